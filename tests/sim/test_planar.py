"""The planar renderer (``casnav.sim.planar``): its kernel against a slow numpy reference, its
geometry and ground truth, and its clips through the suite and ``casnav eval``."""

import math

import numpy as np
import pytest

from casnav.errors import CasnavError
from casnav.io.clip import open_clip
from casnav.sim import _planar_kernels as PK
from casnav.sim.planar import (PLANAR_SCENARIOS, Head, Quad, build_planar, load_photos, render_planar,
                               render_quads, rig_for_planar, write_planar)
from casnav.sim.suite import suite_clip_name, suite_clips

R_LOOK_Y = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # camera looking along world +Y


def reference_quad(rad, zbuf, ids, R_wc, centre, f, cx, cy, q: Quad, tex, near_m):
    """Slow, obvious numpy version of ``draw_quad`` over the whole image."""
    h, w = rad.shape
    nl, th, tw = tex.shape
    n = np.cross(q.u, q.v)

    def bilinear(level, su, sv):
        i0, j0 = int(math.floor(su)) % tw, int(math.floor(sv)) % th
        wu, wv = su - math.floor(su), sv - math.floor(sv)
        t_ = tex[level]
        return ((1 - wv) * ((1 - wu) * t_[j0, i0] + wu * t_[j0, (i0 + 1) % tw])
                + wv * ((1 - wu) * t_[(j0 + 1) % th, i0] + wu * t_[(j0 + 1) % th, (i0 + 1) % tw]))

    for y in range(h):
        for x in range(w):
            d = R_wc @ np.array([(x - cx) / f, (y - cy) / f, 1.0])
            den = float(n @ d)
            if den == 0.0:
                continue
            t = float(n @ (q.centre - centre)) / den
            if not (near_m < t < zbuf[y, x]):
                continue
            p = centre + d * t - q.centre
            a, b = p @ q.u / (q.u @ q.u), p @ q.v / (q.v @ q.v)
            if abs(a) > 1 or abs(b) > 1:
                continue
            # texels per pixel: the footprint t·|d| / (f·|cos|) times the texels per metre
            cos = abs(den) / (np.linalg.norm(n) * np.linalg.norm(d))
            rho = tw / q.tile_m * t * np.linalg.norm(d) / (f * cos)
            lv = math.log2(rho) if rho > 1 else 0.0
            k = min(int(lv), nl - 1)
            w1 = min(lv - k, 1.0) if k < nl - 1 else 0.0
            su = (a + 1) * np.linalg.norm(q.u) / q.tile_m * tw
            sv = (1 - b) * np.linalg.norm(q.v) / q.tile_m * th
            val = (1 - w1) * bilinear(k, su, sv) + (w1 * bilinear(k + 1, su, sv) if w1 > 0 else 0.0)
            zbuf[y, x], rad[y, x], ids[y, x] = t, val * q.shade, q.mover


def _random_quad(rng, mover):
    c = np.array([rng.uniform(-1, 1), rng.uniform(3, 8), rng.uniform(-1, 1)])
    u = rng.normal(size=3)
    v = np.cross(u, rng.normal(size=3))
    u *= rng.uniform(0.3, 1.5) / np.linalg.norm(u)
    v *= rng.uniform(0.3, 1.5) / np.linalg.norm(v)
    return Quad(c, u, v, int(rng.integers(0, 5)), float(rng.uniform(0.3, 2.0)), float(rng.uniform(0.5, 1.2)), mover)


def test_kernel_equals_reference_on_random_overlapping_quads(rng):
    photos = load_photos()
    w, h, f = 40, 30, 30.0
    yaw = 0.2
    R = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1.0]]) @ R_LOOK_Y
    centre = np.array([0.1, -0.5, 0.2])
    quads = [_random_quad(rng, k + 1) for k in range(6)]
    fast = (np.zeros((h, w), np.float32), np.full((h, w), np.inf), np.zeros((h, w), np.uint16))
    slow = (np.zeros((h, w), np.float32), np.full((h, w), np.inf), np.zeros((h, w), np.uint16))
    for q in quads:
        PK.draw_quad(*fast, R, centre, f, 19.5, 14.5, 0, 0, w, h, q.centre, q.u, q.v, photos[q.photo], q.tile_m,
                     q.shade, q.mover, 0.1)
        reference_quad(*slow, R, centre, f, 19.5, 14.5, q, photos[q.photo], 0.1)
    assert (fast[2] > 0).sum() > 200  # (the quads cover much of the view and hide each other)
    assert len(np.unique(fast[2])) >= 4
    np.testing.assert_array_equal(fast[2], slow[2])
    np.testing.assert_allclose(fast[1], slow[1], rtol=1e-12)
    np.testing.assert_allclose(fast[0], slow[0], atol=1e-5)


