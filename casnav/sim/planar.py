"""A second street renderer, built apart from ``casnav.sim``'s, for scenes the method was not tuned on.

Issue 4 asks for the metrics on "scenes you have not seen, from another renderer with other
textures, motions and people". Everything the motion and objects stages were tuned on comes from
the main simulator (analytic boxes, cylinders and ellipsoids ray cast by numba kernels,
procedural textures, its head model, its movers). This module shares none of that:

- **Geometry**: textured planar rectangles only (``Quad``); people are flat cut-outs (torso,
  head and two legs that swing about the hip), cars boxes of five quads, the street a ground quad
  with a road on it, façades, posters and poles.
- **Textures**: real photographs (``casnav/sim/photos``: OpenCV's Aloe, basketball and
  rubber-whale images, a calibration chessboard, Middlebury Cones), tiled, mip-mapped by the
  pixel's footprint and sampled trilinearly.
- **Rendering**: ray-plane intersection per quad within its projected bounding box (a numba
  kernel, ``_planar_kernels``), a z-buffer, 2×2 supersampling box-filtered for the images (the
  ground truth from the pixel-centre rays), flat shading per quad, vignetting, signal-dependent
  (shot + read) noise; no lens blur.
- **Motion**: the wearer's head turns by a sum of random sinusoids (not a scan), bobs with a
  rectified-sine gait; movers: a person crossing, a person walking ahead, a car coming down the
  road, a cyclist crossing diagonally, a person and a car at once; the static walk and stand.
- **Camera**: the same 7.5 cm OAK-D-like baseline (the product's camera), but a 68° field of view.

A clip is written like the main simulator's (``write_planar``: clip spec v1 with ``gt/``), so
``casnav eval`` scores it unchanged; ``casnav eval --sim-seeds S --renderer planar`` renders and
scores every scenario.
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
from casnav.sim import _planar_kernels as PK
from casnav.types import FrameGT, GTObject, StereoFrame

PLANAR_SCENARIOS = ("static_walk", "static_stand", "crossing", "car_approach", "walker_ahead",
                    "cyclist_diagonal", "person_and_car")
PHOTOS = ("aloe", "basketball", "rubberwhale", "chessboard", "cones")
PHOTO_DIR = Path(__file__).resolve().parent / "photos"

HFOV_DEG = 68.0          # field of view of the rectified pair, degrees (the main sim: 72)
BASELINE_M = 0.075       # OAK-D baseline, m
SUPERSAMPLE = 2          # image rays per pixel side (box-filtered); ground truth from the pixel centres
NEAR_M = 0.1             # intersections nearer than this are ignored, m
SKY = (0.80, 0.62)       # sky radiance at the horizon and straight up
EXPOSURE_DN = 230.0      # DN of radiance 1
READ_NOISE_DN = 1.5      # read noise 1-sigma, DN
SHOT_NOISE_DN2 = 0.03    # shot noise variance per DN of signal, DN² (sigma 2.9 DN at 200 DN)
VIGNETTING = 0.22        # radiance falls by this at the image corners (quadratic in the radius)
RIGHT_GAIN_MAX = 0.03    # right camera gain drawn from 1 ± this
NOISE_STREAM = 11        # rng stream tag of the per-frame noise
GAIT_LEG_SWING_RAD = 0.40  # legs swing ±this about the hip
STEP_HZ_PER_MPS = 1.35   # a walker's step rate per m/s of speed
CAR_HALF_WIDTH_M = 0.9   # half the width of a moving car, m
MIP_LEVELS = 7           # texture pyramid levels (256 px down to 4 px of detail)


@dataclass(frozen=True)
class Quad:
    """A textured rectangle: ``centre`` (3,) world m; ``u``, ``v`` (3,) its half-extent axes (world,
    m, orthogonal); ``photo`` index into ``PHOTOS``; ``tile_m`` the side of one texture tile on it,
    m; ``shade`` radiance scale; ``mover`` id (0 = static)."""

    centre: np.ndarray
    u: np.ndarray
    v: np.ndarray
    photo: int
    tile_m: float
    shade: float
    mover: int = 0


def _quad(c, u, v, photo, tile_m, shade, mover=0) -> Quad:
    return Quad(np.asarray(c, np.float64), np.asarray(u, np.float64), np.asarray(v, np.float64),
                int(photo), float(tile_m), float(shade), int(mover))


def mip_levels(img: np.ndarray, levels: int = MIP_LEVELS) -> np.ndarray:
    """(levels, h, w) float32: ``img`` (h, w) and versions 2, 4, ... times coarser (``cv2.pyrDown``),
    each brought back to (h, w) by bilinear resizing: the texture at each footprint size."""
    h, w = img.shape
    out = [img.astype(np.float32)]
    small = out[0]
    for _ in range(levels - 1):
        small = cv2.pyrDown(small)
        out.append(cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR))
    return np.ascontiguousarray(np.stack(out), np.float32)


def load_photos() -> list[np.ndarray]:
    """The texture photographs as mip pyramids (``mip_levels``: (MIP_LEVELS, 256, 256) float32
    radiance in [0, 1])."""
    out = []
    for name in PHOTOS:
        img = cv2.imread(str(PHOTO_DIR / f"{name}.png"), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise CasnavError(f"planar renderer: texture {PHOTO_DIR / name}.png is missing; reinstall casnav")
        out.append(mip_levels(img.astype(np.float32) / 255.0))
    return out


def box_quads(centre, half, yaw_rad, photo, tile_m, shade, mover=0) -> list[Quad]:
    """Five quads (four sides and the top) of a box standing on its base: ``centre`` (3,) world,
    ``half`` (3,) half-sizes along its length, width and height, turned by ``yaw_rad`` about Z."""
    c = np.asarray(centre, np.float64)
    ca, sa = math.cos(yaw_rad), math.sin(yaw_rad)
    ax = np.array([ca, sa, 0.0]) * half[0]
    ay = np.array([-sa, ca, 0.0]) * half[1]
    az = np.array([0.0, 0.0, 1.0]) * half[2]
    return [_quad(c + ax, ay, az, photo, tile_m, shade * 0.9, mover), _quad(c - ax, ay, az, photo, tile_m, shade * 0.9, mover),
            _quad(c + ay, ax, az, photo, tile_m, shade, mover), _quad(c - ay, ax, az, photo, tile_m, shade, mover),
            _quad(c + az, ax, ay, photo, tile_m, shade * 1.1, mover)]


# ------------------------------------------------------------------------------------------ movers
@dataclass(frozen=True)
class Mover:
    """Something that moves by itself. kind: "person", "car" or "cyclist"; start (3,) world m of
    its ground point; velocity (3,) m/s; photo/shade its texture; size (length or width, height) m."""

    id: int
    kind: str
    start: np.ndarray
    velocity: np.ndarray
    photo: int
    shade: float
    size: tuple
    phase: float = 0.0

    def ground_point(self, t_s: float) -> np.ndarray:
        return self.start + self.velocity * t_s

    def centre(self, t_s: float) -> np.ndarray:
        """(3,) world centre, m (half its height above its ground point)."""
        return self.ground_point(t_s) + np.array([0.0, 0.0, 0.5 * self.size[1]])

    def quads(self, t_s: float) -> list[Quad]:
        g = self.ground_point(t_s)
        speed = float(np.linalg.norm(self.velocity[:2]))
        heading = math.atan2(self.velocity[1], self.velocity[0]) if speed > 0 else 0.0
        if self.kind == "car":
            length, height = self.size
            return box_quads(g + [0, 0, 0.5 * height], (0.5 * length, CAR_HALF_WIDTH_M, 0.5 * height), heading,
                             self.photo, 0.9, self.shade, self.id)
        # a flat cut-out in the vertical plane through the walking direction (a person seen from
        # the side when crossing, a cyclist), or across it (a person walking ahead, seen from behind)
        along = np.array([math.cos(heading), math.sin(heading), 0.0])
        across = np.array([-along[1], along[0], 0.0])
        up = np.array([0.0, 0.0, 1.0])
        width, height = self.size
        if self.kind == "cyclist":
            body = _quad(g + up * 0.5 * height, along * 0.5 * width, up * 0.5 * height, self.photo, 0.6, self.shade, self.id)
            return [body]
        side = abs(along[0]) > 0.5  # crossing the street: seen from the side
        facing = along if side else across
        swing = GAIT_LEG_SWING_RAD * math.sin(2 * math.pi * STEP_HZ_PER_MPS * speed * t_s + self.phase)
        leg_h, torso_h, head_h = 0.47 * height, 0.33 * height, 0.14 * height
        hip = g + up * leg_h
        quads = [_quad(hip + up * 0.5 * torso_h, facing * 0.5 * width, up * 0.5 * torso_h, self.photo, 0.5, self.shade, self.id),
                 _quad(hip + up * (torso_h + 0.55 * head_h), facing * 0.32 * width, up * 0.5 * head_h, self.photo, 0.3,
                       self.shade * 1.15, self.id)]
        for s in (swing, -swing):
            down = -up * math.cos(s) + facing * math.sin(s)
            quads.append(_quad(hip + down * 0.5 * leg_h, np.cross(np.cross(facing, up), down) * 0.16 * width,
                               down * 0.5 * leg_h, self.photo, 0.4, self.shade * 0.8, self.id))
        return quads


# ------------------------------------------------------------------------------------------ wearer
@dataclass(frozen=True)
class Head:
    """The wearer's camera: walks along +Y at ``speed_mps`` (0 = stands); yaw and pitch are sums
    of random sinusoids ``(amp rad, hz, phase)``; the gait bob is a rectified sine."""

    start: np.ndarray
    speed_mps: float
    yaw_terms: tuple
    pitch_rad: float
    pitch_terms: tuple
    bob_m: float
    step_hz: float

    def pose(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(R_wc (3, 3) camera->world, centre (3,) world m) of the left camera."""
        yaw = sum(a * math.sin(2 * math.pi * hz * t_s + ph) for a, hz, ph in self.yaw_terms)
        pitch = self.pitch_rad + sum(a * math.sin(2 * math.pi * hz * t_s + ph) for a, hz, ph in self.pitch_terms)
        bob = self.bob_m * (abs(math.sin(math.pi * self.step_hz * t_s)) - 2 / math.pi)
        centre = self.start + np.array([0.0, self.speed_mps * t_s, bob])
        # camera axes (x right, y down, z forward) looking along +Y, then pitch and yaw
        R0 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
        cp, sp = math.cos(pitch), math.sin(pitch)
        Rx = np.array([[1.0, 0, 0], [0, cp, -sp], [0, sp, cp]])
        cy_, sy_ = math.cos(yaw), math.sin(yaw)
        Rz = np.array([[cy_, -sy_, 0], [sy_, cy_, 0], [0, 0, 1.0]])
        return Rz @ R0 @ Rx, centre


