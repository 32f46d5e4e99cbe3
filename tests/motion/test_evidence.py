"""Temporal evidence: one noisy frame raises nothing; a slow consistent mover is eventually flagged."""

from __future__ import annotations

import numpy as np

from casnav.motion.evidence import TrackEvidence, birth_priors, frame_log_likelihood_ratio
from casnav.motion.params import MotionParams

P = MotionParams()


def run(ev, ids, r2_frames):
    prob = None
    for r2 in r2_frames:
        prob = ev.update(ids, r2, np.full(len(ids), 3))
    return prob


def test_one_noisy_frame_does_not_raise_a_point(rng):
    ev = TrackEvidence(P)
    ids = np.arange(200)
    frames = [rng.chisquare(3, 200) for _ in range(20)]  # static points: r² ~ χ²(3)
    frames[10] = np.full(200, 1e4)                        # one frame where every point jumps
    probs = []
    for r2 in frames:
        probs.append(ev.update(ids, r2, np.full(200, 3)))
    assert not ev.is_moving(probs[10]).any()
    assert ev.is_moving(probs[-1]).mean() < 0.01


def test_new_track_with_a_bad_first_frame_is_not_raised():
    ev = TrackEvidence(P)
    prob = ev.update(np.array([5]), np.array([1e6]), np.array([3]))
    assert not ev.is_moving(prob)[0]


def test_slow_consistent_mover_is_flagged(rng):
    """Residual 3.5 sigma RMS over 3 components every frame (a slow mover): flagged within 10 frames,
    while the static points around it stay down."""
    ev = TrackEvidence(P)
    ids = np.arange(100)
    mover = ids < 10
    first = None
    for k in range(30):
        comps = rng.normal(0, 1, (100, 3))
        comps[mover] += 2.0  # |mean| = 3.5 sigma
        prob = ev.update(ids, (comps ** 2).sum(1), np.full(100, 3))
        if first is None and ev.is_moving(prob)[mover].mean() > 0.8:
            first = k
    assert first is not None and first < 10
    assert ev.is_moving(prob)[mover].mean() > 0.9
    assert ev.is_moving(prob)[~mover].mean() < 0.05


def test_mover_that_stops_is_released(rng):
    ev = TrackEvidence(P)
    ids = np.arange(10)
    run(ev, ids, [np.full(10, 100.0)] * 10)
    prob = run(ev, ids, [rng.chisquare(3, 10) for _ in range(10)])
    assert not ev.is_moving(prob).any()


def test_unjudged_frames_keep_state_and_dead_tracks_are_forgotten():
    ev = TrackEvidence(P)
    p1 = run(ev, np.array([1, 2]), [np.array([100.0, 100.0])] * 3)
    p2 = ev.update(np.array([2, 3]), np.array([np.nan, np.nan]), np.array([3, 3]))
    assert p2[0] == p1[1]                                  # kept
    assert abs(p2[1] - P.prior_moving) < 1e-9              # new id starts at the prior
    p3 = ev.update(np.array([1]), np.array([np.nan]), np.array([3]))
    assert abs(p3[0] - P.prior_moving) < 1e-9              # id 1 was dropped, so it is new again


def test_llr_crossover():
    k = P.moving_sigma_ratio
    r_star2 = 2 * 3 * np.log(k) / (1 - 1 / k ** 2)
    llr = frame_log_likelihood_ratio(np.array([r_star2 * 0.9, r_star2 * 1.1, np.nan]), np.array([3, 3, 3]), k, 2.0)
    assert llr[0] < 0 < llr[1] and llr[2] == 0


def test_a_given_prior_applies_to_new_ids_only():
    ev = TrackEvidence(P)
    p1 = run(ev, np.array([1]), [np.array([100.0])] * 3)
    p2 = ev.update(np.array([1, 2]), np.array([np.nan, np.nan]), np.array([3, 3]), prior=np.array([0.5, 0.5]))
    assert p2[0] == p1[0]                                   # a known track keeps its log-odds
    assert abs(p2[1] - 0.5) < 1e-9                          # a new one starts at the given prior
    known = ev.known_probabilities(np.array([2, 1, 7]))
    assert abs(known[0] - 0.5) < 1e-9 and known[1] == p1[0] and np.isnan(known[2])


def test_a_neighbour_prior_flags_a_new_corner_one_frame_sooner():
    """With the same evidence, a track born at 0.5 is moving after one judged frame, one born at
    the base prior only after two; a static residual takes either down at once."""
    ev = TrackEvidence(P)
    ids, dof = np.array([1, 2, 3]), np.full(3, 3)
    prior = np.array([0.5, P.prior_moving, 0.5])
    ev.update(ids, np.full(3, np.nan), dof, prior)          # born: not judged yet
    strong, static = 30.0, 3.0                              # r² of a mover / of a static point (dof 3)
    prob = ev.update(ids, np.array([strong, strong, static]), dof)
    assert ev.is_moving(prob).tolist() == [True, False, False]
    prob = ev.update(ids, np.array([strong, strong, static]), dof)
    assert ev.is_moving(prob).tolist() == [True, True, False]


F_PX, FB = 200.0, 200.0 * 0.1   # a rig with f 200 px and B 0.1 m: disparity 4 px at 5 m


def test_birth_priors_beside_a_moving_track_at_its_depth():
    # one moving track at 5 m (d 4 px): 0.5 m there is 20 px; new tracks around it
    pts = np.array([[100, 100],      # moving, known
                    [110, 105],      # new, 11 px away, same disparity -> neighbour prior
                    [100, 125],      # new, 25 px away -> base prior
                    [95, 100],       # new, close but at 10 m (d 2 px) -> base prior
                    [104, 100],      # new, close, no depth -> base prior
                    [102, 102]],     # known static track -> unused (base)
                   float)
    d = np.array([4.0, 4.05, 4.0, 2.0, np.nan, 4.0])
    sd = np.full(6, 0.15)
    known = np.array([0.9, np.nan, np.nan, np.nan, np.nan, 0.02])
    prior = birth_priors(pts, d, sd, known, F_PX, FB, P)
    assert prior.tolist() == [P.prior_moving, P.neighbour_prior_moving] + [P.prior_moving] * 4
    # the radius follows the neighbour's depth: the same 25 px offset is "beside" a mover at 2.5 m
    d2 = np.array([8.0, 8.0, 8.0, 2.0, np.nan, 8.0])
    assert birth_priors(pts, d2, sd, known, F_PX, FB, P)[2] == P.neighbour_prior_moving
    # off when equal to the base prior; nothing moving: the base prior everywhere
    off = MotionParams(neighbour_prior_moving=P.prior_moving)
    assert (birth_priors(pts, d, sd, known, F_PX, FB, off) == P.prior_moving).all()
    known_static = np.where(np.isnan(known), np.nan, 0.02)
    assert (birth_priors(pts, d, sd, known_static, F_PX, FB, P) == P.prior_moving).all()


def test_neighbour_prior_is_checked():
    import pytest
    with pytest.raises(ValueError, match="neighbour_prior_moving"):
        MotionParams(neighbour_prior_moving=1.0)
