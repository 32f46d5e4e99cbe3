"""The tracks' disparities refined against the right image: the wrapper keeps the map's value
where the search fails, and on a sim clip the refined disparities' changes over time are
measurably closer to the truth than the dense map's."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from casnav.motion._disparity_kernels import refine_disparities
from casnav.motion.params import MotionParams
from casnav.motion.sparse_disparity import refine_track_disparities


def _pair(h=60, w=90, shift_px=2.7):
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)

    def tex(xx):
        return 128 + 40 * np.sin(0.7 * xx + 0.3 * y) + 30 * np.sin(0.31 * xx - 0.8 * y + 1.0) + 20 * np.cos(0.45 * y)

    return (np.clip(np.rint(tex(x)), 0, 255).astype(np.uint8),
            np.clip(np.rint(1.02 * tex(x + shift_px) + 3), 0, 255).astype(np.uint8))


def test_refined_points_take_the_kernel_values_and_the_others_keep_the_map():
    left, right = _pair()
    p = MotionParams()
    pts = np.array([[45.0, 30.0], [50.5, 20.2], [1.0, 30.0], [40.0, 30.0], [44.0, 28.0]])
    d_map = np.array([2.5, 3.1, 2.6, np.nan, 5.0], np.float32)  # the last one 2.3 px off: beyond max change
    s_map = np.array([0.2, 0.2, 0.3, 0.4, 0.5], np.float32)
    flat_map = np.full(left.shape, 2.7, np.float32)
    d, s, ok = refine_track_disparities(left, right, pts, d_map, s_map, flat_map, p)
    np.testing.assert_array_equal(ok, [True, True, False, False, False])
    kd, ks = refine_disparities(left, right, pts[:2], d_map[:2].astype(np.float64), p.refine_window_px // 2,
                                p.refine_max_iterations, p.refine_epsilon_px, p.refine_max_change_px)
    np.testing.assert_allclose(d[:2], kd, rtol=1e-6)
    np.testing.assert_allclose(s[:2], np.fmax(p.refine_sigma_scale * ks, p.refine_sigma_floor_px), rtol=1e-6)
    assert np.all(np.abs(d[:2] - 2.7) < 0.05)
    np.testing.assert_array_equal(d[2:], d_map[2:])
    np.testing.assert_array_equal(s[2:], s_map[2:])
    # the floor holds on a noise-free pair, where the bound is far below it
    assert np.all(s[:2] >= p.refine_sigma_floor_px)


def test_points_whose_window_spans_a_depth_edge_keep_the_map_value():
    left, right = _pair()
    p = MotionParams()
    pts = np.array([[45.0, 30.0], [30.0, 30.0]])
    d_map = np.array([2.5, 2.5], np.float32)
    s_map = np.array([0.2, 0.2], np.float32)
    step = np.full(left.shape, 2.7, np.float32)
    step[:, 48:] = 2.7 + p.refine_max_window_spread_px + 0.5  # an edge 3 px right of the first point
    d, s, ok = refine_track_disparities(left, right, pts, d_map, s_map, step, p)
    np.testing.assert_array_equal(ok, [False, True])
    assert d[0] == d_map[0] and s[0] == s_map[0]
    # with the test off, both are refined
    d, _, ok = refine_track_disparities(left, right, pts, d_map, s_map, step, replace(p, refine_max_window_spread_px=0.0))
    np.testing.assert_array_equal(ok, [True, True])


def test_mismatched_images_are_refused():
    left, right = _pair()
    with pytest.raises(ValueError, match="differ in size"):
        refine_track_disparities(left, right[:, :-1], np.array([[45.0, 30.0]]), np.array([2.5], np.float32),
                                 np.array([0.2], np.float32), np.full(left.shape, 2.5, np.float32), MotionParams())


def test_refined_track_disparities_change_as_the_truth_does_on_a_sim_walk():
    """Static tracks of a walk past a street: the error of each track's disparity change over 6
    frames (against the GT disparity at the same points) is at least a third smaller with the
    refinement than with the dense map alone (measured 0.23-0.28 -> 0.09-0.10 px MAD-sigma near)."""
    pytest.importorskip("casnav.sim")
    from casnav.config import Config
    from casnav.pipeline.process import FrameProcessor
    from casnav.sim.render import render_scenario

    clip = render_scenario("static_walk", 104, 320, 240, 15.0, 1.4)
    frames = list(clip.frames())
    fB = clip.rig.f_px * clip.rig.baseline_m
    errs = {}
    for refine in (False, True):
        cfg = Config()
        # every window refined: the edge test reads the dense map's range over the window, which
        # its noise alone puts above 1 px at most of this walk's tracks
        cfg = replace(cfg, motion=replace(cfg.motion, refine_disparity=refine, refine_max_window_spread_px=0.0))
        proc = FrameProcessor(clip.rig, cfg, seed=0)
        hist: dict[int, dict[int, tuple[float, float]]] = {}
        for i, f in enumerate(frames):
            m = proc.process(f).motion
            gt = f.gt.disparity_px.astype(np.float64)
            h, w = gt.shape
            xi, yi = np.rint(m.points_px[:, 0]).astype(int), np.rint(m.points_px[:, 1]).astype(int)
            inside = (xi >= 2) & (xi < w - 2) & (yi >= 2) & (yi < h - 2)
            for k in np.flatnonzero(inside & np.isfinite(m.depth_m)):
                patch = gt[yi[k] - 2:yi[k] + 3, xi[k] - 2:xi[k] + 3]
                if np.ptp(patch) < 0.3:  # away from depth edges, where "the truth" is ambiguous
                    hist.setdefault(int(m.track_ids[k]), {})[i] = (fB / float(m.depth_m[k]), float(gt[yi[k], xi[k]]))
        e = [(a - a0) - (g - g0) for h_ in hist.values() for i, (a, g) in h_.items() if i - 6 in h_
             for a0, g0 in [h_[i - 6]]]
        e = np.asarray(e)
        errs[refine] = 1.4826 * np.median(np.abs(e - np.median(e)))
        assert len(e) > 300, len(e)
    assert errs[True] < 0.67 * errs[False], errs
