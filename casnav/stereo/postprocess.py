"""Post-processing of a disparity map: median across scanlines, hole filling.

All maps are (H, W) float32 disparities in px with NaN = invalid; functions return new arrays.
"""

from __future__ import annotations

import numpy as np

from casnav.stereo._post_kernels import fill_rows, median5_columns


def vertical_median(disp_px: np.ndarray, size: int) -> np.ndarray:
    """Median over ``size`` vertically adjacent pixels (Birchfield–Tomasi's streak removal).

    disp_px: (H, W) float32 px, NaN = invalid (NaN only where the centre pixel is NaN;
    invalid neighbours are replaced by the centre value). size: odd >= 3; rows at the border
    replicate. Returns (H, W) float32.
    """
    if size <= 1:
        return disp_px.copy()
    if size % 2 == 0:
        raise ValueError(f"median size must be odd, got {size}")
    if size == 5:  # the default: one pass (numba)
        d = np.ascontiguousarray(disp_px, np.float32)
        out = np.empty_like(d)
        median5_columns(d, out)
        return out
    r = size // 2
    pad = np.pad(disp_px, ((r, r), (0, 0)), mode="edge")
    h = disp_px.shape[0]
    stack = np.stack([pad[i:i + h] for i in range(size)])
    stack = np.where(np.isnan(stack), disp_px[None], stack)
    if size == 3:
        out = _med3(*stack)
    else:
        out = np.median(stack, axis=0)
    return out.astype(np.float32)


def _med3(a, b, c):
    return np.maximum(np.minimum(a, b), np.minimum(np.maximum(a, b), c))


def fill_holes(disp_px: np.ndarray) -> np.ndarray:
    """Dense map: each invalid pixel takes the smaller (background) of the nearest valid
    disparities to its left and right in the same row (occlusions are background); pixels with
    a valid neighbour on one side only take that one; rows with none stay NaN.

    disp_px: (H, W) float32 px, NaN = invalid. Returns (H, W) float32.
    """
    d = np.ascontiguousarray(disp_px, np.float32)
    out = np.empty_like(d)
    fill_rows(d, out)
    return out
