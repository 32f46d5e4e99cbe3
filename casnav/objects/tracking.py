"""Object identities across frames, 3-D position and ground-relative velocity, time to contact.

Each track is a constant-velocity Kalman filter of the object's centre (x, y, z, vx, vy, vz) kept
in the *current* camera frame. The ego-motion of the motion stage (X_cur = R X_prev + t) moves the
state from one camera frame to the next, so the velocity the filter estimates is relative to the
ground, expressed in the current camera frame:

    x_pred = R (x + v dt) + t,    v_pred = R v.

The range rate of an object relative to the wearer comes from a second, 1-D constant-velocity filter
(process noise ``range_accel_sigma_mps2``) of the measured range |X| (its noise the depth error
along the line of sight) and, when the detection carries one, of the range rate measured from the
image expansion of its points (``casnav.objects.expansion``), so neither the camera's velocity
estimate nor the ground velocity adds its noise to it. The object is approaching when the range
rate is below ``-approach_speed_mps``, and its time to contact is range / closing speed. The
expansion's range rate also updates the 3-D filter (``velocity_from_expansion``): it measures the
line-of-sight part of the velocity, which a far object's depth hardly does (a 0.1 px disparity
error is 0.7 m at 15 m, 640 px wide), so a car closing from 20 m is not taken for a static thing.

Association is greedy on box IoU between the predicted and the detected boxes, gated on IoU, on
the depth ratio and on the Mahalanobis distance m of the measured centre from the predicted one (so
a track cannot jump to another structure, which would fake a velocity). The gate is robust: a
detection beyond ``gate_sigmas`` but within ``robust_gate_sigmas`` (and inside the box and depth
gates) is still the track's, but as an outlier measurement: its noise is inflated by
m / ``gate_sigmas``, so it moves the state no more than an innovation at the gate would (a Huber
weight), and it is no hit: it keeps a track alive without confirming it. A mask's median depth
jumps with the mask (0.5-1.3 m between frames on a person crossing at 7 m, 640x400, against a
claimed 0.15 m), and without this a young track died at each jump and restarted from zero hits.
A track is reported once it has ``min_hits`` detections (one noisy frame
raises nothing); a reported track coasts on its prediction for ``report_coast`` missed frames and
is dropped after ``max_missed``; a tentative one is dropped at its first miss. A track whose ground
speed is below ``static_speed_mps`` (speed + ``static_sigmas``·σ below it) is kept but not
reported: a static object whose points the motion stage flagged (a bollard the wearer walks
towards) is not independently moving, whatever its image motion. Of two reported tracks, one
whose box lies mostly inside the other's is a duplicate (``without_duplicates``); two adjacent
ones at one depth, moving together, are parts of one object and are reported as their union
(``joined_adjacent``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from casnav.objects.boxes import box_gap_px, fits_largest_object
from casnav.objects.params import ObjectParams

MAX_ID = 65535  # ids also label the uint16 mask


def _measure_component(x: np.ndarray, P: np.ndarray, i: int, z: float, var: float) -> tuple[np.ndarray, np.ndarray]:
    """Kalman update of state x (n,) with covariance P (n, n) by a measurement z of its
    component i with variance var; returns the new (x, P)."""
    K = P[:, i] / (P[i, i] + var)
    return x + K * (z - x[i]), P - np.outer(K, P[i, :])


@dataclass(frozen=True)
class Detection:
    """One object measured in one frame.

    box: (x0, y0, x1, y1) float px.  depth_m: metres.  position_m: (3,) centre in the camera frame, m.
    sigma_depth_m: 1-sigma of depth_m, metres.  score: [0, 1].
    range_rate_mps, sigma_range_rate_mps: d(range)/dt measured from the image expansion of the
    object's points (``casnav.objects.expansion``) and its 1-sigma, m/s; None = not measured.
    """

    box: tuple[float, float, float, float]
    depth_m: float
    position_m: np.ndarray
    sigma_depth_m: float
    score: float
    range_rate_mps: float | None = None
    sigma_range_rate_mps: float | None = None


@dataclass
class Track:
    """Mutable state of one track (internal to the tracker).

    x: (6,) float64 [x, y, z (m), vx, vy, vz (m/s)] current camera frame; P: (6, 6) covariance.
    box: (4,) float64 px, smoothed.  hits: detections so far; missed: consecutive misses.
    """

    id: int
    x: np.ndarray
    P: np.ndarray
    box: np.ndarray
    hits: int = 1
    missed: int = 0
    confirmed: bool = False
    score: float = 0.0
    det_index: int | None = None  # index of this frame's detection, None when coasting
    range_x: np.ndarray | None = None  # (2,) [range m, range rate m/s] relative to the wearer
    range_P: np.ndarray | None = None  # (2, 2) its covariance
    report_box: np.ndarray | None = None  # (4,) px: this frame's reported box when adjacent parts
                                          # of the same object were joined into it, else None
    part_det_indices: tuple = ()  # this frame's detections of the tracks joined into it


def box_iou(a, b) -> float:
    """IoU of two boxes (x0, y0, x1, y1), x1/y1 exclusive."""
    iw = min(a[2], b[2]) - max(a[0], b[0])
    ih = min(a[3], b[3]) - max(a[1], b[1])
    if iw <= 0 or ih <= 0:
        return 0.0
    inter = iw * ih
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return float(inter / union) if union > 0 else 0.0


def box_overlap_of_smaller(a, b) -> float:
    """Intersection of two boxes (x0, y0, x1, y1) over the area of the smaller one, in [0, 1]."""
    iw = min(a[2], b[2]) - max(a[0], b[0])
    ih = min(a[3], b[3]) - max(a[1], b[1])
    if iw <= 0 or ih <= 0:
        return 0.0
    small = min((a[2] - a[0]) * (a[3] - a[1]), (b[2] - b[0]) * (b[3] - b[1]))
    return float(iw * ih / small) if small > 0 else 0.0


class MultiObjectTracker:
    """Tracks detections over frames. ``f_px, cx, cy``: rectified left intrinsics (px)."""

    def __init__(self, f_px: float, cx: float, cy: float, baseline_m: float,
                 params: ObjectParams = ObjectParams()):
        self.f_px, self.cx, self.cy, self.baseline_m = float(f_px), float(cx), float(cy), float(baseline_m)
        self.params = params
        self.reset()

    def reset(self) -> None:
        self.tracks: list[Track] = []
        self._next_id = 1
        self._last_t: float | None = None

    # ---------------------------------------------------------------- geometry
    def project(self, X: np.ndarray) -> tuple[float, float]:
        z = max(float(X[2]), 1e-3)
        return self.cx + self.f_px * float(X[0]) / z, self.cy + self.f_px * float(X[1]) / z

    def backproject(self, u: float, v: float, z: float) -> np.ndarray:
        """(3,) metres: the point at pixel (u, v) and depth z."""
        return np.array([(u - self.cx) * z / self.f_px, (v - self.cy) * z / self.f_px, z])

    def measurement_sigma(self, X: np.ndarray, sigma_z: float) -> np.ndarray:
        """(3,) 1-sigma of a measured centre: image noise pos_sigma_px scaled by Z/f, plus depth."""
        z = max(float(X[2]), 1e-3)
        s_img = self.params.pos_sigma_px * z / self.f_px
        sx = math.hypot(s_img, abs(X[0]) / z * sigma_z)
        sy = math.hypot(s_img, abs(X[1]) / z * sigma_z)
        return np.array([sx, sy, sigma_z])

    # ---------------------------------------------------------------- filter
    def _predict(self, tr: Track, R: np.ndarray, t: np.ndarray, dt: float) -> None:
        F = np.zeros((6, 6))
        F[:3, :3] = R
        F[:3, 3:] = R * dt
        F[3:, 3:] = R
        old_z = float(tr.x[2])
        old_uv = self.project(tr.x[:3])
        tr.x = F @ tr.x
        tr.x[:3] += t
        q = self.params.accel_sigma_mps2 ** 2
        Q = np.zeros((6, 6))
        Q[:3, :3] = np.eye(3) * q * dt ** 4 / 4
        Q[:3, 3:] = Q[3:, :3] = np.eye(3) * q * dt ** 3 / 2
        Q[3:, 3:] = np.eye(3) * q * dt ** 2
        tr.P = F @ tr.P @ F.T + Q
        if tr.range_x is not None:
            Fr = np.array([[1.0, dt], [0.0, 1.0]])
            qr = self.params.range_accel_sigma_mps2 ** 2
            Qr = qr * np.array([[dt ** 4 / 4, dt ** 3 / 2], [dt ** 3 / 2, dt ** 2]])
            tr.range_x = Fr @ tr.range_x
            tr.range_P = Fr @ tr.range_P @ Fr.T + Qr
        # the box follows the projected centre and scales with 1/Z
        new_z = max(float(tr.x[2]), 1e-3)
        u, v = self.project(tr.x[:3])
        s = old_z / new_z if old_z > 0 else 1.0
        cxb, cyb = (tr.box[0] + tr.box[2]) / 2, (tr.box[1] + tr.box[3]) / 2
        hw, hh = (tr.box[2] - tr.box[0]) / 2 * s, (tr.box[3] - tr.box[1]) / 2 * s
        cxb += u - old_uv[0]
        cyb += v - old_uv[1]
        tr.box = np.array([cxb - hw, cyb - hh, cxb + hw, cyb + hh])

    def mahalanobis(self, tr: Track, det: Detection) -> float:
        """Distance (sigmas) of the detection's centre from the track's predicted centre."""
        sig = self.measurement_sigma(det.position_m, det.sigma_depth_m)
        S = tr.P[:3, :3] + np.diag(sig ** 2)
        r = det.position_m - tr.x[:3]
        return float(math.sqrt(max(float(r @ np.linalg.solve(S, r)), 0.0)))

    def outlier_scale(self, distance_sigmas: float) -> float:
        """Factor (>= 1) on the noise of a measurement at Mahalanobis distance
        ``distance_sigmas``: 1 inside ``gate_sigmas``, distance / ``gate_sigmas`` beyond (the
        robust gate's outliers; see the module doc)."""
        return max(1.0, float(distance_sigmas) / self.params.gate_sigmas)

    def _update(self, tr: Track, det: Detection, distance_sigmas: float = 0.0,
                step_t_m: np.ndarray | None = None, dt_s: float = 0.0) -> None:
        """Kalman update of ``tr`` by ``det``, measured ``distance_sigmas`` (``mahalanobis``)
        from its prediction: beyond ``gate_sigmas`` as an outlier (``outlier_scale``, no hit).
        ``step_t_m`` (3,), ``dt_s``: the camera's translation and the time since the last frame
        (``step``), for the range rate's measurement of the velocity (``_measure_range_rate``)."""
        scale = self.outlier_scale(distance_sigmas)
        sig = scale * self.measurement_sigma(det.position_m, det.sigma_depth_m)
        H = np.zeros((3, 6))
        H[:, :3] = np.eye(3)
        S = H @ tr.P @ H.T + np.diag(sig ** 2)
        K = tr.P @ H.T @ np.linalg.inv(S)
        tr.x = tr.x + K @ (det.position_m - H @ tr.x)
        tr.P = (np.eye(6) - K @ H) @ tr.P
        r, sr = self.measured_range(det)
        tr.range_x, tr.range_P = _measure_component(tr.range_x, tr.range_P, 0, r, (scale * sr) ** 2)
        if det.range_rate_mps is not None:  # the looming measurement of the rate itself
            tr.range_x, tr.range_P = _measure_component(tr.range_x, tr.range_P, 1, det.range_rate_mps,
                                                        det.sigma_range_rate_mps ** 2)
            if self.params.velocity_from_expansion and dt_s > 0:
                self._measure_range_rate(tr, det.range_rate_mps, (scale * det.sigma_range_rate_mps) ** 2,
                                         np.zeros(3) if step_t_m is None else step_t_m, dt_s)
        a = self.params.box_smoothing
        tr.box = a * np.asarray(det.box, np.float64) + (1 - a) * tr.box
        if scale == 1.0 or tr.confirmed:  # an outlier keeps a tentative track alive, confirms nothing
            tr.hits += 1
        tr.missed = 0
        tr.score = 0.5 * tr.score + 0.5 * det.score
        if tr.hits >= self.params.min_hits:
            tr.confirmed = True

    @staticmethod
    def _measure_range_rate(tr: Track, rate_mps: float, var: float, step_t_m: np.ndarray, dt_s: float) -> None:
        """Extended Kalman update of the 3-D state by a measured range rate (m/s, variance
        ``var``) over the last frame interval ``dt_s``, in which the camera moved by ``step_t_m``
        (X_cur = R X_prev + t): the object was then at range |X − t − v·dt| (rotation keeps
        ranges), so the rate predicted by the state is h = (|X| − |X − t − v·dt|) / dt. It gives
        the velocity the line-of-sight component that a far object's stereo depth cannot: at
        15 m a 0.1 px disparity error is 0.7 m, and a car closing at 2.6 m/s had filtered
        ground speeds under 0.4 m/s (hence "static", not reported) while its range filter,
        which takes this measurement, had it approaching."""
        X, v = tr.x[:3], tr.x[3:]
        b = X - step_t_m - v * dt_s
        rx, rb = float(np.linalg.norm(X)), float(np.linalg.norm(b))
        if rx <= 0 or rb <= 0:
            return
        H = np.concatenate([(X / rx - b / rb) / dt_s, b / rb])
        PH = tr.P @ H
        K = PH / (float(H @ PH) + var)
        tr.x = tr.x + K * (rate_mps - (rx - rb) / dt_s)
        tr.P = tr.P - np.outer(K, PH)

    def _new_track(self, det: Detection) -> Track:
        sig = self.measurement_sigma(det.position_m, det.sigma_depth_m)
        P = np.diag(np.concatenate([sig ** 2, np.full(3, self.params.init_speed_sigma_mps ** 2)]))
        r, sr = self.measured_range(det)
        rate, s_rate = 0.0, self.params.init_speed_sigma_mps
        if det.range_rate_mps is not None and det.sigma_range_rate_mps < s_rate:
            rate, s_rate = det.range_rate_mps, det.sigma_range_rate_mps
        tr = Track(self._next_id, np.concatenate([det.position_m, np.zeros(3)]), P,
                   np.asarray(det.box, np.float64), score=det.score,
                   confirmed=self.params.min_hits <= 1, range_x=np.array([r, rate]),
                   range_P=np.diag([sr ** 2, s_rate ** 2]))
        self._next_id = self._next_id % MAX_ID + 1
        return tr

    # ---------------------------------------------------------------- one frame
    def step(self, detections: list[Detection], ego_R: np.ndarray | None, ego_t_m: np.ndarray | None,
             t_s: float) -> list[Track]:
        """Advance to time ``t_s`` with this frame's detections; return the tracks to report
        (confirmed, not coasting longer than ``report_coast``), each with ``det_index`` set."""
        p = self.params
        dt = 0.0 if self._last_t is None else max(0.0, float(t_s) - self._last_t)
        self._last_t = float(t_s)
        R = np.eye(3) if ego_R is None else np.asarray(ego_R, np.float64)
        t = np.zeros(3) if ego_t_m is None else np.asarray(ego_t_m, np.float64).reshape(3)
        for tr in self.tracks:
            self._predict(tr, R, t, dt)
            tr.det_index = None
        # greedy association on IoU, gated on IoU, depth ratio and (robustly) Mahalanobis distance
        gate = max(p.gate_sigmas, p.robust_gate_sigmas)
        pairs = []
        for i, tr in enumerate(self.tracks):
            zt = max(float(tr.x[2]), 1e-3)
            for j, det in enumerate(detections):
                iou = box_iou(tr.box, det.box)
                if iou < p.min_iou:
                    continue
                if abs(math.log(max(det.depth_m, 1e-3) / zt)) > p.max_log_depth_ratio:
                    continue
                m = self.mahalanobis(tr, det)
                if m > gate:
                    continue
                pairs.append((iou, i, j, m))
        pairs.sort(key=lambda x: -x[0])
        used_t, used_d = set(), set()
        for _, i, j, m in pairs:
            if i in used_t or j in used_d:
                continue
            used_t.add(i)
            used_d.add(j)
            self._update(self.tracks[i], detections[j], m, t, dt)
            self.tracks[i].det_index = j
        kept = []
        for i, tr in enumerate(self.tracks):
            if i not in used_t:
                tr.missed += 1
                if (tr.confirmed and tr.missed > p.max_missed) or (not tr.confirmed):
                    continue
            kept.append(tr)
        for j, det in enumerate(detections):
            if j not in used_d:
                tr = self._new_track(det)
                tr.det_index = j
                kept.append(tr)
        self.tracks = kept
        reported = [tr for tr in self.tracks
                    if tr.confirmed and tr.missed <= p.report_coast and not self.surely_static(tr)]
        reported = self.without_duplicates(reported)
        return self.joined_adjacent(reported) if p.join_adjacent_tracks else reported

    def moving_together(self, a: Track, b: Track) -> bool:
        """Whether two tracks' ground velocities agree within ``gate_sigmas`` (Mahalanobis
        distance of their difference under both covariances); True while either is unknown."""
        if not (self.velocity_known(a) and self.velocity_known(b)):
            return True
        dv = a.x[3:] - b.x[3:]
        S = a.P[3:, 3:] + b.P[3:, 3:]
        return float(dv @ np.linalg.solve(S, dv)) <= self.params.gate_sigmas ** 2

    def joined_adjacent(self, tracks: list[Track]) -> list[Track]:
        """Join tracks that are parts of one object: boxes within ``join_gap_m`` of each other
        (metric, at the nearer depth), depths compatible (``max_log_depth_ratio``), moving
        together (``moving_together``) and their union no larger than the largest object. A far
        car side-on is wider than the size prior's box, and its few moving points can fall into
        two boxes; each becomes a track, and each alone covers too little of the car. The better
        track (``_better_first``) keeps its identity and reports the union
        (``report_box``); the other is not reported, its detection labels the better one's mask."""
        p = self.params
        for tr in tracks:
            tr.report_box, tr.part_det_indices = None, ()
        kept: list[Track] = []
        for tr in self._better_first(tracks):
            host = None
            for other in kept:
                z1, z2 = max(float(tr.x[2]), 1e-3), max(float(other.x[2]), 1e-3)
                if abs(math.log(z1 / z2)) > p.max_log_depth_ratio:
                    continue
                ob = other.box if other.report_box is None else other.report_box
                if box_gap_px(tr.box, ob) > p.join_gap_m * self.f_px / min(z1, z2):
                    continue
                union = np.array([min(tr.box[0], ob[0]), min(tr.box[1], ob[1]),
                                  max(tr.box[2], ob[2]), max(tr.box[3], ob[3])])
                if not fits_largest_object(union, min(z1, z2), self.f_px, p):
                    continue
                if not self.moving_together(tr, other):
                    continue
                host = other
                break
            if host is None:
                kept.append(tr)
                continue
            host.report_box = union
            if tr.det_index is not None:  # tr itself hosts nothing: hosts are kept, tr is not
                host.part_det_indices = host.part_det_indices + (tr.det_index,)
        return [tr for tr in tracks if any(tr is k for k in kept)]

    @staticmethod
    def _better_first(tracks: list[Track]) -> list[Track]:
        """The tracks, better first: measured this frame, then fewer misses, more hits, older id."""
        return sorted(tracks, key=lambda tr: (tr.det_index is None, tr.missed, -tr.hits, tr.id))

    def without_duplicates(self, tracks: list[Track]) -> list[Track]:
        """Drop tracks that duplicate a better one: most of the smaller box (``duplicate_overlap``
        of its area) inside the other at a compatible depth (``max_log_depth_ratio``) — one object
        whose detections split or jumped between two tracks. The better track is the one measured
        this frame, then the one with more hits (the older identity is kept)."""
        p = self.params
        order = self._better_first(tracks)
        kept: list[Track] = []
        for tr in order:
            dup = False
            for other in kept:
                zr = abs(math.log(max(float(tr.x[2]), 1e-3) / max(float(other.x[2]), 1e-3)))
                if zr <= p.max_log_depth_ratio and box_overlap_of_smaller(tr.box, other.box) >= p.duplicate_overlap:
                    dup = True
                    break
            if not dup:
                kept.append(tr)
        return [tr for tr in tracks if any(tr is k for k in kept)]

    # ---------------------------------------------------------------- derived quantities
    def velocity_known(self, tr: Track) -> bool:
        return tr.hits >= self.params.min_velocity_hits

    def surely_static(self, tr: Track) -> bool:
        """Whether the track's ground speed + ``static_sigmas``·σ is below ``static_speed_mps``
        (only once its velocity is known)."""
        if not self.velocity_known(tr):
            return False
        v = tr.x[3:]
        speed = float(np.linalg.norm(v))
        Pv = tr.P[3:, 3:]
        if speed > 1e-6:
            u = v / speed
            sigma = math.sqrt(max(float(u @ Pv @ u), 0.0))
        else:
            sigma = math.sqrt(max(float(np.trace(Pv)) / 3, 0.0))
        return speed + self.params.static_sigmas * sigma < self.params.static_speed_mps

    @staticmethod
    def measured_range(det: Detection) -> tuple[float, float]:
        """(range m, 1-sigma m) of a detection's centre: the depth error along the line of sight."""
        r = float(np.linalg.norm(det.position_m))
        z = max(float(det.position_m[2]), 1e-3)
        return r, det.sigma_depth_m * r / z

    def range_rate_mps(self, tr: Track) -> float:
        """d(range)/dt of the object relative to the wearer, m/s (negative = closing), from the
        track's own range filter: the measured ranges alone, so neither the camera's velocity
        estimate nor the object's ground velocity adds its noise."""
        return float(tr.range_x[1])

    def approach(self, tr: Track) -> tuple[bool, float | None]:
        """(approaching, time to contact s or None)."""
        if not self.velocity_known(tr):
            return False, None
        rate = self.range_rate_mps(tr)
        if rate >= -self.params.approach_speed_mps:
            return False, None
        return True, float(np.linalg.norm(tr.x[:3])) / -rate