# ------------------------------------------------------------------------------------------ scenes
@dataclass(frozen=True)
class PlanarScenario:
    name: str
    seed: int
    seconds: float
    static: tuple
    movers: tuple
    head: Head
    right_gain: float


def _street(rng: np.random.Generator) -> list[Quad]:
    """Ground, road, façades on both sides with posters, parked cars, poles (world X across the
    street, Y along it, Z up; the wearer's sidewalk at X = 0, the road from the kerb at X = 1.6)."""
    u = rng.uniform
    q = [_quad((0, 40, 0), (30, 0, 0), (0, 45, 0), 4, 1.5, 0.75),          # ground (cones photo)
         _quad((5.2, 40, 0.005), (3.6, 0, 0), (0, 45, 0), 1, 2.5, 0.55)]   # road
    left_x, right_x = -u(2.5, 4.0), u(10.0, 13.0)
    for x, sgn in ((left_x, 1.0), (right_x, -1.0)):
        y = -5.0
        while y < 80.0:  # façade segments of different photos and heights
            w = u(6.0, 14.0)
            h = u(5.0, 12.0)
            q.append(_quad((x, y + w / 2, h / 2), (0, w / 2, 0), (0, 0, h / 2), int(rng.integers(0, 3)), u(1.5, 3.0),
                           u(0.7, 1.0)))
            if rng.random() < 0.6:  # a poster or shop window in front of it
                pw, ph = u(1.0, 2.5), u(1.0, 2.0)
                q.append(_quad((x + sgn * 0.05, y + u(pw, w - pw), u(1.0, 2.5)), (0, pw / 2, 0), (0, 0, ph / 2),
                               int(rng.integers(0, len(PHOTOS))), pw, u(0.8, 1.1)))
            y += w
    for _ in range(int(rng.integers(2, 5))):  # parked cars along the far side of the road
        y = u(6.0, 45.0)
        q += box_quads((u(7.5, 8.3), y, 0.72), (2.1, 0.9, 0.72), math.pi / 2 + u(-0.05, 0.05),
                       int(rng.integers(0, len(PHOTOS))), 0.9, u(0.6, 1.0))
    for _ in range(int(rng.integers(3, 7))):  # poles at the kerb, facing the wearer
        y = u(4.0, 40.0)
        q.append(_quad((1.5, y, 1.5), (0.06, 0, 0), (0, 0, 1.5), 3, 0.3, u(0.4, 0.7)))
    return q


