"""The objects stage: MotionEstimate + DepthMap -> ranked TrackedObjects and a dense uint16 mask.

Per frame: the moving points -> boxes (mode depth, size prior over f/Z, RANSAC, re-applied to the
outliers) -> a dense mask grown from each box's points through depth-consistent pixels, kept off
the ground (the plane fitted to the disparity map, ``objects.ground``, and a vertical-gradient
test); its bounding box and the points not left on the ground become the object's box; a
detection whose points lie on a nearer one's contour is a ghost of it and is dropped -> tracks
(IDs, Kalman position/velocity relative to the ground, approaching, time to contact; adjacent
tracks at one depth that move together are reported as one object) -> urgency ranking;
``nearest`` is the most urgent object's id.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from casnav.objects._mask_kernels import count_near_label, label_depths
from casnav.objects._seed_kernels import box_seed_keep, count_on_ground, fill_missing_depths
from casnav.objects.boxes import BoxFit, box_gap_px, find_objects, fits_largest_object
from casnav.objects.expansion import PointHistory, expansion_ratio, range_rate_from_expansion
from casnav.objects.ground import fit_ground_plane, on_ground_plane
from casnav.objects.mask import extend_to_feet, grow_object_mask, ground_like, mask_box, object_window
from casnav.objects.params import ObjectParams
from casnav.objects.ranking import rank_objects
from casnav.objects.stats import median
from casnav.objects.tracking import Detection, MultiObjectTracker, Track
from casnav.rig import Rig
from casnav.types import DepthMap, MotionEstimate, TrackedObject


@dataclass(frozen=True)
class ObjectFrame:
    """Output of the objects stage for one frame.

    objects: ranked most urgent first.  nearest: id of objects[0] (the sonified one) or None.
    mask: (H, W) uint16, the reported objects' ids at their pixels, 0 = background.
    """

    objects: tuple[TrackedObject, ...]
    nearest: int | None
    mask: np.ndarray


def point_depths(motion: MotionEstimate, depth: DepthMap) -> np.ndarray:
    """(N,) float64 metres: each point's depth from the motion stage, else from the depth map at
    its pixel (NaN when neither is valid)."""
    z = np.asarray(motion.depth_m, np.float64).copy()
    if len(z):
        fill_missing_depths(np.asarray(motion.points_px, np.float64).reshape(-1, 2), depth.depth_m, z)
    return z


def _pixel_index(coord_px: np.ndarray, size: int) -> np.ndarray:
    """(N,) int64: the pixel row or column nearest each coordinate (N,) px, clipped to 0..size − 1."""
    return np.minimum(np.maximum(np.rint(coord_px).astype(np.int64), 0), size - 1)


def _points_box(points_px: np.ndarray) -> tuple:
    """Box (x0, y0, x1, y1) px, x1/y1 exclusive (+1), of (K, 2) points px, K >= 1."""
    lo, hi = points_px.min(axis=0), points_px.max(axis=0)
    return (lo[0], lo[1], hi[0] + 1, hi[1] + 1)


class ObjectTracker:
    """Boxes, dense masks, IDs, velocities and urgency of the independently moving objects."""

    def __init__(self, rig: Rig, params: ObjectParams = ObjectParams(), seed: int = 0):
        self.rig = rig
        self.params = params
        self.seed = int(seed)
        self.tracker = MultiObjectTracker(rig.f_px, rig.cx, rig.cy, rig.baseline_m, params)
        self.reset()

    def reset(self) -> None:
        """Forget every track (ids restart at 1) and reseed the RANSAC."""
        self.tracker.reset()
        self.rng = np.random.default_rng(self.seed)
        self.ground_rng = np.random.default_rng(self.seed + 1)  # the ground plane's RANSAC, apart from the boxes'
        self.history = PointHistory(self.params.expansion_frames)
        self._last_moving: dict[int, int] = {}  # track id -> last frame it was flagged moving
        self._frame = 0

    # ------------------------------------------------------------------ per frame
    def detect(self, motion: MotionEstimate, depth: DepthMap,
               t_s: float | None = None) -> tuple[list[Detection], np.ndarray, tuple[int, int, int, int] | None]:
        """This frame's object detections, the mask labelled 1..n by detection index + 1, and the
        window (x0, y0, x1, y1) px outside which that mask is 0 (None: all 0).
        ``t_s``: the frame's time, s; with it (and the points of earlier frames in ``history``)
        each detection carries its range rate from the image expansion of its points."""
        p = self.params
        h, w = depth.depth_m.shape
        labels = np.zeros((h, w), np.uint16)
        moving = self._recently_moving(motion)
        pts = np.asarray(motion.points_px, np.float64).reshape(-1, 2)[moving]
        z = point_depths(motion, depth)[moving]
        prob = np.asarray(motion.moving_prob, np.float64)[moving]
        ids = np.asarray(motion.track_ids, np.int64).reshape(-1)
        ids = ids[moving] if ids.shape == moving.shape else None
        strong = None  # points that, two together, make an object (see pair_min_residual_sigma)
        if p.pair_min_residual_sigma > 0:
            res = np.asarray(motion.residual, np.float64).reshape(-1)
            if res.shape == moving.shape:
                strong = res[moving] >= p.pair_min_residual_sigma  # NaN: not strong (the threshold is > 0)
        fits = find_objects(pts, z, self.rig.f_px, p, self.rng, baseline_m=self.rig.baseline_m,
                            sigma_disparity_px=self._point_disparity_sigma(depth, pts), strong=strong)
        if not fits:
            return [], labels, None
        fit_windows = [object_window(pts[f.point_idx], f.depth_m, self.rig.f_px, (w, h), p) for f in fits]
        ground = self._ground(depth, fit_windows) if p.ground_rejection else None
        if ground is not None:
            keep = [k for k, f in enumerate(fits) if not self._on_ground(pts[f.point_idx], ground, z[f.point_idx])]
            fits, fit_windows = [fits[k] for k in keep], [fit_windows[k] for k in keep]
            if not fits:
                return [], labels, None
        blocked = self._blocked(depth, fit_windows, ground) if p.mask_enabled else None
        plane_ground, plane_blocked = None, None
        if p.ground_rejection and p.ground_plane and p.mask_enabled:
            plane_ground = self._plane_ground(depth, fit_windows)
            plane_blocked = blocked | plane_ground
        ground_px = ground if plane_ground is None else ground | plane_ground  # (H, W) bool or None
        groups: list[list[BoxFit]] = []  # fits whose seeds fell into an earlier fit's mask join it
        windows = []
        group_boxes = []  # each group's mask-and-seeds box, px
        for fit, win in zip(fits, fit_windows):
            seeds = pts[fit.point_idx]
            if p.mask_enabled:
                s = np.rint(seeds).astype(np.int64)
                ok = (s[:, 0] >= 0) & (s[:, 0] < w) & (s[:, 1] >= 0) & (s[:, 1] < h)
                hit = labels[s[ok, 1], s[ok, 0]]
                hit = hit[hit > 0]
                if hit.size * 2 > len(seeds):
                    groups[int(np.bincount(hit).argmax()) - 1].append(fit)
                    continue
                k = self._adjacent_group(seeds, fit.depth_m, groups, group_boxes)
                if k is not None:
                    groups[k].append(fit)
                    continue
                label = len(groups) + 1
                self._grow(depth, labels, seeds, fit.depth_m, label, win, blocked, plane_ground, plane_blocked)
                windows.append(win)
                mb = mask_box(labels, label, win)
                sb = _points_box(seeds)
                group_boxes.append(sb if mb is None else
                                   (min(mb[0], sb[0]), min(mb[1], sb[1]), max(mb[2], sb[2]), max(mb[3], sb[3])))
            groups.append([fit])
        dets = []
        for k, group in enumerate(groups):
            idx = np.concatenate([f.point_idx for f in group])
            seeds = pts[idx]
            pbox = _points_box(seeds)
            box, zobj = None, median(z[idx])
            if p.mask_enabled:
                x0, y0, x1, y1 = windows[k]
                mask_depths = np.empty((y1 - y0) * (x1 - x0), depth.depth_m.dtype)
                n_mask = label_depths(depth.depth_m, labels, labels.dtype.type(k + 1), x0, y0, x1, y1, mask_depths)
                if n_mask >= p.mask_min_px:
                    mb = mask_box(labels, k + 1, windows[k], p.mask_profile_frac)
                    with np.errstate(divide="ignore"):
                        seed_d = self.rig.f_px * self.rig.baseline_m / z[idx]
                    keep = self._box_seeds(seeds, labels, k + 1, ground_px, seed_d, self._ground_seed_min_disparity())
                    if keep.any():  # seeds on the ground that the mask did not take do not widen it
                        s_in = seeds[keep]
                        pbox = _points_box(s_in)
                    box = (min(mb[0], pbox[0]), min(mb[1], pbox[1]), max(mb[2], pbox[2]), max(mb[3], pbox[3]))
                    zobj = median(mask_depths[:n_mask])
            if box is None:  # the paper's box: the size prior(s), holding all the points
                fb = [f.box for f in group]
                box = (min(min(b[0] for b in fb), pbox[0]), min(min(b[1] for b in fb), pbox[1]),
                       max(max(b[2] for b in fb), pbox[2]), max(max(b[3] for b in fb), pbox[3]))
            box = (max(0.0, box[0]), max(0.0, box[1]), min(float(w), box[2]), min(float(h), box[3]))
            u, v = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
            sigma_z = zobj ** 2 * p.disparity_sigma_px / (self.rig.f_px * self.rig.baseline_m)
            pos = self.tracker.backproject(u, v, zobj)
            rate = None
            if t_s is not None and ids is not None:
                rate = self._expansion_rate(ids[idx], seeds, float(np.linalg.norm(pos)), t_s)
            dets.append(Detection(box, zobj, pos, sigma_z, min(max(float(np.mean(prob[idx])), 0.0), 1.0),
                                  *(rate if rate is not None else (None, None))))
        if p.mask_enabled and p.contour_radius_px > 0 and len(dets) > 1:
            seeds_of = [pts[np.concatenate([f.point_idx for f in g])] for g in groups]
            dets, labels = self._without_contour_ghosts(dets, seeds_of, labels, windows)
        return dets, labels, (self._span(windows) if windows and dets else None)

    def _without_contour_ghosts(self, dets: list[Detection], seeds_of: list[np.ndarray], labels: np.ndarray,
                                windows: list) -> tuple[list[Detection], np.ndarray]:
        """Drop the ghosts behind movers: detections whose points (``seeds_of[k]``, (K, 2) px)
        lie mostly (``contour_max_frac``) within ``contour_radius_px`` of the mask of a detection
        nearer by more than twice ``object_depth_extent_m``. Tracks on a mover's silhouette move
        with it but sample the depth behind it, and make an object there; an object passing
        behind the mover keeps points of its own away from that contour. Returns the kept
        detections and ``labels`` (H, W) uint16 renumbered 1..n for them."""
        p = self.params
        h, w = labels.shape
        r = int(p.contour_radius_px)
        disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
        by_depth = sorted(range(len(dets)), key=lambda k: dets[k].depth_m)
        drop: set[int] = set()
        for a, j in enumerate(by_depth):
            behind = [k for k in by_depth[a + 1:]
                      if dets[k].depth_m - dets[j].depth_m >= 2 * p.object_depth_extent_m]
            if not behind:
                continue
            # the nearer mask widened by the radius (a disk), over its window grown by the radius only
            x0, y0 = max(0, windows[j][0] - r), max(0, windows[j][1] - r)
            x1, y1 = min(w, windows[j][2] + r), min(h, windows[j][3] + r)
            for k in behind:
                if k in drop:
                    continue
                xi, yi = _pixel_index(seeds_of[k][:, 0], w), _pixel_index(seeds_of[k][:, 1], h)
                n_on = count_near_label(labels, labels.dtype.type(j + 1), x0, y0, x1, y1, disk, xi, yi)
                if n_on / len(xi) >= p.contour_max_frac:
                    drop.add(k)
        if not drop:
            return dets, labels
        keep = [k for k in range(len(dets)) if k not in drop]
        lut = np.zeros(len(dets) + 1, np.uint16)
        lut[np.array(keep) + 1] = np.arange(1, len(keep) + 1)
        x0, y0, x1, y1 = self._span(windows)  # labels are 0 outside the windows
        labels[y0:y1, x0:x1] = lut[labels[y0:y1, x0:x1]]
        return [dets[k] for k in keep], labels

    @staticmethod
    def _box_seeds(seeds: np.ndarray, labels: np.ndarray, label: int, ground: np.ndarray | None,
                   seed_disparity_px: np.ndarray | None = None, min_disparity_px: float = 0.0) -> np.ndarray:
        """(K,) bool: the seeds (K, 2) px that span the object's box: all but those on ``ground``
        pixels (falsely flagged ground texture next to a person) that its mask ``label`` did not
        take. ground: (H, W) bool or None (then all). seed_disparity_px: (K,) px, the seeds' own
        disparities; seeds below ``min_disparity_px`` (or NaN) are kept whatever their pixels say:
        their height above the ground is not known well enough to call them ground."""
        keep = np.ones(len(seeds), bool)
        if ground is None:
            return keep
        if seed_disparity_px is None:
            seed_disparity_px, min_disparity_px = np.zeros(len(seeds)), 0.0
        box_seed_keep(np.asarray(seeds, np.float64), labels, labels.dtype.type(label), ground,
                      np.asarray(seed_disparity_px, np.float64), float(min_disparity_px), keep)
        return keep

    def _ground_seed_min_disparity(self) -> float:
        """Disparity (px) above which a seed's height above the ground plane is known to
        ``ground_height_m`` / ``ground_seed_sigmas`` (1-sigma camera height · σ_d / d, σ_d =
        ``ground_disparity_sigma_px``); 0 when ``ground_seed_sigmas`` is 0 (every seed judged)."""
        p = self.params
        return p.ground_seed_sigmas * p.camera_height_m * p.ground_disparity_sigma_px / p.ground_height_m

    def _grow(self, depth: DepthMap, labels: np.ndarray, seeds: np.ndarray, depth_m: float, label: int,
              win: tuple[int, int, int, int], blocked: np.ndarray, plane_ground: np.ndarray | None,
              plane_blocked: np.ndarray | None) -> None:
        """Grow one object's mask into ``labels``: kept off the fitted ground plane
        (``plane_blocked``, None = off) and then continued down to its feet, which lie within the
        plane's height tolerance; when the plane leaves fewer than ``mask_min_px`` pixels (a stereo
        map that smears thin legs into the ground), kept off the gradient test's ground alone
        (``blocked``)."""
        p = self.params
        if plane_blocked is not None:
            n_px = grow_object_mask(depth.depth_m, plane_blocked, labels, seeds, depth_m, label, win, p, step_fb_px_m=self._fb())
            if n_px >= p.mask_min_px:
                extend_to_feet(depth.depth_m, plane_ground, labels, label, win,
                               int(np.ceil(p.ground_height_m * self.rig.f_px / depth_m)), p)
                return
            sub = labels[win[1]:win[3], win[0]:win[2]]
            sub[sub == label] = 0
        grow_object_mask(depth.depth_m, blocked, labels, seeds, depth_m, label, win, p, step_fb_px_m=self._fb())

    def _fb(self) -> float | None:
        """f·B, px·m, for the masks' disparity steps; None when ``mask_step_disparity_px`` is 0."""
        return self.rig.f_px * self.rig.baseline_m if self.params.mask_step_disparity_px > 0 else None

    def _expansion_rate(self, ids: np.ndarray, pts: np.ndarray, range_m: float, t_s: float):
        """(range rate m/s, 1-sigma) of an object from the expansion of its points ``pts`` (K, 2)
        px (track ids ``ids``) since the oldest stored frame holding at least 3 of them, or None."""
        old = self.history.oldest_with(ids, 3)
        if old is None or not t_s > old[0]:
            return None
        t0, present, then, frames_back = old
        er = expansion_ratio(pts[present], then[present], self.params)
        if er is None:
            return None
        rate, sigma = range_rate_from_expansion(range_m, er[0], er[1], t_s - t0)
        # consecutive frames' measurements share all but one of their frames_back intervals: each
        # one's variance is inflated by frames_back, so the filter gains over the span the
        # information of independent frame-to-frame measurements, not frames_back times it
        return rate, sigma * float(np.sqrt(frames_back))

    def _point_disparity_sigma(self, depth: DepthMap, pts: np.ndarray) -> float:
        """Disparity 1-sigma (px) of the moving points' depths: the depth map's own sigma at them
        (median), at most ``point_disparity_sigma_px`` (a tracked corner's disparity is better
        than a map-wide sigma says)."""
        cap = self.params.point_disparity_sigma_px
        if depth.sigma_depth_m is None or len(pts) == 0:
            return cap
        h, w = depth.depth_m.shape
        xi, yi = _pixel_index(pts[:, 0], w), _pixel_index(pts[:, 1], h)
        with np.errstate(invalid="ignore"):
            sd = depth.sigma_depth_m[yi, xi] * depth.disparity_px[yi, xi] ** 2 / (self.rig.f_px * self.rig.baseline_m)
        sd = sd[np.isfinite(sd) & (sd > 0)]
        return float(min(cap, median(sd))) if sd.size else cap

    def _recently_moving(self, motion: MotionEstimate) -> np.ndarray:
        """(N,) bool: points flagged moving now or in the last ``moving_memory_frames`` frames
        (by track id): an object does not stop within a fraction of a second, while the motion
        stage's per-frame decision flickers on weakly textured movers."""
        moving = np.asarray(motion.moving, bool)
        ids = np.asarray(motion.track_ids, np.int64)
        self._frame += 1
        mem = self.params.moving_memory_frames
        if mem <= 0 or ids.shape != moving.shape:
            return moving
        for i in ids[moving]:
            self._last_moving[int(i)] = self._frame
        out = moving.copy()
        for k, i in enumerate(ids):
            f = self._last_moving.get(int(i))
            if f is not None and self._frame - f <= mem:
                out[k] = True
        if len(self._last_moving) > 4 * max(len(ids), 1):
            self._last_moving = {i: f for i, f in self._last_moving.items() if self._frame - f <= mem}
        return out

    def _adjacent_group(self, seeds: np.ndarray, depth_m: float, groups, group_boxes) -> int | None:
        """Index of an earlier group this fit continues, or None: its seeds' box lies within
        ``merge_gap_m`` (metric, at the nearer depth) of the group's mask box and its depth within
        ``mask_depth_range_m`` of the group's (the far side of an oblique car, which the mode-depth
        split separates from its near side), and both together no larger than the largest object."""
        p = self.params
        sb = _points_box(seeds)
        best, best_gap = None, np.inf
        for k, (group, gb) in enumerate(zip(groups, group_boxes)):
            zg = median(np.array([f.depth_m for f in group]))
            if abs(depth_m - zg) > p.mask_depth_range_m:
                continue
            gap = box_gap_px(sb, gb)
            union = (min(sb[0], gb[0]), min(sb[1], gb[1]), max(sb[2], gb[2]), max(sb[3], gb[3]))
            if not fits_largest_object(union, min(zg, depth_m), self.rig.f_px, p):
                continue
            if gap <= p.merge_gap_m * self.rig.f_px / min(zg, depth_m) and gap < best_gap:
                best, best_gap = k, gap
        return best

    @staticmethod
    def _span(windows) -> tuple[int, int, int, int]:
        """Bounding box (x0, y0, x1, y1) px of the windows."""
        return (min(wi[0] for wi in windows), min(wi[1] for wi in windows),
                max(wi[2] for wi in windows), max(wi[3] for wi in windows))

    def _over_span(self, depth: DepthMap, windows, part) -> np.ndarray:
        """(H, W) bool, False outside the bounding box of the windows (no object reaches there)
        and ``part(window)`` inside it: a (y1 − y0, x1 − x0) bool array, or None for all False."""
        out = np.zeros(depth.depth_m.shape, bool)
        x0, y0, x1, y1 = self._span(windows)
        if x1 > x0 and y1 > y0:
            sub = part((x0, y0, x1, y1))
            if sub is not None:
                out[y0:y1, x0:x1] = sub
        return out

    def _ground(self, depth: DepthMap, windows) -> np.ndarray:
        """(H, W) bool: ground-like pixels by the vertical disparity gradient (``ground_like``),
        inside the bounding box of the windows."""
        return self._over_span(depth, windows, lambda win: ground_like(
            depth.disparity_px, self.rig.baseline_m, self.params, win))

    def _plane_ground(self, depth: DepthMap, windows) -> np.ndarray:
        """(H, W) bool: pixels on the ground plane fitted to this frame's disparity map
        (``objects.ground``), inside the bounding box of the windows; none without a plane."""
        def part(win):
            plane = fit_ground_plane(depth.disparity_px, self.rig.f_px, self.rig.cx, self.rig.cy,
                                     self.rig.baseline_m, self.ground_rng, self.params)
            return None if plane is None else on_ground_plane(depth.disparity_px, plane, win, self.params)
        return self._over_span(depth, windows, part)

    def _blocked(self, depth: DepthMap, windows, ground: np.ndarray | None) -> np.ndarray:
        """(H, W) bool: pixels the masks may not take (invalid depth, ``ground`` when given),
        inside the bounding box of the windows (the masks cannot grow elsewhere)."""
        blocked = self._over_span(depth, windows, lambda win: ~np.isfinite(
            depth.depth_m[win[1]:win[3], win[0]:win[2]]))
        if ground is not None:
            blocked |= ground
        return blocked

    def _on_ground(self, seeds: np.ndarray, ground: np.ndarray, depth_m: np.ndarray | None = None) -> bool:
        """Whether more than ``ground_max_frac`` of a fit's points (N, 2) px lie on ground-like
        pixels: false moving points on ground texture or shadows, not an object (movers rise
        above the ground; a person's feet are a few of his points). depth_m: (N,) the points'
        depths, m; with ``ground_group_near_only`` a point counts as on the ground only where its
        disparity is at least ``_ground_seed_min_disparity`` (farther, the ground test reads the
        matcher's noise and the blur of a far car's bottom edge into the road below it)."""
        p = self.params
        by_disparity = p.ground_group_near_only and depth_m is not None
        d = np.zeros(len(seeds))
        if by_disparity:
            with np.errstate(divide="ignore", invalid="ignore"):
                d = self.rig.f_px * self.rig.baseline_m / np.asarray(depth_m, np.float64)
        n_on = count_on_ground(np.asarray(seeds, np.float64), ground, d, by_disparity,
                               float(self._ground_seed_min_disparity()))
        return n_on / len(seeds) > p.ground_max_frac

    def _object(self, tr: Track) -> TrackedObject:
        w, h = self.rig.image_size
        b = [min(max(float(v), 0.0), float(lim))
             for v, lim in zip(tr.box if tr.report_box is None else tr.report_box, (w, h, w, h))]
        approaching, ttc = self.tracker.approach(tr)
        vel = tuple(float(v) for v in tr.x[3:]) if self.tracker.velocity_known(tr) else None
        return TrackedObject(
            id=int(tr.id),
            box=(math.floor(b[0]), math.floor(b[1]), math.ceil(b[2]), math.ceil(b[3])),
            depth_m=float(tr.x[2]), position_m=tuple(float(v) for v in tr.x[:3]), velocity_mps=vel,
            approaching=approaching, ttc_s=ttc, score=float(tr.score))

    def update(self, motion: MotionEstimate, depth: DepthMap, t_s: float) -> ObjectFrame:
        """Process one frame (``t_s``: its capture time, s). Frames must come in time order."""
        dets, labels, span = self.detect(motion, depth, t_s if self.params.expansion_frames > 0 else None)
        if self.params.expansion_frames > 0 and np.shape(motion.track_ids) == np.shape(motion.moving):
            self.history.push(t_s, motion.track_ids, motion.points_px)
        reported = self.tracker.step(dets, motion.ego_R, motion.ego_t_m, t_s)
        lut = np.zeros(len(dets) + 1, np.uint16)
        for tr in reported:
            if tr.det_index is not None:
                lut[tr.det_index + 1] = tr.id
            for j in tr.part_det_indices:
                lut[j + 1] = tr.id
        mask = np.zeros(labels.shape, np.uint16)
        if span is not None:  # labels are 0 outside it (a full-image gather costs ~0.1 ms)
            x0, y0, x1, y1 = span
            mask[y0:y1, x0:x1] = lut[labels[y0:y1, x0:x1]]
        objects = rank_objects([self._object(tr) for tr in reported])
        return ObjectFrame(objects, objects[0].id if objects else None, mask)
