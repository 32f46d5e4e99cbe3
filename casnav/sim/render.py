"""Rendering a scenario into stereo frames with exact ground truth, and writing it as a clip.

Per frame: the wearer's head pose, the movers posed at that instant, both views ray cast by the
numba kernels (left and right share the scene state: a synchronised stereo pair), then a lens
blur, the right camera's gain/offset mismatch and Gaussian sensor noise (seeded per frame).
Ground truth comes from the left view's pixel-centre rays: disparity f·B/Z from the exact ray
depth (NaN for sky), mover ids per pixel, and one ``GTObject`` per *visible* mover (objects
with no visible pixel are not listed; static street furniture and parked cars are never listed,
their pixels have id 0).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterator

import cv2
import numpy as np

from casnav.errors import CasnavError
from casnav.rig import Rig
from casnav.sim import _render_kernels as rk
from casnav.sim.camera import Pose
from casnav.sim.params import SimParams
from casnav.sim.scenarios import SCENARIOS, Scenario, build_scenario
from casnav.sim.scene import Primitives, SceneBuilder
from casnav.types import FrameGT, GTObject, StereoFrame

NOISE_STREAM = 7                # rng stream tag of the per-frame sensor noise
POSES_HEADER = "frame,t_s,r00,r01,r02,r10,r11,r12,r20,r21,r22,tx_m,ty_m,tz_m"


@dataclass(frozen=True)
class View:
    """One rendered view. radiance: (H, W) float32 in [0, 1]; depth_m: (H, W) float32 camera Z,
    inf = sky; ids: (H, W) uint16 mover id (0 = static)."""

    radiance: np.ndarray
    depth_m: np.ndarray
    ids: np.ndarray


@dataclass(frozen=True)
class SimFrame:
    """A rendered frame with everything known about it.

    frame: the StereoFrame (uint8 images, gt filled); pose: left camera pose;
    left, right: the noise-free views (right depth/ids are GT of the right image).
    """

    frame: StereoFrame
    pose: Pose
    left: View
    right: View


def rig_for(width: int, height: int, params: SimParams = SimParams()) -> Rig:
    """The ideal rectified OAK-D-like rig of the simulator for an image size."""
    f = 0.5 * width / math.tan(0.5 * math.radians(params.hfov_deg))
    return Rig.from_rectified(f, 0.5 * (width - 1), 0.5 * (height - 1), params.baseline_m, width, height)


def render_view(prims: Primitives, R_wc: np.ndarray, centre_m: np.ndarray, rig: Rig, sun_dir: np.ndarray,
                params: SimParams) -> View:
    """Ray cast ``prims`` from a camera at ``centre_m`` (world) with orientation ``R_wc``."""
    Rt = np.ascontiguousarray(prims.R.transpose(0, 2, 1))           # world -> local
    M = np.ascontiguousarray(Rt @ R_wc)                              # camera ray dir -> local
    org = np.ascontiguousarray(np.einsum("nij,nj->ni", Rt, centre_m - prims.centre))
    light = np.ascontiguousarray(np.einsum("nij,j->ni", Rt, sun_dir))
    w, h = rig.width, rig.height
    bounds = rk.screen_bounds(M, org, prims.half, rig.f_px, rig.cx, rig.cy, params.near_m)
    start, items = rk.bin_tiles(bounds, params.tile_px, w, h)
    img, depth, ids = rk.render_view(w, h, rig.f_px, rig.cx, rig.cy, params.supersample, params.tile_px,
                                     start, items, prims.kinds, prims.half, org, M, prims.mats,
                                     prims.mat_params, light, prims.mover_ids,
                                     np.ascontiguousarray(R_wc), params.ambient, params.diffuse,
                                     params.sky_horizon, params.sky_zenith, params.near_m)
    return View(img, depth, ids)


def gt_objects(scenario: Scenario, t_s: float, pose: Pose, depth_m: np.ndarray, ids: np.ndarray) -> tuple[GTObject, ...]:
    """One GTObject per mover with visible pixels (box of its id pixels, median depth, centre and
    ground-relative velocity in the left camera frame)."""
    out = []
    for m in scenario.movers:
        ys, xs = np.nonzero(ids == m.id)
        if xs.size == 0:
            continue
        box = (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1)
        pos = pose.to_camera(m.centre(t_s))
        vel = pose.R_cw @ m.velocity(t_s)
        out.append(GTObject(id=int(m.id), box=box, depth_m=float(np.median(depth_m[ys, xs])),
                            position_m=tuple(float(v) for v in pos), velocity_mps=tuple(float(v) for v in vel),
                            moving=True, visible_px=int(xs.size), extra={"class": m.cls}))
    return tuple(out)


class SimClip:
    """A rendered scenario: ``rig``, ``n_frames``, ``fps``, ``frames()`` (StereoFrames with GT),
    ``pose(i)`` (left camera, world->camera via ``Pose.R_cw``/``t_cw``) and ``render(i)``."""

    def __init__(self, scenario: Scenario, width: int, height: int, fps: float, params: SimParams = SimParams()):
        if params.exposure_wave_amp and not (params.exposure_wave_period_s > 0 and abs(params.exposure_wave_amp) < 1):
            raise CasnavError(f"sim: the exposure wave needs a period > 0 s and an amplitude below 1, got "
                              f"{params.exposure_wave_period_s} s and {params.exposure_wave_amp}")
        self.scenario = scenario
        self.params = params
        self.fps = float(fps)
        self.n_frames = max(1, int(round(scenario.seconds * self.fps)))
        self.rig = rig_for(width, height, params)

    @property
    def name(self) -> str:
        return self.scenario.name

    @property
    def source(self) -> str:
        s = self.scenario
        return (f"casnav sim {s.name} OUT --seed {s.seed} --width {self.rig.width} --height {self.rig.height} "
                f"--fps {self.fps:g} --seconds {s.seconds:g} (synthetic street)")

    def t_s(self, i: int) -> float:
        return i / self.fps

    def pose(self, i: int) -> Pose:
        return self.scenario.head.pose(self.t_s(i))

    def primitives(self, i: int) -> Primitives:
        """Static street plus the movers posed at frame i."""
        return self._primitives_at(self.t_s(i))

    def _primitives_at(self, t_s: float) -> Primitives:
        b = SceneBuilder()
        for m in self.scenario.movers:
            m.add_parts(b, t_s)
        return Primitives.concat([self.scenario.static, b.build()]) if len(b) else self.scenario.static

    def exposure_gain(self, t_s: float) -> float:
        """Both cameras' gain at time t_s (``SimParams.exposure_wave_*``; 1 = constant exposure)."""
        p = self.params
        if p.exposure_wave_amp == 0:
            return 1.0
        return 1.0 + p.exposure_wave_amp * math.sin(2.0 * math.pi * t_s / p.exposure_wave_period_s)

    def _expose(self, radiance: np.ndarray, gain: float, offset_dn: float, rng: np.random.Generator) -> np.ndarray:
        p = self.params
        dn = radiance * np.float32(p.exposure_dn)
        if p.psf_sigma_px > 0:
            dn = cv2.GaussianBlur(dn, (0, 0), p.psf_sigma_px)
        dn = dn * np.float32(gain) + np.float32(offset_dn)
        if p.noise_sigma_dn > 0:
            dn = dn + rng.standard_normal(dn.shape, np.float32) * np.float32(p.noise_sigma_dn)
        return np.clip(np.rint(dn), 0, 255).astype(np.uint8)

    def render(self, i: int) -> SimFrame:
        """Frame i (0 <= i < n_frames) with its ground truth."""
        if not 0 <= i < self.n_frames:
            raise IndexError(f"frame {i} outside 0..{self.n_frames - 1}")
        s = self.scenario
        t = self.t_s(i)
        pose = self.pose(i)
        prims = self.primitives(i)
        left = render_view(prims, pose.R_wc, pose.centre_m, self.rig, s.sun_dir, self.params)
        dt = self.params.right_time_offset_s  # (an unsynchronised right camera sees a later scene)
        pose_r, prims_r = (pose, prims) if dt == 0 else (s.head.pose(t + dt), self._primitives_at(t + dt))
        right_centre = pose_r.centre_m + pose_r.R_wc @ np.array([self.rig.baseline_m, 0.0, 0.0])
        right = render_view(prims_r, pose_r.R_wc, right_centre, self.rig, s.sun_dir, self.params)
        rng = np.random.default_rng([s.seed, SCENARIOS.index(s.name), i, NOISE_STREAM])
        g = self.exposure_gain(t)
        left_u8 = self._expose(left.radiance, g, 0.0, rng)
        right_u8 = self._expose(right.radiance, g * s.right_gain, s.right_offset_dn, rng)
        disparity = self.rig.disparity_from_depth(np.where(np.isfinite(left.depth_m), left.depth_m, np.nan))
        gt = FrameGT(disparity_px=disparity, moving_ids=left.ids.copy(),
                     objects=gt_objects(s, t, pose, left.depth_m, left.ids))
        return SimFrame(StereoFrame(i, t, left_u8, right_u8, gt, right_offset_s=dt), pose, left, right)

    def frames(self) -> Iterator[StereoFrame]:
        for i in range(self.n_frames):
            yield self.render(i).frame

    def poses_csv(self) -> str:
        """``gt/poses.csv`` text: world->left-camera (X_cam = R X_world + t) per frame; world frame
        X across the street, Y along it, Z up, metres."""
        rows = [POSES_HEADER]
        for i in range(self.n_frames):
            p = self.pose(i)
            vals = list(p.R_cw.ravel()) + list(p.t_cw)
            rows.append(f"{i},{self.t_s(i):.6f}," + ",".join(f"{v:.9f}" for v in vals))
        return "\n".join(rows) + "\n"