def build_planar(name: str, seed: int = 0, seconds: float = 4.0) -> PlanarScenario:
    """Sample scenario ``name`` (one of ``PLANAR_SCENARIOS``) for ``seed``, deterministically."""
    if name not in PLANAR_SCENARIOS:
        raise CasnavError(f"planar renderer: unknown scenario {name!r}; one of {', '.join(PLANAR_SCENARIOS)}")
    rng = np.random.default_rng([int(seed), PLANAR_SCENARIOS.index(name), 4242])
    u = rng.uniform
    static = _street(rng)
    standing = name == "static_stand"
    speed = 0.0 if standing else u(0.9, 1.5)
    yaw_amp = math.radians(u(10.0, 18.0) if standing else u(5.0, 10.0))
    yaw_terms = tuple((yaw_amp * w, u(0.05, 0.5), u(0, 2 * math.pi)) for w in (0.6, 0.3, 0.1))
    pitch_terms = tuple((math.radians(u(0.5, 1.5)), u(0.3, 1.2), u(0, 2 * math.pi)) for _ in range(2))
    head = Head(np.array([0.0, 0.0, u(1.5, 1.75)]), speed, yaw_terms, -math.radians(u(3.0, 9.0)), pitch_terms,
                0.0 if standing else u(0.02, 0.04), STEP_HZ_PER_MPS * max(speed, 0.1) * 1.4)
    movers = []

    def person(mid, start, vel):
        return Mover(mid, "person", np.asarray(start, float), np.asarray(vel, float), int(rng.integers(0, 3)),
                     u(0.7, 1.1), (u(0.42, 0.52), u(1.6, 1.9)), u(0, 2 * math.pi))

    def car(mid, start, vel):
        return Mover(mid, "car", np.asarray(start, float), np.asarray(vel, float), int(rng.integers(0, len(PHOTOS))),
                     u(0.7, 1.1), (u(3.9, 4.6), u(1.4, 1.6)))

    if name == "crossing":
        y = u(5.0, 9.0) + speed * seconds * 0.3
        s = u(1.0, 1.5) * (1 if rng.random() < 0.5 else -1)
        movers.append(person(1, (-s * seconds * 0.45 + 0.3, y, 0), (s, 0, 0)))
    elif name == "car_approach":
        movers.append(car(1, (u(3.5, 5.5), u(24.0, 30.0), 0), (0, -u(3.0, 6.0), 0)))
    elif name == "walker_ahead":
        movers.append(person(1, (u(-0.3, 0.4), u(3.5, 6.0), 0), (0, speed * u(0.9, 1.05), 0)))
    elif name == "cyclist_diagonal":
        a = math.radians(u(25.0, 45.0))
        v = u(3.0, 5.0)
        movers.append(Mover(1, "cyclist", np.array([u(5.0, 7.0), u(9.0, 13.0), 0.0]),
                            np.array([-v * math.cos(a), v * math.sin(a), 0.0]), int(rng.integers(0, 3)), u(0.7, 1.0),
                            (1.7, u(1.6, 1.8))))
    elif name == "person_and_car":
        s = u(1.0, 1.4)
        movers.append(person(1, (-2.5, u(5.0, 8.0), 0), (s, 0, 0)))
        movers.append(car(2, (u(3.5, 5.5), u(22.0, 28.0), 0), (0, -u(3.0, 5.0), 0)))
    return PlanarScenario(name, int(seed), float(seconds), tuple(static), tuple(movers), head,
                          float(1.0 + u(-RIGHT_GAIN_MAX, RIGHT_GAIN_MAX)))