def test_far_walls_take_coarser_texture_levels_and_do_not_alias():
    # the same wall at 3 m and at 40 m: close, the texture's contrast; far, its blur (a single
    # ray per pixel without the pyramid would keep the full contrast at every distance, as noise)
    rig = rig_for_planar(96, 64)
    photos = load_photos()
    stds = []
    for z in (3.0, 40.0):
        wall = Quad(np.array([0.0, z, 0.0]), np.array([z, 0.0, 0.0]), np.array([0.0, 0.0, z]), 2, 1.0, 1.0)
        rad, _, _ = render_quads([wall], photos, R_LOOK_Y, np.zeros(3), rig.f_px, rig.cx, rig.cy, rig.width, rig.height)
        stds.append(float(rad.std()))
    assert stds[1] < 0.5 * stds[0]
    level_stds = [float(level.std()) for level in photos[2]]
    assert level_stds == sorted(level_stds, reverse=True)  # each level smoother than the last


def test_a_fronto_parallel_wall_has_its_depth_and_the_right_view_is_shifted_by_the_disparity():
    rig = rig_for_planar(96, 64)
    photos = load_photos()
    # (a texture tile of 20 m: under one texel per pixel, so that the single ray per pixel does not alias)
    wall = Quad(np.array([0.0, 4.0, 0.0]), np.array([5.0, 0.0, 0.0]), np.array([0.0, 0.0, 5.0]), 4, 20.0, 1.0)
    centre = np.zeros(3)
    rad_l, z, ids = render_quads([wall], photos, R_LOOK_Y, centre, rig.f_px, rig.cx, rig.cy, rig.width, rig.height)
    np.testing.assert_allclose(z, 4.0, rtol=1e-6)
    right_centre = centre + R_LOOK_Y @ np.array([rig.baseline_m, 0.0, 0.0])
    rad_r, _, _ = render_quads([wall], photos, R_LOOK_Y, right_centre, rig.f_px, rig.cx, rig.cy, rig.width, rig.height)
    d = rig.f_px * rig.baseline_m / 4.0  # a sub-pixel disparity: compare by interpolating the right row
    xs = np.arange(rig.width)
    err = [np.abs(np.interp(xs[10:-10] - d, xs, rad_r[y]) - rad_l[y, 10:-10]).mean() for y in range(rig.height)]
    shifted = [np.abs(np.interp(xs[10:-10] - d - 1.0, xs, rad_r[y]) - rad_l[y, 10:-10]).mean() for y in range(rig.height)]
    assert np.mean(err) < 0.25 * np.mean(shifted)


def test_ground_truth_of_a_rendered_frame():
    clip = render_planar("person_and_car", seed=7, width=160, height=120, seconds=1.0)
    frame = clip.render(5)
    gt = frame.gt
    assert frame.left.shape == (120, 160) and frame.left.dtype == np.uint8
    z = clip.rig.f_px * clip.rig.baseline_m / gt.disparity_px
    assert np.isnan(gt.disparity_px).any() and np.nanmax(gt.disparity_px) < 48  # sky; the default search range
    objs = {o.id: o for o in gt.objects}
    assert set(objs) == {1, 2} and objs[1].extra["class"] == "person" and objs[2].extra["class"] == "car"
    for o in objs.values():
        ys, xs = np.nonzero(gt.moving_ids == o.id)
        assert o.box == (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1) and o.visible_px == xs.size
        assert o.depth_m == pytest.approx(float(np.median(z[ys, xs])), rel=1e-5)
    # velocities relative to the ground, in the camera frame: the car comes down the road (-Y),
    # which the camera, looking roughly along +Y, sees as coming closer
    assert objs[2].velocity_mps[2] < -2.5
    R_wc, _ = clip.scenario.head.pose(frame.t_s)
    np.testing.assert_allclose(objs[1].velocity_mps, R_wc.T @ clip.scenario.movers[0].velocity, atol=1e-9)