def render_scenario(name: str, seed: int = 0, width: int = 320, height: int = 240, fps: float = 15.0,
                    seconds: float = 4.0, params: SimParams = SimParams()) -> SimClip:
    """The scenario ``name`` (one of ``SCENARIOS``) for ``seed`` as a lazily rendered clip."""
    if width < 16 or height < 16:
        raise CasnavError(f"sim: image size {width}x{height} too small (need at least 16x16)")
    if not fps > 0:
        raise CasnavError(f"sim: --fps must be > 0 (got {fps})")
    return SimClip(build_scenario(name, seed, seconds, params), int(width), int(height), fps, params)


def write_scenario(name: str, out_dir: str | os.PathLike, seed: int = 0, width: int = 320, height: int = 240,
                   fps: float = 15.0, seconds: float = 4.0, progress: Callable[[int, int], None] | None = None,
                   overwrite: bool = False, params: SimParams = SimParams()) -> Path:
    """Render scenario ``name`` into a clip folder (clip spec v1, with gt/ and gt/poses.csv).

    progress(done, total) is called after each frame. Returns the clip path.
    """
    from casnav.io.clip import ClipWriter
    clip = render_scenario(name, seed, width, height, fps, seconds, params)
    out = Path(out_dir)
    sc = clip.scenario
    meta = {"sim": {"scenario": sc.name, "seed": sc.seed, "seconds": sc.seconds,
                    "movers": [{"id": m.id, "class": m.cls} for m in sc.movers]}}
    writer = ClipWriter(out, clip.fps, clip.rig, source=clip.source, rectified=True, overwrite=overwrite,
                        meta_extra=meta)
    try:
        for i in range(clip.n_frames):
            writer.write(clip.render(i).frame)
            if progress is not None:
                progress(i + 1, clip.n_frames)
    finally:
        writer.close()
    gt_dir = out / "gt"
    gt_dir.mkdir(parents=True, exist_ok=True)
    tmp = gt_dir / "poses.csv.tmp"
    tmp.write_text(clip.poses_csv())
    os.replace(tmp, gt_dir / "poses.csv")
    return out