# ------------------------------------------------------------------------------------------ render
def rig_for_planar(width: int, height: int) -> Rig:
    f = 0.5 * width / math.tan(0.5 * math.radians(HFOV_DEG))
    return Rig.from_rectified(f, 0.5 * (width - 1), 0.5 * (height - 1), BASELINE_M, width, height)


def _screen_box(q: Quad, R_wc, centre, f, cx, cy, w, h):
    """(x0, y0, x1, y1) px bounding the quad's projection: its corners in the camera frame, the
    polygon clipped to z >= NEAR_M (Sutherland–Hodgman), projected; empty when all is behind."""
    corners = [q.centre - q.u - q.v, q.centre + q.u - q.v, q.centre + q.u + q.v, q.centre - q.u + q.v]
    cam = [(c - centre) @ R_wc for c in corners]
    poly = []
    for i in range(4):
        a, b = cam[i], cam[(i + 1) % 4]
        if a[2] >= NEAR_M:
            poly.append(a)
        if (a[2] >= NEAR_M) != (b[2] >= NEAR_M):
            poly.append(a + (b - a) * (NEAR_M - a[2]) / (b[2] - a[2]))
    if not poly:
        return 0, 0, 0, 0
    pts = np.array(poly)
    x = f * pts[:, 0] / pts[:, 2] + cx
    y = f * pts[:, 1] / pts[:, 2] + cy
    return (max(0, int(math.floor(x.min()))), max(0, int(math.floor(y.min()))),
            min(w, int(math.ceil(x.max())) + 1), min(h, int(math.ceil(y.max())) + 1))


