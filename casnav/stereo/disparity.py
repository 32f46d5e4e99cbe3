"""Dense disparity of a rectified pair: Birchfield–Tomasi scanline DP (default) or OpenCV SGBM.

``compute_disparity(left, right, params)`` is the rig-free entry point; ``BTDPMatcher`` keeps
the thread pool. The numba kernel (``_dp_kernels.scanline_dp_blocks``) releases the GIL, so other
Python threads (e.g. the motion stage's KLT) run while it works, and ``params.threads`` bands of
rows run in parallel.

BT-DP here = Birchfield–Tomasi's sampling-insensitive dissimilarity on two channels (SGBM's
clipped x-derivative prefilter, plus the intensity at ``intensity_weight``), summed over a
(2r+1)² box, then BT's scanline DP (occlusion penalty κ_occ, match reward κ_r, ordering and
uniqueness, jumps cheap only at intensity edges — BT's "sided" handling of untextured areas —
plus ±1 px slant steps at κ_slant). The default solver (``dp_solver = "path"``) is BT's own: a
forward pass and the exact backtracking of one optimal sequence per scanline; unmatched pixels
are BT occlusions (invalid). ``"marginals"`` solves forwards and backwards for min-marginals
instead (winner per pixel, a left–right check of the marginals, a marginal-gap confidence) at
about twice the DP work, and measured no better (bad-2, all pixels, 320/640 px: Motorcycle
7.83/7.87 vs 7.82/7.86 path, Aloe 6.69/5.56 vs 6.38/5.34, Cones 9.31/10.07 vs 9.16/10.11).
The paper's vertical median removes streaks, a row-wise background fill makes the map dense.
Each stage's switch was measured (see ``casnav bench depth`` and the parameter comments; sums of
bad-2 over the three pairs at 320 px): prefilter −28 %, LR check −3 %, median 5 instead of 3
−1 %, slant steps −2 %, edge-gated jumps (factor 3) −5 %; segment smoothing +10 % (worse, off).

Coarse-to-fine (``coarse_to_fine``, default): a full-range BT-DP of the half-size pair (1/8 of
the work) bounds the disparities each 16-row block searches at full size (1st..99th percentile
of the coarse disparities near the block ± 2 px), so the cost volume and the DP shrink to
0.35–0.7 of the full range on the Middlebury pairs; bad-2 stays within ±0.3 of the full-range
DP on all six pair/size cases, and it is 1.1–1.6× faster except on Motorcycle@320 (0.9×).
Threads split the blocks by their work (disparity ranges), not by rows; results do not depend
on the number of threads. Tried and dropped (no gain measured): per-column ranges inside a block
(the per-column bookkeeping cost as much as it saved), cheaper coarse passes (one channel, 3×3
window), sub-bands of 2 blocks, 32- or 64-row lane blocks (same speed, more padding), fusing the
forward pass's loops (LLVM then stops vectorising them), one BT channel (5–11 % faster, bad-2
up by 0.6–2.5 points), a row-oriented cost volume (BT and both boxes in long loops over x, then
scattered into the lane layout: exact, but 25–35 % slower), sub-bands of 1, 2 or 8 blocks instead
of 4 (7–40 % slower), the kernel images written straight into the transposed layout in 16-row
tiles (slower than computing them row-major and transposing with OpenCV), and, with two threads
at 640 px, the full-size preparation on a third thread during the coarse pass (Cones −5 %,
Aloe +1 %, Motorcycle +5 %).
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass, replace

import cv2
import numpy as np

from casnav.stereo import _dp_kernels as K
from casnav.stereo._c2f_kernels import block_bounds
from casnav.stereo.params import DepthParams
from casnav.stereo._post_kernels import post_rows
from casnav.stereo.postprocess import fill_holes
from casnav.stereo.sgbm import sgbm_disparity

METHODS = ("bt-dp", "sgbm")
SOLVERS = {"path": K.SOLVER_PATH, "marginals": K.SOLVER_MARGINALS}
COARSE_SCALE = 2  # coarse-to-fine: the coarse pass runs at 1/COARSE_SCALE of the width and height
COARSE_MIN_WIDTH_PX = 32  # coarse-to-fine never recurses below this width, whatever the parameters
HALF_GRAY = 2  # kernels work on doubled intensities (exact half-pixel interpolation)


def to_gray(img: np.ndarray, name: str = "image") -> np.ndarray:
    """(H, W) uint8 from (H, W) uint8 gray or (H, W, 3) uint8 BGR."""
    img = np.asarray(img)
    if img.dtype != np.uint8:
        raise ValueError(f"{name}: expected uint8 pixels, got {img.dtype}")
    if img.ndim == 3 and img.shape[2] == 3:
        return cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    if img.ndim == 2:
        return img
    raise ValueError(f"{name}: expected (H, W) gray or (H, W, 3) BGR, got shape {img.shape}")


def check_pair(left: np.ndarray, right: np.ndarray) -> None:
    if np.shape(left)[:2] != np.shape(right)[:2]:
        raise ValueError(f"left is {np.shape(left)[1]}x{np.shape(left)[0]} but right is "
                         f"{np.shape(right)[1]}x{np.shape(right)[0]}: a rectified pair has one size")


@dataclass(frozen=True)
class RawDP:
    """What the DP kernel returns for one pair.

    disparity_px: (H, W) float32 px, the min-marginal winner (with subpixel when enabled).
    on_path: (H, W) bool, matched by an optimal scanline sequence (False = BT occlusion).
    lr_ok: (H, W) bool, left–right check passed.
    margin: (H, W) float32, second-best minus best marginal, gray levels per window pixel.
    """

    disparity_px: np.ndarray
    on_path: np.ndarray
    lr_ok: np.ndarray
    margin: np.ndarray


def _units(params: DepthParams) -> float:
    """Kernel cost units per 'gray level of mean dissimilarity over the window'."""
    side = 2 * params.window_radius_px + 1
    return float(HALF_GRAY * side * side)


def jump_penalties(gray: np.ndarray, params: DepthParams, rows: int | None = None) -> np.ndarray:
    """(H, W) float32 occlusion penalty of a disparity jump landing on each left pixel: kappa_occ
    where the left image has an intensity edge within ``edge_reach_px``, else
    kappa_occ * untextured_jump_factor (BT: discontinuities go with intensity edges). Kernel units.
    ``rows``: return that many rows (>= H), the last image row repeated below it."""
    u = _units(params)
    base = round(params.kappa_occ * u)
    far = round(params.kappa_occ * params.untextured_jump_factor * u)
    out = np.empty((gray.shape[0] if rows is None else rows, gray.shape[1]), np.float32)
    min_step = np.int32(min(max(np.ceil(params.edge_threshold), 0), 256))  # |dI| >= threshold, in whole gray levels
    K.jump_rows(np.ascontiguousarray(gray, np.uint8), min_step, max(int(params.edge_reach_px), 0),
                np.float32(base), np.float32(far), out)
    return out


def channel_weights(params: DepthParams) -> list[float]:
    """The weight of each channel ``prefilter`` makes (see there)."""
    if params.prefilter in ("none", "xsobel"):
        return [1.0]
    if params.prefilter == "xsobel+intensity":
        return [1.0, float(params.intensity_weight)]
    raise ValueError(f"unknown prefilter {params.prefilter!r}; use 'none', 'xsobel' or 'xsobel+intensity'")


def prefilter(gray: np.ndarray, params: DepthParams) -> list[tuple[np.ndarray, float]]:
    """The channels BT compares, each with its weight: intensity ("none"), SGBM's clipped
    x-derivative ("xsobel", robust to exposure differences between the cameras), or both
    ("xsobel+intensity", intensity weighted by ``intensity_weight``). (H, W) uint8 in."""
    weights = channel_weights(params)
    if params.prefilter == "none":
        return [(gray, weights[0])]
    cap = int(params.prefilter_cap)
    dx = cv2.Sobel(gray, cv2.CV_16S, 1, 0, ksize=3)
    xsobel = (np.clip(dx, -cap, cap) + cap).astype(np.uint8)
    return [(xsobel, weights[0])] + ([(gray, weights[1])] if len(weights) > 1 else [])


INT16_MAX = 32767
MAX_INT16_SCALE = 64  # largest U tried for int16 kernel images


def int16_scale(params: DepthParams) -> int:
    """U for int16 kernel images (the kernel module's doc), or 0 for float32 ones: the smallest
    power of two for which U times every channel's doubled, weighted values is an even integer
    (so their half-pixel envelope is exact), if the largest (2r+1)² window sum of BT then fits
    in int16. The defaults (x-derivative + intensity at weight 0.25, 5×5) give U = 4, window
    sums up to 18,750; a weight that is no multiple of 1/64, or a larger window, gives 0.
    (Cost phase of the kernel with int16 images: 0.67-0.70x of the float32 one, interleaved,
    on Aloe@320 and Cones@640, identical costs.)"""
    side = 2 * int(params.window_radius_px) + 1
    u = 1
    while u <= MAX_INT16_SCALE:
        if all(float(u * w).is_integer() for w in channel_weights(params)):
            fits = side * side * HALF_GRAY * u * max_dissimilarity(params) <= INT16_MAX
            return u if fits else 0
        u *= 2
    return 0


def _block_means(gray: np.ndarray, size: tuple[int, int], row_scale: int = COARSE_SCALE) -> np.ndarray:
    """(H, W) uint8 -> ``size`` = (ceil(W/2), ceil(H/row_scale)): the mean of each 2 x row_scale
    pixel block (odd last rows or columns are replicated first, so every coarse pixel covers exactly
    such a block and OpenCV takes its fast integer-scale area path: the generic one costs 0.2-0.4 ms
    per image)."""
    h, w = gray.shape
    pad_y, pad_x = -h % row_scale, -w % COARSE_SCALE
    if pad_y or pad_x:
        gray = cv2.copyMakeBorder(gray, 0, pad_y, 0, pad_x, cv2.BORDER_REPLICATE)
    return cv2.resize(gray, size, interpolation=cv2.INTER_AREA)


def _prepare(gray: np.ndarray, params: DepthParams, hp: int, out=None, scale: int | None = None):
    """Kernel images: transposed doubled weighted channels and their BT envelopes,
    (C, W, hp + 2r + LANES) each, row y at index y + r, edge-padded; int16 holding U times the
    values when ``int16_scale`` gives a U, else float32. out: None or three such arrays to fill
    (reused buffers). scale: ``int16_scale(params)`` when the caller has it. Each channel is
    transposed as uint8 by OpenCV and built in that layout by ``K.envelope_cols``."""
    r = int(params.window_radius_px)
    u = int16_scale(params) if scale is None else scale
    chans = prefilter(gray, params)
    shape = (len(chans), gray.shape[1], hp + 2 * r + K.LANES)  # LANES spare rows: whole vectors
    dtype = np.int16 if u else np.float32
    if out is None or any(o.shape != shape or o.dtype != dtype for o in out):
        out = [np.empty(shape, dtype) for _ in range(3)]
    for c, (img, weight) in enumerate(chans):
        K.envelope_cols(cv2.transpose(np.ascontiguousarray(img)), np.float32(HALF_GRAY * weight * (u or 1)), r,
                        *(o[c] for o in out))
    return out


def _post_rows(raw_t, params: DepthParams, y0: int, y1: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows y0..y1-1 of the post-processed map from the kernel's outputs ``raw_t`` = (disparity,
    flags, margin), (H, W) each: invalid pixels (BT occlusions, failed LR check) removed, the
    vertical median (over the whole map's rows, so bands give the whole map's values), holes
    filled; and the confidence. (y1 - y0, W) float32 each."""
    p = params
    disp_px, flags, margin = raw_t
    need = (K.FLAG_ON_PATH if p.occluded_invalid else 0) | (K.FLAG_LR_OK if p.lr_check else 0)
    disp = np.empty((y1 - y0, disp_px.shape[1]), np.float32)
    conf = np.empty_like(disp)
    post_rows(disp_px, flags, margin, y0, y1, np.uint8(need), int(p.median), np.float32(1.0 / _units(p)),
              np.float32(p.confidence_margin), disp, conf)
    if p.fill and not p.segment_smoothing:
        disp = fill_holes(disp)
    return disp, conf


def max_dissimilarity(params: DepthParams) -> float:
    """Largest BT dissimilarity summed over the weighted channels, gray levels."""
    sobel = 2.0 * params.prefilter_cap
    return {"none": 255.0, "xsobel": sobel}.get(params.prefilter, sobel + 255.0 * params.intensity_weight)


COARSE_BIN_PX = 0.125  # coarse-to-fine percentiles are read off histograms with bins this wide, px


MIN_BLOCKS_PER_THREAD = 2  # smaller images (e.g. the coarse pass) run on one thread: hand-overs cost more
# a coarse pass of fewer row blocks than this per thread is overlapped with the full-size input
# preparation on a worker, which then also takes the coarse pass's last blocks
# (``_coarse_overlapped``; 2 threads, Middlebury pairs 320 px wide, 7-9 coarse blocks: speed-up
# 1.08-1.39 with the coarse pass split alone -> 1.24-1.44 with the coarse pass on the caller
# beside the preparation -> 2-8 % faster again, interleaved; 640 px wide, 14-18 coarse blocks:
# the coarse pass split over the threads is as fast or faster, 1.50-1.69 against 1.50-1.62)
OVERLAP_MAX_COARSE_BLOCKS = 6
BLOCK_FIXED_WORK = 2.0  # per-block work independent of its disparity range, in disparities
# preparing the kernel inputs of one full-size pixel (both images and the jumps) costs as much as
# the kernel's work on this many disparities of one row-block column (measured at 320x213: 0.5 ms
# against 61 ns per disparity and column of a coarse block)
FULL_PREP_WORK = 0.12
# two threads: each call's two kernel spans are timed, and each thread's seconds per unit of
# estimated work are averaged over the calls (weight of the newest) to place the next call's cut
# (consecutive calls of a stream, or a bench's repeats, see similar ranges; the work estimate
# misjudges some blocks, and on this VM the two vCPUs are not always equally fast). Handing the
# blocks out while the threads run instead (here and in the overlapped coarse pass; maps
# identical) measured no better, interleaved against this over 40 rounds at the six bench
# sizes: from both ends, a sub-band or half of what is left per claim, 0.97-1.03x the time;
# costliest sub-band first, the last one block by block, 0.97-1.02x
BALANCE_WEIGHT = 0.5


def _padded_rows(h: int) -> int:
    """Rows of an (H, W) image rounded up to whole row blocks (the kernel's Hp)."""
    return -(-h // K.LANES) * K.LANES


def _block_work(n_blocks: int, n_disp=None) -> np.ndarray:
    """(n_blocks + 1,) cumulative estimated work of the row blocks: a block's work ~ its number of
    disparities ``n_disp[b]`` + BLOCK_FIXED_WORK (all equal when None)."""
    work = np.ones(n_blocks) if n_disp is None else np.asarray(n_disp, float) + BLOCK_FIXED_WORK
    return np.concatenate([[0.0], np.cumsum(work)])


def _toward(old: float, new: float) -> float:
    """A running average of measured times: ``old`` moved BALANCE_WEIGHT of the way to ``new``."""
    return old + BALANCE_WEIGHT * (new - old)


def _blocks(n_blocks: int, n: int, n_disp=None, unit_s: tuple[float, float] | None = None) -> list[tuple[int, int]]:
    """Split row blocks into ``n`` spans of about equal estimated work (``_block_work``). With two
    spans and ``unit_s`` = (first, second) thread's seconds per unit of estimated work, the cut
    is the block boundary where the later of the two would finish first. The kernel's sub-bands
    are aligned groups of blocks whatever the split, so results do not depend on it."""
    n = max(1, min(int(n), n_blocks // MIN_BLOCKS_PER_THREAD))
    cum = _block_work(n_blocks, n_disp)
    if n == 2 and unit_s is not None:
        cut = 1 + int(np.argmin(np.maximum(cum[1:-1] * unit_s[0], (cum[-1] - cum[1:-1]) * unit_s[1])))
        return [(0, cut), (cut, n_blocks)]
    edges = [int(np.argmin(np.abs(cum - cum[-1] * k / n))) for k in range(n + 1)]
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def group_bounds(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-block disparity ranges widened to the union over each aligned group of
    SUBBAND_BLOCKS blocks (the kernel computes the costs of a group's blocks together, over one
    range: with grouped bounds each row's range is exactly its block's). (Measured, not kept:
    costs over the union but each block's DP over its own range, 12-30 % narrower, took 0.97-1.03x
    the time on one thread, and bad-2 rose on five of the six Middlebury cases, by up to 0.3 %
    at motorcycle@640: the union is a useful margin.)"""
    g = K.SUBBAND_BLOCKS
    lo, hi = np.array(lo, np.int64), np.array(hi, np.int64)
    if lo.size == 0:
        return lo, hi
    starts = np.arange(0, lo.size, g)
    sizes = np.diff(np.append(starts, lo.size))
    return np.repeat(np.minimum.reduceat(lo, starts), sizes), np.repeat(np.maximum.reduceat(hi, starts), sizes)


EXACT_LIMIT = 2 ** 23  # |phi|, |psi'| below this keep the kernel's float32 sums exact


class _KernelJob:
    """One kernel call of a matcher on prepared inputs, runnable in row-block spans by any threads
    (each span with its own scratch slot); ``outputs()`` once every block has run."""

    def __init__(self, m: "BTDPMatcher", shape: tuple[int, int], bounds, inputs):
        p = m.params
        h, w = shape
        nd = int(p.ndisp)
        r = int(p.window_radius_px)
        u = _units(p)
        if w * u * max(max_dissimilarity(p), p.kappa_r) >= EXACT_LIMIT:
            raise ValueError(f"image width {w} px with window radius {r} px is too large for exact "
                             "float32 costs; use a smaller window_radius_px or downscale")
        n_blocks = -(-h // K.LANES)
        hp = n_blocks * K.LANES
        if bounds is None:  # (the full range: already grouped)
            self.lo, self.hi = np.zeros(n_blocks, np.int64), np.full(n_blocks, nd, np.int64)
        else:
            blk_lo, blk_hi = (np.ascontiguousarray(b, np.int64) for b in bounds)
            if blk_lo.shape != (n_blocks,) or blk_hi.shape != (n_blocks,) or not (
                    (0 <= blk_lo).all() and (blk_lo < blk_hi).all() and (blk_hi <= nd).all()):
                raise ValueError(f"bounds must be two ({n_blocks},) int arrays with 0 <= lo < hi <= ndisp")
            self.lo, self.hi = group_bounds(blk_lo, blk_hi)
        self.n_blocks, self.n_disp = n_blocks, self.hi - self.lo
        self.m, self.h, self.w = m, h, w
        self.inputs = inputs
        self.unit = 1.0 / m.int16_scale if m.int16_scale else 1.0  # (int16 images hold U times the values)
        if m._out is None or m._out[0].shape != (hp, w):  # reused across calls
            m._out = (np.empty((hp, w), np.float32), np.empty((hp, w), np.uint8), np.empty((hp, w), np.float32))
        self.args = (nd, r, float(round(p.kappa_r * u)),
                     float(round(p.kappa_slant * u)) if p.kappa_slant >= 0 else -1.0,
                     float(round(p.kappa_occ * u)), int(p.lr_tol_px), bool(p.subpixel), SOLVERS[p.dp_solver])

    def reserve(self, n_slots: int) -> None:
        """Scratch for ``n_slots`` spans running at once (kept by the matcher across calls): per
        slot the cost volume, of the kernel images' dtype, and φ, float32."""
        m = self.m
        nd = int(m.params.ndisp)
        dtype = np.int16 if m.int16_scale else np.float32
        need = K.volume_size(self.w, nd), K.work_size(self.w, nd)
        if len(m._work) < n_slots or any(v.size < need[0] or v.dtype != dtype or f.size < need[1]
                                         for v, f in m._work[:n_slots]):
            m._work = [(np.empty(need[0], dtype), np.empty(need[1], np.float32)) for _ in range(n_slots)]

    def run(self, b0: int, b1: int, slot: int) -> None:
        """Row blocks b0 <= b < b1 with scratch ``slot`` (releases the GIL)."""
        (l2, lmin, lmax), (r2, rmin, rmax), jump = self.inputs
        nd, r, kr, ks, start, lr_tol, subpixel, solver = self.args
        disp, flags, margin = self.m._out
        K.scanline_dp_blocks(l2, lmin, lmax, r2, rmin, rmax, self.unit, jump, b0, b1, nd, self.lo, self.hi, r, kr, ks,
                             start, lr_tol, subpixel, solver, disp, flags, margin, *self.m._work[slot])

    def outputs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(disparity px, flags, margin), (H, W) each: views of the matcher's output buffers, valid
        until its next call."""
        h = self.h
        return tuple(a[:h] for a in self.m._out)


class BTDPMatcher:
    """Birchfield–Tomasi scanline DP on aggregated BT dissimilarity; reusable (keeps its threads)."""

    def __init__(self, params: DepthParams = DepthParams()):
        # (the parameters' own check, DepthParams.__post_init__, refused bad values already)
        self._row_scale = int(params.coarse_row_scale)
        self.params = params
        self.int16_scale = int16_scale(params)  # U of the kernel images, 0 = float32 (see int16_scale)
        self._pool = ThreadPoolExecutor(params.threads) if params.threads > 1 else None
        self._work = []  # per-thread kernel scratch, reused across calls (see K.work_size)
        self._prep = [None, None]  # kernel images of the left and right image, reused
        self._out = None  # kernel outputs, reused
        self._lock = threading.Lock()  # one call at a time uses the scratch
        self._coarse = None  # the half-size matcher (itself coarse-to-fine), made on first use
        self._unit_s, self._unit_shape = None, None  # two threads: s per unit of work of each span's thread (_blocks)
        self._overlap_s, self._overlap_shape = None, None  # _coarse_overlapped's timing model (_timed_overlap)
        self._overlap_units = True  # (that model is still the estimate in work units)
        self._warm = False  # the first call's timings are not learnt from (numba loads its code then)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None
        if self._coarse is not None:
            self._coarse.close()

    def coarse_bounds(self, left_gray: np.ndarray, right_gray: np.ndarray,
                      parallel: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Per row block (LANES rows) disparity range [lo, hi) px for the full-resolution DP, from
        a full-range BT-DP of the pair at 1/COARSE_SCALE size: the block's rows (±
        coarse_row_margin_px) of the valid coarse disparities, scaled up, from their
        coarse_percentile-th percentile − coarse_margin_px to their (100 − coarse_percentile)-th
        + coarse_margin_px; the full range where the coarse pass has no valid pixel. ``parallel``:
        the coarse pass may use the matcher's threads (else it runs on the calling thread)."""
        lc, rc = self._coarse_pair(left_gray, right_gray)
        return self._bounds_from_coarse(self._coarse.compute(lc, rc, parallel)[0], left_gray.shape)

    def _coarse_pair(self, left_gray: np.ndarray, right_gray: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The pair at 1/COARSE_SCALE width and 1/coarse_row_scale height, (ceil(H/rs), ceil(W/2))
        uint8; makes the coarse matcher (full range of the halved disparities, no hole filling; if
        it is itself coarse-to-fine, its own coarse pass halves the rows as the columns) on first use."""
        h, w = left_gray.shape
        rs = self._row_scale
        size = (max(2, -(-w // COARSE_SCALE)), max(2, -(-h // rs)))
        self._coarse_matcher()
        return tuple(_block_means(img, size, rs) for img in (left_gray, right_gray))

    def _coarse_matcher(self) -> "BTDPMatcher":
        """The coarse pass's matcher (see ``_coarse_pair``), made on first use."""
        if self._coarse is None:
            nd = int(self.params.ndisp)
            self._coarse = BTDPMatcher(replace(self.params, fill=False, ndisp=max(2, -(-nd // COARSE_SCALE) + 1),
                                               coarse_row_scale=COARSE_SCALE))
        return self._coarse

    def _bounds_from_coarse(self, coarse_px: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """``coarse_bounds`` from the coarse disparity map (coarse px, NaN = invalid) of an
        image of ``shape`` (H, W): per row block, ``block_bounds`` (grouped as ``group_bounds``)."""
        p = self.params
        h = shape[0]
        # (a coarse pixel covers 2 columns and row_scale rows: ``_block_means``)
        dc = np.ascontiguousarray(coarse_px * np.float32(COARSE_SCALE), np.float32)
        n_blocks = -(-h // K.LANES)
        lo, hi = np.empty(n_blocks, np.int64), np.empty(n_blocks, np.int64)
        block_bounds(dc, h, K.LANES, int(p.coarse_row_margin_px), self._row_scale, float(p.coarse_percentile),
                     COARSE_BIN_PX, int(p.coarse_margin_px), int(p.ndisp), K.SUBBAND_BLOCKS, lo, hi)
        return lo, hi

    def _run_spans(self, spans, run) -> None:
        """run(i) for every span; the calling thread takes span 0 (one thread hand-over fewer)."""
        if self._pool is None or len(spans) == 1:
            for i in range(len(spans)):
                run(i)
        else:
            others = [self._pool.submit(run, i) for i in range(1, len(spans))]
            run(0)
            for f in others:
                f.result()

    def raw(self, left_gray: np.ndarray, right_gray: np.ndarray, bounds=None) -> RawDP:
        """Run the kernel on (H, W) uint8 gray images (no post-processing). bounds: None (all
        blocks search 0..ndisp-1) or (lo, hi), (ceil(H / LANES),) int arrays: the disparities
        lo[b] <= d < hi[b] searched by row block b (see ``coarse_bounds``), widened by
        ``group_bounds``."""
        with self._lock:  # one call at a time: the matcher's buffers are reused
            return self._raw(left_gray, right_gray, bounds)

    def _inputs(self, left_gray: np.ndarray, right_gray: np.ndarray, hp: int, parallel: bool = True):
        """Kernel images of both images and the transposed jump penalties (into the reused
        buffers); with ``parallel`` and a pool, the right image and the jumps on workers."""
        p = self.params
        if self._pool is None or not parallel:
            left = self._prep[0] = _prepare(left_gray, p, hp, self._prep[0], self.int16_scale)
            right = self._prep[1] = _prepare(right_gray, p, hp, self._prep[1], self.int16_scale)
            return left, right, jump_penalties(left_gray, p, hp)
        # (numba and OpenCV release the GIL) the right image on a worker, the left one and the
        # jumps (a fifth of an image's preparation) here: two threads, as many as the kernel's
        right_job = self._pool.submit(_prepare, right_gray, p, hp, self._prep[1], self.int16_scale)
        left = self._prep[0] = _prepare(left_gray, p, hp, self._prep[0], self.int16_scale)
        jump = jump_penalties(left_gray, p, hp)
        right = self._prep[1] = right_job.result()
        return left, right, jump

    def _raw(self, left_gray: np.ndarray, right_gray: np.ndarray, bounds=None) -> RawDP:
        disp, flags, margin = (a.copy() for a in self._raw_t(left_gray, right_gray, bounds))
        margin *= np.float32(1.0 / _units(self.params))
        return RawDP(disp, (flags & K.FLAG_ON_PATH) > 0, (flags & K.FLAG_LR_OK) > 0, margin)

    def _raw_t(self, left_gray: np.ndarray, right_gray: np.ndarray, bounds=None, inputs=None,
               parallel: bool = True, after_span=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The kernel's outputs, back in image layout: disparity px (float32), flags (uint8,
        FLAG_*) and margin (float32, kernel cost units), (H, W) each. ``after_span(i, rows,
        outputs)``: called by the thread of span i once its blocks are done, ``rows`` the
        [(row0, row1)] image rows of every span, ``outputs`` as returned (only span i's rows
        are final then)."""
        if inputs is None:
            inputs = self._inputs(left_gray, right_gray, _padded_rows(left_gray.shape[0]), parallel)
        job = _KernelJob(self, left_gray.shape, bounds, inputs)
        if self._unit_shape != left_gray.shape:  # (a new image size starts from the estimate alone)
            self._unit_shape, self._unit_s = left_gray.shape, None
        spans = _blocks(job.n_blocks, self.params.threads if parallel else 1, job.n_disp, self._unit_s)
        job.reserve(len(spans))
        took = [0.0] * len(spans)

        rows = [(b0 * K.LANES, min(b1 * K.LANES, left_gray.shape[0])) for b0, b1 in spans]

        def run(i):
            t0 = time.perf_counter()
            job.run(spans[i][0], spans[i][1], i)
            took[i] = time.perf_counter() - t0
            if after_span is not None:
                after_span(i, rows, job.outputs())

        self._run_spans(spans, run)
        if len(spans) == 2 and min(took) > 0 and self._warm:
            cum = _block_work(job.n_blocks, job.n_disp)
            cut = spans[0][1]
            seen = (took[0] / cum[cut], took[1] / (cum[-1] - cum[cut]))
            prev = seen if self._unit_s is None else self._unit_s
            self._unit_s = tuple(_toward(a, b) for a, b in zip(prev, seen))
        return job.outputs()

    def _uses_coarse_to_fine(self, width_px: int) -> bool:
        """Whether ``compute`` bounds the disparities of an image this wide by a coarse pass."""
        p = self.params
        return bool(p.coarse_to_fine and width_px >= max(p.coarse_min_width_px, COARSE_MIN_WIDTH_PX))

    def compute(self, left_gray: np.ndarray, right_gray: np.ndarray,
                parallel: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """(disparity_px (H, W) float32 NaN = invalid, confidence (H, W) float32 in [0, 1]).
        ``parallel``: use the matcher's threads (False: everything on the calling thread; the maps
        are the same either way)."""
        p = self.params
        h = left_gray.shape[0]
        c2f = self._uses_coarse_to_fine(left_gray.shape[1])
        pool = self._pool if parallel else None
        with self._lock:
            if c2f and pool is not None and -(-h // (self._row_scale * K.LANES)) < OVERLAP_MAX_COARSE_BLOCKS * p.threads:
                # a small coarse pass splits badly over the threads on its own: a worker prepares
                # the full-size kernel images, which do not depend on it, then takes its last blocks
                bounds, inputs = self._coarse_overlapped(left_gray, right_gray, pool)
            else:
                bounds = self.coarse_bounds(left_gray, right_gray, parallel) if c2f else None
                inputs = None
            if pool is None or p.segment_smoothing:
                raw_t = self._raw_t(left_gray, right_gray, bounds, inputs, parallel=parallel)
                out = self._finish(raw_t, left_gray)
            else:
                out = self._raw_finished(left_gray, right_gray, bounds, inputs)
            self._warm = True
            return out

    def _raw_finished(self, left_gray: np.ndarray, right_gray: np.ndarray, bounds, inputs
                      ) -> tuple[np.ndarray, np.ndarray]:
        """``_raw_t`` then ``_finish`` (no segment smoothing) with the threads: each span's thread
        post-processes its own rows as soon as its blocks are done, but for the rows within the
        vertical median's radius of a cut between spans, which need both sides and follow once
        all are done (the maps are those of ``_finish``: the median reads the whole map's rows,
        the hole filling works row by row). (Session 17: post-processing the map in two bands
        after the kernel left one thread idle while the other finished its span, and cost more
        than doing it on one thread at 320 px.)"""
        p = self.params
        h, w = left_gray.shape
        disp, conf = np.empty((h, w), np.float32), np.empty((h, w), np.float32)
        r = max(int(p.median), 1) // 2

        def rows_into(raw_t, y0, y1):
            if y1 > y0:
                disp[y0:y1], conf[y0:y1] = _post_rows(raw_t, p, y0, y1)

        cuts = []  # first rows of the spans after the first

        def after_span(i, rows, raw_t):
            y0, y1 = rows[i]
            if i == 0:
                cuts[:] = [a for a, _ in rows[1:]]
            rows_into(raw_t, y0 + (r if i > 0 else 0), y1 - (r if i < len(rows) - 1 else 0))

        raw_t = self._raw_t(left_gray, right_gray, bounds, inputs, after_span=after_span)
        for a in cuts:
            rows_into(raw_t, max(a - r, 0), min(a + r, h))
        return disp, conf

    def _finish(self, raw_t, left_gray: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``compute``'s maps from the kernel's outputs on this thread: post-processing, segment
        smoothing, hole filling (with threads, ``_raw_finished`` overlaps the post-processing with
        the kernel instead)."""
        p = self.params
        h = left_gray.shape[0]
        if p.segment_smoothing:  # (segments span the image: one band)
            disp, conf = _post_rows(raw_t, p, 0, h)
            from casnav.stereo.segmentation import segment_smooth
            disp = segment_smooth(disp, left_gray, p)
            return (fill_holes(disp) if p.fill else disp), conf
        return _post_rows(raw_t, p, 0, h)

    def _timed_overlap(self, took: dict) -> list[float]:
        """``_coarse_overlapped``'s timing model after a call that measured ``took`` (some of: pc,
        pw the two preparations in s; uc, uw each thread's s per unit of coarse kernel work):
        averaged into the previous one (BALANCE_WEIGHT); a first call's model, in estimated work
        units, is replaced by what was measured. A call whose split gave one thread no coarse
        block measured one per-unit speed only: the other thread, running the same kernel, is
        taken to be as fast (otherwise a first split that puts every block on one side would
        never be measured out of the estimate)."""
        model = list(self._overlap_s)
        took = dict(took)
        if self._overlap_units and ("uc" in took) != ("uw" in took):
            took["uw" if "uc" in took else "uc"] = took.get("uc", took.get("uw"))
        if self._overlap_units and len(took) < 4:
            return model
        for i, key in enumerate(("pc", "pw", "uc", "uw")):
            if key in took:
                model[i] = took[key] if self._overlap_units else _toward(model[i], took[key])
        self._overlap_units = False
        return model

    def _coarse_overlapped(self, left_gray: np.ndarray, right_gray: np.ndarray, pool):
        """(bounds, full-size kernel inputs) with the work on two threads: a worker prepares the
        full-size inputs and then runs the last row blocks of the coarse kernel, while this thread
        prepares the coarse pass (its inputs and, when it is itself coarse-to-fine, its own
        coarse bounds on this thread alone) and runs its first blocks, the split balancing the
        two: on a first call by the estimate (``FULL_PREP_WORK``), then by the timings of the
        previous calls (``_timed_overlap``). The bounds are those of ``coarse_bounds``.
        (Until session 17 a coarse pass that is itself coarse-to-fine, at 640 px, ran whole on
        this thread while the worker, its preparation done, waited 4-5 ms for it. Tried then and
        not kept: the coarse right image prepared on the worker before the full-size inputs, to
        shorten this thread's chain at 320 px: Aloe@320 8.2-8.5 -> 9.8-9.9 ms, the worker's
        part then ran longer than this thread's.)"""
        h, w = left_gray.shape
        hp = _padded_rows(h)
        cm = self._coarse_matcher()
        with cm._lock:
            coarse_ready = threading.Event()
            took = {}
            state = {}  # "job" and "k", set by this thread before coarse_ready

            def worker():
                t0 = time.perf_counter()
                inputs = self._inputs(left_gray, right_gray, hp, False)
                took["pw"] = time.perf_counter() - t0
                coarse_ready.wait()
                job, k = state.get("job"), state.get("k")
                if job is not None and job.inputs is not None and k < job.n_blocks:  # (None: this thread failed)
                    t2 = time.perf_counter()
                    job.run(k, job.n_blocks, 1)
                    took["uw"] = (time.perf_counter() - t2) / (state["cum"][-1] - state["cum"][k])
                return inputs

            full = pool.submit(worker)  # (first: its work does not depend on the coarse pair)
            t0 = time.perf_counter()
            try:
                lc, rc = self._coarse_pair(left_gray, right_gray)
                inner = cm.coarse_bounds(lc, rc, parallel=False) if cm._uses_coarse_to_fine(lc.shape[1]) else None
                job = _KernelJob(cm, lc.shape, inner, None)  # (its inputs follow below)
                job.reserve(2)
                cum = _block_work(job.n_blocks, job.n_disp) * lc.shape[1]  # (per pixel column, as the prep)
                if self._overlap_shape != (h, w):  # this thread: coarse prep + blocks [0, k); the
                    prep = FULL_PREP_WORK * h * w  # worker: full prep (4x the coarse one) + [k, n)
                    self._overlap_shape, self._overlap_s = (h, w), [prep / (COARSE_SCALE * self._row_scale), prep, 1.0, 1.0]
                    self._overlap_units = True
                pc, pw, uc, uw = self._overlap_s  # (seconds, or estimated work units on a first call)
                k = int(np.argmin(np.maximum(pc + uc * cum, max(pc, pw) + uw * (cum[-1] - cum))))
                job.inputs = cm._inputs(lc, rc, _padded_rows(lc.shape[0]), parallel=False)
                state.update(job=job, k=k, cum=cum)
            except BaseException:
                coarse_ready.set()
                wait([full])  # (the worker is done with the reused buffers before this call gives up)
                raise
            coarse_ready.set()
            t1 = time.perf_counter()
            took["pc"] = t1 - t0
            if k > 0:
                job.run(0, k, 0)
                took["uc"] = (time.perf_counter() - t1) / cum[k]
            inputs = full.result()
            coarse_px = cm._finish(job.outputs(), lc)[0]
            if self._warm:
                self._overlap_s = self._timed_overlap(took)
        return self._bounds_from_coarse(coarse_px, (h, w)), inputs


def compute_disparity(left: np.ndarray, right: np.ndarray, params: DepthParams = DepthParams(),
                      matcher=None) -> tuple[np.ndarray, np.ndarray]:
    """Disparity of the left image of a rectified pair, without a rig.

    left, right: (H, W) uint8 gray or (H, W, 3) uint8 BGR, same size.
    Returns (disparity_px (H, W) float32 px NaN = invalid, confidence (H, W) float32 in [0, 1],
    0 = no support). ``matcher``: a ``BTDPMatcher`` to reuse (threads) for method "bt-dp".
    """
    check_pair(left, right)
    lg, rg = to_gray(left, "left"), to_gray(right, "right")
    if params.method == "bt-dp":
        m = matcher if matcher is not None else BTDPMatcher(params)
        try:
            return m.compute(lg, rg)
        finally:
            if matcher is None:
                m.close()
    if params.method == "sgbm":
        disp = sgbm_disparity(lg, rg, params)
        conf = np.where(np.isnan(disp), 0.0, 1.0).astype(np.float32)
        if params.fill:
            disp = fill_holes(disp)
        return disp, conf
    if params.method == "device":
        raise ValueError("depth method 'device' takes the camera's own disparity (DepthEstimator.compute "
                         "with device_disparity_px); compute_disparity computes 'bt-dp' or 'sgbm'")
    raise ValueError(f"unknown depth method {params.method!r}; use one of {', '.join(METHODS)}")
