"""Parameters of the sparse motion stage (KLT tracks, MLESAC background model, temporal evidence).

Every field has a default and a comment with its unit and meaning. Field types are only
bool/int/float/str/tuple so the class maps one-to-one onto a TOML table ``[motion]``.
Defaults are physical or statistical choices (pixel noise of a tracker, a stereo matcher's
sub-pixel accuracy, a 0.95 success probability), not values fitted to one scene.
"""

from __future__ import annotations

from dataclasses import dataclass

MODELS = ("stereo6dof", "homography")
EDGE_MODES = ("skip", "contour")


@dataclass(frozen=True)
class MotionParams:
    # ---------------------------------------------------------------- background model
    model: str = "stereo6dof"          # "stereo6dof" (R, t from stereo depth) or "homography" (paper)
    analysis_fps: float = 15.0         # frames/s the pipeline analyses at most: every count of frames here (window,
                                       # evidence, replenishment, the objects' confirmation) was tuned at 15 fps, so a
                                       # faster source is thinned to this rate (casnav.pipeline.rate; 0 = every frame).
                                       # 30 fps clips, 320x240 101+102, frame by frame: F1 0.700, nearest hit 0.597, 25.7
                                       # false alarms/min; thinned to 15 fps: 0.818 / 0.704 / 9.6 (10 / 20 / 25 fps frame by
                                       # frame: F1 0.772 / 0.792 / 0.723; 20 / 25 fps thinned to 15: 0.830 / 0.814). Not kept:
                                       # KLT chained through each skipped frame (twice the LK work), 30 fps 101+102, F1 /
                                       # nearest hit / false alarms per min: 320x240 0.818 / 0.704 / 9.6 -> 0.820 / 0.735 /
                                       # 13.9, 640x400 0.886 / 0.834 / 12.9 -> 0.891 / 0.837 / 10.7, delays unchanged
    window_frames: int = 10            # frames in the sliding trajectory window (model fitted first→last)
                                       # (until session 14: 6 for all points; see near_window_frames)
                                       # (e2e sim 101+102: 4 -> recall 0.61→0.43; 8 / 10 -> false alarms 15→34 / 45 per min;
                                       # session 14, 8 again after the pose-chain fix, 320x240 101-106: F1 0.786 / 0.847 /
                                       # 0.841 -> 0.794 / 0.848 / 0.816, static-walk false-alarm events 1 -> 4; 7: 0.789 on 101+102)
                                       # (session 26, for the far points only (near_window_frames 6 as now), F1 / nearest hit /
                                       # false alarms per min: 14 / 18 at 320x240 101+102 0.836 / 0.728 / 6.4 -> 0.835 / 0.727 /
                                       # 6.4 and 0.839 / 0.741 / 7.5, 201+202 0.852 / 0.724 / 3.2 -> 0.861 / 0.740 / 3.2 and
                                       # 0.862 / 0.738 / 3.2 (the approaching car found sooner: first warned 3.92 s before
                                       # contact instead of 3.51); but 14 at 640x400 101+102 0.900 / 0.841 -> 0.892 / 0.829,
                                       # more false objects on both cyclist_away clips, 201+202 unchanged: not kept)
    near_window_frames: int = 6        # ... but a point whose disparity is not below far_disparity_px is judged from one of
                                       # its last this many frames only (0, or window_frames or more: the whole window for all)
                                       # (5 / 7: F1 0.794 / 0.866 / 0.846 -> 0.749 / 0.857 / 0.835 and 0.787 / 0.853 / 0.845 on
                                       # 320x240 101-106, 7 with 3 more static-walk events; a window of 12: 0.786 / 0.870 / 0.843;
                                       # far_disparity_px 1.5: 0.782 / 0.863 / 0.839)
    far_disparity_px: float = 1.1      # "far": disparity below this, px -- where one point's depth is uncertain by more than
                                       # ~14 % (σ_d 0.15 px), 15 m on the 320x240 sim rig, 30 m at 640x400. Session 14, against 6
                                       # frames for all (F1 / nearest hit / false alarms per min): 320x240 101+102 0.787 / 0.679 /
                                       # 11.8 -> 0.794 / 0.677 / 8.6, 103+104 0.843 / 0.749 / 12.9 -> 0.866 / 0.797 / 11.8, 105+106
                                       # 0.841 / 0.759 / 16.1 -> 0.846 / 0.763 / 19.3 (the approaching cars gain most: 0.487 ->
                                       # 0.667 on s101); 640x400 101+102 0.877 / 0.832 / 12.9 -> 0.888 / 0.842 / 10.7, 103+104
                                       # 0.923 / 0.863 / 5.4 -> 0.926 / 0.866 / 4.3, 105+106 0.910 / 0.851 / 10.7 -> 0.906 / 0.851 /
                                       # 12.9; no new static-walk event; cost x1.04 / x1.05 of the stage (411 / 500 tracks,
                                       # interleaved in one process; x1.07 / x1.13 with a refit for every column). Far = beyond
                                       # 10 m (metric): 0.798 / 0.839 on 320x240 101+102 / 105+106; beyond 15 m at 640x400 (2.2
                                       # px): 0.891 on 105+106 with 20.4 false alarms per min; a window of 8: 0.796 / 0.837

    # ---------------------------------------------------------------- KLT tracks
    max_tracks: int = 500              # upper bound on simultaneously tracked points
    corner_quality: float = 0.01       # Shi–Tomasi quality level (fraction of the best corner score)
                                       # (session 18, 0.003, for more corners on a dark far car: F1
                                       # 0.841 / 0.860 -> 0.784 / 0.784 at 320x240 on 101+102 / 105+106,
                                       # false alarms 7.5 / 9.6 -> 25.7 / 28.9 per min: weak corners
                                       # slip and are flagged; session 32, with the slip and periodic-
                                       # texture checks, against the far car's 1-5 tracks beyond 14 m:
                                       # 0.005 / 0.003 gave 0.837 / 0.860 on 101+102, 0.891 / 0.883 on
                                       # 103+104, 0.856 / 0.848 on 105+106, 0.849 / 0.856 on 201+202
                                       # (0.836 / 0.887 / 0.874 / 0.858 at 0.01), false-alarm objects
                                       # 20 -> 36 / 29, static-walk events 0 -> 2 / 1)
    corner_min_distance_px: float = 7.0  # minimum spacing of corners, and radius of "already tracked"
                                         # (5: recall 0.61→0.67 but false alarms 15→31/min; session 26,
                                         # 5 again at 320x240, F1 / nearest hit / false alarms per min /
                                         # median delay: 101+102 0.836 / 0.728 / 6.4 / 0.47 s -> 0.838 /
                                         # 0.735 / 15.0 / 0.57 s, 201+202 0.852 / 0.724 / 3.2 / 0.40 s ->
                                         # 0.861 / 0.773 / 11.8 / 0.33 s: recall 0.742 / 0.750 -> 0.773 /
                                         # 0.799, but false alarms on the movers' scenes (none on the
                                         # static ones); 640x400 101+102 0.900 / 0.841 / 10.7 / 0.30 s ->
                                         # 0.915 / 0.858 / 9.6 / 0.30 s with a false-alarm event on a
                                         # static walk, 201+202 0.931 / 0.864 / 3.2 / 0.27 s -> 0.923 /
                                         # 0.858 / 7.5 / 0.27 s; not kept)
    corner_block_px: int = 5           # Shi–Tomasi structure-tensor window, px
    lk_window_px: int = 9              # Lucas–Kanade window side, px (7: e2e F1 0.782 -> 0.708, false alarms 10.7 -> 16.1 per min;
                                       # 15 at 640x400: F1 0.850 -> 0.805; session 16, 7 / 11 px for the tracks flagged moving
                                       # only, at 320x240: 0.825 / 0.857 -> 0.818 / 0.841 and 0.796 / 0.848 on 101+102 / 105+106)
    lk_levels: int = 3                 # pyramid levels above the base image (starting instead where the camera's last
                                       # motion puts a static point, over 1 / 2 levels, failures retried over all:
                                       # e2e F1 0.782 -> 0.744-0.770, false alarms 10.7 -> 12.9-20.4 per min;
                                       # 2 levels, ~20 % less LK time: F1 0.782 / 0.834 / 0.776 -> 0.762 / 0.821 / 0.782
                                       # on seeds 101+102 / 103+104 / 105+106, recall lower on all three; session 17, the
                                       # backward pass of the round trip started at the point's old position over 1 / 0
                                       # levels: 0.64 / 0.30 ms instead of 1.2 ms at 500 points, but F1 0.825 -> 0.814 /
                                       # 0.800 and false alarms 5.4 -> 12.9 / 15.0 per min at 320x240 101+102: a check that
                                       # starts at the answer passes tracks an independent one fails)
    lk_max_iterations: int = 10        # LK iterations per level
    lk_epsilon_px: float = 0.01        # LK convergence threshold, px
                                       # (0.03 / 0.05: 13 / 19 % less LK time, points within 0.002 / 0.004 px (median);
                                       # 0.03: F1 0.786 / 0.847 / 0.841 -> 0.792 / 0.844 / 0.849 at 320x240 on 101-106,
                                       # but 0.922 / 0.903 -> 0.911 / 0.890 on 103-106 at 640x400; 0.05: 0.829 on 103+104)
    fb_max_error_px: float = 0.5       # forward–backward check: max round-trip error, px (session 16, with the relaxed limit
                                       # below for moving tracks, 0.4 / 0.35 at 320x240: 0.825 / 0.857 -> 0.790 / 0.832 and
                                       # 0.781 / 0.844 on 101+102 / 105+106)
                                       # (0.7 / 1.0: e2e recall 0.632 -> 0.655 / 0.662 but false alarms 13.9 -> 20.4 / 21.4 per min;
                                       # 1.0 / 0.7 only for tracks flagged moving, so that a walking person's corners live
                                       # longer: F1 0.786 / 0.841 -> 0.802 / 0.845 and 0.795 / 0.822 on 101+102 / 105+106,
                                       # the crossings' hits 32 + 42 -> 46 + 47 (1.0), but 4 / 1 new false-alarm events on the
                                       # static walks of 101 and 102: a static point falsely flagged also lives longer)
    fb_moving_max_error_px: float = 1.0  # ... for a track flagged moving (moving_prob >= fb_moving_prob), on rigs where the
                                       # LK window spans at least fb_moving_min_window_mrad: there a small mover carries a
                                       # few corners whose windows straddle its contour, and the round trip of LK on a
                                       # non-rigid, partly occluding target errs by more than 0.5 px (crossing s101 at
                                       # 320x240: every one of the 17 tracks the person lost in frames 3-30 failed the
                                       # check, median 1.0 px, so 1-2 flagged points lived at a time and no object formed
                                       # for 1.6 s). Session 16, F1 / false alarms per min at 320x240 (with slide_sigmas 3):
                                       # 0.794 / 8.6 -> 0.825 / 5.4 (101+102), 0.866 / 11.8 -> 0.870 / 10.7 (103+104),
                                       # 0.846 / 19.3 -> 0.857 / 11.8 (105+106), no new static-scene event; crossing s101
                                       # 0.711 -> 0.816. Variants (slide test against the default sigma_disparity_px):
                                       # limit 0.8 / 1.2: 0.807 / 0.815 and 0.846 / 0.855 (101+102, 105+106); 1.5: two
                                       # static-walk events
    fb_moving_prob: float = 0.9        # moving_prob from which a track gets that limit (0.7: 0.822 / 0.853; 0.5 without the
                                       # slide test: a static-walk event on s102)
    # The relaxed limit only where the LK window spans at least this angle (lk_window_px / f_px, mrad; 0 = every rig):
    # 9 px span 41 mrad on the 320x240 sim rig, 20 mrad at 640x400, where a person carries four times the corners and
    # the limit (1.0 / 0.7 px, with the slide test) cost F1: 0.889 -> 0.889 / 0.888 (101+102), 0.926 -> 0.917 (103+104),
    # 0.908 -> 0.893 / 0.903 (105+106), tracks on the far side of a car or a walker kept alive as movers
    # (the person's lost tracks there failed by 2.4 px, median: beyond any limit that keeps the check meaningful).
    # Instead of this gate, the relaxed limit on every rig but only for flagged tracks with fewer than 4 flagged
    # neighbours within 0.5 m (a mover carried by few tracks): 640x400 0.890 / 0.906 on 101+102 / 105+106 (0.889 /
    # 0.908 without any), 320x240 0.817 / 0.852 (0.825 / 0.857 with the gate)
    fb_moving_min_window_mrad: float = 30.0
    slide_sigmas: float = 3.0          # a track that passed only by the relaxed limit and whose disparity now differs from
                                       # its last by more than this many sigmas (or is unknown) slid across a depth edge
                                       # onto the scene behind: it is dropped (0 = never; without it, a mover's slid tracks
                                       # made false objects behind it: with the relaxed limit at 640x400, F1 0.881 / 0.894
                                       # without the test against 0.889 / 0.893 with it (101+102, 105+106); at 320x240
                                       # 2 / 5 sigmas did as 3: 0.824 / 0.823, 0.857 / 0.857; the test on every track flagged
                                       # moving, relaxed or not: 0.746 / 0.827 at 320x240, 0.887 / 0.901 at 640x400 against
                                       # 0.889 / 0.908 -- a mover's own disparity jumps often)
    # (session 30, every track forgetting its past when its disparity changed between frames by
    # more than a range rate of 20 m/s allows, by 4 sigmas -- a facade corner born inside a pole's
    # fattened outline with the pole's 8.0 px, true 0.66 px, judged at 25 sigmas: F1 / false alarms
    # (counts) at 320x240 0.835 / 5 -> 0.835 / 6 (101+102), 0.872 / 5 -> 0.858 / 7 (105+106, both
    # two-object clips worse), the planar static walk of seed 320 11 -> 10 frames with an object;
    # stopped there, not kept)
    # Periodic texture (brick courses, paving, railings): pyramidal LK from the point's own position
    # can lock onto the next period, where the window fits as well, and the forward-backward
    # round trip then comes back along the same wrong path (static walk of seed 202 at 320x240:
    # facade bricks tracked 5-11 px off their true motion, judged moving at 6-9 sigmas even with
    # the GT depth, a false object for 3 frames). Each frame, a homography fitted to the forward
    # tracks (trimmed least squares, ambiguity_inlier_px) predicts where the background puts each
    # point; a track that landed more than ambiguity_min_px from that prediction is tracked again
    # at the base level only, starting at the prediction. When that search ends more than
    # ambiguity_min_px away from the first and its window fits at least as well (mean absolute
    # difference at most ambiguity_difference_ratio times the first's), the track has two equally
    # good matches and is dropped. A mover's second search mostly lands on a worse fit (crossing
    # s101: 17 % of its mover candidates fit as well; static ones about half), so its tracks are
    # kept. Session 31, F1 / false-alarm objects, session 30's code -> with the check, street sim
    # 320x240: 101+102 0.831 / 6 -> 0.836 / 5, 103+104 0.883 / 6 -> 0.887 / 6, 105+106 0.869 / 5 ->
    # 0.874 / 3, 201+202 0.847 / 6 -> 0.858 / 6 (its static-walk event gone: every static clip
    # silent); 640x400 0.898 / 10 -> 0.896 / 8, 0.932 / 3 -> 0.935 / 2, 0.909 / 9 -> 0.921 / 4,
    # 0.937 / 0 -> 0.936 / 1; planar renderer 311+312 0.898 / 7 -> 0.901 / 8, its static walks
    # 311-324 unchanged, 301+302 0.908 / 9 -> 0.914 / 8 (320x240) and 0.897 / 15 -> 0.894 / 17
    # (640x400). Prototypes (OpenCV's RANSAC homography, 1.3-2.0 ms a frame): dropping every such
    # track whatever its fit lost movers (640x400 F1 0.898 -> 0.883, 0.932 -> 0.897); taking the
    # better-fitting match instead of dropping, 47 false alarms over the 8 street sets against 45
    # (39 dropping).
    ambiguity_check: bool = True
    ambiguity_inlier_px: float = 1.0   # the background homography's inlier distance, px (a trimmed least-squares fit,
                                       # homography.fit_homography_trimmed: OpenCV's RANSAC took 1.3-2.0 ms a frame)
    ambiguity_fit_points: int = 64     # ... fitted to at most this many of the tracks, evenly spread over their list
    ambiguity_min_px: float = 1.0      # deviation from the prediction that triggers the second search, and the
                                       # distance between the two answers that makes them two matches, px
    ambiguity_difference_ratio: float = 1.0  # the second match is as good when its window difference is at most
                                       # this times the first's
    # (a second opinion on each new track's first step, against periodic texture: LK again over 1 level from where
    # the established tracks' median motion puts it, taking that match (or dropping the track) when it lands
    # >= fb_max_error_px away with a smaller patch difference. It removed the static-walk false alarm of seed 102
    # at 640x400 (four new corners on a facade's windows locked onto the next window, ~27 px off, both ways),
    # touched no mover's track, but e2e F1 take / drop: 640x400 0.863 -> 0.873 / 0.866 (101+102), 0.920 -> 0.911,
    # 0.817 -> 0.818; 320x240 0.782 -> 0.775 / 0.772, 0.834 -> 0.836 / 0.828, 0.776 -> 0.757; and against the
    # sim's ground truth the taken match was the better one in 62-81 % of cases only: not kept)
    # Exposure: a camera's auto-exposure changes the brightness of a whole frame, and LK (which
    # matches raw intensities) then pulls each track towards where the intensities agree. Sim
    # clips with the gain swinging +-10 % over 2 s (SimParams.exposure_wave_amp), seeds 101-104,
    # 320x240, static walk and stand plus crossing and walker ahead: 5 false-alarm events on the
    # static stands and F1 0.824, 14.1 false alarms/min; with the compensation below, none, 0.861,
    # 7.5 (without the swing 0.873, 4.7 either way; the same detections as without the compensation
    # on the sim suite, 320x240 101+102 and 105+106, 640x400 101+102). ~85 us per frame at 320x240.
    exposure_compensation: bool = True  # the current frame is scaled by the measured gain before LK, when it changed
    exposure_patch_px: int = 25        # the gain is the median ratio of the means of patches this wide around the tracks,
                                       # previous frame against this one (where LK put them first; 7 px patches took a
                                       # third of the change for LK's own pull: the gain came out 0.3-0.6 % short)
    exposure_min_change: float = 0.005  # a gain off 1 by less than this is left alone (estimates err by ~0.1 %)
    exposure_min_points: int = 20      # fewer usable patches: no estimate
    exposure_dark_dn: float = 10.0     # patches whose mean is at or below this in either frame are not used (noise floor)
    exposure_bright_dn: float = 245.0  # ... or at or above this (saturation clips the gain)
    # Whether the camera can see (casnav.motion.view): a covered lens, darkness, glare or a blank
    # wall still gives frames, but no track survives to be judged, and silence would then read as
    # "clear". Points judged against the background model per frame, sim suite 320x240 seeds
    # 101-104 and 201-202 from the third frame on: at least 128 (p5 138-260 per clip; 640x400,
    # seeds 101 and 201: at least 281); with the lens covered (uniform dark, grey or white with
    # the sensor's noise): 0; behind a Gaussian blur of 12 px (a fogged lens): 31-45; at 160x120
    # 50-98.
    view_min_points: int = 40          # a frame with fewer points judged than this is one where the camera sees nothing
    view_blocked_after_s: float = 0.5  # such frames for this long -> the "view_blocked" status
    view_clear_after_s: float = 0.2    # seeing frames for this long after it -> "view_clear" (about when the first
                                       # object can be confirmed again, 4 frames after the lens is free)
    view_reminder_s: float = 5.0       # while blocked, "view_blocked" again every this many s (0 = once)
    border_px: float = 3.0             # tracks closer than this to the image edge are dropped
                                       # (5, the LK window's half side + 1, against the static-walk false alarms at the
                                       # image edges: F1 0.841 -> 0.834 on 320x240 105+106, a new static-walk event at 640x400 s104)
    slip_sigmas: float = 5.0           # a track whose last step is this many sigmas off the camera motion's prediction is
                                       # tested for a slip onto a repeat of periodic texture (casnav.motion.slips); 0 = off.
                                       # Against off (e2e F1 / nearest hit / false alarms per min): 640x400 101+102 0.888 /
                                       # 0.842 / 10.7 -> 0.889 / 0.839 / 10.7 (the static-walk event of 102 gone, one more
                                       # false-alarm run on cyclist_away 102), 103+104 unchanged, 105+106 0.906 / 0.851 ->
                                       # 0.908 / 0.854; 320x240 101+102 and 105+106 unchanged
    slip_match_ratio: float = 0.8      # ... a slip when the static prediction's patch difference is at most this fraction of
                                       # LK's own match (1.0: the same figures; 4 of 5 tracks reset on cyclist_away 102 at
                                       # 640x400 were on the cyclist, 0.8 keeps those)
    slip_min_sep_px: float = 2.0       # ... and LK restarted at that prediction ends at least this far from its own match, px
    replenish_below: float = 0.75      # re-detect when fewer than this fraction of the tracks after the last detection remain
                                       # (0.9: e2e F1 0.755 -> 0.726, false alarms 13.9 -> 30 per min)
    replenish_every_frames: int = 5    # ... and at least every this many frames (3: F1 0.727, false alarms 24.6 per min)
                                       # (in between, new corners within 10 px of each track just lost, since a mover loses
                                       # its tracks far faster, ~19 % per frame for a crossing person, all to the
                                       # forward-backward check: F1 0.782 -> 0.798 on seeds 101+102 but 0.834 -> 0.837 on
                                       # 103+104, the crossings better and the far car worse on all four; within the
                                       # spread between seed pairs, not kept; session 13, only around lost tracks that were
                                       # flagged moving, 2 corners each: F1 0.786 / 0.841 -> 0.793 / 0.837 on 101+102 /
                                       # 105+106 with the lost tracks counting as moving neighbours for
                                       # neighbour_prior_moving, 0.788 / 0.831 without; the crossings better, false alarms
                                       # 9.6 / 16.1 -> 19.3 / 22.5 and 15.0 / 24.6 per min; session 21, re-measured, 3 / 2 / 1
                                       # at 320x240 101+102: F1 0.836 -> 0.831 / 0.834 / 0.826, nearest hit 0.728 -> 0.727 /
                                       # 0.750 / 0.728, false alarms 6.4 -> 8.6 / 10.7 / 12.9 per min; 2 at 640x400: F1 0.900 ->
                                       # 0.900, nearest hit 0.841 -> 0.847, false alarms 10.7 -> 12.9, the crossings found
                                       # sooner and the cyclists' scenes with more false objects; corners also every frame where
                                       # no track lies within 15 / 25 px at 320x240, 25 / 40 px at 640x400, for what comes into
                                       # view: F1 0.826 / 0.832 and 0.886 / 0.901; not kept)
    focus_prob: float = 0.5            # tracks with moving_prob above this are focus points: corners are added densely around them
    focus_radius_px: float = 20.0      # radius around a focus point where denser corners are detected, px
    focus_min_distance_px: float = 3.0  # corner spacing (and "already tracked" radius) there, px
    focus_max_new: int = 0             # at most this many focus corners started per frame (may exceed max_tracks); 0 = off
                                       # (e2e sim 101+102, 30 / 60 with focus_prob 0.3: recall 0.662 -> 0.735 / 0.726,
                                       # movers carry 3-5x the tracks, but false alarms 10.7 -> 41.8 / 58.9 per min, F1
                                       # 0.782 -> 0.734 / 0.700: dense corners also grow around static points briefly
                                       # judged moving, and a mover's contour tracks with the background's depth make
                                       # a second object behind it; kept to pixels at the focus point's disparity over
                                       # the whole LK window: recall 0.683, 24.6 per min, F1 0.739. Session 13, with the
                                       # ghost filter of the objects stage: 30 per frame around points above 0.5: F1 0.778 /
                                       # 0.835 -> 0.785 / 0.829 on 101+102 / 105+106, false alarms 9.6 -> 32.1 per min and 6
                                       # events on the static walk of 102; 30 per frame inside the masks of this frame's
                                       # detections (eroded by 2 px) instead: 0.784 / 0.829, 16.1 / 16.1 per min, and with
                                       # neighbour_prior_moving 0.781 against 0.786 without it on 101+102; session 18, 8 per
                                       # frame around points above 0.9: 0.841 / 0.860 -> 0.757 / 0.824 on 101+102 / 105+106,
                                       # false alarms 7.5 / 9.6 -> 36.4 / 28.9 per min)

    # ---------------------------------------------------------------- depth sampling
    min_confidence: float = 0.0        # DepthMap.confidence below this = no depth
                                       # (0.01 / 0.2, i.e. no depth on filled or weakly supported pixels: e2e F1 0.782 ->
                                       # 0.759 / 0.774, false alarms 10.7 -> 15.0 / 16.1 per min)
                                       # (session 15, for the reference frame only: a track judged from its oldest frame with
                                       # confidence >= 0.3: F1 0.794 / 0.846 -> 0.775 / 0.839 on 320x240 101+102 / 105+106)
    max_disparity_spread_px: float = 1.0  # 2×2 neighbourhood disparity range above this = depth edge, invalid
    sigma_disparity_px: float = 0.35   # disparity 1-sigma used where the DepthMap gives no sigma, px
    min_disparity_px: float = 0.25     # disparities below this are treated as unknown (too far), px
    edge_radius_px: int = 4            # a point whose (2r+1)² neighbourhood spans a depth edge is judged as an edge point
                                       # (at 640x400, 8 / 3 / 2: F1 0.850 -> 0.277 / 0.844 / 0.863; with the disparity
                                       # thresholds below doubled as well: 0.735; both at 0.7 px: 0.639. 2 px on four
                                       # seed-pair/size sets: 0.782 -> 0.797 and 0.834 -> 0.836 at 320x240 (seeds 101+102,
                                       # 103+104), 0.850 -> 0.863 and 0.872 -> 0.868 at 640x400, where R <= 10 m fell
                                       # 0.846 -> 0.761 on 103+104: not kept; 3 px at 320x240: 0.783)
    edge_disparity_px: float = 1.0     # disparity range in that neighbourhood that makes a depth edge, px
    edge_invalid: bool = True          # invalid disparity in the neighbourhood (sky, holes) also counts as an edge
    # (a point on a depth edge taking the near side's depth for the objects, as the moving side of an
    # occluding contour usually is: e2e F1 0.782 -> 0.753, false alarms 10.7 -> 19.3 per min)
    edge_points: str = "contour"       # edge points: "contour" (judged across the occluding contour only) or "skip"
    # ("skip" at 640x400: F1 0.850 -> 0.784; edge points judged by their own depth only where most of
    # the LK window lies on the far side, >= 0.7 / 0.5 of it: 0.786 / 0.780 at 320x240, 0.839 / 0.815
    # at 640x400)
    contour_disparity: bool = False    # contour points also judged by the near side's disparity (False: image residual across the contour only)
    # An edge point is static when either the contour judgement or its own depth explains it (a
    # background point beside a thin near post moves with the background, yet the contour judgement
    # takes the post's depth). Off by default at 320x240 (on at 640x400, next parameter): there it
    # makes the stage quieter but slower.
    # e2e F1 / false alarms per min / median delay, seeds 101+102, 103+104, 105+106 (dev), 201+202:
    # 640x400: 0.850 -> 0.863 / 25.7 -> 18.2, 0.872 -> 0.920 / 24.6 -> 6.4, 0.815 -> 0.817 / 30.0 ->
    # 21.4, 0.895 -> 0.898 / 10.7 -> 8.6, delay unchanged (0.27-0.30 s), static-scene false alarm
    # events 6 -> 1 (dev) but 0 -> 1 (201+202); 320x240: 0.782 -> 0.762, 0.834 -> 0.834, 0.776 ->
    # 0.794, 0.828 -> 0.814, precision up on all (e.g. 0.859 -> 0.936), recall down on all, median
    # delay 0.40-0.47 -> 0.53 s on the dev pairs, the approaching car's hits fewer on 4 of 6 clips, a
    # walker's silhouette points (sampled on the far side) looking static; static-scene events 3 -> 0
    # (session 19, on top of left_edge_own_depth and left_edge_current_depth: 320x240 0.836 / 0.886
    # / 0.883 / 0.858 -> 0.815 / 0.880 / 0.862 / 0.858 on 101-108, median delay 0.40-0.47 -> 0.40-0.50 s)
    edge_either_side: bool = False
    # ... and, whatever edge_either_side says, on rigs where the LK window spans less than this angle
    # (lk_window_px / f_px, mrad; 0 = never): 9 px span 41 mrad on the 320x240 sim rig (f 220 px),
    # where the option costs recall and delay (above), and 20 mrad at the OAK-D's 640x400 (f ~440 px),
    # where it made every one of the four seed pairs measured better (F1, precision, nearest hit,
    # false alarms; figures above) -- there a KLT window straddling a contour covers half the angle
    # of the scene, so fewer of a mover's own points are judged by the background behind it (the
    # 640x400 figures in the other comments of this file were measured without it)
    either_side_max_window_mrad: float = 30.0
    # An edge point that was on a depth edge at its reference frame but is on none now is also
    # judged by its own depth, on every rig (where either_side_judgement is off, only those points):
    # a T-junction of an occluding contour stays on the contour as the camera moves, so a point that
    # left it is a surface point beside an edge -- a tree trunk's bark beside a nearer bollard -- and
    # the near side's depth mispredicts its flow. 320x240 (either side off), F1 / false alarms per
    # min, seeds 101+102, 103+104, 105+106, 107+108: 0.841 -> 0.842 / 7.5 -> 6.4, 0.880 -> 0.880 /
    # 9.6 -> 9.6, 0.860 -> 0.877 / 9.6 -> 5.4, 0.850 -> 0.843 / 19.3 -> 20.4 (a far car's box at
    # half its width on two_objects 108); static-scene events 3 -> 1 (static walks of 105 and 107
    # gone, 7 and 1 frames; the static stand of 107 stays). No effect where either_side_judgement is on.
    left_edge_own_depth: bool = True
    # ... and by its current depth alone (casnav.motion.edge_points): its reference disparity lay on
    # the edge, where the matcher's aggregation window fattens the near surface (at a bin beside a
    # nearer bollard, 640x400: 1.1-2.4 px too near at steps of 4-7 px; the static-walk event of 103),
    # while its current one is clean; the reference position is predicted from the current 3-D point
    # and the reference disparity is not used (2 dof). F1, 320x240 / 640x400, seeds 101+102, 103+104,
    # 105+106, 107+108, 109+110, 111+112 (107-112 extra development data): 0.842 / 0.900 -> 0.836 /
    # 0.900, 0.880 / 0.922 -> 0.886 / 0.929, 0.877 / 0.909 -> 0.883 / 0.917, 0.843 -> 0.858, 0.882 /
    # 0.941 -> 0.879 / 0.942, 0.848 / 0.919 -> 0.858 / 0.925; static-scene events at 640x400 1 -> 0;
    # the same-pace walker lost 0.02-0.04 on 3 of 12 clips (102, 103, 110 at 320x240), gained on
    # 107 (+0.035) and on 105 at 640x400 (+0.024).
    # Comparing the reference disparity with the one the current depth implies, its sigma grown by
    # half the edge's step: 0.844 / 0.883 / 0.867 / 0.854 / 0.876 / 0.851 at 320x240, 0.900 / 0.929 /
    # 0.911 at 640x400, and a 3-frame event back on the static walk of 105 (with 1.0 x the step:
    # 0.844 / 0.880 / 0.869 / 0.851, 0.899 / 0.924 / 0.913).
    left_edge_current_depth: bool = True
    contour_spread_noise: bool = True  # a contour point's near-side disparity sigma = at least its spread over the window (the near side slides)
    # A contour point whose near side is thinner than the LK window (a pole, a post: walking from
    # the point along the contour normal, the map's near pixels run for fewer than lk_window_px +
    # thin_edge_fattening_px) has no KLT window on one surface: every window there mixes the near
    # structure's texture with the far side's, and LK's shift of such a window is a blend of the
    # two surfaces' flows -- which, the flow of a static point being (nearly) linear in its
    # disparity, is the flow of a static point at a disparity between the two. Its reference
    # disparity is then searched over this many values from the far side's to the near side's,
    # the smallest residual counting (< 2 = off).
    # (Session 30: the planar renderer's static walks on its development seeds 311-316 at 320x240,
    # whose false alarms are façade tracks beside kerb poles 5-9 px wide: 7.5 -> 0.0 per min, 3
    # false alarms -> 0; its moving clips of 311+312 F1 0.876 -> 0.894, false alarms 15.0 -> 12.5
    # per min (measured later). F1 / false alarms (counts) at 320x240, seeds 101+102, 103+104, 105+106,
    # 201+202: 0.836 / 7 -> 0.835 / 5, 0.888 / 9 -> 0.881 / 6, 0.865 / 8 -> 0.872 / 5, 0.849 / 4
    # -> 0.847 / 5, median delay 0.40 -> 0.47 s on 103+104 (one far object of a two-object clip
    # found later); at 640x400, where edge_either_side's judgement applies, within +-0.001. The
    # interval over every edge track, thin or not: the same-pace walker's outline looks like the
    # background behind it, F1 0.938 -> 0.899 and 0.879 -> 0.846, delay 0.47 -> 0.73 s on 101+102.
    # The cost: a mover's outline against a thin structure keeps less evidence when its motion
    # across the contour lies between the two surfaces' static flows -- constructed, a person
    # crossing behind a post 3 m away against the wearer's parallax, r2/dof 18.7 -> 3.7; along
    # it, unchanged: tests/motion/test_edge_points.py.)
    thin_edge_interval_steps: int = 5
    # ... "thinner than the LK window" in the depth map, which shows a near structure wider than it
    # is by the matcher's fattening: up to its aggregation radius on each side (2 x
    # DepthParams.window_radius_px = 4 px at the defaults), px. (Session 30, against 0: the
    # planar renderer's development seeds, static walks 311-324 3 -> 1 false alarms (poles
    # 5-7 px wide at 4-5 m, 9-11 px in the map), moving clips of 311+312 F1 0.894 -> 0.898, false
    # alarms 12.5 -> 8.8 per min; the street sets at 320x240 0.835 / 0.881 / 0.872 / 0.847 ->
    # 0.831 / 0.883 / 0.869 / 0.847, false alarms (counts) 21 -> 23; 640x400 F1 unchanged.)
    thin_edge_fattening_px: int = 4
    texture_sigma: bool = True         # per-point disparity sigma from the local horizontal texture (Cramér–Rao of a 1-D shift), capped by the map's
    texture_window_px: int = 5         # side of the matching support over which the horizontal gradient energy is summed, px
    sigma_disparity_floor_px: float = 0.15  # least disparity sigma of a textured point: the BT-DP matcher's measured error at tracked corners (0.12–0.19 px), px
                                       # (plus 2 / 3 % of the disparity in quadrature, for near slanted surfaces: F1 0.841 ->
                                       # 0.838 / 0.826 on 320x240 105+106, false alarms 16.1 -> 16.1 / 23.6 per min)
                                       # (session 15: x (1 + 1.5 (1 - confidence)), capped by the map's sigma, after the measured
                                       # error at tracked points: 0.18 px at confidence 1, 0.29 at 0.4-0.7, 0.44 below 0.05; F1
                                       # 0.794 / 0.846 -> 0.774 / 0.839 on 320x240 101+102 / 105+106, 0.780 / 0.836 with the birth
                                       # priors on the old sigma, both with a second static-walk event on 105)
                                       # (session 19, at least each track's own disparity jitter: the RMS residual of a
                                       # straight line through its disparities over the window, for a finely striped
                                       # bollard whose disparity flipped 5.1 <-> 5.9 px between frames, the static stand
                                       # of 107: F1 0.836 / 0.886 / 0.883 / 0.858 -> 0.830 / 0.878 / 0.867 / 0.853 on
                                       # 320x240 101-108, though that event went)
    # Each track's disparity refined against the right image by a 1-D Lucas-Kanade search along
    # its scanline, with a gain and an offset between the cameras (``casnav.motion.sparse_disparity``),
    # from the dense map's value (session 32). The measurement is better: the error of a static
    # track's disparity change over 6 frames (MAD-sigma, map -> refined, under 5 m / 5-10 / 10-20 /
    # beyond) 0.28 -> 0.09, 0.23 -> 0.10, 0.19 -> 0.08, 0.24 -> 0.14 px on sim car_approach s105 at
    # 320x240, 0.19 -> 0.09, 0.25 -> 0.12, 0.20 -> 0.12, 0.18 -> 0.14 on static_walk s103 at 640x400,
    # and 0.14 -> 0.09, 0.12 -> 0.10 near on the planar renderer's sharper images. End to end it is
    # not, so it is off. F1 against off, 320x240 101+102 / 103+104 / 105+106 / 201+202, 640x400
    # 103+104, planar development moving clips 311+312 (0.836 / 0.887 / 0.874 / 0.858 / 0.935 /
    # 0.901): sigma 2x the bound, floor 0.05, windows over a depth edge not refined (the defaults
    # below) 0.844 / 0.895 / 0.873 / 0.871 / 0.929 / 0.881, with a static-walk event on 640x400
    # s103 (tracks whose disparity, refined or not, lagged the truth by 0.3 px, now judged at 3-5
    # sigmas) and one more among the planar static walks (317); 3x the bound 0.840 / 0.889 / 0.876
    # / 0.861 / 0.935 / 0.896, the 640x400 event stays; the edge test at 0.5 px: as off (few windows
    # pass it at 640x400); every window refined: 0.846 / 0.883 / 0.870 / 0.880 / - / 0.875, false-
    # alarm objects 20 -> 25 over the four street sets, and floors of 0.10 / 0.15 px then 0.835 /
    # 0.878 and 0.799 / 0.870 on the first two; the refined values with the map's sigma: 0.820 /
    # 0.887 / 0.871 / 0.848 / 0.937 / 0.896. The stage's thresholds were set around the map's
    # sigma, and every variant moved F1 within the spread between seed pairs. (The edge test at
    # 1 px passes ~30 % of a static walk's tracks at either size: the map's range over the window
    # includes its own noise.) Cost: 4.4 ms per frame for 500 tracks at 320x240 on one core, as
    # much as the stage's LK round trip with its pyramids (4.2 ms in the same process).
    refine_disparity: bool = False
    refine_window_px: int = 11         # side of the refinement window, px
    refine_max_iterations: int = 10    # Gauss-Newton steps at most
    refine_epsilon_px: float = 0.01    # ... stopping once a step moves the disparity less than this, px
    refine_max_change_px: float = 1.0  # a refinement that ends farther than this from the map's disparity is not used, px
    refine_sigma_scale: float = 2.0    # the refined disparity's sigma = this x the window's own Cramer-Rao bound (the
                                       # measured error / bound has a MAD of 2.1 on the clip above: the bound ignores the
                                       # window model's own error), ...
    refine_sigma_floor_px: float = 0.05  # ... and at least this, px
    refine_max_window_spread_px: float = 1.0  # not refined where the dense map spans more than this over the window (a depth edge), px; 0 = no test

    # ---------------------------------------------------------------- MLESAC
    sigma_track_px: float = 0.5        # 1-sigma KLT localisation noise of a point in its best-textured direction, px
                                       # (plus 5 / 10 % of each point's predicted displacement from the camera's translation,
                                       # for errors of the fitted motion: e2e F1 0.782 -> 0.770 / 0.742 at 320x240, 0.850 ->
                                       # 0.861 / 0.865 at 640x400; the fit's own Cramér–Rao covariance adds only 0.02-0.08
                                       # of a point's variance (median), at most ~0.6)
                                       # (session 18: plus g^2 fb^2 / 2 in each frame, fb its forward-backward round trip,
                                       # px -- a deforming patch, e.g. a near wall at the image edge walked past, drifts
                                       # under LK's translation model: g = 1 / 2 / 4 at 320x240 F1 0.841 -> 0.845 / 0.847 /
                                       # 0.832 on 101+102, g = 2 0.880 / 0.860 / 0.850 -> 0.886 / 0.864 / 0.829 on 103-108,
                                       # false alarms 19.3 -> 23.6 per min on 107+108, 640x400 0.900 / 0.922 / 0.909 ->
                                       # 0.899 / 0.921 / 0.903; the static-walk events stayed: not kept; also plus (k D r)^2,
                                       # D the RMS of A - I, A the 2x2 Jacobian of the static model's warp over the judged
                                       # span (from the dense depth at +-r), r the LK half-window: k = 0.25 / 0.5 F1 0.841 /
                                       # 0.860 -> 0.844 / 0.861 and 0.847 / 0.859 on 101+102 / 105+106, the static walk of
                                       # 105 kept its event and at 0.5 gained a second: not kept)
    sigma_track_ref_noise_dn: float = 2.5  # ... for images whose sensor noise (klt.flat_noise_sigma) is at most this, DN;
                                       # a noisier one scales it by its noise / this (0 = never). LK fails in the weaker corners
                                       # of a noisy image: a sim frame shifted by (0.37, -0.21) px under fresh noise of 2 / 4 /
                                       # 6 / 8 DN was tracked to 0.06 / 0.14 / 0.45 / 0.58 px RMS, and the quarter of its
                                       # corners weakest against the noise to 0.08 / 0.24 / 0.77 / 0.84 px, most of them through
                                       # the round trip. The sim's 2 DN reads 2.1; real images at 320 px 0.5-2.6.
    max_anisotropy: float = 100.0      # cap on λ_max/λ_min of a point's structure tensor (its noise grows as sqrt of it)
    homography_sigma_px: float = 0.8   # homography model tolerance (parallax, distortion) added to the tracker noise, px
    confidence: float = 0.95           # probability that at least one minimal sample is all inliers
    max_samples: int = 300             # cap on minimal samples per fit
    min_samples: int = 10              # floor on minimal samples per fit (guards early stopping on luck)
    em_iterations: int = 8             # EM iterations for the mixing parameter γ of each hypothesis
    min_points: int = 12               # fewest correspondences for a fit; fewer = no model this frame
    refine_iterations: int = 5         # Gauss–Newton / DLT refinement passes on the inliers
    refine_references: bool = True     # also fit the motion from each younger window frame to now (from the chained
                                       # poses), for the tracks judged from there and the frame-to-frame ego-motion
    refine_max_points: int = 150       # such a refit uses at most this many tracks, evenly spread over the track list
    refine_max_change_m: float = 0.15  # such a refit is refused when its translation moved farther than this from the
                                       # chained guess (guesses are off by < 0.07 m, 90th percentile, in sim walks), m
    min_depth_m: float = 0.3           # nearest plausible depth; sets the outliers' uniform disparity range

    # ---------------------------------------------------------------- temporal evidence (per-track log-odds)
    prior_moving: float = 0.05         # prior probability that a new track moves independently
    neighbour_prior_moving: float = 0.5  # ... when born beside a track flagged moving (evidence.birth_priors);
                                       # = prior_moving: off. e2e F1 / nearest hit / false alarms per min against
                                       # off, 320x240 seeds 101+102, 103+104, 105+106: 0.778 / 0.661 / 9.6 ->
                                       # 0.786 / 0.675 / 9.6, 0.842 / 0.745 / 8.6 -> 0.847 / 0.752 / 12.9,
                                       # 0.835 / 0.741 / 18.2 -> 0.841 / 0.751 / 16.1; 640x400 101+102 0.876 / 0.811 /
                                       # 12.9 -> 0.877 / 0.815 / 13.9, 103+104 0.908 / 0.847 / 8.6 -> 0.922 / 0.863 / 5.4,
                                       # 105+106 0.896 / 0.817 / 9.6 -> 0.903 / 0.824 / 11.8; static-scene events unchanged
                                       # at 320x240, one more at 640x400 (the static walk of 103: a static object at 3.5 m leaving
                                       # the image at the right, 3 frames). 0.3: 0.785 / 0.832 on 101+102 / 105+106;
                                       # 0.7: 0.787 but 15.0 false alarms per min on 101+102
    neighbour_radius_m: float = 0.5    # "beside": within this distance at the moving track's depth (f·R/Z px), m
                                       # (1.0: 0.792 / 0.840 on 101+102 / 105+106, false alarms 11.8 / 19.3 per min)
    neighbour_disparity_sigmas: float = 3.0  # ... and at its disparity, within this many of the two points' combined sigma
                                       # (only neighbours above 0.9 instead of above moving_threshold: F1 0.787 / 0.849 / 0.839
                                       # on 101-106, 0.917 on 640x400 103+104, and the static walk event of 103 there stays)
    moving_sigma_ratio: float = 3.0    # an independent mover's residual spread, in units of the static sigma
                                       # (2.0 / 2.5: e2e F1 0.781 -> 0.754 / 0.777, false alarms 9.6 -> 16.1 / 11.8 per min)
    max_frame_evidence: float = 2.0    # clip of one frame's log-likelihood ratio (one frame cannot raise a point)
                                       # (1.0 / 1.3 for edge points only: e2e F1 0.782 -> 0.757 / 0.766, delay 0.47 -> 0.60 /
                                       # 0.53 s; 1.0 at 640x400: 0.850 -> 0.862)
    min_prob: float = 0.01             # log-odds floor (lets a point that starts moving be found quickly)
    max_prob: float = 0.99             # log-odds ceiling (lets a point that stops moving be released)
    moving_threshold: float = 0.5      # moving_prob above this = moving
    min_track_frames: int = 2          # frames a track must span before it is judged
    clean_reference: bool = True       # judge a track from its oldest window frame off a depth edge, when it has one
    clean_reference_min_frames: int = 4  # ... spanning at least this many frames up to now (tracker.reference_columns)
    # (session 34: a far car's corners born on its outline were judged across the contour, along
    # which the car moved, for as long as their birth frame stayed in the window. F1 / false-positive
    # object frames against the oldest frame for all, street sim 320x240: 101+102 0.837 / 19 ->
    # 0.834 / 17, 103+104 0.892 / 26 -> 0.892 / 24, 105+106 0.878 / 8 -> 0.884 / 9, 201+202 0.859 /
    # 15 -> 0.866 / 9; 640x400 0.896 / 33 -> 0.907 / 16, 0.935 / 9 -> 0.935 / 9, 0.915 / 20 -> 0.928
    # / 10, 0.937 / 0 -> 0.938 / 1; planar renderer 311+312 0.901 -> 0.899, unseen 301+302 0.916 ->
    # 0.916 (320x240) and 0.892 -> 0.894 (640x400); every static clip as before. Spans of 2 / 3 / 6
    # frames at 320x240: 0.823 / 0.891 / 0.880 / 0.862, 0.842 / 0.894 / 0.887 / 0.862, 0.839 / 0.893
    # / 0.887 / 0.860 -- a same-pace walker's outline points then lose most of their depth evidence;
    # 3 frames at 640x400: 0.902 / 0.935 / 0.918 / 0.932)
    robust_reference: bool = False     # also judge from the frame midway in the window; the smaller residual counts
                                       # (session 15, on: F1 0.794 / 0.846 -> 0.615 / 0.715 on 320x240 101+102 / 105+106,
                                       # recall 0.681 -> 0.451 on 101+102; the static-walk event of 105 goes)

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"MotionParams.model must be one of {MODELS}, got {self.model!r}")
        if not 0.0 <= self.exposure_dark_dn < self.exposure_bright_dn <= 255.0:
            raise ValueError("MotionParams needs 0 <= exposure_dark_dn < exposure_bright_dn <= 255, got "
                             f"{self.exposure_dark_dn} and {self.exposure_bright_dn}")
        if not self.analysis_fps >= 0.0:
            raise ValueError(f"MotionParams.analysis_fps must be >= 0 (0 = every frame), got {self.analysis_fps}")
        if self.window_frames < 2:
            raise ValueError(f"MotionParams.window_frames must be >= 2, got {self.window_frames}")
        if not (self.near_window_frames == 0 or self.near_window_frames >= 2):
            raise ValueError(f"MotionParams.near_window_frames must be 0 (off) or >= 2, got {self.near_window_frames}")
        if not self.far_disparity_px >= 0.0:
            raise ValueError(f"MotionParams.far_disparity_px must be >= 0, got {self.far_disparity_px}")
        if not 0.0 < self.confidence < 1.0:
            raise ValueError(f"MotionParams.confidence must be in (0, 1), got {self.confidence}")
        if self.edge_points not in EDGE_MODES:
            raise ValueError(f"MotionParams.edge_points must be one of {EDGE_MODES}, got {self.edge_points!r}")
        if not self.fb_moving_max_error_px >= self.fb_max_error_px:
            raise ValueError(f"MotionParams.fb_moving_max_error_px ({self.fb_moving_max_error_px}) must be >= "
                             f"fb_max_error_px ({self.fb_max_error_px}): it relaxes the check for moving tracks")
        if not 0.0 <= self.fb_moving_prob <= 1.0:
            raise ValueError(f"MotionParams.fb_moving_prob must be in [0, 1], got {self.fb_moving_prob}")
        if not self.either_side_max_window_mrad >= 0.0:
            raise ValueError(f"MotionParams.either_side_max_window_mrad must be >= 0, got {self.either_side_max_window_mrad}")
        if not 0.0 < self.min_prob < self.prior_moving < self.max_prob < 1.0:
            raise ValueError("MotionParams needs 0 < min_prob < prior_moving < max_prob < 1")
        if not self.min_prob <= self.neighbour_prior_moving <= self.max_prob:
            raise ValueError(f"MotionParams.neighbour_prior_moving must be within [min_prob, max_prob] = "
                             f"[{self.min_prob}, {self.max_prob}], got {self.neighbour_prior_moving}")
        ranges = (  # (value, lowest allowed, strictly above it) for counts, sizes and sigmas
            ("max_tracks", 0, False), ("corner_block_px", 1, False), ("lk_window_px", 3, False),
            ("ambiguity_inlier_px", 0.0, True), ("ambiguity_fit_points", 8, False), ("ambiguity_min_px", 0.0, True),
            ("ambiguity_difference_ratio", 0.0, True),
            ("lk_levels", 0, False), ("lk_max_iterations", 1, False), ("lk_epsilon_px", 0.0, True),
            ("fb_max_error_px", 0.0, True), ("fb_moving_max_error_px", 0.0, True),
            ("fb_moving_min_window_mrad", 0.0, False), ("slide_sigmas", 0.0, False),
            ("border_px", 0.0, False), ("slip_sigmas", 0.0, False), ("exposure_patch_px", 1, False),
            ("exposure_min_change", 0.0, False), ("exposure_min_points", 1, False),
            ("view_min_points", 1, False), ("view_blocked_after_s", 0.0, False), ("view_clear_after_s", 0.0, False),
            ("view_reminder_s", 0.0, False), ("sigma_track_ref_noise_dn", 0.0, False),
            ("slip_match_ratio", 0.0, True), ("slip_min_sep_px", 0.0, False), ("replenish_every_frames", 1, False),
            ("corner_min_distance_px", 0.0, False), ("focus_min_distance_px", 0.0, False),
            ("focus_max_new", 0, False), ("sigma_disparity_px", 0.0, True), ("min_disparity_px", 0.0, True),
            ("edge_radius_px", 0, False), ("thin_edge_interval_steps", 0, False), ("thin_edge_fattening_px", 0, False),
            ("texture_window_px", 1, False), ("sigma_disparity_floor_px", 0.0, True),
            ("refine_window_px", 3, False), ("refine_max_iterations", 1, False), ("refine_epsilon_px", 0.0, True),
            ("refine_max_change_px", 0.0, True), ("refine_sigma_scale", 0.0, True), ("refine_sigma_floor_px", 0.0, True),
            ("refine_max_window_spread_px", 0.0, False),
            ("sigma_track_px", 0.0, True), ("max_anisotropy", 1.0, False), ("homography_sigma_px", 0.0, False),
            ("max_samples", 1, False), ("min_samples", 1, False), ("em_iterations", 1, False),
            ("min_points", 4, False), ("refine_iterations", 0, False), ("refine_max_change_m", 0.0, True),
            ("refine_max_points", 3, False), ("min_depth_m", 0.0, True),
            ("neighbour_radius_m", 0.0, False), ("neighbour_disparity_sigmas", 0.0, False),
            ("moving_sigma_ratio", 1.0, True), ("max_frame_evidence", 0.0, True), ("min_track_frames", 1, False),
            ("clean_reference_min_frames", 2, False),
        )
        for name, low, strict in ranges:
            v = getattr(self, name)
            if not (v > low if strict else v >= low):
                raise ValueError(f"MotionParams.{name} must be {'>' if strict else '>='} {low}, got {v}")
