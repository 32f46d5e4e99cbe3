"""numba kernels of the Birchfield–Tomasi scanline dynamic programme (pure: numpy, numba, math and
the lane vectors of ``casnav._simd``).

Units: costs are float32 holding multiples of 1/U *half gray levels* (intensities are doubled so
the half-pixel interpolation of Birchfield–Tomasi stays exact, and U·v is an even integer for
every channel value v: U = 4 for the default intensity weight 0.25), hence every sum is exact
while |φ| < 2^24 / U (the orchestration checks this). The kernel images (BT envelopes) are
either float32 in those units or, when every window sum fits (``disparity.int16_scale``),
int16 holding U times them: the dissimilarities and both box sums then run on int16 vectors
(twice the lanes per instruction). The cost volume holds those box sums in the images' dtype;
its readers make a cell's float32 cost, unit·sum − κ_r with unit = 1/U (``_match_cost``): the
same values either way.

The model of one scanline is Birchfield & Tomasi's (IJCV 1999): a sequence of matches
(x, x − δ) obeying ordering and uniqueness, costing Σ c(x, δ) + Σ jump penalties, with
c = window-aggregated BT dissimilarity − κ_r (the match reward) and one penalty per occlusion
(a left occlusion skips left pixels: δ increases; a right occlusion skips right pixels: δ
decreases); the penalty of a jump is that of the left pixel it lands on (the orchestration makes
it cheap at intensity edges only: BT's "discontinuities go with intensity edges"). Optional slant
transitions |Δδ| = 1 between neighbouring pixels cost κ_slant (< 0 disables them: pure BT).

Instead of back-tracking one path, the recurrence runs forwards (φ) and backwards (ψ′) and gives
min-marginals M(x, δ) = φ(x, δ) + ψ′(x, δ) − c(x, δ): the cost of the best sequence matching x at
δ. E* = min M is the optimum; x lies on an optimal path iff min_δ M(x, δ) = E*, otherwise BT's
model calls it occluded.

Layout: rows are processed in blocks of ``LANES`` scanlines that form the innermost (SIMD) axis,
so every step is a vector operation over LANES independent scanlines. Images are given
transposed, (W, Hq), with ``radius`` replicated rows above and enough below (see
``scanline_dp_blocks``).

Note: numba's on-disk cache keys a kernel on its own source file only; after editing
``casnav/_simd.py`` delete ``casnav/*/__pycache__/*.nbi`` so the kernels recompile.
"""

from __future__ import annotations

import numpy as np
from numba import njit, types
from numba.extending import overload

from casnav._simd import (LANES, vadd, vand, vdiv, vdouble, veq, vfill, vfloat, vgather, vgt, viota, vle, vlike, vload,
                          vlt, vmax, vmin, vmul, vsplat, vstore, vsub, vwhere, vzero)

# LANES (casnav._simd): scanlines per block, the innermost axis, one float32 vector
# (measured, not kept: 32 lanes with SUBBAND_BLOCKS = 2, the same 64-row cost groups and the
# same maps, ran 1-2 % faster on the six Middlebury cases and 0-2 % slower on the sim frames,
# interleaved in one process; the 6 % seen first came from 32-row coarse percentiles, narrower
# ranges that cost eval F1 0.002-0.008)
SUBBAND_BLOCKS = 4  # blocks whose costs are computed together (long SIMD loops over rows)
INF = np.float32(1e9)  # "impossible" cost; never reached by real sums (< 2^24)

FLAG_ON_PATH = np.uint8(1)  # pixel matched by an optimal scanline sequence
FLAG_LR_OK = np.uint8(2)  # left and right min-marginal winners agree
SOLVER_MARGINALS = 0  # forward–backward min-marginals (winner per pixel, LR check of marginals)
SOLVER_PATH = 1  # forward pass + backtracking of one optimal sequence (BT's own formulation)


def like(x, arr):
    """x in the element type of the array ``arr`` (in plain Python: x itself). In the kernels:
    a cast after each operation on int16 images (numba widens int16 arithmetic to int64, and the
    vectors to a quarter of their lanes); on float32 ones a no-op."""
    return x


@overload(like, inline="always")
def _like_impl(x, arr):
    if isinstance(arr, types.Array):
        cast = getattr(np, str(arr.dtype))
        return lambda x, arr: cast(x)
    return None


def scaled(u, scale, arr):
    """A uint8 pixel u times ``scale`` (float32) in the element type of the array ``arr``:
    integer arithmetic for integer arrays (scale is then an integer), float32 otherwise."""
    return u * scale


@overload(scaled, inline="always")
def _scaled_impl(u, scale, arr):
    if isinstance(arr, types.Array):
        cast = getattr(np, str(arr.dtype))
        if isinstance(arr.dtype, types.Integer):
            return lambda u, scale, arr: cast(np.int32(u) * np.int32(scale))
        return lambda u, scale, arr: cast(np.float32(u) * scale)
    return None


def halve(x, arr):
    """x / 2 in the element type of the array ``arr``: a shift for integers (the kernel images'
    integers are even where they are halved), x · ½ for floats (in plain Python: x / 2)."""
    return x / 2


@overload(halve, inline="always")
def _halve_impl(x, arr):
    if isinstance(arr, types.Array):
        cast = getattr(np, str(arr.dtype))
        if isinstance(arr.dtype, types.Integer):
            return lambda x, arr: cast(x >> 1)
        half = cast(0.5)
        return lambda x, arr: cast(x * half)
    return None


