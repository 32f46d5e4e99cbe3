"""numba kernels of the objects stage's look-ups at the moving points' pixels (the nearest pixel,
np.rint, of each point). Pure: imports only numpy and numba. Points are finite px (x, y)."""

import numpy as np
from numba import njit


@njit(nogil=True, cache=True)
def fill_missing_depths(points_px, depth_map_m, depth_m):
    """depth_m[i], where not finite, := the depth map at point i's nearest pixel (float32 ->
    float64), NaN when that pixel is outside the map (``stage.point_depths``).

    points_px: (N, 2) float64 px.  depth_map_m: (H, W) float32 m.  depth_m: (N,) float64 m, in place."""
    h, w = depth_map_m.shape
    for i in range(depth_m.size):
        if np.isfinite(depth_m[i]):
            continue
        x, y = np.rint(points_px[i, 0]), np.rint(points_px[i, 1])
        if 0 <= x < w and 0 <= y < h:
            depth_m[i] = depth_map_m[int(y), int(x)]
        else:
            depth_m[i] = np.nan


@njit(nogil=True, cache=True)
def box_seed_keep(seeds_px, labels, label, ground, seed_disparity_px, min_disparity_px, keep):
    """keep[k] := seed k spans the object's box (``ObjectTracker._box_seeds``): its nearest
    pixel is outside the image, or is ``label``'s or not ``ground``; or min_disparity_px > 0
    and its disparity is not >= min_disparity_px (NaN included).

    seeds_px: (K, 2) float64 px.  labels: (H, W) uint16.  ground: (H, W) bool.
    seed_disparity_px: (K,) float64 px (read only when min_disparity_px > 0).  keep: (K,) bool out."""
    h, w = labels.shape
    for k in range(seeds_px.shape[0]):
        x, y = np.rint(seeds_px[k, 0]), np.rint(seeds_px[k, 1])
        ok = True
        if 0 <= x < w and 0 <= y < h:
            xi, yi = int(x), int(y)
            ok = labels[yi, xi] == label or not ground[yi, xi]
        if min_disparity_px > 0 and not seed_disparity_px[k] >= min_disparity_px:
            ok = True
        keep[k] = ok


@njit(nogil=True, cache=True)
def count_on_ground(seeds_px, ground, seed_disparity_px, by_disparity, min_disparity_px):
    """How many seeds have a ``ground`` nearest pixel (clipped to the image) and, with
    ``by_disparity``, a disparity >= min_disparity_px (not NaN) (``ObjectTracker._on_ground``).

    seeds_px: (K, 2) float64 px.  ground: (H, W) bool.  seed_disparity_px: (K,) float64 px
    (read only with by_disparity)."""
    h, w = ground.shape
    n = 0
    for k in range(seeds_px.shape[0]):
        xi = min(max(int(np.rint(seeds_px[k, 0])), 0), w - 1)
        yi = min(max(int(np.rint(seeds_px[k, 1])), 0), h - 1)
        if ground[yi, xi] and (not by_disparity or seed_disparity_px[k] >= min_disparity_px):
            n += 1
    return n