def test_a_walking_person_changes_shape_and_the_scene_is_deterministic():
    a = render_planar("crossing", seed=3, width=160, height=120, seconds=1.0)
    areas = [a.render(i).gt.objects[0].visible_px for i in range(0, 15, 2)]
    assert len(set(areas)) > 3  # (the legs swing)
    b = render_planar("crossing", seed=3, width=160, height=120, seconds=1.0)
    np.testing.assert_array_equal(a.render(4).left, b.render(4).left)
    c = render_planar("crossing", seed=4, width=160, height=120, seconds=1.0)
    assert not np.array_equal(a.render(4).left, c.render(4).left)


def test_head_motion_is_not_the_street_simulators_scan():
    head = build_planar("static_walk", seed=2).head
    assert isinstance(head, Head) and head.speed_mps > 0
    ys = [head.pose(t)[1][1] for t in (0.0, 1.0, 2.0)]
    assert ys[1] - ys[0] == pytest.approx(head.speed_mps) and ys[2] - ys[1] == pytest.approx(head.speed_mps)
    assert build_planar("static_stand", seed=2).head.speed_mps == 0.0


def test_bad_arguments_are_named():
    with pytest.raises(CasnavError, match="unknown scenario 'parade'"):
        build_planar("parade")
    with pytest.raises(CasnavError, match="too small"):
        render_planar("crossing", width=8, height=8)


def test_planar_clips_through_the_suite(tmp_path):
    size, seconds = (64, 48), 0.4
    clips = suite_clips([9], tmp_path, size, seconds=seconds, scenarios=("crossing", "static_stand"),
                        renderer="planar")
    assert [c.name for c in clips] == [suite_clip_name(s, 9, size, seconds, renderer="planar")
                                       for s in ("crossing", "static_stand")]
    assert clips[0].name.startswith("planar_crossing_s9_64x48")
    c = open_clip(clips[0])
    assert (c.rig.width, c.rig.height, len(c)) == (64, 48, 6)
    f = c.frame(3)
    assert f.gt is not None and f.gt.disparity_px is not None and len(c.gt_objects(3)) == 1
    with pytest.raises(CasnavError, match="unknown sim renderer"):
        suite_clips([9], tmp_path, size, renderer="blender")
    assert set(PLANAR_SCENARIOS) >= {"static_walk", "static_stand", "car_approach"}


def test_write_planar_makes_a_readable_clip(tmp_path):
    out = write_planar("car_approach", tmp_path / "c", seed=1, width=64, height=48, seconds=0.2)
    c = open_clip(out)
    assert len(c) == 3 and c.info()["frames"] == 3


def test_cli_sim_and_eval_with_the_planar_renderer(tmp_path, capsys):
    import json

    from casnav.cli import main

    assert main(["sim", "--list", "--renderer", "planar"]) == 0
    assert capsys.readouterr().out.split() == list(PLANAR_SCENARIOS)
    out = tmp_path / "clip"
    assert main(["sim", "cyclist_diagonal", str(out), "--renderer", "planar", "--width", "64", "--height", "48",
                 "--seconds", "0.2", "--quiet"]) == 0
    assert len(open_clip(out)) == 3
    ev = tmp_path / "ev"
    rc = main(["eval", "--sim-seeds", "3", "--renderer", "planar", "--size", "160x120", "--seconds", "0.4",
               "--json", "--quiet", "--out", str(ev)])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["overall"]["clips"] == len(PLANAR_SCENARIOS)
    assert sorted(p.name for p in (ev / "clips").iterdir()) == sorted(
        suite_clip_name(s, 3, (160, 120), 0.4, renderer="planar") for s in PLANAR_SCENARIOS)