@njit(nogil=True, cache=True)
def envelope_cols(img_t, scale, radius, v, lo, hi):
    """One channel of the kernel images, built straight in the kernel's transposed layout.

    img_t: (W, H) uint8, the image transposed (row x = image column x). scale: float32, 2·weight·U
    (doubled intensities: half-pixel interpolation stays exact). v, lo, hi: (W, Hq) out, float32,
    or int16 when scale is an even integer (the values are then exact integers),
    Hq ≥ H + 2·radius: element (x, j) is image pixel (y = clamp(j − radius, 0, H − 1), x) (rows
    outside the image replicate); v = scale·img, lo/hi = min/max of v and its linearly
    interpolated half-pixel neighbours along the image row (x ± ½, borders replicate):
    Birchfield–Tomasi's envelope. Every loop runs over j, contiguous (SIMD); the neighbours
    x ± 1 are the adjacent rows of v. (Computed row-major and transposed by OpenCV, the same
    arrays took 1.5-2.5x as long: a 3-array scratch per call and six float transposes.)"""
    w, h = img_t.shape
    hq = v.shape[1]
    for x in range(w):
        src = img_t[x]
        vr = v[x]
        top = scaled(src[0], scale, v)
        bottom = scaled(src[h - 1], scale, v)
        for j in range(min(radius, hq)):
            vr[j] = top
        inner = vr[radius:min(radius + h, hq)]  # (indices of a range: an offset index such as
        for i in range(len(inner)):  # src[j - radius] is wrap-checked by numba and does not vectorise)
            inner[i] = scaled(src[i], scale, v)
        for j in range(radius + h, hq):
            vr[j] = bottom
    for x in range(w):  # (in the images' dtype: int16 arithmetic where they are int16)
        c = v[x]
        a = v[max(x - 1, 0)]
        b = v[min(x + 1, w - 1)]
        lr = lo[x]
        hr = hi[x]
        for j in range(hq):
            cj = c[j]
            aj = halve(like(cj + a[j], v), v)
            bj = halve(like(cj + b[j], v), v)
            lr[j] = min(cj, min(aj, bj))
            hr[j] = max(cj, max(aj, bj))


@njit(nogil=True, cache=True)
def jump_rows(gray, min_step, reach, base, far, out):
    """Occlusion penalty of a disparity jump landing on each pixel, row-major and edge-padded:
    out (Hp, W) float32, Hp >= H, row j = image row min(j, H − 1); ``base`` where the left image
    has a horizontal step |I(x) − I(x − 1)| >= min_step (int32 gray levels, x ≥ 1) within
    ``reach`` px (window fattening), else ``far``. gray: (H, W) uint8."""
    h, w = gray.shape
    edge = np.zeros(w, np.uint8)
    edge[0] = min_step <= 0  # (no left neighbour: a step of 0)
    near = np.empty(w, np.uint8)
    for j in range(min(h, out.shape[0])):
        row = gray[j]
        cur, prv, e = row[1:], row[:w - 1], edge[1:]  # (range indices only: offset indices
        for x in range(w - 1):  # such as row[x - 1] are wrap-checked by numba and do not vectorise)
            e[x] = abs(np.int32(cur[x]) - np.int32(prv[x])) >= min_step
        near[:] = edge
        for k in range(1, min(reach, w - 1) + 1):  # dilation along the row: loops over whole rows (SIMD)
            a, b = near[:w - k], edge[k:]
            for x in range(w - k):
                a[x] |= b[x]
            a, b = near[k:], edge[:w - k]
            for x in range(w - k):
                a[x] |= b[x]
        o = out[j]
        for x in range(w):
            o[x] = base if near[x] else far
    for j in range(h, out.shape[0]):
        out[j] = out[h - 1]


