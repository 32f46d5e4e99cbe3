"""Temporal integration of independent-motion evidence: per-track log-odds.

Each frame, a judged track contributes the log-likelihood ratio of its normalised residual r
(r² = sum of squared residual components in sigmas, ``dof`` components) under two zero-mean
Gaussians: "moving" with spread ``moving_sigma_ratio`` = k times the static one, and "static"
with unit spread:

    ℓ = log N(r; 0, k²I) − log N(r; 0, I) = −dof·log k + r²/2 · (1 − 1/k²)

clipped to ±``max_frame_evidence`` so one frame (a bad disparity, a KLT slip) can never raise a
point on its own, yet a slow mover whose residual stays above the crossover radius
r* = sqrt(2·dof·log k / (1 − 1/k²)) (2.7 sigmas for dof 3, k 3) accumulates evidence until it is
flagged. The log-odds start at the prior, are clamped to [logit(min_prob), logit(max_prob)] so
state changes stay quick, and a point is ``moving`` when its probability exceeds
``moving_threshold``. Tracks without a judgement this frame keep their log-odds.
(Session 15: a heavy-tailed static model, Student-t with 5 degrees of freedom, against the
persistent 2–2.5 σ residuals of near static surfaces, removed the static-walk event of 105 at
320x240 but cut recall 0.681 -> 0.581 and F1 0.794 / 0.846 -> 0.718 / 0.739 on 101+102 /
105+106.)

A new track's log-odds start at ``prior_moving``, or at ``neighbour_prior_moving`` when it is born
beside a track flagged moving in the last update (``birth_priors``): within
``neighbour_radius_m`` of it at its depth (f·R/Z px) and at its disparity (within
``neighbour_disparity_sigmas`` of the two points' combined sigma). A mover's corners live only a
few frames (a walking person's fail the forward-backward check at ~20-30 % per frame), so its new
corners must not each start from the prior of a random point of the street: beside a mover,
independent motion is far likelier. The prior never decides alone: a new track is judged only
from its second frame, and one frame's evidence is clipped. From 0.5, one frame of positive
evidence flags it and one static frame releases it; from 0.05 flagging takes two frames.
"""

from __future__ import annotations

import numpy as np

from casnav.motion.params import MotionParams


def _logit(p: float) -> float:
    return float(np.log(p / (1.0 - p)))


def frame_log_likelihood_ratio(r2: np.ndarray, dof: np.ndarray, moving_sigma_ratio: float,
                               max_frame_evidence: float) -> np.ndarray:
    """(N,) float64 clipped log-likelihood ratio moving : static of one frame; 0 where r2 is NaN."""
    k = float(moving_sigma_ratio)
    r2 = np.asarray(r2, np.float64)
    llr = -np.asarray(dof, np.float64) * np.log(k) + 0.5 * r2 * (1.0 - 1.0 / (k * k))
    llr = np.minimum(np.maximum(llr, -max_frame_evidence), max_frame_evidence)  # np.clip, cheaper per call
    return np.where(np.isfinite(r2), llr, 0.0)


def birth_priors(points_px: np.ndarray, disparity_px: np.ndarray, sigma_disparity_px: np.ndarray,
                 known_prob: np.ndarray, f_px: float, fB_px_m: float, params: MotionParams) -> np.ndarray:
    """(N,) float64 prior moving probability of each track the evidence does not know yet.

    points_px (N, 2) px and disparity_px / sigma_disparity_px (N,) px: the tracks now (NaN
    disparity = no depth); known_prob (N,): ``TrackEvidence.known_probabilities`` (NaN = new
    track). f_px: focal length, px; fB_px_m: focal length × baseline, px·m. New tracks beside a
    moving one (module doc) get ``neighbour_prior_moving``, others ``prior_moving``; the entries
    of known tracks are ``prior_moving`` and unused."""
    p = params
    prior = np.full(len(known_prob), p.prior_moving)
    d = np.asarray(disparity_px, np.float64)
    with np.errstate(invalid="ignore"):
        new = np.isnan(known_prob) & (d > 0)
        nb = (known_prob > p.moving_threshold) & (d > 0)
    if p.neighbour_prior_moving == p.prior_moving or not new.any() or not nb.any():
        return prior
    pts = np.asarray(points_px, np.float64)
    sd = np.asarray(sigma_disparity_px, np.float64)
    pn, dn, sn = pts[new], d[new], sd[new]
    pm, dm, sm = pts[nb], d[nb], sd[nb]
    radius_px = f_px * p.neighbour_radius_m * dm / fB_px_m  # f R / Z of each moving neighbour
    near = ((pn[:, None, :] - pm[None, :, :]) ** 2).sum(-1) <= radius_px[None, :] ** 2
    same_depth = np.abs(dn[:, None] - dm[None, :]) <= p.neighbour_disparity_sigmas * np.hypot(sn[:, None], sm[None, :])
    prior[np.flatnonzero(new)[(near & same_depth).any(1)]] = p.neighbour_prior_moving
    return prior


class TrackEvidence:
    """Log-odds of independent motion per track id.

    State is kept for the ids of the last update only (ids of dead tracks are forgotten).
    """

    def __init__(self, params: MotionParams = MotionParams()):
        self.p = params
        self.reset()

    def reset(self) -> None:
        self._ids = np.zeros(0, np.int64)
        self._L = np.zeros(0, np.float64)

    def _known_log_odds(self, track_ids: np.ndarray) -> np.ndarray:
        """(N,) float64 log-odds of each id after the last update; NaN for ids it does not know."""
        out = np.full(track_ids.size, np.nan)
        if self._ids.size and track_ids.size:
            order = np.argsort(self._ids)
            sid = self._ids[order]
            pos = np.minimum(np.searchsorted(sid, track_ids), sid.size - 1)
            known = sid[pos] == track_ids
            out[known] = self._L[order][pos[known]]
        return out

    def known_probabilities(self, track_ids: np.ndarray) -> np.ndarray:
        """(N,) float64 moving probability of each id after the last update; NaN for ids it does not know."""
        return 1.0 / (1.0 + np.exp(-self._known_log_odds(np.asarray(track_ids, np.int64))))

    def update(self, track_ids: np.ndarray, r2: np.ndarray, dof: np.ndarray,
               prior: np.ndarray | None = None) -> np.ndarray:
        """Add one frame of evidence; returns (N,) float64 moving probability of each track.

        track_ids: (N,) int64 live tracks. r2: (N,) squared normalised residual, NaN = not judged.
        dof: (N,) residual components of each r2. prior: (N,) prior moving probability of the
        tracks it does not know yet (``birth_priors``); None = ``prior_moving`` for all.
        """
        p = self.p
        track_ids = np.asarray(track_ids, np.int64)
        L = self._known_log_odds(track_ids)
        new = np.isnan(L)
        if prior is None:
            L[new] = _logit(p.prior_moving)
        else:
            pr = np.minimum(np.maximum(np.asarray(prior, np.float64)[new], p.min_prob), p.max_prob)
            L[new] = np.log(pr / (1.0 - pr))
        L = L + frame_log_likelihood_ratio(r2, dof, p.moving_sigma_ratio, p.max_frame_evidence)
        L = np.minimum(np.maximum(L, _logit(p.min_prob)), _logit(p.max_prob))
        self._ids = track_ids.copy()
        self._L = L
        return 1.0 / (1.0 + np.exp(-L))

    def is_moving(self, prob: np.ndarray) -> np.ndarray:
        """(N,) bool decision from moving probabilities."""
        return np.asarray(prob) > self.p.moving_threshold