def render_quads(quads, photos, R_wc, centre, f, cx, cy, w, h):
    """(radiance (h, w) float32, depth (h, w) float32 camera Z m (inf = sky), ids (h, w) uint16) of
    pixel-centre rays (x, y integer pixel coordinates) of a camera at ``centre`` (world) with
    rotation ``R_wc`` (camera -> world) and intrinsics f, cx, cy: the sky's gradient, then each
    quad within its projected bounding box (``_planar_kernels.draw_quad``)."""
    xn = ((np.arange(w) - cx) / f)[None, :]
    yn = ((np.arange(h) - cy) / f)[:, None]
    # the sky: the world-up component of each unit ray (the rotation keeps the rays' lengths)
    up = (R_wc[2, 0] * xn + R_wc[2, 1] * yn + R_wc[2, 2]) / np.sqrt(xn * xn + yn * yn + 1.0)
    rad = (SKY[0] + (SKY[1] - SKY[0]) * np.clip(up, 0.0, 1.0)).astype(np.float32)
    zbuf = np.full((h, w), np.inf)
    ids = np.zeros((h, w), np.uint16)
    R = np.ascontiguousarray(R_wc, np.float64)
    c = np.ascontiguousarray(centre, np.float64)
    for q in quads:
        x0, y0, x1, y1 = _screen_box(q, R_wc, centre, f, cx, cy, w, h)
        if x1 > x0 and y1 > y0:
            PK.draw_quad(rad, zbuf, ids, R, c, float(f), float(cx), float(cy), x0, y0, x1, y1, q.centre, q.u, q.v,
                         photos[q.photo], q.tile_m, q.shade, q.mover, NEAR_M)
    return rad, zbuf.astype(np.float32), ids


