from dataclasses import replace

import numpy as np
import pytest

from casnav.objects.boxes import find_objects, mode_depth, prior_size_px, ransac_box, size_depth_m
from casnav.objects.params import ObjectParams


def test_mode_depth_picks_largest_cluster(rng):
    z = np.concatenate([rng.normal(8.0, 0.1, 40), rng.normal(3.0, 0.05, 15), rng.uniform(1, 30, 20), [np.nan] * 5])
    assert abs(mode_depth(z) - 8.0) < 0.2
    assert mode_depth(np.array([np.nan, 0.1])) is None


def test_ransac_box_holds_cluster_not_outliers(rng):
    cluster = rng.normal([100, 80], [4, 10], (30, 2))
    outliers = rng.uniform(0, 320, (15, 2))
    p = np.vstack([cluster, outliers])
    box, inl = ransac_box(p, (30, 60), 60, rng)
    assert inl[:30].mean() >= 0.9
    assert inl[30:].sum() <= 3
    cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
    assert abs(cx - 100) < 4 and abs(cy - 80) < 6
    assert abs((box[2] - box[0]) - 30) < 1e-9 and abs((box[3] - box[1]) - 60) < 1e-9


def test_two_objects_found_in_turn(rng):
    f = 300.0
    p_params = ObjectParams()
    # a person at 6 m (box ~ 50 x 90 px) and a person at 12 m further right
    a = np.column_stack([rng.uniform(60, 100, 25), rng.uniform(60, 150, 25)])
    b = np.column_stack([rng.uniform(220, 240, 12), rng.uniform(100, 140, 12)])
    pts = np.vstack([a, b])
    z = np.concatenate([rng.normal(6.0, 0.05, 25), rng.normal(12.0, 0.1, 12)])
    fits = find_objects(pts, z, f, p_params, rng)
    assert len(fits) == 2
    assert abs(fits[0].depth_m - 6.0) < 0.1 and abs(fits[1].depth_m - 12.0) < 0.2
    assert set(fits[0].point_idx.tolist()) == set(range(25))
    assert set(fits[1].point_idx.tolist()) == set(range(25, 37))
    w, h = prior_size_px(6.0, f, p_params)
    # box size follows f/Z of the mode depth (within the depth estimate's 2 %)
    assert abs((fits[0].box[2] - fits[0].box[0]) / w - 1) < 0.02
    assert abs((fits[0].box[3] - fits[0].box[1]) / h - 1) < 0.02


def test_wide_object_boxes_merge(rng):
    # a car side-on at 8 m spans 4.5 m = 170 px: the 1 m prior box splits it, merging rejoins it
    pts = np.column_stack([rng.uniform(60, 230, 60), rng.uniform(100, 150, 60)])
    z = rng.normal(8.0, 0.05, 60)
    fits = find_objects(pts, z, 300.0, ObjectParams(), rng)
    assert len(fits) == 1
    assert len(fits[0].point_idx) >= 57
    members = pts[fits[0].point_idx]
    assert fits[0].box[0] <= members[:, 0].min() and fits[0].box[2] >= members[:, 0].max()
    assert members[:, 0].max() - members[:, 0].min() > 130  # most of the 170 px car, one box


def test_scattered_points_make_no_object(rng):
    pts = rng.uniform(0, 320, (8, 2))
    z = rng.uniform(2, 30, 8)
    assert find_objects(pts, z, 300.0, ObjectParams(), rng) == []


def test_far_object_points_grouped_in_disparity_space(rng):
    # a car at 12 m (f 220 px, B 0.075 m: disparity 1.38 px) whose points' disparities carry the
    # matcher's 0.2 px noise: their depths scatter over 10-15 m, beyond the car's physical extent
    f, b = 220.0, 0.075
    d = f * b / 12.0 + rng.normal(0.0, 0.2, 12)
    pts = np.column_stack([rng.uniform(100, 125, 12), rng.uniform(100, 120, 12)])
    z = f * b / d
    assert np.ptp(z) > 2 * ObjectParams().object_depth_extent_m
    fits = find_objects(pts, z, f, ObjectParams(), rng, baseline_m=b, sigma_disparity_px=0.2)
    assert len(fits) == 1 and len(fits[0].point_idx) == 12
    assert abs(fits[0].depth_m - 12.0) < 1.5
    # physical extent only: points are lost
    loose = find_objects(pts, z, f, ObjectParams(), rng)
    assert sum(len(fi.point_idx) for fi in loose) < 12


