"""KLT tracks: following image motion, forward–backward rejection, replenishment, depth sampling."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from casnav.errors import CasnavError
from casnav.motion.klt import KLTTracker, sample_disparity
from casnav.motion.params import MotionParams
from tests.motion.scenes import W, H, shifted, texture


def test_tracks_follow_subpixel_shift(rng):
    tex = texture(rng)
    kt = KLTTracker(MotionParams(max_tracks=200, window_frames=4))
    for k in range(6):
        kt.track(shifted(tex, -50 + 0.7 * k, -50 - 0.3 * k).astype(np.uint8), k / 15)
    win = kt.window
    old = win.span_frames() == 4
    assert old.sum() > 100
    d = win.xy[old, -1] - win.xy[old, 0]
    np.testing.assert_allclose(np.median(d, axis=0), [2.1, -0.9], atol=0.05)
    assert np.percentile(np.abs(d - [2.1, -0.9]), 95) < 0.2
    assert np.all(np.diff(win.ids) > 0)  # ids increase: stable, never reused


def test_forward_backward_check_drops_points_where_the_image_changes(rng):
    tex = texture(rng)
    kt = KLTTracker(MotionParams(max_tracks=300, replenish_every_frames=100, replenish_below=0.0))
    a = shifted(tex, -50, -50).astype(np.uint8)
    kt.track(a, 0.0)
    before = kt.window.current_px.copy()
    b = a.copy()
    b[:, : W // 2] = texture(rng)[: H, : W // 2].astype(np.uint8)  # left half replaced by new content
    kt.track(b, 1 / 15)
    after = kt.window.current_px
    left_before = (before[:, 0] < W // 2 - 10).sum()
    left_after = (after[:, 0] < W // 2 - 10).sum()
    right_before = (before[:, 0] > W // 2 + 10).sum()
    right_after = (after[:, 0] > W // 2 + 10).sum()
    assert left_after < 0.15 * left_before
    assert right_after > 0.9 * right_before


def test_replenishes_where_the_image_has_no_tracks(rng):
    tex = texture(rng)
    p = MotionParams(max_tracks=300)
    kt = KLTTracker(p)
    a = shifted(tex, -50, -50).astype(np.uint8)
    kt.track(a, 0.0)
    n0 = len(kt.window)
    b = a.copy()
    b[:, : W // 2] = texture(rng)[: H, : W // 2].astype(np.uint8)
    kt.track(b, 1 / 15)  # lost the left half, so below replenish_below: re-detected there
    pts = kt.window.current_px
    assert (pts[:, 0] < W // 2 - 10).sum() > 0.5 * (n0 / 2)
    span = kt.window.span_frames()
    assert np.mean(span[pts[:, 0] < W // 2 - 10] == 1) > 0.9  # new tracks, one frame long
    # new corners respect the spacing to existing tracks
    dd = np.linalg.norm(pts[:, None] - pts[None], axis=2) + np.eye(len(pts)) * 1e9
    assert dd.min() >= p.corner_min_distance_px - 1.0


def test_rejects_bad_images():
    kt = KLTTracker()
    with pytest.raises(CasnavError, match="uint8"):
        kt.track(np.zeros((10, 10), np.float32), 0.0)
    kt.track(np.zeros((20, 20), np.uint8), 0.0)
    with pytest.raises(CasnavError, match="reset"):
        kt.track(np.zeros((30, 20), np.uint8), 0.1)


def ref_sample(d, pts, spread, dmin):
    out = []
    for x, y in pts:
        x0, y0 = int(np.floor(x)), int(np.floor(y))
        if not (0 <= x0 < d.shape[1] - 1 and 0 <= y0 < d.shape[0] - 1):
            out.append(np.nan)
            continue
        q = d[y0:y0 + 2, x0:x0 + 2]
        if not np.all(np.isfinite(q)) or q.max() - q.min() > spread:
            out.append(np.nan)
            continue
        fx, fy = x - x0, y - y0
        v = q[0, 0] * (1 - fx) * (1 - fy) + q[0, 1] * fx * (1 - fy) + q[1, 0] * (1 - fx) * fy + q[1, 1] * fx * fy
        out.append(v if v >= dmin else np.nan)
    return np.array(out, np.float32)


def test_sample_disparity_matches_reference(rng):
    d = rng.uniform(0.0, 8, (30, 40)).astype(np.float32)
    d[5:10, 5:10] = np.nan
    pts = rng.uniform(-2, 42, (300, 2)).astype(np.float32)
    got = sample_disparity(d, None, pts, 0.0, 3.0, 0.5)
    np.testing.assert_allclose(got, ref_sample(d, pts, 3.0, 0.5), rtol=1e-5, equal_nan=True)
    conf = np.ones_like(d)
    conf[20:, :] = 0
    low = sample_disparity(d, conf, pts, 0.5, 3.0, 0.5)
    assert np.all(np.isnan(low[pts[:, 1] >= 19]))


def test_focus_adds_dense_corners_only_around_focus_points(rng):
    """set_focus: the next frame gets corners spaced by focus_min_distance_px within
    focus_radius_px of the focus points, and nowhere else."""
    tex = texture(rng)
    frames = [shifted(tex, -50 + 0.5 * k, -50).astype(np.uint8) for k in range(3)]
    centre = np.array([[W / 2, H / 2]], np.float32)

    def run(max_new):
        kt = KLTTracker(MotionParams(max_tracks=400, replenish_every_frames=100, replenish_below=0.0,
                                     focus_max_new=max_new, focus_radius_px=20.0, focus_min_distance_px=3.0))
        kt.track(frames[0], 0.0)
        far_before = np.linalg.norm(kt.window.current_px - centre, axis=1) > 30
        kt.set_focus(centre)
        for k in (1, 2):
            kt.track(frames[k], k / 15)
        pts = kt.window.current_px
        dist = np.linalg.norm(pts - centre, axis=1)
        return kt, (dist < 20.5 + 1.0).sum(), (dist > 30).sum(), far_before.sum()

    plain, near0, far0, _ = run(0)
    kt, near1, far1, far_before = run(60)
    assert near1 >= near0 + 15, (near0, near1)
    assert far1 <= far_before  # no new tracks away from the focus
    pts = kt.window.current_px
    new = kt.window.span_frames() <= 2
    dd = np.linalg.norm(pts[new][:, None] - pts[None], axis=2)
    dd[dd == 0] = np.inf
    assert dd.min() >= 2.5  # spacing honoured (tracks drift slightly after detection)


def _stub_lk(kt: KLTTracker, step_px: float, round_trip_error_px: np.ndarray):
    """Replace the tracker's LK by a fake one: forward moves every point by step_px in x; the
    backward pass lands round_trip_error_px (N,) px (in y) from where each point started."""
    def lk(a, b, pts):
        q = pts.reshape(-1, 2).astype(np.float32)
        if lk.forward:
            out = q + np.float32([step_px, 0])
        else:
            out = q - np.float32([step_px, 0]) + np.column_stack((np.zeros(len(q)), lk.err[: len(q)])).astype(np.float32)
        lk.forward = not lk.forward
        return out.reshape(-1, 1, 2), np.ones(len(q), bool)
    lk.forward, lk.err = True, np.asarray(round_trip_error_px, np.float32)
    kt._lk = lk


def test_tracks_flagged_moving_get_the_relaxed_forward_backward_limit(rng):
    p = MotionParams(max_tracks=200, replenish_every_frames=100, replenish_below=0.0)
    assert p.fb_max_error_px < 0.8 < p.fb_moving_max_error_px < 1.2
    kt = KLTTracker(p)
    a = shifted(texture(rng), -50, -50).astype(np.uint8)
    kt.track(a, 0.0)
    ids = kt.window.ids.copy()
    n = len(ids)
    assert n > 40
    err = np.full(n, 0.8)  # a round trip between the two limits ...
    err[: n // 4] = 1.2    # ... and beyond both
    err[n // 4: n // 2] = 0.1  # ... and within both
    moving = ids[::2]
    kt.set_moving(moving)
    _stub_lk(kt, 0.0, err)  # (no step: no track leaves the image)
    kt.track(a, 1 / 15)
    alive = set(kt.window.ids.tolist())
    flagged = np.isin(ids, moving)
    for k, i in enumerate(ids):
        expected = err[k] < 0.5 or (flagged[k] and err[k] < 1.0)
        assert (int(i) in alive) == expected, (k, err[k], flagged[k])
    # the tracks alive only thanks to the relaxed limit are reported (the slide test looks at them)
    np.testing.assert_array_equal(np.sort(kt.relaxed_ids), np.sort(ids[flagged & (err == 0.8)]))
    kt.set_moving(np.zeros(0, np.int64))  # nothing flagged: the ordinary limit for all
    _stub_lk(kt, 0.0, np.full(len(kt.window), 0.8))
    kt.track(a, 2 / 15)
    assert len(kt.window.ids) == 0 or not np.isin(kt.window.ids, ids).any()
    assert len(kt.relaxed_ids) == 0


def test_patch_means_match_a_slow_reference(rng):
    import cv2

    from casnav.motion.klt import patch_means

    img = rng.integers(0, 256, (H, W)).astype(np.uint8)
    pts = np.vstack([rng.uniform(0, [W - 1, H - 1], (40, 2)), [[0, 0], [W - 1, H - 1], [3.4, H - 2.6]]])
    got = patch_means(cv2.integral(img), pts, 25)
    for (x, y), m in zip(pts, got):
        cx, cy = int(np.rint(x)), int(np.rint(y))
        ref = img[max(cy - 12, 0):min(cy + 13, H), max(cx - 12, 0):min(cx + 13, W)].mean()  # cut to the image
        assert m == pytest.approx(ref, rel=1e-12)


def _uint8(a):
    return np.clip(np.rint(a), 0, 255).astype(np.uint8)


def test_an_exposure_change_is_measured_and_taken_out_before_lk(rng):
    """A frame 6 % brighter than the last: LK on raw intensities pulls the tracks off the true
    shift; measured at the tracks and scaled back first, the shift is found as without it."""
    tex = texture(rng) * 0.5 + 60  # mid-range: 6 % brighter clips nothing
    a, b = _uint8(shifted(tex, -50, -50)), _uint8(shifted(tex, -49.2, -50.4) * 1.06)
    err = {}
    for on in (True, False):
        kt = KLTTracker(MotionParams(max_tracks=200, window_frames=4, exposure_compensation=on))
        kt.track(a, 0.0)
        kt.track(b, 1 / 15)
        win = kt.window
        both = win.span_frames() == 2
        assert both.sum() > 100
        err[on] = float(np.median(np.linalg.norm(win.xy[both, -1] - win.xy[both, -2] - [0.8, -0.4], axis=1)))
        if on:
            assert kt.exposure_gain == pytest.approx(1 / 1.06, abs=0.003)
        else:
            assert kt.exposure_gain is None
    assert err[True] < 0.05 and err[True] < 0.3 * err[False], err  # (median px: ~0.03 against ~0.19)


def test_no_exposure_estimate_without_usable_patches(rng):
    from casnav.motion.klt import exposure_gain

    import cv2

    sat = np.full((H, W), 255, np.uint8)  # saturated: a gain cannot be read off it
    pts = rng.uniform(20, [W - 20, H - 20], (50, 2))
    i = cv2.integral(sat)
    assert exposure_gain(i, i, pts, pts, MotionParams()) is None
    mid = cv2.integral(np.full((H, W), 100, np.uint8))
    assert exposure_gain(mid, cv2.integral(np.full((H, W), 125, np.uint8)), pts, pts, MotionParams()) == 0.8
    assert exposure_gain(mid, mid, pts[:5], pts[:5], MotionParams()) is None  # too few tracks


def street_like(rng, sigma_dn: float) -> np.ndarray:
    """A textured frame whose top third is smooth (a sky, a wall) plus Gaussian noise, uint8."""
    img = shifted(texture(rng), -50, -50)
    img[: H // 3] = np.linspace(90.0, 150.0, W, dtype=np.float32)[None, :]
    return np.clip(np.rint(img + rng.normal(0, sigma_dn, img.shape)), 0, 255).astype(np.uint8)


def test_flat_noise_sigma_reads_the_noise_where_immerkaers_reads_the_texture(rng):
    from casnav.motion.klt import flat_noise_sigma
    from casnav.motion.tracker import image_noise_sigma

    assert image_noise_sigma(street_like(rng, 0.0)) > 3.0  # the texture alone
    assert flat_noise_sigma(street_like(rng, 0.0)) < 0.3
    for sigma_dn in (2.0, 4.0, 8.0):
        est = [flat_noise_sigma(street_like(rng, sigma_dn)) for _ in range(3)]
        assert np.allclose(est, sigma_dn, rtol=0.2), (sigma_dn, est)  # (a third flat: the tenth is 30 % of them)
    with pytest.raises(CasnavError, match="no 16 px tile"):
        flat_noise_sigma(np.zeros((10, 200), np.uint8))


def test_the_tracker_noise_grows_with_the_sensor_noise(rng):
    """sigma_track_px holds up to sigma_track_ref_noise_dn of sensor noise; a noisier frame
    scales it, and the localisation covariances stored with it, by its noise over that."""
    from casnav.motion.klt import flat_noise_sigma

    p = MotionParams(max_tracks=100, window_frames=3)
    for sigma_dn, scaled in ((2.0, False), (8.0, True)):
        img = street_like(rng, sigma_dn)
        kt = KLTTracker(p)
        kt.track(img, 0.0)
        sn = flat_noise_sigma(img)
        assert kt.noise_sigma_dn == sn
        scale = kt.sigma_track_px(img) / p.sigma_track_px
        assert scale == (sn / p.sigma_track_ref_noise_dn if scaled else 1.0) and (scale > 2.5) == scaled
        off = KLTTracker(MotionParams(max_tracks=100, window_frames=3, sigma_track_ref_noise_dn=0.0))
        off.track(img, 0.0)
        np.testing.assert_array_equal(kt.window.current_px, off.window.current_px)
        np.testing.assert_allclose(kt.window.cov_px2[:, -1], scale ** 2 * off.window.cov_px2[:, -1], rtol=1e-12)


def _brick_wall_scene(rng, course_px: float = 5.0, brick_px: float = 10.0):
    """A 400 x 400 canvas: coarse texture, and inside (100:300, 120:340) a wall whose smooth
    pattern repeats every course_px rows and brick_px columns, too fine to survive on LK's
    coarser levels (a 5 px period keeps 1 % of its contrast two pyramid levels up)."""
    canvas = texture(rng)
    yy, xx = np.mgrid[0:400, 0:400].astype(np.float32)
    wall = 128.0 + 60.0 * np.cos(2 * np.pi * yy / course_px) * np.cos(2 * np.pi * xx / brick_px)
    canvas[100:300, 120:340] = wall[100:300, 120:340]
    return canvas


def _crop(canvas, x0: int, y0: int) -> np.ndarray:
    return np.ascontiguousarray(canvas[y0:y0 + 240, x0:x0 + 320]).astype(np.uint8)


def _two_frames_over_a_wall(canvas, check: bool):
    """Track two frames of the wall scene: the view moves 1 px left and 4 px up, so the image
    content moves by (-1, -4) px, most of a 5 px course. (tracks in frame 1 by id, tracks in frame
    2 by id, error of each frame-2 track against the true motion, px)."""
    kt = KLTTracker(MotionParams(max_tracks=500, replenish_every_frames=100, replenish_below=0.0,
                                 ambiguity_check=check))
    kt.track(_crop(canvas, 40, 80), 0.0)
    before = dict(zip(kt.window.ids.tolist(), kt.window.current_px.copy()))
    kt.track(_crop(canvas, 41, 84), 1 / 15)
    after = dict(zip(kt.window.ids.tolist(), kt.window.current_px.copy()))
    err = {i: float(np.hypot(*(q - before[i] - (-1.0, -4.0)))) for i, q in after.items()}
    return before, err


def test_a_track_that_locks_onto_the_next_course_of_a_periodic_wall_is_dropped(rng):
    canvas = _brick_wall_scene(rng)
    before, err_off = _two_frames_over_a_wall(canvas, check=False)
    before_on, err_on = _two_frames_over_a_wall(canvas, check=True)
    assert before_on.keys() == before.keys()  # the same corners: only the second frame differs
    wall = {i for i, (x, y) in before.items() if 80 + 12 < x < 300 - 12 and 20 + 12 < y < 220 - 12}
    assert len(wall) > 60
    background = [i for i in err_off if i not in wall]
    assert len(background) > 100 and max(err_on[i] for i in background if i in err_on) < 0.1
    wrong_off = {i for i in wall & err_off.keys() if err_off[i] > 1.0}
    right_off = {i for i in wall & err_off.keys() if err_off[i] <= 1.0}
    # the scene fools LK: without the check, wall tracks survive a course or a brick off, round trip and all
    assert len(wrong_off) >= 4
    # with it, those are gone, and the wall's right tracks and the background's are all kept
    assert not {i for i in wall & err_on.keys() if err_on[i] > 1.0}
    assert right_off <= err_on.keys()
    assert set(background) <= err_on.keys()


def test_keep_and_advance_equals_keep_then_advance(rng):
    from casnav.motion.klt import TrackWindow

    def window():
        win = TrackWindow(5)
        win.add(np.arange(1, 31), rng.uniform(0, 100, (30, 2)).astype(np.float32))
        for k in range(3):
            win.advance(rng.uniform(0, 100, (30, 2)).astype(np.float32), k / 15, k)
            win.disparity_px[:, -1] = rng.uniform(1, 5, 30)
            win.on_edge[:, -1] = rng.uniform(size=30) < 0.3
            win.cov_px2[:, -1] = rng.uniform(0, 1, (30, 3))
            win.edge_normal[::3, -1] = 0.6, 0.8
        win.pose[-1] = np.eye(4)
        return win

    state = rng.bit_generator.state
    a = window()
    rng.bit_generator.state = state
    b = window()
    for all_lost in (False, True):
        mask = np.zeros(len(a), bool) if all_lost else rng.uniform(size=len(a)) < 0.6
        q = rng.uniform(0, 100, (int(mask.sum()), 2)).astype(np.float32)
        a.keep(mask)
        a.advance(q, 1.0, 9)
        b.keep_and_advance(mask, q, 1.0, 9)
        for name, value in vars(a).items():
            if isinstance(value, np.ndarray):
                other = getattr(b, name)
                assert other.dtype == value.dtype and other.flags.c_contiguous, name
                np.testing.assert_array_equal(other, value, err_msg=name)


def test_is_member_equals_isin(rng):
    from casnav.motion.klt import _is_member

    for m in (0, 1, 5, 200):
        ids = np.sort(rng.integers(0, 300, m))  # duplicates too
        values = rng.integers(-5, 320, 400)
        np.testing.assert_array_equal(_is_member(values, ids), np.isin(values, ids))
    assert _is_member(np.zeros(0, np.int64), np.arange(3)).shape == (0,)


def test_views_of_larger_images_are_taken(rng):
    """A frame or a disparity map that is a view (e.g. one half of a side-by-side pair) works
    as its copy does."""
    from casnav.motion.klt import on_depth_edge

    pair = np.concatenate([_uint8(shifted(texture(rng), -50, -50))] * 2, axis=1)
    a, b = KLTTracker(MotionParams(max_tracks=100)), KLTTracker(MotionParams(max_tracks=100))
    for k in range(2):
        a.track(pair[:, :W], k / 15)
        b.track(pair[:, :W].copy(), k / 15)
    np.testing.assert_array_equal(a.window.cov_px2, b.window.cov_px2)
    d = np.concatenate([rng.uniform(1, 5, (H, W)).astype(np.float32)] * 2, axis=1)
    pts = rng.uniform(0, [W, H], (50, 2))
    np.testing.assert_array_equal(on_depth_edge(d[:, :W], pts, 2, 1.0, True),
                                  on_depth_edge(d[:, :W].copy(), pts, 2, 1.0, True))
