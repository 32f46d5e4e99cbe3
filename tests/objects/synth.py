"""Hand-made scenes for the objects stage: a ground plane and a far wall seen from head height,
fronto-parallel box-shaped movers, a walking/turning camera, and the MotionEstimate/DepthMap the
upstream stages would produce (moving flags set on the movers' points)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from casnav.rig import Rig
from casnav.types import DepthMap, MotionEstimate

W, H = 320, 240
F_PX, CX, CY, BASELINE_M = 300.0, 160.0, 120.0, 0.1
CAMERA_HEIGHT_M = 1.6
WALL_M = 25.0


def rig() -> Rig:
    return Rig.from_rectified(F_PX, CX, CY, BASELINE_M, W, H)


@dataclass
class Mover:
    """A fronto-parallel box standing on the ground: centre (x, z) world metres, size (w, h) m,
    ground velocity (vx, vz) m/s, and which vertical part of it has moving points (0 = top, 1 = feet)."""

    x_m: float
    z_m: float
    width_m: float
    height_m: float
    vx_mps: float = 0.0
    vz_mps: float = 0.0
    moving_part: tuple[float, float] = (0.0, 1.0)
    n_points: int = 20


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def background_depth() -> np.ndarray:
    """(H, W) float32 metres: level ground below the horizon, a wall at WALL_M above it."""
    v = np.arange(H, dtype=np.float64)[:, None] + 0.5
    with np.errstate(divide="ignore"):
        zg = np.where(v > CY, F_PX * CAMERA_HEIGHT_M / (v - CY), np.inf)
    return np.broadcast_to(np.minimum(zg, WALL_M), (H, W)).astype(np.float32).copy()


def depth_map(depth_m: np.ndarray) -> DepthMap:
    d = (F_PX * BASELINE_M / depth_m).astype(np.float32)
    sigma = (depth_m ** 2 * 0.25 / (F_PX * BASELINE_M)).astype(np.float32)
    return DepthMap(d, depth_m.astype(np.float32), sigma, np.ones_like(d))


def mover_rect(centre_cam: np.ndarray, m: Mover) -> tuple[int, int, int, int] | None:
    """Projected (x0, y0, x1, y1) of a mover whose bottom-centre is at centre_cam (camera frame)."""
    x, y_feet, z = centre_cam
    if z <= 0.5:
        return None
    x0 = CX + F_PX * (x - m.width_m / 2) / z
    x1 = CX + F_PX * (x + m.width_m / 2) / z
    y0 = CY + F_PX * (y_feet - m.height_m) / z
    y1 = CY + F_PX * y_feet / z
    r = (int(round(max(x0, 0))), int(round(max(y0, 0))), int(round(min(x1, W))), int(round(min(y1, H))))
    return r if r[2] > r[0] and r[3] > r[1] else None


def render(movers_cam: list[tuple[np.ndarray, Mover]], rng: np.random.Generator, n_static: int = 250,
           noise_moving: int = 0, depth_noise_rel: float = 0.01):
    """Depth map and MotionEstimate of one frame. movers_cam: (bottom-centre in camera frame, Mover).
    Returns (depth_m array, MotionEstimate-without-ego fields as dict, per-mover rects)."""
    depth = background_depth()
    rects = []
    for c, m in sorted(movers_cam, key=lambda cm: -cm[0][2]):  # far to near
        r = mover_rect(c, m)
        rects.append(r)
        if r is not None:
            depth[r[1]:r[3], r[0]:r[2]] = c[2]
    pts, mov = [], []
    sp = np.column_stack([rng.uniform(0, W, n_static), rng.uniform(0, H, n_static)])
    pts.append(sp)
    mov.append(np.zeros(n_static, bool))
    for (c, m), r in zip(movers_cam, rects):
        if r is None:
            continue
        y_a = r[1] + m.moving_part[0] * (r[3] - r[1])
        y_b = r[1] + m.moving_part[1] * (r[3] - r[1])
        mp = np.column_stack([rng.uniform(r[0], r[2] - 1e-3, m.n_points), rng.uniform(y_a, y_b - 1e-3, m.n_points)])
        pts.append(mp)
        mov.append(np.ones(m.n_points, bool))
    if noise_moving:
        pts.append(np.column_stack([rng.uniform(0, W, noise_moving), rng.uniform(0, H, noise_moving)]))
        mov.append(np.ones(noise_moving, bool))
    p = np.concatenate(pts).astype(np.float32)
    moving = np.concatenate(mov)
    ij = np.clip(p.astype(np.int64), 0, [W - 1, H - 1])
    z = depth[ij[:, 1], ij[:, 0]] * (1 + depth_noise_rel * rng.standard_normal(len(p)))
    return depth, p, z.astype(np.float32), moving, rects


def motion_estimate(p, z, moving, ego_R=None, ego_t=None, moving_residual=3.0) -> MotionEstimate:
    """moving_residual: the moving points' residual, sigmas (3: an ordinary mover, below the
    objects stage's pair_min_residual_sigma)."""
    n = len(p)
    return MotionEstimate(points_px=p, track_ids=np.arange(n, dtype=np.int64), depth_m=z,
                          residual=np.where(moving, moving_residual, 0.5).astype(np.float32),
                          moving_prob=np.where(moving, 0.9, 0.05).astype(np.float32), moving=moving,
                          ego_R=ego_R, ego_t_m=ego_t, model="stereo6dof")


def walk(movers: list[Mover], n_frames: int, fps: float, cam_speed_mps: float, yaw_rate_rps: float,
         rng: np.random.Generator, moving_residual: float = 3.0, **render_kw):
    """A camera walking forward (world +z) while turning its head, over static ground and the movers.

    Yields per frame: (t_s, MotionEstimate, DepthMap, [(bottom-centre cam, ground velocity cam, rect)]).
    World = first camera frame; camera k at C_k = (0, 0, v t), rotation R_k = rot_y(yaw t) (world→cam).
    """
    prev = None
    for k in range(n_frames):
        t = k / fps
        C = np.array([0.0, 0.0, cam_speed_mps * t])
        Rk = rot_y(yaw_rate_rps * t)
        cams = []
        for m in movers:
            pw = np.array([m.x_m + m.vx_mps * t, CAMERA_HEIGHT_M, m.z_m + m.vz_mps * t])
            cams.append((Rk @ (pw - C), m))
        depth, p, z, moving, rects = render(cams, rng, **render_kw)
        if prev is None:
            ego_R, ego_t = None, None
        else:
            Rp, Cp = prev
            ego_R = Rk @ Rp.T
            ego_t = Rk @ (Cp - C)
        prev = (Rk, C)
        truth = [(c, Rk @ np.array([m.vx_mps, 0.0, m.vz_mps]), r) for (c, m), r in zip(cams, rects)]
        yield t, motion_estimate(p, z, moving, ego_R, ego_t, moving_residual), depth_map(depth), truth
