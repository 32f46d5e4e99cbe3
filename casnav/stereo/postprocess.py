"""Post-processing of a disparity map: median across scanlines, hole filling.

All maps are (H, W) float32 disparities in px with NaN = invalid; functions return new arrays.
"""

from __future__ import annotations

import numpy as np

from casnav.stereo._post_kernels import fill_rows, post_rows


def vertical_median(disp_px: np.ndarray, size: int) -> np.ndarray:
    """Median over ``size`` vertically adjacent pixels (Birchfield–Tomasi's streak removal).

    disp_px: (H, W) float32 px, NaN = invalid (NaN only where the centre pixel is NaN;
    invalid neighbours are replaced by the centre value). size: odd >= 3, <= 1 = off; rows at
    the border replicate. Returns (H, W) float32. (The matcher applies the same median, fused
    with its validity and confidence, in ``_post_kernels.post_rows``.)
    """
    if size > 1 and size % 2 == 0:
        raise ValueError(f"median size must be odd, got {size}")
    d = np.ascontiguousarray(disp_px, np.float32)
    out, conf = np.empty_like(d), np.empty_like(d)
    post_rows(d, np.zeros(d.shape, np.uint8), np.zeros_like(d), 0, d.shape[0], np.uint8(0), int(size),
              np.float32(1), np.float32(1), out, conf)
    return out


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
