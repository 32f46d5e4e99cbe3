"""Depth stage: disparity of a rectified pair → metric depth with per-pixel uncertainty."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from casnav.errors import CasnavError
from casnav.rig import Rig
from casnav.stereo.disparity import BTDPMatcher, compute_disparity
from casnav.stereo.postprocess import fill_holes
from casnav.stereo.params import DepthParams
from casnav.types import DepthMap


def depth_uncertainty(depth_m: np.ndarray, f_px: float, baseline_m: float,
                      sigma_disparity_px: float) -> np.ndarray:
    """1-sigma depth error Z²·σ_d/(f·B), metres; NaN where depth is NaN. (H, W) float32."""
    z = np.asarray(depth_m, np.float32)
    return (z * z * np.float32(sigma_disparity_px / (f_px * baseline_m))).astype(np.float32)


def disparities_for(rig: Rig, params: DepthParams) -> int:
    """Disparities the depth stage searches on ``rig``: ``params.ndisp``, widened to reach
    ``params.min_depth_m`` (ceil(f·B / min_depth_m): the 320x240 OAK-D-like rig keeps 48)."""
    nd = int(params.ndisp)
    if params.min_depth_m > 0:
        nd = max(nd, int(np.ceil(rig.f_px * rig.baseline_m / params.min_depth_m)))
    return nd


class DepthEstimator:
    """Dense depth of the left image of a rectified pair from ``rig``.

    ``compute`` releases the GIL inside the numba kernel (method "bt-dp"), so other Python
    threads run meanwhile. Call ``close()`` (or use as a context manager) to stop its threads.
    """

    def __init__(self, rig: Rig, params: DepthParams = DepthParams()):
        self.rig = rig
        if params.method != "device":
            params = replace(params, ndisp=disparities_for(rig, params))
        self.params = params
        self._f_px = rig.f_px
        self._baseline_m = rig.baseline_m
        self._matcher = BTDPMatcher(params) if params.method == "bt-dp" else None

    def compute(self, left: np.ndarray, right: np.ndarray, device_disparity_px: np.ndarray | None = None,
                where: str = "frame") -> DepthMap:
        """left, right: (H, W) uint8 gray or (H, W, 3) uint8 BGR, rectified, same size.
        device_disparity_px: the camera's disparity of this pair ((H, W) float32 px, NaN =
        invalid), required by method "device" and ignored by the others. where: names the
        frame in error messages."""
        if self.params.method == "device":
            disp, conf = self._device(left, device_disparity_px, where)
        else:
            disp, conf = compute_disparity(left, right, self.params, matcher=self._matcher)
        return self.depth_map(disp, conf)

    def depth_map(self, disparity_px: np.ndarray, confidence: np.ndarray) -> DepthMap:
        """The DepthMap of a disparity map ((H, W) float32 px, NaN = invalid) and its confidence."""
        depth = self.rig.depth_from_disparity(disparity_px)
        sigma = depth_uncertainty(depth, self._f_px, self._baseline_m, self.params.sigma_disparity_px)
        return DepthMap(disparity_px=disparity_px, depth_m=depth, sigma_depth_m=sigma, confidence=confidence)

    def _device(self, left: np.ndarray, disp: np.ndarray | None, where: str):
        if disp is None:
            raise CasnavError(f"{where}: depth method 'device' needs the camera's own disparity, "
                              "and this source gives none; open the OAK-D with oak:?disparity=1 or "
                              "set [depth] method = \"bt-dp\"")
        disp = np.asarray(disp, np.float32)
        if disp.shape != np.shape(left)[:2]:
            raise CasnavError(f"{where}: the camera's disparity is {disp.shape[1]}x{disp.shape[0]} but the "
                              f"images are {np.shape(left)[1]}x{np.shape(left)[0]}; request both at one size")
        disp = np.where(disp > 0, disp, np.nan).astype(np.float32)
        conf = np.isfinite(disp).astype(np.float32)
        if self.params.fill:
            disp = fill_holes(disp)
        return disp, conf

    def close(self) -> None:
        if self._matcher is not None:
            self._matcher.close()

    def __enter__(self) -> "DepthEstimator":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
