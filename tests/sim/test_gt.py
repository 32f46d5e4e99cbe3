"""Ground truth of the synthetic street is consistent with the images it comes with."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from casnav.sim.params import SimParams
from casnav.sim.render import SimFrame, render_scenario, render_view
from casnav.sim.scene import Primitives

NOISE_FREE = SimParams(noise_sigma_dn=0.0, right_gain_max=0.0, right_offset_max_dn=0.0)
SIGMA_DN = SimParams().noise_sigma_dn
# Mean |a - b| of two independent N(0, σ²) noises is σ·√2·√(2/π) = 2.26 DN for σ = 2 DN (bilinear
# interpolation of the right image lowers its share a little, down to 0.5 σ² at half-pixel shifts).
NOISE_MAR_DN = SIGMA_DN * np.sqrt(2.0) * np.sqrt(2.0 / np.pi)
# Noise-free, what is left is the two uint8 roundings (mean |U - U'| = 1/3 DN) and bilinear
# interpolation of blurred texture between pixel centres; measured 0.73-0.88 DN at 320x240.
INTERP_MAR_DN = 1.0
# Both together add about in quadrature: sqrt(2.26² + 0.9²) = 2.43 DN; measured 2.44-2.56 DN.
NOISY_MAR_DN = 2.8
MIN_VALID_FRACTION = 0.6       # non-occluded, non-sky, away-from-depth-edge pixels compared
OCCLUSION_TOL_PX = 0.25        # left and right GT disparities must agree to call a pixel visible in both
EDGE_SPREAD_PX = 0.5           # pixels with more disparity spread in 5x5 (blurred depth edges) are left out


@pytest.fixture(scope="session")
def frames() -> dict:
    """A few frames of moving scenarios at full size: noisy and noise-free renders."""
    out = {}
    for name, idx in (("car_approach", 40), ("crossing", 30), ("two_objects", 20)):
        for tag, params in (("noisy", SimParams()), ("clean", NOISE_FREE)):
            clip = render_scenario(name, seed=3, params=params)
            out[name, tag] = (clip, clip.render(idx))
    return out


def warp_residual(sf: SimFrame, rig, disparity_offset_px: float = 0.0):
    """Left image vs the right image warped by GT disparity, on pixels visible in both views.

    Returns (mean |residual| DN after a least-squares gain/offset fit, gain, offset, valid fraction).
    """
    L = sf.frame.left.astype(np.float32)
    R = sf.frame.right.astype(np.float32)
    d = sf.frame.gt.disparity_px
    h, w = d.shape
    d0 = np.nan_to_num(d, nan=-1e4)
    map_x = (np.arange(w, dtype=np.float32)[None, :] - d0 - disparity_offset_px).astype(np.float32)
    map_y = np.repeat(np.arange(h, dtype=np.float32)[:, None], w, 1)
    warped = cv2.remap(R, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    d_right = rig.disparity_from_depth(np.where(np.isfinite(sf.right.depth_m), sf.right.depth_m, np.nan))
    d_right_at = cv2.remap(np.nan_to_num(d_right, nan=-1e4), map_x, map_y, cv2.INTER_NEAREST,
                           borderMode=cv2.BORDER_CONSTANT, borderValue=-1e4)
    k = np.ones((5, 5), np.uint8)
    spread = cv2.dilate(d0, k) - cv2.erode(d0, k)
    valid = (np.isfinite(d) & (map_x >= 1) & (map_x <= w - 2) & np.isfinite(warped)
             & (np.abs(d_right_at - d0) < OCCLUSION_TOL_PX) & (spread < EDGE_SPREAD_PX))
    gain, offset = np.polyfit(warped[valid], L[valid], 1)
    res = np.abs(L[valid] - (gain * warped[valid] + offset))
    return float(res.mean()), float(gain), float(offset), float(valid.mean())


@pytest.mark.parametrize("name", ["car_approach", "crossing", "two_objects"])
def test_right_warped_by_gt_disparity_reproduces_left(frames, name):
    clip, sf = frames[name, "clean"]
    mar, gain, offset, valid = warp_residual(sf, clip.rig)
    assert valid > MIN_VALID_FRACTION
    assert mar < INTERP_MAR_DN
    assert gain == pytest.approx(1.0, abs=0.01)
    # negative control: one pixel of disparity error is clearly detected
    assert warp_residual(sf, clip.rig, 1.0)[0] > 3 * mar

    clip, sf = frames[name, "noisy"]
    mar, gain, offset, valid = warp_residual(sf, clip.rig)
    assert valid > MIN_VALID_FRACTION
    assert NOISE_MAR_DN * 0.9 < mar < NOISY_MAR_DN
    # the fitted gain undoes the right camera's gain mismatch
    assert gain * clip.scenario.right_gain == pytest.approx(1.0, abs=0.01)


def _split(prims: Primitives, movers: bool) -> Primitives:
    keep = (prims.mover_ids > 0) if movers else (prims.mover_ids == 0)
    return Primitives(*(getattr(prims, f)[keep] for f in ("kinds", "R", "centre", "half", "mats",
                                                          "mat_params", "mover_ids")))


@pytest.mark.parametrize("name", ["car_approach", "crossing", "two_objects"])
def test_moving_ids_are_exactly_the_pixels_of_movers(frames, name):
    """Render the street and the movers separately: id pixels are where a mover is in front."""
    clip, sf = frames[name, "noisy"]
    prims = clip.primitives(sf.frame.index)
    views = [render_view(_split(prims, m), sf.pose.R_wc, sf.pose.centre_m, clip.rig, clip.scenario.sun_dir,
                         clip.params) for m in (False, True)]
    static, movers = views
    in_front = movers.depth_m < static.depth_m
    ids = sf.frame.gt.moving_ids
    np.testing.assert_array_equal(ids > 0, in_front)
    np.testing.assert_array_equal(ids[in_front], movers.ids[in_front])
    assert in_front.sum() > 200
    # and the GT depth there is the mover's
    d = sf.frame.gt.disparity_px
    z = clip.rig.depth_from_disparity(d)
    np.testing.assert_allclose(z[in_front], movers.depth_m[in_front], rtol=1e-5)


@pytest.mark.parametrize("name", ["car_approach", "crossing", "two_objects"])
def test_objects_match_their_id_pixels(frames, name):
    clip, sf = frames[name, "noisy"]
    gt = sf.frame.gt
    ids = gt.moving_ids
    present = set(np.unique(ids)) - {0}
    assert {o.id for o in gt.objects} == present
    z = clip.rig.depth_from_disparity(gt.disparity_px)
    movers = {m.id: m for m in clip.scenario.movers}
    for o in gt.objects:
        ys, xs = np.nonzero(ids == o.id)
        assert o.box == (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)
        assert o.visible_px == xs.size
        assert o.depth_m == pytest.approx(float(np.median(z[ys, xs])), rel=1e-5)
        assert o.moving
        # the object's centre lies within its own half-extent behind the visible surface and
        # projects inside its box
        x, y, zc = o.position_m
        assert o.depth_m - 0.2 < zc < o.depth_m + movers[o.id].footprint_radius_m()
        u = clip.rig.cx + clip.rig.f_px * x / zc
        v = clip.rig.cy + clip.rig.f_px * y / zc
        x0, y0, x1, y1 = o.box
        margin = 0.25 * max(x1 - x0, y1 - y0)
        assert x0 - margin <= u <= x1 + margin and y0 - margin <= v <= y1 + margin


def test_velocity_is_ground_relative_in_camera_frame(frames):
    clip, sf = frames["car_approach", "noisy"]
    (car,) = clip.scenario.movers
    (o,) = sf.frame.gt.objects
    v = np.array(o.velocity_mps)
    assert np.linalg.norm(v) == pytest.approx(car.speed_mps, rel=1e-3)  # not the wearer-relative speed
    world = sf.pose.R_wc @ v
    np.testing.assert_allclose(world[:2], car.velocity_xy, atol=1e-3)


def test_gt_disparity_is_nan_only_on_sky(frames):
    clip, sf = frames["car_approach", "clean"]
    d = sf.frame.gt.disparity_px
    assert np.isnan(d).any() and np.all(d[np.isfinite(d)] > 0)
    assert np.array_equal(np.isnan(d), np.isinf(sf.left.depth_m))
    # sky is at the top of the image, never at the bottom (ground)
    assert np.isnan(d[0]).mean() > np.isnan(d[-1]).mean()
    f_b = clip.rig.f_px * clip.rig.baseline_m
    np.testing.assert_allclose(d[np.isfinite(d)], f_b / sf.left.depth_m[np.isfinite(d)], rtol=1e-5)


def test_the_exposure_wave_scales_both_cameras_and_nothing_else():
    """Auto-exposure at work (SimParams.exposure_wave_*): the same scene, noise and ground truth,
    both images scaled by 1 + amp sin(2 pi t / period); amplitude 0 is the constant exposure."""
    from casnav.errors import CasnavError

    flat = render_scenario("static_stand", 3, 160, 120, 15.0, 0.6, SimParams(noise_sigma_dn=0.0))
    wave = render_scenario("static_stand", 3, 160, 120, 15.0, 0.6,
                           SimParams(noise_sigma_dn=0.0, exposure_wave_amp=0.1, exposure_wave_period_s=2.0))
    same = render_scenario("static_stand", 3, 160, 120, 15.0, 0.6, SimParams(noise_sigma_dn=0.0, exposure_wave_amp=0.0))
    for i in (0, 4, 8):
        f, w = flat.render(i).frame, wave.render(i).frame
        g = 1 + 0.1 * np.sin(2 * np.pi * f.t_s / 2.0)
        assert wave.exposure_gain(f.t_s) == pytest.approx(g)
        for a, b in ((f.left, w.left), (f.right, w.right)):
            ok = (a > 20) & (a < 200)  # away from clipping, where rounding is all that differs
            np.testing.assert_allclose(b[ok].astype(float), a[ok] * g, atol=1.5)  # two roundings; the right offset
        np.testing.assert_array_equal(f.gt.disparity_px, w.gt.disparity_px)
        assert np.array_equal(same.render(i).frame.left, f.left)
    with pytest.raises(CasnavError, match="exposure wave"):
        render_scenario("static_stand", 3, 160, 120, 15.0, 0.6, SimParams(exposure_wave_amp=0.1, exposure_wave_period_s=0))