def test_depth_range_grows_with_depth_in_metres():
    from casnav.objects.boxes import depth_range_m

    p = ObjectParams()
    fb = 220.0 * 0.075
    for z in (3.0, 8.0, 15.0):
        lo, hi = depth_range_m(z, p, fb, 0.2)
        # the range's ends are depth_sigmas disparity sigmas beyond the physical extent
        assert abs(fb / lo - fb / (z - p.object_depth_extent_m) - p.depth_sigmas * 0.2) < 1e-9
        assert abs(fb / (z + p.object_depth_extent_m) - fb / hi - p.depth_sigmas * 0.2) < 1e-9
    assert depth_range_m(3.0, p) == (3.0 - p.object_depth_extent_m, 3.0 + p.object_depth_extent_m)


def test_person_and_false_ground_points_are_not_merged(rng):
    # a person at 3.5 m (f 220 px: 0.5 x 1.8 m = 31 x 113 px) and three falsely flagged ground
    # points nearer, below and to the left (frame 42 of a sim two_objects clip): their boxes
    # touch, but together they would be larger than any object
    f = 220.0
    person = np.column_stack([rng.uniform(235, 270, 16), rng.uniform(70, 180, 16)])
    ground = np.array([[55.0, 226.0], [49.0, 231.0], [143.0, 200.0]])
    pts = np.vstack([person, ground])
    z = np.concatenate([rng.normal(3.5, 0.2, 16), [2.2, 2.4, 2.9]])
    fits = find_objects(pts, z, f, ObjectParams(), rng, baseline_m=0.075, sigma_disparity_px=0.25)
    main = max(fits, key=lambda fi: len(fi.point_idx))
    assert set(main.point_idx.tolist()) == set(range(16))
    p = ObjectParams()
    assert main.box[3] - main.box[1] <= p.max_height_m * f / main.depth_m


def test_two_strong_points_make_an_object_two_weak_do_not(rng):
    # a thin crossing person at 7 m keeping two live tracks, and a pair of ordinary static
    # false alarms elsewhere at 12 m
    pts = np.array([[100.0, 120.0], [104.0, 140.0], [250.0, 100.0], [256.0, 110.0]])
    z = np.array([7.0, 7.05, 12.0, 12.1])
    strong = np.array([True, True, False, False])
    fits = find_objects(pts, z, 220.0, ObjectParams(), rng, strong=strong)
    assert len(fits) == 1 and sorted(fits[0].point_idx.tolist()) == [0, 1]
    assert find_objects(pts, z, 220.0, ObjectParams(), rng) == []  # no strength known: min_points
    # two strong points at different depths are not one object
    z_apart = np.array([7.0, 11.0, 12.0, 12.1])
    assert find_objects(pts, z_apart, 220.0, ObjectParams(), rng, strong=strong) == []
    # a single strong point never is
    assert find_objects(pts[:1], z[:1], 220.0, ObjectParams(), rng, strong=strong[:1]) == []


def test_a_negative_pair_residual_is_refused():
    with pytest.raises(ValueError, match="pair_min_residual_sigma"):
        ObjectParams(pair_min_residual_sigma=-1.0)


@pytest.mark.parametrize("field", ["min_points", "max_objects", "min_hits"])
def test_counts_below_one_are_refused(field):
    with pytest.raises(ValueError, match=field):
        replace(ObjectParams(), **{field: 0})


def test_far_object_box_is_sized_at_the_near_end_of_its_depth_noise(rng):
    # a car at 18 m (f 220 px, B 0.075 m: disparity 0.92 px) keeping three flagged corners, two at
    # its left end: sized at its mode depth (19.6 px wide) the box around their centroid misses the
    # right one; sized 1 disparity sigma nearer (14.1 m, 24.9 px) it holds all three
    f, b, sd = 220.0, 0.075, 0.25
    pts = np.array([[100.0, 110.0], [102.0, 118.0], [119.0, 114.0]])
    z = np.array([18.0, 18.2, 17.9])
    at_mode = ObjectParams(size_disparity_sigmas=0.0)
    assert find_objects(pts, z, f, at_mode, rng, baseline_m=b, sigma_disparity_px=sd) == []
    fits = find_objects(pts, z, f, ObjectParams(), rng, baseline_m=b, sigma_disparity_px=sd)
    assert len(fits) == 1 and sorted(fits[0].point_idx.tolist()) == [0, 1, 2]
    zs = size_depth_m(18.0, ObjectParams(), f * b, sd)
    assert abs(f * b / zs - (f * b / 18.0 + sd)) < 1e-12
    # a near object keeps its size within sigma_d / d (4.5 % at 3 m), and no stereo means the mode
    assert 0.95 < size_depth_m(3.0, ObjectParams(), f * b, sd) / 3.0 < 1.0
    assert size_depth_m(18.0, ObjectParams()) == 18.0
    with pytest.raises(ValueError, match="size_disparity_sigmas"):
        ObjectParams(size_disparity_sigmas=-1.0)
