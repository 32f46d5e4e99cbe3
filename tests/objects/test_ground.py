import numpy as np
import pytest

from casnav.objects.ground import GroundPlane, fit_ground_plane, on_ground_plane, plane_height_m
from casnav.objects.params import ObjectParams

W, H = 320, 240
F_PX, CX, CY, B_M = 220.0, 160.0, 120.0, 0.075


def plane_coeffs(height_m, pitch_deg, roll_deg):
    """(a, b, c) of the ground seen from height_m with the camera pitched down and rolled:
    the ground normal (pointing up, towards the camera) in camera coordinates (y down)."""
    p, r = np.radians(pitch_deg), np.radians(roll_deg)
    n = np.array([np.sin(r), np.cos(r) * np.cos(p), np.cos(r) * np.sin(p)])  # unit, +y = down
    a, b = B_M * n[0] / height_m, B_M * n[1] / height_m
    c = B_M * (F_PX * n[2] - n[0] * CX - n[1] * CY) / height_m
    return a, b, c


def scene(height_m=1.5, pitch_deg=6.0, roll_deg=8.0, noise_px=0.1, rng=None):
    """Ground plane disparity below its horizon, a far wall (0.5 px) above, an upright object
    (constant disparity 4 px, standing on the ground) in the middle; returns (disparity, object mask)."""
    a, b, c = plane_coeffs(height_m, pitch_deg, roll_deg)
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
    d = a * xx + b * yy + c
    d = np.where(d > 0.5, d, 0.5)
    obj = np.zeros((H, W), bool)
    x0, x1 = 140, 170
    feet = int(np.argmin(np.abs(a * 155 + b * np.arange(H) + c - 4.0)))  # the row where the ground is at 4 px
    obj[feet - 100:feet, x0:x1] = True
    d[obj] = 4.0
    if rng is not None:
        d = d + noise_px * rng.standard_normal(d.shape)
    return d.astype(np.float32), obj, (a, b, c), feet


def test_height_and_normal_of_a_level_ground():
    a, b, c = plane_coeffs(1.6, 0.0, 0.0)
    assert a == pytest.approx(0.0) and b == pytest.approx(B_M / 1.6)
    h, cos_down = zip(*(plane_height_m(plane, F_PX, CX, CY, B_M)
                        for plane in ([a, b, c], plane_coeffs(1.2, 10.0, 20.0), [0.0, 0.0, 0.0])))
    assert h[:2] == pytest.approx([1.6, 1.2])
    assert cos_down[:2] == pytest.approx([1.0, np.cos(np.radians(20.0)) * np.cos(np.radians(10.0))])
    assert h[2] == np.inf and cos_down[2] == 0.0  # a degenerate plane


def test_fit_recovers_a_pitched_and_rolled_ground_next_to_an_object(rng):
    d, obj, (a, b, c), _ = scene(rng=rng)
    plane = fit_ground_plane(d, F_PX, CX, CY, B_M, rng)
    assert plane is not None
    assert plane.height_m == pytest.approx(1.5, abs=0.03)
    yy, xx = np.mgrid[0:H, 0:W]
    truth = a * xx + b * yy + c
    ground = (truth >= 1.0) & ~obj
    assert np.abs(plane.disparity_px(xx, yy) - truth)[ground].max() < 0.05


def test_ground_pixels_are_near_the_plane_and_the_object_is_not(rng):
    d, obj, (a, b, c), feet = scene(rng=rng)
    plane = GroundPlane(a, b, c, 1.5)
    p = ObjectParams()
    g = on_ground_plane(d, plane, (0, 0, W, H), p)
    yy, xx = np.mgrid[0:H, 0:W]
    truth = a * xx + b * yy + c
    precise = truth >= 1.5 * p.ground_disparity_sigma_px / p.ground_height_m  # its height is known
    assert g[precise & ~obj].mean() > 0.99
    # the object 0.3 m above its feet and higher is not ground (at 4 px a row is ~0.019 m of
    # height: 0.15 m tolerance + 4 sigmas of the 0.1 px noise, 0.0375 m per 0.1 px, + the roll)
    upright = obj.copy()
    upright[feet - 16:feet] = False
    assert not g[upright].any()
    assert not g[truth < 0.5 * 1.5 * p.ground_disparity_sigma_px / p.ground_height_m].any()  # far: unknown
    window = (100, 120, 220, 200)  # a window gives the same pixels
    assert np.array_equal(on_ground_plane(d, plane, window, p), g[120:200, 100:220])


def test_no_plane_without_a_ground(rng):
    d = np.full((H, W), 5.0, np.float32) + 0.05 * rng.standard_normal((H, W)).astype(np.float32)  # a wall facing the camera
    assert fit_ground_plane(d, F_PX, CX, CY, B_M, rng) is None
    xx = np.mgrid[0:H, 0:W][1].astype(np.float32)
    side = 1.0 + 0.03 * xx  # a side wall: its normal is horizontal
    assert fit_ground_plane(side, F_PX, CX, CY, B_M, rng) is None
    assert fit_ground_plane(np.full((H, W), np.nan, np.float32), F_PX, CX, CY, B_M, rng) is None


@pytest.mark.parametrize("field,value", [("ground_grid_px", 0), ("ground_score_samples", 0),
                                         ("ground_ransac_iterations", 0), ("ground_height_m", 0.0),
                                         ("ground_min_height_m", 3.0), ("ground_max_tilt_deg", 90.0)])
def test_bad_ground_parameters_are_refused(field, value):
    with pytest.raises(ValueError, match=field):
        ObjectParams(**{field: value})
