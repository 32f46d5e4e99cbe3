"""Parameters of the objects stage (boxes, dense mask, tracking, ranking).

Every value is a physical prior or a statistical tolerance, not a constant fitted to one scene.
Field types are bool/int/float/str/tuple so the dataclass maps one-to-one onto a TOML table.
"""

from __future__ import annotations

from dataclasses import dataclass

from casnav.params_check import require


@dataclass(frozen=True)
class ObjectParams:
    # --- which sparse points are evidence -------------------------------------------------------
    min_points: int = 3                   # moving (MotionEstimate.moving), depth-consistent points
                                          # needed to form an object (2: false alarms 15 -> 36/min)
    # two moving points suffice (instead of min_points) when both are this far off the background
    # model in the current frame (RMS residual per component, sigmas): a static point that far off
    # is a gross model failure, two of them at one depth inside one object's box are rare, while a
    # thin crossing person often keeps only two live tracks (its silhouette corners fail the
    # forward-backward check). 0 = off. e2e sim 101+102: 3 / 4 / 5 / 8 sigmas: F1 0.775 ->
    # 0.780 / 0.785 / 0.782 / 0.779, false alarms 10.7 -> 15.0 / 10.7 / 10.7 / 10.7 per min;
    # crossing s101 0.635 -> 0.711 at 5
    pair_min_residual_sigma: float = 5.0
    # (session 15: also two points both at the evidence ceiling, moving_prob >= 0.985: F1 0.819 /
    # 0.872 / 0.843 -> 0.808 / 0.869 / 0.855 on 320x240 101-106, 0.890 -> 0.886 at 640x400 101+102,
    # measured with ransac_box's extent-centred hypotheses, since taken out)
    # (session 15: when the best box at a depth holds too few points but that depth has a strong
    # pair, dropping only the box's points and searching again: 0.794 / 0.846 -> 0.794 / 0.842 on
    # 320x240 101+102 / 105+106)
    moving_memory_frames: int = 0         # a point flagged moving stays evidence this many frames
                                          # (by track id); 0 = only this frame's decision. Measured
                                          # (sim 101+102): 4 raises recall 0.37 -> 0.45 but false
                                          # alarms 33 -> 46/min, so it is off. (Session 16: a point
                                          # flagged at moving_prob >= 0.9 whose track was lost kept as
                                          # evidence one more frame, at its last position plus its last
                                          # step, objects needing 2 live points: F1 0.794 / 0.866 / 0.846
                                          # -> 0.796 / 0.867 / 0.848 at 320x240 101-106, 0.889 / 0.908 ->
                                          # 0.894 / 0.899 at 640x400 101+102 / 105+106; not kept.
                                          # Session 26, ByteTrack-style: inside a confirmed object's
                                          # predicted box, at its depth, points counted as moving
                                          # from moving_prob 0.1 / 0.2 on: F1 / nearest hit / false
                                          # alarms per min, 320x240 101+102 0.836 / 0.728 / 6.4 ->
                                          # 0.852 / 0.758 / 5.4 and 0.850 / 0.755 / 5.4, 201+202
                                          # 0.852 / 0.724 / 3.2 -> 0.854 / 0.727 / 2.1 and unchanged;
                                          # 640x400 201+202 0.931 / 0.864 / 3.2 -> 0.934 / 0.869 / 1.1
                                          # and 0.935 / 0.870 / 1.1, but 101+102 0.900 / 0.841 / 10.7
                                          # -> 0.893 / 0.834 / 13.9 and 0.893 / 0.834 / 11.8: continued
                                          # boxes widened onto static points at the object's depth
                                          # (crossing and cyclist_away s102). At 0.1 only for objects
                                          # whose ground speed is 1 sigma above static_speed_mps, and
                                          # with the grouping's depth range instead of the association's
                                          # ratio gate: 0.851 (320x240) and 0.894 / 12.9 (640x400,
                                          # 101+102). Also each confirmed object looked for first at its
                                          # prediction, before the mode-depth search: F1 / false alarms
                                          # 0.828 / 8.6 (101+102) and 0.856 / 6.4 (201+202) at 320x240.
                                          # Not kept)
    max_objects: int = 6                  # objects extracted per frame (re-applied to box outliers)

    # --- mode depth (histogram of log-depth) ----------------------------------------------------
    log_depth_bin: float = 0.05           # histogram bin width in ln(metres) (≈ 5 % of depth)
    min_depth_m: float = 0.3              # points nearer than this are ignored (stereo blind zone)
    max_depth_m: float = 60.0             # points farther than this are ignored
    object_depth_extent_m: float = 1.2    # half-extent in depth of one object around its mode, m
    point_disparity_sigma_px: float = 0.25  # 1-sigma disparity error of one tracked point's depth,
                                          # px, at most (the depth map's sigma counts when smaller;
                                          # BT-DP: 0.12-0.19 px at corners): σ_Z = Z² σ_d / (f B)
    depth_sigmas: float = 2.0             # points within this many disparity sigmas of an object's
                                          # depth extent belong to it (a far object's points spread
                                          # over metres of depth)

    # --- box: physical size prior over f/Z ------------------------------------------------------
    size_disparity_sigmas: float = 1.0    # the prior box is sized at the depth this many point disparity
                                          # sigmas nearer than the mode (boxes.size_depth_m): a far object's
                                          # mode depth is uncertain by sigma_d / d, and sized at its mode a
                                          # car at 16-20 m at 320x240 (1 px of disparity) lost its corner
                                          # points. 0 = at the mode. Session 18, object F1 0 -> 1 (0.5 / 2):
                                          # 320x240 seeds 101+102 0.825 -> 0.841 (0.834 / 0.835; car_approach
                                          # s101 0.619 -> 0.792), 105+106 0.857 -> 0.860 (0.860 at 0.5),
                                          # 103+104 0.870 -> 0.880, 107+108 0.842 -> 0.850; 640x400 0.889 ->
                                          # 0.900, 0.926 -> 0.922, 0.908 -> 0.909; no static-scene event came
                                          # or went (the mask's growth window and the merge gap sized the
                                          # same way: F1 unchanged, 0.841 / 0.861 on 101+102 / 105+106)
    prior_width_m: float = 1.6            # RANSAC window width, m: a car head-on; wider movers merge
                                          # (1.2: F1 0.755 -> 0.714, sim 101+102; 2.0 / 2.5 with the
                                          # ground plane: F1 0.781 -> 0.789 / 0.784 but false alarms
                                          # 9.6 -> 13.9 / 16.1 per min; session 18, with
                                          # size_disparity_sigmas, 1.8: 320x240 101-108 F1 0.841 /
                                          # 0.880 / 0.860 / 0.850 -> 0.845 / 0.887 / 0.866 / 0.845,
                                          # false alarms on 107+108 19.3 -> 22.5 per min, 640x400
                                          # 0.900 / 0.909 unchanged on 101+102 / 105+106: not kept)
    prior_height_m: float = 1.8           # RANSAC window height, m
    max_width_m: float = 5.5              # largest object (a car side-on); bounds mask growth, m
    max_height_m: float = 3.0             # largest object height (van, bus front), m
    ransac_iterations: int = 60           # random 3-point centroids tried per object
    merge_gap_m: float = 0.5              # boxes closer than this (metric gap at their depth) merge
                                          # (1.0 / 1.5: F1 0.781 -> 0.776 on sim 101+102)

    # --- dense mask -----------------------------------------------------------------------------
    mask_enabled: bool = True             # grow a dense whole-object mask from the moving points
    mask_margin_x_m: float = 0.3          # the mask may extend this far left/right of its moving
                                          # points, metres: about a person's half-width (shoulder
                                          # width ~0.5 m); wider leaks along smoothed stereo edges
                                          # (0.5: F1 0.755 -> 0.735, FA 13.9 -> 19.3/min; with the
                                          # ground plane 0.5 / 0.8: F1 0.781 -> 0.777 / 0.769)
    mask_margin_y_m: float = 1.2          # and this far above/below them (a body above moving legs)
    mask_depth_range_m: float = 3.5       # the mask may span ± this around the mode depth (a car's
                                          # side seen obliquely spans its length), metres
    mask_step_abs_m: float = 0.15         # max depth step between 4-neighbours inside one object, m
    mask_step_rel: float = 0.03           # plus this fraction of depth (disparity quantisation)
    mask_step_disparity_px: float = 0.15  # or this disparity step between 4-neighbours, px, when it is
                                          # more (beyond ~6 m at 320x240, ~8.5 m at 640x400): far away
                                          # the dense disparity's noise alone breaks the metric steps, and
                                          # a far car's mask covered a few of its pixels. Sim seeds 101-106,
                                          # F1 / pixel F: 320x240 0.779 / 0.838 / 0.807 -> 0.778 / 0.842 /
                                          # 0.832 and 0.268 / 0.281 / 0.268 -> 0.343 / 0.374 / 0.348;
                                          # 640x400 0.876 / 0.913 / 0.878 -> 0.876 / 0.905 / 0.887 and
                                          # 0.376 / 0.385 / 0.357 -> 0.437 / 0.443 / 0.419. 0.1: 0.775 /
                                          # 0.820 (320x240 101+102 / 105+106), 0.908 (640x400 103+104);
                                          # 0.25: 0.770 / 0.831, 0.884 (640x400 105+106). 0 = off
    contour_radius_px: int = 5            # a detection whose points lie mostly within this of a
                                          # nearer one's mask (farther by > 2 object_depth_extent_m) is
                                          # a ghost: silhouette tracks moving with the nearer mover but
                                          # sampling the depth behind it (about the LK window's half
                                          # side, 4 px, + 1). 0 = off. Sim seeds 101-106: 320x240 F1
                                          # 0.778 / 0.842 / 0.832 -> 0.778 / 0.842 / 0.835, 640x400
                                          # 0.876 / 0.905 / 0.887 -> 0.876 / 0.908 / 0.896 (precision
                                          # 0.943 -> 0.963, false alarms 12.9 -> 9.6 per min on 105+106)
    contour_max_frac: float = 0.5         # "mostly": this fraction of its points
    mask_min_px: int = 30                 # a mask smaller than this is not used to size the box
    mask_profile_frac: float = 0.25       # the box spans the mask's columns (rows) holding more than
                                          # this fraction of a typical column's (row's) pixels: thin
                                          # leaks (ground at the feet, stereo edges) do not widen it
    ground_rejection: bool = True         # do not grow into pixels that look like the ground plane,
                                          # and drop groups of points lying mostly on it
    ground_max_frac: float = 0.5          # a group with more than this fraction of its moving points
                                          # on ground-like pixels is not an object (false points on
                                          # ground texture/shadows; a mover rises above the ground;
                                          # 1 = off: F1 0.755 -> 0.735, P 0.939 -> 0.908)
                                          # (dropping every moving point on ground-like or ground-plane
                                          # pixels before the boxes are fitted, against paving seams merged
                                          # into a walker's box at 640x400: F1 0.782 -> 0.691 at 320x240,
                                          # where it eats the movers' own points; 0.817 -> 0.823 at 640;
                                          # only points ground by both tests: 0.782 / 0.834 / 0.776 ->
                                          # 0.773 / 0.831 / 0.775 at 320x240 (recall and delay worse on
                                          # all), 0.863 / 0.920 / 0.817 -> 0.882 / 0.907 / 0.831 at 640,
                                          # false alarms 6.4 -> 16.1 per min on 103+104)
                                          # (session 17: a group also dropped when its points lie mostly
                                          # on ground-plane pixels (either test): 320x240 101+102 / 105+106
                                          # F1 0.825 / 0.857 -> 0.816 / 0.861, false alarms 5.4 / 11.8 ->
                                          # 5.4 / 8.6 per min; it removed an 18-frame false object on the
                                          # ground at 3-4 m (car_approach s105, BT-DP disparities 0.6 px
                                          # short there), but took the legs of walkers and crossers)
    ground_plane: bool = True             # masks also stay off pixels near a plane fitted to the
                                          # disparity map (objects/ground.py; a group's rejection
                                          # above keeps the gradient test). Sim 101+102 / 201+202:
                                          # F1 0.755 -> 0.775 / 0.812 -> 0.829, false alarms 13.9 ->
                                          # 10.7 / 10.7 -> 8.6 per min, pixel F 0.267 -> 0.294 /
                                          # 0.271 -> 0.310 (with the feet put back and ground seeds
                                          # left out of the box)
    ground_height_m: float = 0.15         # pixels less than this above the plane are ground, m (a curb;
                                          # 0.08 / 0.25: F1 0.761 / 0.764 on 101+102)
    ground_disparity_sigma_px: float = 0.2  # dense disparity 1-sigma for that height's precision, px
                                          # (farther pixels, whose height is noise, are not judged:
                                          # judging all, a far car's bottom is eaten, F1 0.748)
    ground_grid_px: int = 4               # the plane is fitted to every this-many-th pixel, px
                                          # (8: F1 0.775, false alarms 11.8/min on 101+102)
    ground_min_disparity_px: float = 1.0  # samples need at least this disparity (far ones are noise), px
    ground_min_samples: int = 50          # fewer valid samples: no plane
    ground_ransac_iterations: int = 60    # 3-point planes tried
    ground_score_samples: int = 1200      # the planes tried are scored on at most this many of them
    ground_fit_tol_px: float = 0.4        # a sample within this of a plane supports it, px
    ground_min_inlier_frac: float = 0.15  # the plane must hold this fraction of the samples
    ground_min_height_m: float = 0.8      # the camera is this high above the ground at least, m
    ground_max_height_m: float = 2.5      # and at most, m
    ground_max_tilt_deg: float = 35.0     # largest angle between its normal and the image's down axis (head pitch and roll), deg
    ground_seed_sigmas: float = 1.5       # a moving point on ground pixels that the mask did not take
                                          # is left out of its object's box only where its height above
                                          # the ground is known to ground_height_m / this (1-sigma camera
                                          # height · ground_disparity_sigma_px / d, d its own disparity:
                                          # within 5.2 m at 320x240, 10.3 m at 640x400); farther, the
                                          # ground tests are noise and cut a far car's lower half off its
                                          # box. 0 = every seed judged. With join_adjacent_tracks, seeds
                                          # 101-106, 320x240: F1 0.780 / 0.828 / 0.798 -> 0.779 / 0.838 /
                                          # 0.807, false alarms 10.7 / 12.9 / 26.8 -> 8.6 / 10.7 / 22.5 per
                                          # min; 640x400: 0.873 / 0.911 / 0.862 -> 0.876 / 0.913 / 0.878.
                                          # 2.0: 0.772 (101+102; a person's box at 4.5 m widened by ground
                                          # points at his feet) and 0.810 (105+106)
    ground_group_near_only: bool = True   # a group's points count towards ground_max_frac only where
                                          # ground_seed_sigmas judges them too (within 5.2 m at 320x240,
                                          # 10.3 m at 640x400; see _on_ground). Session 33: a far car's
                                          # corners sit on its bottom rows, which the gradient test calls
                                          # ground (the matcher blurs the car's lower edge into the road,
                                          # over rows that are 0.3 m of car at 15 m), and its groups were
                                          # dropped (car_approach s105 at 320x240, 12-15 m: 3 of the 5
                                          # frames with a 3-point group). F1 / false alarms per min, off
                                          # -> on: 320x240 101+102 0.836 / 5.4 -> 0.837 / 5.4, 103+104
                                          # 0.887 / 6.4 -> 0.892 / 7.5, 105+106 0.874 / 3.2 -> 0.878 /
                                          # 2.1, 201+202 0.858 / 6.4 -> 0.859 / 7.5 (car_approach s103
                                          # 0.667 -> 0.717, s105 0.545 -> 0.600); 640x400 0.896 / 8.6 ->
                                          # 0.896 / 8.6, 0.935 / 2.1 -> 0.935 / 2.1, 0.921 / 4.3 -> 0.915
                                          # / 6.4, 0.936 / 1.1 -> 0.937 / 0.0; planar development clips
                                          # 311+312 0.901 -> 0.901; no static clip gained an event (street
                                          # sets, planar static walks 311-324)
    camera_height_m: float = 1.6          # camera above the ground (head-mounted), m
    ground_gradient_frac: float = 0.5     # ground-like if d(disparity)/dy >= frac * B / camera height
    ground_dy_px: int = 3                 # half-span (rows) of the vertical disparity gradient

    # --- tracking --------------------------------------------------------------------------------
    min_iou: float = 0.1                  # association gate on box IoU (predicted vs detected)
    max_log_depth_ratio: float = 0.35     # association gate: |ln(Z_det / Z_track)|
    gate_sigmas: float = 4.0              # association gate: Mahalanobis distance of the measured
                                          # centre from the predicted one (3-D, in sigmas; 6: F1
                                          # 0.735 -> 0.736 but static_walk false alarms 0 -> 15/min)
                                          # (session 13: a tentative track failing only this gate restarted
                                          # at the detection, keeping its id and hits -- on a crossing
                                          # person at 640x400 whose mask's median depth jumped 0.5-1.3 m
                                          # between frames, the 2-hit velocity missed every third frame for
                                          # 1.5 s: F1 0.877 / 0.903 -> 0.876 / 0.900 at 640x400 on 101+102 /
                                          # 105+106, that crossing 37 -> 44 hits but 12 more false positives
                                          # on cyclist_away s102; reporting a restarted track only once its
                                          # new velocity is known: 0.877, false alarms 13.9 -> 16.1 per min;
                                          # 320x240 101+102 unchanged)
    robust_gate_sigmas: float = 8.0       # ... but a detection inside the box and depth gates up to
                                          # this far is still the track's, as an outlier: its noise
                                          # inflated by distance / gate_sigmas (a Huber weight), no hit
                                          # (it keeps a young track alive, confirms nothing); 0 = off.
                                          # Session 14, F1 / nearest hit / false alarms per min, 640x400:
                                          # 101+102 0.877 / 0.815 / 13.9 -> 0.877 / 0.832 / 12.9, 103+104
                                          # 0.922 / 0.863 / 5.4 -> 0.923 / 0.863 / 5.4, 105+106 0.903 /
                                          # 0.824 / 11.8 -> 0.910 / 0.851 / 10.7 (approaching 0.97 -> 0.98);
                                          # 320x240: 0.786 / 0.675 / 9.6 -> 0.787 / 0.679 / 11.8, 0.847 /
                                          # 0.752 / 12.9 -> 0.843 / 0.749 / 12.9, 0.841 / 0.751 / 16.1 ->
                                          # 0.841 / 0.759 / 16.1; the crossings of 101+102 at 640x400 0.852 /
                                          # 0.763 -> 0.899 / 0.857, no new static-walk event. Outliers
                                          # counted as hits (16: as 8): 0.876 at 640x400 (101+102),
                                          # a static object walked towards reported for 12 frames on
                                          # cyclist_away s102 and a new static-walk event on s101
    min_hits: int = 3                     # detections needed before a track is reported (2: recall
                                          # 0.617 -> 0.655 but static_walk false alarms 0 -> 15, 45/min;
                                          # 2 for detections of >= 10 points only: F1 +0.001, FA +3/min;
                                          # tentative tracks surviving 1 / 2 misses: F1 0.755 ->
                                          # 0.751 / 0.758, FA 13.9 -> 15.0 / 16.1/min (session 15,
                                          # 1 miss: 0.794 / 0.846 -> 0.800 / 0.846 on 320x240
                                          # 101+102 / 105+106, FA 8.6 -> 15.0/min); re-measured
                                          # in session 6: 2 gives F1 0.782 -> 0.776, FA 10.7 -> 31/min;
                                          # detections of >= 2 / 3 points >= 5 sigmas confirmed at 2 / 1
                                          # hits: F1 0.788 / 0.791, FA 12.9 / 16.1/min, delay unchanged;
                                          # session 18, tentative tracks beyond 11 m surviving one
                                          # miss, for a far car's flickering detections: 0.841 / 0.860
                                          # -> 0.836 / 0.859 on 101+102 / 105+106, FA 7.5 -> 10.7/min;
                                          # session 21, a track confirmed at its 2nd hit when its and
                                          # the detection's scores are >= 0.9 / 0.95: F1 0.836 ->
                                          # 0.834 / 0.835 at 320x240 101+102, FA 6.4 -> 9.6 / 7.5/min,
                                          # delay unchanged: the points' evidence needs as many frames)
    max_missed: int = 4                   # frames a track survives unmatched (coasting), then dropped
    duplicate_overlap: float = 0.6        # a reported track whose box lies this much (fraction of the
                                          # smaller box) inside a better track's, at a compatible
                                          # depth, is the same object and is not reported
    join_adjacent_tracks: bool = True     # report adjacent tracks at one depth, moving together, as
                                          # one object (MultiObjectTracker.joined_adjacent): a far car
                                          # side-on, wider than the size prior, whose few points fell
                                          # into two boxes. Sim 320x240, seeds 101-106: F1 0.781 / 0.826 /
                                          # 0.775 -> 0.780 / 0.828 / 0.798, false alarms 10.7 / 15.0 / 32.1
                                          # -> 10.7 / 12.9 / 26.8 per min; 640x400 0.872 -> 0.873 (101+102),
                                          # 0.860 -> 0.862 (105+106)
    join_gap_m: float = 1.0               # largest gap between two such tracks' boxes, m at the nearer
                                          # depth (0.5: 0.790 on 105+106; 1.5: as 1.0)
    report_coast: int = 2                 # confirmed tracks are still reported this many missed frames
    box_smoothing: float = 0.5            # weight of the new box in the weighted average (1 = none;
                                          # 0.8: F1 0.735 -> 0.731, FA 15 -> 21/min)
    pos_sigma_px: float = 4.0             # 1-sigma image noise of a box centre, px
                                          # (6 / 8 at 640x400, the same angle or more: recall 0.825 ->
                                          # 0.842 / 0.844, false alarms 25.7 -> 28.9 / 32.1 per min)
                                          # (plus 5 / 10 % of the detection box's width / height, the
                                          # measured jitter of raw detection centres (MAD 5-10 %): F1
                                          # 0.782 / 0.834 / 0.776 -> 0.787 / 0.832 / 0.781 at 320x240 on
                                          # seeds 101-106 (10 %: 0.775 on 101+102), 640x400 0.863 / 0.920 /
                                          # 0.817 -> 0.872 / 0.919 / 0.825 with recall and nearest hit up
                                          # on all three but false alarms up 1.1-6.4 per min and a new
                                          # static-walk event; not kept. Skipping the Mahalanobis gate for
                                          # tracks younger than 3 hits: 0.776 / 0.865, false alarms +3 / +6)
                                          # (session 20, 8 at 640x400, re-measured: F1 0.900 / 0.929 /
                                          # 0.917 -> 0.897 / 0.934 / 0.910, nearest hit 0.841 / 0.869 /
                                          # 0.849 -> 0.832 / 0.878 / 0.844 on seeds 101-106, no static
                                          # event either way; not kept)
    disparity_sigma_px: float = 0.1       # 1-sigma error of an object's (median) disparity, px
                                          # (0.2: approaching 0.906 -> 0.860, static_walk FA 0 -> 30/min;
                                          # session 18, at least its points' sigma / sqrt(n): F1 0.841 ->
                                          # 0.840, approaching 0.956 -> 0.944 on 320x240 101+102)
    accel_sigma_mps2: float = 2.0         # process noise: white acceleration, m/s²
    range_accel_sigma_mps2: float = 1.0   # process noise of the range filter (the range rate's own
                                          # white acceleration), m/s². 2 (as the 3-D filter): approaching
                                          # accuracy 0.949 / 0.956 / 0.922 (seeds 101-106, 320x240) and
                                          # 0.965 / 0.955 / 0.973 (640x400); 1: 0.954 / 0.964 / 0.942 and
                                          # 0.967 / 0.968 / 0.977 (the slow walkers ahead, 0.1 m/s closing,
                                          # cross the 0.3 m/s threshold less often; the cars unchanged; the
                                          # detections identical). In a 1-D model of this filter a sudden
                                          # 0 -> 3 (1) m/s approach is flagged after 0.2 s (0.33 s) instead
                                          # of 0.13 s (0.2 s)
    init_speed_sigma_mps: float = 3.0     # prior 1-sigma of a new track's velocity, m/s
                                          # (0.5 m/s for the vertical component, movers being ground-bound:
                                          # F1 0.782 -> 0.776 at 320x240, 0.863 -> 0.877 at 640x400, but the
                                          # median delay 0.47 -> 0.53 / 0.30 -> 0.37 s)
    velocity_from_expansion: bool = True  # the range rate measured from the image expansion also
                                          # updates the 3-D filter's velocity (its line-of-sight part;
                                          # ``MultiObjectTracker._measure_range_rate``), not only the
                                          # range filter's
    min_velocity_hits: int = 3            # measurements before a velocity is reported
    static_speed_mps: float = 0.4         # not reported while its ground speed is below this:
                                          # speed + static_sigmas * sigma_speed < static_speed_mps
    # (not reporting a track whose ground velocity along the fitted ground plane's normal exceeds
    # 2 m/s by 1 sigma -- street movers are ground-bound, and most static-walk false alarms had
    # 2.7-5.5 m/s vertical speeds, tracks sliding along posts: F1 0.786 / 0.841 -> 0.784 / 0.834 on
    # seeds 101+102 / 105+106; with a looser forward-backward check for tracks flagged moving
    # (motion params) 0.808 / 0.845 / 0.840 on 101-106 at 320x240, but 19.3 false alarms per min on
    # 103+104, a new static-walk event on 104, and 0.877 -> 0.872 at 640x400 on 101+102: not kept)
    static_sigmas: float = 0.0            # margin of that test in sigmas (0 = the point estimate;
                                          # > 0 reports uncertain slow objects too; -0.5 / -1, i.e.
                                          # only significantly moving: recall 0.61 -> 0.59 / 0.55)

    # --- approaching / ranking -------------------------------------------------------------------
    approach_speed_mps: float = 0.3       # closing speed above which an object is "approaching"
                                          # (the range-rate point estimate; requiring it 0.5 / 1 sigma
                                          # below: approaching 0.952 -> 0.966 / 0.952 on 101+102 but
                                          # 0.998 -> 0.993 / 0.968 on unseen 201+202; re-measured with
                                          # today's filter, 1 / 2 sigmas on seeds 101-106 at 320x240:
                                          # 0.949 / 0.956 / 0.922 -> 0.954 / 0.967 / 0.920 and 0.892 /
                                          # 0.924 / 0.869, up on slow walkers ahead but down on the
                                          # approaching car, 1.0 -> 0.84-0.91, and the crossings: a
                                          # hazard's flag comes later)

    # --- range rate from image expansion (looming) -----------------------------------------------
    expansion_frames: int = 5             # the object's points are compared with their positions up
                                          # to this many frames back (the motion window's span);
                                          # 0 = range rate from the measured ranges only (approaching
                                          # 0.952 -> 0.906 on sim 101+102, 0.998 -> 0.956 on 201+202)
    expansion_min_pair_px: float = 6.0    # point pairs closer than this then are not used (their
                                          # distance ratio is dominated by the tracking noise), px
    expansion_track_sigma_px: float = 0.5  # 1-sigma tracking noise of one point position, px (the
                                          # least spread of a pair's distance ratio)
    expansion_max_points: int = 40        # at most this many of an object's points (evenly spaced)
                                          # form the pairs (cost ∝ points²; 40 = 780 pairs)

    def __post_init__(self) -> None:
        checks = (
            (self.min_points >= 1, "min_points must be >= 1"),
            (self.max_objects >= 1, "max_objects must be >= 1"),
            (self.min_hits >= 1, "min_hits must be >= 1"),
            (self.ground_grid_px >= 1, "ground_grid_px must be >= 1"),
            (self.ground_score_samples >= 1, "ground_score_samples must be >= 1"),
            (self.ground_ransac_iterations >= 1, "ground_ransac_iterations must be >= 1"),
            (self.ground_height_m > 0, "ground_height_m must be > 0"),
            (self.ground_fit_tol_px > 0, "ground_fit_tol_px must be > 0"),
            (0 < self.ground_min_height_m < self.ground_max_height_m,
             "ground_min_height_m and ground_max_height_m need 0 < min < max"),
            (0 <= self.ground_max_tilt_deg < 90, "ground_max_tilt_deg must be in [0, 90)"),
            (self.pair_min_residual_sigma >= 0, "pair_min_residual_sigma must be >= 0 (0 = off)"),
            (self.join_gap_m >= 0, "join_gap_m must be >= 0"),
            (self.size_disparity_sigmas >= 0, "size_disparity_sigmas must be >= 0 (0 = at the mode depth)"),
            (self.ground_seed_sigmas >= 0, "ground_seed_sigmas must be >= 0 (0 = off)"),
            (self.mask_step_disparity_px >= 0, "mask_step_disparity_px must be >= 0 (0 = off)"),
            (self.contour_radius_px >= 0, "contour_radius_px must be >= 0 (0 = off)"),
            (self.gate_sigmas > 0, "gate_sigmas must be > 0"),
            (self.robust_gate_sigmas == 0 or self.robust_gate_sigmas >= self.gate_sigmas,
             "robust_gate_sigmas must be 0 (off) or >= gate_sigmas"),
            (0 < self.contour_max_frac <= 1, "contour_max_frac must be in (0, 1]"),
        )
        require("ObjectParams", checks)