class PlanarClip:
    """A planar-renderer scenario as a lazily rendered clip: ``rig``, ``n_frames``, ``fps``,
    ``render(i)`` -> StereoFrame with ground truth, ``frames()``."""

    def __init__(self, scenario: PlanarScenario, width: int, height: int, fps: float):
        if width < 16 or height < 16:
            raise CasnavError(f"planar renderer: image size {width}x{height} too small (need at least 16x16)")
        if not fps > 0:
            raise CasnavError(f"planar renderer: fps must be > 0 (got {fps})")
        self.scenario = scenario
        self.fps = float(fps)
        self.n_frames = max(1, int(round(scenario.seconds * self.fps)))
        self.rig = rig_for_planar(int(width), int(height))
        self._photos = load_photos()
        r = self.rig
        yy, xx = np.mgrid[0:r.height, 0:r.width]
        rr = ((xx - r.cx) ** 2 + (yy - r.cy) ** 2) / (r.cx ** 2 + r.cy ** 2)
        self._vignette = (1.0 - VIGNETTING * rr).astype(np.float32)

    @property
    def source(self) -> str:
        s = self.scenario
        return (f"casnav planar renderer {s.name} seed {s.seed} {self.rig.width}x{self.rig.height} "
                f"{self.fps:g} fps {s.seconds:g} s (photo-textured planar street)")

    def _view(self, quads, R_wc, centre):
        r = self.rig
        ss = SUPERSAMPLE
        # image: ss x ss rays per pixel, at the sub-pixel centres, box-filtered
        fs, cxs, cys = r.f_px * ss, (r.cx + 0.5) * ss - 0.5, (r.cy + 0.5) * ss - 0.5
        rad, _, _ = render_quads(quads, self._photos, R_wc, centre, fs, cxs, cys, r.width * ss, r.height * ss)
        img = cv2.resize(rad, (r.width, r.height), interpolation=cv2.INTER_AREA) * self._vignette
        _, depth, ids = render_quads(quads, self._photos, R_wc, centre, r.f_px, r.cx, r.cy, r.width, r.height)
        return img, depth, ids

    def _expose(self, radiance, gain, rng):
        dn = radiance * np.float32(EXPOSURE_DN * gain)
        sigma = np.sqrt(READ_NOISE_DN ** 2 + SHOT_NOISE_DN2 * np.maximum(dn, 0.0))
        dn = dn + rng.standard_normal(dn.shape).astype(np.float32) * sigma.astype(np.float32)
        return np.clip(np.rint(dn), 0, 255).astype(np.uint8)

    def render(self, i: int) -> StereoFrame:
        if not 0 <= i < self.n_frames:
            raise IndexError(f"frame {i} outside 0..{self.n_frames - 1}")
        s = self.scenario
        t = i / self.fps
        R_wc, centre = s.head.pose(t)
        quads = list(s.static) + [q for m in s.movers for q in m.quads(t)]
        left, depth, ids = self._view(quads, R_wc, centre)
        right, _, _ = self._view(quads, R_wc, centre + R_wc @ np.array([self.rig.baseline_m, 0.0, 0.0]))
        rng = np.random.default_rng([s.seed, PLANAR_SCENARIOS.index(s.name), i, NOISE_STREAM])
        left_u8 = self._expose(left, 1.0, rng)
        right_u8 = self._expose(right, s.right_gain, rng)
        disparity = self.rig.disparity_from_depth(np.where(np.isfinite(depth), depth, np.nan))
        objects = []
        for m in s.movers:
            yy, xx = np.nonzero(ids == m.id)
            if xx.size == 0:
                continue
            pos = (m.centre(t) - centre) @ R_wc
            vel = R_wc.T @ m.velocity
            objects.append(GTObject(id=m.id, box=(int(xx.min()), int(yy.min()), int(xx.max()) + 1, int(yy.max()) + 1),
                                    depth_m=float(np.median(depth[yy, xx])), position_m=tuple(float(v) for v in pos),
                                    velocity_mps=tuple(float(v) for v in vel), moving=True, visible_px=int(xx.size),
                                    extra={"class": m.kind}))
        gt = FrameGT(disparity_px=disparity, moving_ids=ids, objects=tuple(objects))
        return StereoFrame(i, t, left_u8, right_u8, gt)

    def frames(self) -> Iterator[StereoFrame]:
        for i in range(self.n_frames):
            yield self.render(i)


def render_planar(name: str, seed: int = 0, width: int = 320, height: int = 240, fps: float = 15.0,
                  seconds: float = 4.0) -> PlanarClip:
    """Scenario ``name`` of the planar renderer for ``seed`` as a lazily rendered clip."""
    return PlanarClip(build_planar(name, seed, seconds), width, height, fps)


def write_planar(name: str, out_dir: str | os.PathLike, seed: int = 0, width: int = 320, height: int = 240,
                 fps: float = 15.0, seconds: float = 4.0, progress: Callable[[int, int], None] | None = None,
                 overwrite: bool = False) -> Path:
    """Render scenario ``name`` into a clip folder (clip spec v1 with ``gt/``). Returns its path."""
    from casnav.io.clip import ClipWriter

    clip = render_planar(name, seed, width, height, fps, seconds)
    sc = clip.scenario
    meta = {"sim": {"renderer": "planar", "scenario": sc.name, "seed": sc.seed, "seconds": sc.seconds,
                    "movers": [{"id": m.id, "class": m.kind} for m in sc.movers]}}
    out = Path(out_dir)
    writer = ClipWriter(out, clip.fps, clip.rig, source=clip.source, rectified=True, overwrite=overwrite,
                        meta_extra=meta)
    try:
        for i in range(clip.n_frames):
            writer.write(clip.render(i))
            if progress is not None:
                progress(i + 1, clip.n_frames)
    finally:
        writer.close()
    return out