@njit(nogil=True, cache=True, fastmath=True)
def _column_rows(l2, lmin, lmax, r2, rmin, rmax, xc, j0, nrows, d0, nd, radius, raw, out):
    """Vertical (2r+1)-box sums of the BT dissimilarity (summed over the C = 1 or 2 channels)
    of column xc for the ``nrows`` rows starting at padded row j0 (nrows a multiple of LANES):
    out[δ − d0, i] = Σ_c Σ_{k≤2r} BT_c(j0 + i + k, xc, δ) for d0 ≤ δ < d0 + nd,
    right column max(xc − δ, 0). raw: (nrows + 2r rounded up to LANES,) scratch (the images must
    have those rows); out: (nd, nrows); raw and out of the images' dtype (float32 or int16).
    Lane vectors along the rows (``_simd``)."""
    nj = -(-(nrows + 2 * radius) // LANES) * LANES  # whole vectors (the images have the spare rows)
    nc, w, hq = l2.shape
    lf, lnf, lxf = l2.reshape(-1), lmin.reshape(-1), lmax.reshape(-1)
    rf, rnf, rxf = r2.reshape(-1), rmin.reshape(-1), rmax.reshape(-1)
    of = out.reshape(-1)
    la = xc * hq + j0  # channel 0 of the left column; channel nc - 1 at lb
    lb = ((nc - 1) * w + xc) * hq + j0
    for d in range(nd):
        xr = max(xc - d0 - d, 0)
        ra = xr * hq + j0
        rb = ((nc - 1) * w + xr) * hq + j0
        if nc == 2:  # the default (x-derivative + intensity): both channels in one pass
            for j in range(0, nj, LANES):
                vstore(raw, j, vadd(_bt_vector(lf, lnf, lxf, rf, rnf, rxf, la + j, ra + j),
                                    _bt_vector(lf, lnf, lxf, rf, rnf, rxf, lb + j, rb + j)))
        else:
            for j in range(0, nj, LANES):
                vstore(raw, j, _bt_vector(lf, lnf, lxf, rf, rnf, rxf, la + j, ra + j))
        o = d * out.shape[1]
        if radius == 2:  # the default window: one pass
            for i in range(0, nrows, LANES):
                vstore(of, o + i, vadd(vadd(vadd(vload(raw, i), vload(raw, i + 1)),
                                            vadd(vload(raw, i + 2), vload(raw, i + 3))), vload(raw, i + 4)))
        else:
            for i in range(0, nrows, LANES):
                v = vload(raw, i)
                for k in range(1, 2 * radius + 1):
                    v = vadd(v, vload(raw, i + k))
                vstore(of, o + i, v)


@njit(nogil=True, cache=True, fastmath=True, inline="always")
def _bt_vector(lf, lnf, lxf, rf, rnf, rxf, il, ir):
    """Birchfield–Tomasi dissimilarity of LANES rows: left value a at flat offset il against the
    right envelope at ir, and right value b against the left envelope: max(min(max(a − max_R,
    min_R − a), max(b − max_L, min_L − b)), 0)."""
    a = vload(lf, il)
    b = vload(rf, ir)
    return vmax(vmin(vmax(vsub(a, vload(rxf, ir)), vsub(vload(rnf, ir), a)),
                     vmax(vsub(b, vload(lxf, il)), vsub(vload(lnf, il), b))), vzero(a))


@njit(nogil=True, cache=True, inline="always")
def _valid_disparities(x, d0, nd):
    """Disparity indices 0 <= i < this are possible at column x (δ = d0 + i <= x)."""
    return max(min(nd, x + 1 - d0), 0)


@njit(nogil=True, cache=True, fastmath=True, inline="always")
def _match_cost(v, unit, kappa_r):
    """The match cost c(x, δ) of a cost-volume cell v (``_subband_cost``): unit·v − κ_r, float32
    in cost units (unit = 1/U for int16 images, 1 for float32 ones; exact either way)."""
    return np.float32(v) * unit - kappa_r


@njit(nogil=True, cache=True, fastmath=True, inline="always")
def _match_costs(cells, unit, kappa_r):
    """``_match_cost`` of a lane vector of cost-volume cells (as read by ``vload``/``vgather``):
    unit·v − κ_r, float32 (unit, kappa_r: float32 lane vectors)."""
    return vsub(vmul(vfloat(cells), unit), kappa_r)


@njit(nogil=True, cache=True, fastmath=True)
def _subband_cost(l2, lmin, lmax, r2, rmin, rmax, j0, nblk, d0, nd, radius, ring, acc, raw, vol):
    """Box-aggregated BT of ``nblk`` consecutive row blocks starting at padded row j0 (= first
    image row of the first block), disparities d0 ≤ δ < d0 + nd: vol[b, x, 1 + δ − d0, l] =
    the (2r+1)² sum, in the images' units (U times the cost units for int16 images), for
    δ ≤ x only (the cells of δ > x and the sentinel rows 0 and nd + 1 are not written: readers
    take ``_valid_disparities``; ``_match_cost`` makes a cell's cost), the horizontal box rolling
    over x with replicated borders. Scratch and vol of the images' dtype: ring (2r+2, nd,
    nblk·LANES); acc (nd, nblk·LANES); raw (nblk·LANES + 2r,); vol (≥ nblk, W, nd + 2, LANES).
    (Until session 20 the volume held float32 costs, INF in invalid cells: converting and
    writing twice the bytes took a third of this step, 14 of 43 ms at Aloe@640.)"""
    w = vol.shape[1]
    nl = vol.shape[3]
    n2 = vol.shape[2]
    nrows = nblk * nl
    k = 2 * radius + 2
    stride = acc.shape[1]  # rows of acc and of the ring's columns (nblk·LANES used)
    accf = acc.reshape(-1)
    volf = vol.reshape(-1)
    for xc in range(min(radius, w - 1) + 1):
        _column_rows(l2, lmin, lmax, r2, rmin, rmax, xc, j0, nrows, d0, nd, radius, raw, ring[xc % k])
    zero = vzero(vload(accf, 0))
    for d in range(nd):
        for i in range(d * stride, d * stride + nrows, LANES):
            vstore(accf, i, zero)
    for t in range(-radius, radius + 1):
        sl = ring[min(max(t, 0), w - 1) % k].reshape(-1)
        for d in range(nd):
            for i in range(d * stride, d * stride + nrows, LANES):
                vstore(accf, i, vadd(vload(accf, i), vload(sl, i)))
    for x in range(w):
        if x > 0:
            xn = x + radius
            if xn <= w - 1:
                _column_rows(l2, lmin, lmax, r2, rmin, rmax, xn, j0, nrows, d0, nd, radius, raw, ring[xn % k])
            sa = ring[min(xn, w - 1) % k].reshape(-1)
            sr = ring[max(x - radius - 1, 0) % k].reshape(-1)
            for d in range(nd):
                for i in range(d * stride, d * stride + nrows, LANES):
                    vstore(accf, i, vadd(vload(accf, i), vsub(vload(sa, i), vload(sr, i))))
        top = _valid_disparities(x, d0, nd)
        for b in range(nblk):
            dst = ((b * w + x) * n2 + 1) * nl
            for d in range(top):
                vstore(volf, dst + d * nl, vload(accf, d * stride + b * nl))


@njit(nogil=True, cache=True, fastmath=True)
def _forward(cost, unit, kappa_r, d0, jump, ks, st, phi, diag, estar, endx):
    """phi[x, 1 + δ, l] = best cost of a sequence of scanline l whose last match is (x, δ);
    estar[l] = the optimum E* of scanline l (a sequence ending at x < W − 1 pays st once more);
    endx[l] (int32) = the first column where an optimal sequence ends.

    cost: (W, nd+2, LANES) cost volume (``_subband_cost``; disparities d0 + index; its cells by
    ``_match_cost``), phi: (W, nd+2, LANES) float32. jump: (W, LANES) float32 penalty of a jump
    landing on x. ks: slant cost (INF = off); st: cost of skipping pixels before the first match.
    Scratch: diag (nd+2, LANES) float32.

    Each column is one pass over δ, descending, on whole lane vectors (``_simd``): (x, δ) is
    entered from (x−1, δ), a slant step from (x−1, δ ± 1), a right occlusion (the running
    minimum of φ(x−1, δ′ > δ), kept in registers), a left occlusion (diag[δ] = min over k ≥ 1
    of φ(x−1−k, δ−k), updated in place: δ − 1 is still the previous column's) or a start (st).
    (Until session 27 three loop nests per column over 16-element lane loops, which LLVM ran as
    scalar code: 4.5-5.5x the time, the same φ.)
    """
    w, n2, nl = cost.shape
    nd = n2 - 2
    cf = cost.reshape(-1)
    pf = phi.reshape(-1)
    jf = jump.reshape(-1)
    dg = diag.reshape(-1)
    col = n2 * LANES
    inf = vsplat(INF)
    vun = vsplat(unit)
    vkr = vsplat(kappa_r)
    vks = vsplat(ks)
    vst = vsplat(st)
    for j in range(col):
        dg[j] = INF
    top = _valid_disparities(0, d0, nd)
    for d in range(n2):
        c = _match_costs(vload(cf, d * LANES), vun, vkr)
        vstore(pf, d * LANES, vmin(c, inf) if 1 <= d <= top else inf)
    es = inf  # E* so far, and where its sequence ends
    ex = vfill(0, endx)
    for x in range(1, w):
        top = _valid_disparities(x, d0, nd)
        prv = (x - 1) * col
        pp = (x - 2) * col
        cur = x * col
        p = vload(jf, x * LANES)
        run = inf  # min of phi[x-1, δ'] over δ' > δ
        pq = inf  # phi[x-1, δ+1]
        p0 = vload(pf, prv + nd * LANES)  # phi[x-1, δ]
        for d in range(nd, 0, -1):
            pm = vload(pf, prv + (d - 1) * LANES)  # phi[x-1, δ-1]
            g = inf
            if x > 1 and d > 1:
                g = vmin(vload(pf, pp + (d - 1) * LANES), vload(dg, (d - 1) * LANES))
                vstore(dg, d * LANES, g)
            if d <= top:
                best = vmin(vmin(p0, vadd(vmin(pm, pq), vks)), vmin(vadd(vmin(run, g), p), vst))
                c = _match_costs(vload(cf, cur + d * LANES), vun, vkr)
                vstore(pf, cur + d * LANES, vmin(vadd(best, c), inf))
            else:
                vstore(pf, cur + d * LANES, inf)
            run = vmin(run, p0)
            pq = p0
            p0 = pm
        vstore(pf, cur, inf)
        vstore(pf, cur + (nd + 1) * LANES, inf)
        e = vadd(run, vst)  # run = min_δ phi[x-1]: a sequence may end there (and pay st)
        better = vlt(e, es)
        es = vwhere(better, e, es)
        ex = vwhere(better, vfill(x - 1, endx), ex)
    for d in range(1, nd + 1):  # sequences ending at the last pixel skip nothing
        e = vload(pf, (w - 1) * col + d * LANES)
        better = vlt(e, es)
        es = vwhere(better, e, es)
        ex = vwhere(better, vfill(w - 1, endx), ex)
    vstore(estar, 0, es)
    vstore(endx, 0, ex)


@njit(nogil=True, cache=True, fastmath=True)
def _decide_column(x, d0, cost, unit, kappa_r, phi, cur, es, mcol, right_val, right_best, win, best_m, margin):
    """Min-marginals of column x relative to E* (``es``, a lane vector; exact float32 while |φ|,
    |ψ′| < 2^23); per lane: winner, best, margin to the best |δ − δ*| > 1; the right image's
    running winners (ties: largest δ, since x runs backwards). Disparities relative to d0
    (δ = d0 + index); a column with no disparity (x < d0) gets winner 0, best and margin INF.
    Lane vectors (``_simd``); mcol (nd, LANES) float32 scratch."""
    n2 = cost.shape[1]
    nd = n2 - 2
    col = n2 * LANES
    top = _valid_disparities(x, d0, nd)
    cf = cost.reshape(-1)
    pf = phi.reshape(-1)
    cu = cur.reshape(-1)
    mf = mcol.reshape(-1)
    rvf = right_val.reshape(-1)
    rbf = right_best.reshape(-1)
    wf = win.reshape(-1)
    inf = vsplat(INF)
    vun = vsplat(unit)
    vkr = vsplat(kappa_r)
    best = inf
    at = vfill(0, wf)
    for d in range(top):
        c = _match_costs(vload(cf, x * col + (d + 1) * LANES), vun, vkr)
        m = vadd(vsub(vload(pf, x * col + (d + 1) * LANES), es), vsub(vload(cu, (d + 1) * LANES), c))
        vstore(mf, d * LANES, m)
        lower = vlt(m, best)
        best = vwhere(lower, m, best)
        at = vwhere(lower, vfill(d, wf), at)
        y = (x - d0 - d) * LANES
        rv = vload(rvf, y)
        lower = vlt(m, rv)
        vstore(rvf, y, vwhere(lower, m, rv))
        vstore(rbf, y, vwhere(lower, vfill(d, rbf), vload(rbf, y)))
    second = inf
    lo = vsub(at, vfill(1, wf))
    hi = vadd(at, vfill(1, wf))
    for d in range(top):
        dv = vfill(d, wf)
        near = vand(vle(lo, dv), vle(dv, hi))
        second = vwhere(near, second, vmin(second, vload(mf, d * LANES)))
    vstore(wf, x * LANES, at)
    vstore(best_m.reshape(-1), x * LANES, best)
    vstore(margin.reshape(-1), x * LANES, vsub(second, best) if top > 0 else inf)


@njit(nogil=True, cache=True, fastmath=True)
def _backward_decide(d0, cost, unit, kappa_r, phi, estar, jump, ks, en, ps_a, ps_b, ps_c, diag, mcol, right_val,
                     right_best, win, best_m, margin):
    """Backward recurrence ψ′ (kept for three columns only: ps_a, ps_b, ps_c, (nd+2, LANES)
    float32) fused with the per-column decision (``_decide_column``). Each column is one pass
    over δ, ascending, on lane vectors: the right occlusion's running minimum of the next
    column over δ′ < δ in registers, the left occlusion's diagonal minimum (diag, (nd+2, LANES)
    float32 scratch) updated in place (δ + 1 still holds the previous column's)."""
    w, n2, nl = cost.shape
    nd = n2 - 2
    col = n2 * LANES
    cf = cost.reshape(-1)
    jf = jump.reshape(-1)
    dg = diag.reshape(-1)
    rvf = right_val.reshape(-1)
    rbf = right_best.reshape(-1)
    inf = vsplat(INF)
    vun = vsplat(unit)
    vkr = vsplat(kappa_r)
    vks = vsplat(ks)
    ven = vsplat(en)
    es = vload(estar, 0)
    for j in range(col):
        dg[j] = INF
    for j in range(w * LANES):
        rvf[j] = INF
        rbf[j] = 0
    cur = ps_a.reshape(-1)
    nxt = ps_b.reshape(-1)
    nn = ps_c.reshape(-1)
    top = _valid_disparities(w - 1, d0, nd)
    for d in range(n2):
        c = _match_costs(vload(cf, (w - 1) * col + d * LANES), vun, vkr)
        vstore(cur, d * LANES, vmin(c, inf) if 1 <= d <= top else inf)
    _decide_column(w - 1, d0, cost, unit, kappa_r, phi, ps_a, es, mcol, right_val, right_best, win, best_m, margin)
    for x in range(w - 2, -1, -1):
        nn, nxt, cur = nxt, cur, nn
        top = _valid_disparities(x, d0, nd)
        p = vload(jf, (x + 1) * LANES)
        q = vload(jf, (x + 2) * LANES) if x < w - 2 else inf
        run = inf  # min of psi'[x+1, δ'] over δ' < δ (right occlusion)
        pm = vload(nxt, 0)  # psi'[x+1, δ-1]
        p0 = vload(nxt, LANES)  # psi'[x+1, δ]
        for d in range(1, nd + 1):
            pq = vload(nxt, (d + 1) * LANES)  # psi'[x+1, δ+1]
            pref = run
            run = vmin(run, p0)
            if x < w - 2 and d < nd:  # left occlusion: diag[δ] = min_{k≥1} jump[x+1+k] + psi'[x+1+k, δ+k]
                g = vmin(vadd(vload(nn, (d + 1) * LANES), q), vload(dg, (d + 1) * LANES))
                vstore(dg, d * LANES, g)
            else:
                g = vload(dg, d * LANES)
            if d <= top:
                best = vmin(vmin(p0, vadd(vmin(pm, pq), vks)), vmin(vmin(vadd(pref, p), g), ven))
                c = _match_costs(vload(cf, x * col + d * LANES), vun, vkr)
                vstore(cur, d * LANES, vmin(vadd(best, c), inf))
            else:
                vstore(cur, d * LANES, inf)
            pm = p0
            p0 = pq
        vstore(cur, 0, inf)
        vstore(cur, (nd + 1) * LANES, inf)
        _decide_column(x, d0, cost, unit, kappa_r, phi, cur.reshape((n2, LANES)), es, mcol, right_val, right_best,
                       win, best_m, margin)


@njit(nogil=True, cache=True, fastmath=True, inline="always")
def _parabola(cf, base, bdl, d0, x, nd, refine, unit, kappa_r):
    """(disparity px (float32 vector), curvature c(δ−1) − 2c(δ) + c(δ+1) (float64 vector), mask of
    the lanes where it is defined) of the match indices bdl (int32 vector, δ = d0 + bdl,
    0 <= bdl < nd) at column x; cf: the flat cost volume, base: the flat offset of column x
    (cells by ``_match_cost``, gathered from each lane's own disparity). With ``refine`` (a
    mask: all lanes or none) the disparity is refined by the parabola through the three costs
    where the curvature is defined and positive (where it is not, the values read are not used:
    they may be cells the volume leaves unset). As the scalar code did: the curvature, the
    quotient and the sum in float64, rounded once to float32."""
    zero = vzero(bdl)
    idx = vadd(vmul(bdl, vlike(LANES, bdl)), viota())
    vun = vsplat(unit)
    vkr = vsplat(kappa_r)
    cm = _match_costs(vgather(cf, base, idx), vun, vkr)
    c0 = _match_costs(vgather(cf, base + LANES, idx), vun, vkr)
    cp = _match_costs(vgather(cf, base + 2 * LANES, idx), vun, vkr)
    dzero = vdouble(vsplat(0.0))
    half = vsplat(0.5)
    den = vadd(vsub(vdouble(cm), vadd(vdouble(c0), vdouble(c0))), vdouble(cp))
    inside = vand(vand(vgt(bdl, zero), vlt(bdl, vlike(nd - 1, bdl))),
                  vle(vadd(bdl, vlike(d0 + 1, bdl)), vlike(x, bdl)))
    sp = vand(vand(inside, vgt(den, dzero)), refine)
    off = vmin(vmax(vdiv(vdouble(vmul(half, vsub(cm, cp))), vwhere(sp, den, vdouble(vsplat(1.0)))),
                    vdouble(vsplat(-0.5))), vdouble(half))
    whole = vdouble(vadd(bdl, vlike(d0, bdl)))
    return vfloat(vwhere(sp, vadd(whole, off), whole)), den, inside


@njit(nogil=True, cache=True)
def _lanes_to_rows(td, tf, tm, row0, disp, flags, marg):
    """Copy lane-innermost (W, LANES) outputs into rows row0 .. row0 + LANES − 1 of the (Hp, W)
    image-layout outputs (the finishing steps compute per column over the lanes: written
    straight into 16 image rows pixel by pixel, the same outputs took 2–2.7× as long)."""
    w, nl = td.shape
    for l in range(nl):
        dd = disp[row0 + l]
        ff = flags[row0 + l]
        mm = marg[row0 + l]
        for x in range(w):
            dd[x] = td[x, l]
            ff[x] = tf[x, l]
            mm[x] = tm[x, l]


@njit(nogil=True, cache=True, fastmath=True)
def _finish_block(d0, cost, unit, kappa_r, win, best_m, margin, right_best, lr_tol, subpixel, row0, disp, flags,
                  marg, td, tf):
    """Marginals solver: on-path flags, LR check and subpixel; writes lanes to rows row0.. of the
    (Hp, W) outputs. Scratch td (W, LANES) float32, tf (W, LANES) uint8: the values are made on
    lane vectors (``_simd``), then copied into image layout (``_lanes_to_rows``)."""
    w, n2, nl = cost.shape
    nd = n2 - 2
    cf = cost.reshape(-1)
    wf = win.reshape(-1)
    bf = best_m.reshape(-1)
    rbf = right_best.reshape(-1)
    df = td.reshape(-1)
    gf = tf.reshape(-1)
    zero = vfill(0, wf)
    refine = veq(vfill(1 if subpixel else 0, wf), vfill(1, wf))  # all lanes or none
    fzero = vsplat(0.0)
    tol = vfill(lr_tol, wf)
    both = vfill(FLAG_ON_PATH | FLAG_LR_OK, gf)
    path = vfill(FLAG_ON_PATH, gf)
    lr = vfill(FLAG_LR_OK, gf)
    none = vfill(0, gf)
    for x in range(w):
        bdl = vload(wf, x * LANES)  # (0 <= bdl < nd: the three costs of the parabola exist)
        on = veq(vload(bf, x * LANES), fzero)
        right = vgather(rbf, 0, vadd(vmul(vmax(vsub(vfill(x - d0, wf), bdl), zero), vfill(LANES, wf)), viota()))
        gap = vsub(right, bdl)
        agree = vand(vle(vmax(gap, vsub(zero, gap)), tol), veq(vfill(1 if x >= d0 else 0, wf), vfill(1, wf)))
        vstore(gf, x * LANES, vwhere(on, vwhere(agree, both, path), vwhere(agree, lr, none)))
        vstore(df, x * LANES, _parabola(cf, x * n2 * LANES, bdl, d0, x, nd, refine, unit, kappa_r)[0])
    _lanes_to_rows(td, tf, margin, row0, disp, flags, marg)


@njit(nogil=True, cache=True)
def _backtrack(cost, unit, kappa_r, phi, jump, ks, st, estar, endx, pathi):
    """Path solver: one optimal sequence of each lane, traced back from its end through φ.
    pathi[x, l] (int32) = 1 + δ − d0 of the match of left pixel x, 0 = unmatched (occluded).
    Each step finds a predecessor whose φ plus transition cost equals φ(x, δ) − c(x, δ) (exact:
    the sums are integers in float32), so the traced sequence costs exactly E*."""
    w, n2, nl = cost.shape
    nd = n2 - 2
    for l in range(nl):
        for x in range(w):
            pathi[x, l] = 0
        if estar[l] >= INF:
            continue
        x = endx[l]
        target = estar[l] if x == w - 1 else estar[l] - st
        i = 0
        for j in range(1, nd + 1):
            if phi[x, j, l] == target:
                i = j
                break
        while i > 0:
            pathi[x, l] = i
            if x == 0:
                break
            v = phi[x, i, l] - _match_cost(cost[x, i, l], unit, kappa_r)
            if phi[x - 1, i, l] == v:
                x -= 1
                continue
            if ks < INF:
                if phi[x - 1, i - 1, l] + ks == v:
                    x -= 1
                    i -= 1
                    continue
                if phi[x - 1, i + 1, l] + ks == v:
                    x -= 1
                    i += 1
                    continue
            if v == st:  # the sequence starts here
                break
            p = jump[x, l]
            nxt = 0
            for j in range(i + 1, nd + 1):  # right occlusion: from a larger disparity
                if phi[x - 1, j, l] + p == v:
                    nxt = j
                    break
            if nxt > 0:
                x -= 1
                i = nxt
                continue
            for k in range(1, min(x - 1, i - 1) + 1):  # left occlusion of k left pixels
                if phi[x - 1 - k, i - k, l] + p == v:
                    nxt = k
                    break
            if nxt == 0:  # unreachable while the sums are exact
                break
            x -= 1 + nxt
            i -= nxt


@njit(nogil=True, cache=True, fastmath=True)
def _finish_path(d0, cost, unit, kappa_r, pathi, subpixel, row0, disp, flags, marg, fill, td, tf, tm):
    """Path solver outputs. Matched pixels take their path disparity (subpixel); an unmatched
    (occluded) pixel takes the smaller of the nearest matches left and right of it on its
    scanline (BT: an occluded pixel belongs to the farther surface). margin = curvature of the
    aggregated cost at the match, c(δ−1) − 2c(δ) + c(δ+1) (0 where it is not defined). Every pixel
    passes the LR check: the path's matches are one-to-one by construction.
    Scratch fill (W, LANES) int32; td, tm (W, LANES) float32, tf (W, LANES) uint8: the outputs
    are made on lane vectors (``_simd``; the parabola's costs gathered from each lane's own
    disparity), then copied into image layout (``_lanes_to_rows``). (Until session 27 a loop
    over the lanes, which LLVM ran element by element: 3.05 -> 1.09 ms per Motorcycle@320 call.)"""
    w, n2, nl = cost.shape
    nd = n2 - 2
    pf = pathi.reshape(-1)
    ff = fill.reshape(-1)
    cf = cost.reshape(-1)
    df = td.reshape(-1)
    gf = tf.reshape(-1)
    mf = tm.reshape(-1)
    zero = vfill(0, pf)
    one = vfill(1, pf)
    last = zero
    for x in range(w):  # nearest match to the left (or the pixel's own)
        i = vload(pf, x * LANES)
        last = vwhere(vgt(i, zero), i, last)
        vstore(ff, x * LANES, last)
    refine = veq(vfill(1 if subpixel else 0, pf), one)  # all lanes or none
    dzero = vdouble(vsplat(0.0))
    on_flags = vfill(FLAG_ON_PATH | FLAG_LR_OK, gf)
    off_flags = vfill(FLAG_LR_OK, gf)
    last = zero
    for x in range(w - 1, -1, -1):  # and to the right: the smaller disparity
        i = vload(pf, x * LANES)
        a = vload(ff, x * LANES)
        b = last
        f = vmax(vwhere(veq(b, zero), a, vwhere(veq(a, zero), b, vmin(a, b))), one)
        on = vgt(i, zero)
        last = vwhere(on, i, b)
        bdl = vsub(vwhere(on, i, f), one)  # (0 <= bdl < nd: the three costs of the parabola exist)
        v, den, inside = _parabola(cf, x * n2 * LANES, bdl, d0, x, nd, refine, unit, kappa_r)
        vstore(df, x * LANES, v)
        vstore(mf, x * LANES, vfloat(vwhere(inside, vmax(den, dzero), dzero)))
        vstore(gf, x * LANES, vwhere(on, on_flags, off_flags))
    _lanes_to_rows(td, tf, tm, row0, disp, flags, marg)


@njit(nogil=True, cache=True)
def work_size(w, ndisp):
    """Length of the float32 ``work`` array (φ) ``scanline_dp_blocks`` needs for width w, ndisp."""
    return w * (ndisp + 2) * LANES


@njit(nogil=True, cache=True)
def volume_size(w, ndisp):
    """Length of the ``vol_work`` array (the cost volume, the images' dtype) ``scanline_dp_blocks``
    needs for width w, ndisp."""
    return SUBBAND_BLOCKS * w * (ndisp + 2) * LANES


@njit(nogil=True, cache=True)
def scanline_dp_blocks(l2, lmin, lmax, r2, rmin, rmax, unit, jump, b0, b1, ndisp, blk_lo, blk_hi, radius,
                       kappa_r, kappa_slant, start_cost, lr_tol, subpixel, solver, disp, flags, marg, vol_work, work):
    """BT dissimilarity, (2r+1)² box aggregation, forward/backward scanline DP and min-marginal
    decision for row blocks b0 ≤ b < b1 (rows b·LANES .. b·LANES + LANES − 1). Buffers are
    allocated once per call, never per row.

    l2, lmin, lmax, r2, rmin, rmax: (C, W, Hp + 2r + LANES), C = 1 or 2, transposed doubled channels
    (each pre-scaled by its weight) and their envelopes, image row y at index y + r (rows
    outside the image replicated); BT is summed over channels. float32, or int16 holding U times
    the values (unit = 1/U, float32; 1 for float32 images: see the module doc). jump: (Hp, W)
    float32 penalty of a jump landing on each pixel (image layout, rows edge-padded). blk_lo, blk_hi: (n_blocks,) int64, the
    disparities searched in block b are blk_lo[b] ≤ δ < blk_hi[b] (0 ≤ lo < hi ≤ ndisp; the
    blocks of one sub-band, an aligned group of SUBBAND_BLOCKS blocks (b // SUBBAND_BLOCKS), share
    the union of their ranges: the scanlines of those blocks see the states of that range only).
    kappa_r, kappa_slant (< 0 = off),
    start_cost: float32, aggregated half-gray-level units (start_cost also ends a sequence).
    solver: SOLVER_MARGINALS (forward–backward min-marginals, winner per pixel, LR check of the
    marginals) or SOLVER_PATH (forward pass + backtracking of one optimal sequence: about half the
    DP work). Out (Hp, W), image layout: disp float32 px, flags uint8 (FLAG_*), marg float32
    (second-best − best marginal, or aggregated cost with SOLVER_PATH). vol_work: scratch of the
    images' dtype, at least ``volume_size(W, ndisp)`` long (the cost volume); work: float32
    scratch of at least ``work_size(W, ndisp)`` (φ); both kept by the caller across calls so the
    large buffers are not re-faulted each call.
    """
    w = l2.shape[1]
    ndm = ndisp
    kr = np.float32(kappa_r)
    un = np.float32(unit)
    ks = np.float32(kappa_slant) if kappa_slant >= 0 else INF
    st = np.float32(start_cost)
    k = 2 * radius + 2
    sub = min(SUBBAND_BLOCKS, max(b1 - b0, 1))
    nl = LANES
    ring_f = np.empty(k * ndm * sub * nl, l2.dtype)  # (the BT sums in the images' dtype)
    acc_f = np.empty(ndm * sub * nl, l2.dtype)
    raw = np.empty(-(-(sub * nl + 2 * radius) // nl) * nl, l2.dtype)
    vol_f = vol_work[:sub * w * (ndm + 2) * nl]
    phi_f = work[:w * (ndm + 2) * nl]
    col_f = np.empty((4, (ndm + 2) * nl), np.float32)
    mcol_f = np.empty(ndm * nl, np.float32)
    estar = np.empty(nl, np.float32)
    endx = np.empty(nl, np.int32)
    pathi = np.empty((w, nl), np.int32)
    fill = np.empty((w, nl), np.int32)
    td = np.empty((w, nl), np.float32)
    tf = np.empty((w, nl), np.uint8)
    tm = np.empty((w, nl), np.float32)
    jb = np.empty((w, nl), np.float32)
    right_val = np.empty((w, nl), np.float32)
    right_best = np.empty((w, nl), np.int32)
    win = np.empty((w, nl), np.int32)
    best_m = np.empty((w, nl), np.float32)
    margin = np.empty((w, nl), np.float32)
    s0 = b0
    while s0 < b1:  # sub-bands aligned to multiples of SUBBAND_BLOCKS: independent of b0, b1
        nblk = min((s0 // SUBBAND_BLOCKS + 1) * SUBBAND_BLOCKS, b1) - s0
        d0 = blk_lo[s0]
        d1 = blk_hi[s0]
        for bi in range(s0 + 1, s0 + nblk):
            d0 = min(d0, blk_lo[bi])
            d1 = max(d1, blk_hi[bi])
        nd = d1 - d0
        n2 = nd + 2
        ring = ring_f[:k * nd * sub * nl].reshape((k, nd, sub * nl))
        acc = acc_f[:nd * sub * nl].reshape((nd, sub * nl))
        vol = vol_f[:sub * w * n2 * nl].reshape((sub, w, n2, nl))
        phi = phi_f[:w * n2 * nl].reshape((w, n2, nl))
        sa = col_f[0, :n2 * nl].reshape((n2, nl))
        pa = col_f[1, :n2 * nl].reshape((n2, nl))
        pb = col_f[2, :n2 * nl].reshape((n2, nl))
        pc = col_f[3, :n2 * nl].reshape((n2, nl))
        mcol = mcol_f[:nd * nl].reshape((nd, nl))
        _subband_cost(l2, lmin, lmax, r2, rmin, rmax, s0 * nl, nblk, d0, nd, radius, ring, acc, raw, vol)
        for bi in range(nblk):
            row0 = (s0 + bi) * nl
            for l in range(nl):
                jr = jump[row0 + l]
                for x in range(w):
                    jb[x, l] = jr[x]
            cost = vol[bi]
            _forward(cost, un, kr, d0, jb, ks, st, phi, sa, estar, endx)
            if solver == SOLVER_PATH:
                _backtrack(cost, un, kr, phi, jb, ks, st, estar, endx, pathi)
                _finish_path(d0, cost, un, kr, pathi, subpixel, row0, disp, flags, marg, fill, td, tf, tm)
            else:
                _backward_decide(d0, cost, un, kr, phi, estar, jb, ks, st, pa, pb, pc, sa, mcol, right_val,
                                 right_best, win, best_m, margin)
                _finish_block(d0, cost, un, kr, win, best_m, margin, right_best, lr_tol, subpixel, row0, disp,
                              flags, marg, td, tf)
        s0 += nblk
