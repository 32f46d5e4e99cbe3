"""The ground plane, fitted to the dense disparity map, and the pixels that lie on it.

A plane in 3-D is an affine function in disparity space: a plane n·X = h (unit normal n, the
camera h metres from it) seen by a rectified rig of focal f px, principal point (cx, cy) and
baseline B m has, at pixel (x, y), the disparity

    d(x, y) = a·x + b·y + c,   a = B·n_x/h,  b = B·n_y/h,  c = B·(f·n_z − n_x·cx − n_y·cy)/h

so the ground is found by a RANSAC of 3-point planes over a grid of disparity samples, kept only
when its normal is near the image's down direction and its distance from the camera is a
plausible eye height (a wall or a car side has the wrong normal). A pixel whose disparity puts
it less than ``ground_height_m`` above that plane, along its viewing ray, is ground:
a point at disparity d on the ray whose ground point has disparity d_g lies h·(d − d_g)/d above
the plane. This follows the head's pitch and roll every frame, where a fixed gradient test
(``mask.ground_like``) cannot, and needs no slope between neighbouring rows (a matcher's ground
often comes out in flat terraces). The bottom ``ground_height_m`` of an object standing on the
ground is within the tolerance too; the objects stage puts it back (``mask.extend_to_feet``).
The loops over samples and pixels are numba kernels (``_ground_kernels``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from casnav.objects import _ground_kernels as K
from casnav.objects.params import ObjectParams


@dataclass(frozen=True)
class GroundPlane:
    """d(x, y) = a·x + b·y + c px at pixel (x, y); height_m: the camera's distance from it, m."""

    a: float
    b: float
    c: float
    height_m: float

    def disparity_px(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return self.a * x + self.b * y + self.c


def plane_height_m(plane, f_px: float, cx: float, cy: float, baseline_m: float) -> tuple[float, float]:
    """For a plane (a, b, c) of d = a·x + b·y + c: (the camera's distance to it, m; the cosine
    between its normal and the image's down axis); (inf, 0) for a degenerate one. In float
    arithmetic: numpy's per-call cost on a single plane is most of the work."""
    a, b, c = float(plane[0]), float(plane[1]), float(plane[2])
    f_px, cx, cy, baseline_m = float(f_px), float(cx), float(cy), float(baseline_m)
    cz = (c + a * cx + b * cy) / f_px  # = B·n_z/h
    k = math.sqrt(a * a + b * b + cz * cz)  # = B/h
    return (baseline_m / k, b / k) if k > 0 else (math.inf, 0.0)


def fit_ground_plane(disparity_px: np.ndarray, f_px: float, cx: float, cy: float, baseline_m: float,
                     rng: np.random.Generator, params: ObjectParams = ObjectParams()) -> GroundPlane | None:
    """The ground plane of a (H, W) float32 disparity map (px, NaN = invalid), or None.

    Samples: every ``ground_grid_px``-th pixel with a valid disparity ≥ ``ground_min_disparity_px``.
    RANSAC: ``ground_ransac_iterations`` 3-point planes; a plane qualifies when the camera lies
    ``ground_min_height_m``..``ground_max_height_m`` from it and its normal is within
    ``ground_max_tilt_deg`` of the image's down axis; the one with the most samples within
    ``ground_fit_tol_px`` wins (at least ``ground_min_inlier_frac`` of the samples; counted on
    an even subset of at most ``ground_score_samples``), refined by least squares on all its
    samples within that tolerance."""
    p = params
    g = max(1, int(p.ground_grid_px))
    h_px, w_px = disparity_px.shape
    size = -(-h_px // g) * -(-w_px // g)
    x, y, d = np.empty(size), np.empty(size), np.empty(size)
    n = K.grid_samples(np.asarray(disparity_px, np.float32), g, np.float32(p.ground_min_disparity_px), x, y, d)
    if n < max(3, int(p.ground_min_samples)):
        return None
    x, y, d = x[:n], y[:n], d[:n]
    cos_min = float(np.cos(np.radians(p.ground_max_tilt_deg)))
    tri = rng.integers(0, n, size=(int(p.ground_ransac_iterations), 3))
    step = max(1, -(-n // int(p.ground_score_samples)))  # hypotheses are scored on a subset
    best = np.empty(3)
    count = K.best_plane(x, y, d, tri, float(f_px), float(cx), float(cy), float(baseline_m),
                         float(p.ground_min_height_m), float(p.ground_max_height_m), cos_min, step,
                         float(p.ground_fit_tol_px), best)
    if count < 0 or count < p.ground_min_inlier_frac * len(range(0, n, step)):
        return None
    ata, atb = np.empty((3, 3)), np.empty(3)
    K.inlier_normal_equations(*(float(v) for v in best), x, y, d, float(p.ground_fit_tol_px), ata, atb)
    plane = np.linalg.solve(ata, atb) if abs(np.linalg.det(ata)) > 1e-9 else best
    h, cos_down = plane_height_m(plane, f_px, cx, cy, baseline_m)
    if not (p.ground_min_height_m <= h <= p.ground_max_height_m and cos_down >= cos_min):
        plane = best  # the refinement left the plausible range: keep the best sample's plane
        h, _ = plane_height_m(plane, f_px, cx, cy, baseline_m)
    return GroundPlane(float(plane[0]), float(plane[1]), float(plane[2]), float(h))


def on_ground_plane(disparity_px: np.ndarray, plane: GroundPlane, window: tuple[int, int, int, int],
                    params: ObjectParams = ObjectParams()) -> np.ndarray:
    """(y1 − y0, x1 − x0) bool over ``window`` (x0, y0, x1, y1) px: pixels less than
    ``ground_height_m`` above the plane (and not below it by more than that), where the plane is
    in front of the camera (its disparity > 0) and that height is known to better than
    ``ground_height_m`` (1-sigma h·σ_d/d with σ_d = ``ground_disparity_sigma_px``: far pixels,
    whose height is noise, are left to the gradient test). NaN disparities are not ground."""
    x0, y0, x1, y1 = window
    out = np.empty((y1 - y0, x1 - x0), bool)
    K.ground_mask(np.ascontiguousarray(disparity_px, np.float32), plane.a, plane.b, plane.c, plane.height_m,
                  float(params.ground_disparity_sigma_px), float(params.ground_height_m), int(x0), int(y0),
                  int(x1), int(y1), out)
    return out
