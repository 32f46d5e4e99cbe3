"""The BT-DP kernel equals a slow, obvious pure-Python implementation of the same model."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from casnav.stereo import _dp_kernels as K
from casnav.stereo.disparity import BTDPMatcher, _prepare, group_bounds, int16_scale, jump_penalties, prefilter
from casnav.stereo.params import DepthParams

def bt_dissimilarity(lrow, rrow, x, y):
    """Birchfield–Tomasi: min of the two one-sided interval distances, gray levels (floats)."""
    def dbar(a_row, b_row, xa, xb):
        w = len(b_row)
        ib = b_row[xb]
        im = 0.5 * (ib + b_row[max(xb - 1, 0)])
        ip = 0.5 * (ib + b_row[min(xb + 1, w - 1)])
        lo, hi = min(im, ip, ib), max(im, ip, ib)
        return max(0.0, a_row[xa] - hi, lo - a_row[xa])
    return min(dbar(lrow, rrow, x, y), dbar(rrow, lrow, y, x))


def reference(left, right, p: DepthParams, row_lo=None, row_hi=None, detail=None):
    """Returns disp (subpixel per params), on_path, lr_ok, margin (half-gray units, None = none).
    row_lo, row_hi: (H,) disparity range lo <= d < hi of each scanline (default 0..ndisp-1).
    detail: None or a list that receives, per scanline, a dict of its match costs ``c``
    {(x, d): cost}, min-marginals ``M``, optimum ``e_star``, jump penalties ``P``, ``ks`` (None =
    no slant steps) and ``st`` (start/end cost), all in half-gray units."""
    h, w = left.shape
    nd, r = p.ndisp, p.window_radius_px
    u = 2 * (2 * r + 1) ** 2
    kr = round(p.kappa_r * u)
    ks = round(p.kappa_slant * u) if p.kappa_slant >= 0 else None
    st = round(p.kappa_occ * u)
    jump = jump_penalties(left, p).astype(np.int64)
    chans = [(lc.astype(float), rc.astype(float), wt)
             for (lc, wt), (rc, _) in zip(prefilter(left, p), prefilter(right, p))]
    out_d = np.zeros((h, w))
    out_path = np.zeros((h, w), bool)
    out_lr = np.zeros((h, w), bool)
    out_margin = [[None] * w for _ in range(h)]

    def clamp(v, n):
        return min(max(v, 0), n - 1)

    for y in range(h):
        lo = 0 if row_lo is None else int(row_lo[y])
        hi = nd if row_hi is None else int(row_hi[y])
        agg = {}
        for x in range(w):
            for d in range(lo, min(hi, x + 1)):
                s = 0.0
                for i in range(-r, r + 1):
                    yy = clamp(y + i, h)
                    for j in range(-r, r + 1):
                        xx = clamp(x + j, w)
                        for L, R, wt in chans:
                            s += 2 * wt * bt_dissimilarity(L[yy], R[yy], xx, max(xx - d, 0))
                agg[x, d] = s
        c = {k: v - kr for k, v in agg.items()}
        states = sorted(c)
        P = jump[y]

        def preds(x, d):
            out = []
            if (x - 1, d) in c:
                out.append(((x - 1, d), 0))
            if ks is not None:
                for dd in (d - 1, d + 1):
                    if (x - 1, dd) in c:
                        out.append(((x - 1, dd), ks))
            for dd in range(d + 1, hi):  # right occlusion
                if (x - 1, dd) in c:
                    out.append(((x - 1, dd), P[x]))
            for k in range(1, x + 1):  # left occlusion of k pixels
                if (x - 1 - k, d - k) in c:
                    out.append(((x - 1 - k, d - k), P[x]))
            return out

        phi = {}
        for (x, d) in states:  # sorted by x: predecessors come first
            best = st if x > 0 else 0
            for q, pen in preds(x, d):
                best = min(best, phi[q] + pen)
            phi[x, d] = best + c[x, d]
        succ = {s_: [] for s_ in states}
        for s_ in states:
            for q, pen in preds(*s_):
                succ[q].append((s_, pen))
        psi = {}
        for (x, d) in sorted(states, reverse=True):
            best = st if x < w - 1 else 0
            for q, pen in succ[x, d]:
                best = min(best, psi[q] + pen)
            psi[x, d] = best + c[x, d]
        M = {s_: phi[s_] + psi[s_] - c[s_] for s_ in states}
        e_star = min(M.values())
        if detail is not None:
            detail.append({"c": c, "M": M, "e_star": e_star, "P": P, "ks": ks, "st": st})
        win = []
        for x in range(w):
            ds = [d for d in range(lo, hi) if (x, d) in M]
            if not ds:  # no disparity of the range fits (x < lo): invalid, no margin
                win.append(None)
                out_d[y, x] = lo
                continue
            bd = min(ds, key=lambda d: (M[x, d], d))
            win.append(bd)
            others = [M[x, d] for d in ds if abs(d - bd) > 1]
            out_margin[y][x] = (min(others) - M[x, bd]) if others else None
            out_path[y, x] = M[x, bd] == e_star
            v = float(bd)
            if p.subpixel and 0 < bd - lo < hi - lo - 1 and bd + 1 <= x:
                cm, c0, cp = c[x, bd - 1], c[x, bd], c[x, bd + 1]
                den = cm - 2 * c0 + cp
                if den > 0:
                    v = bd + min(max(0.5 * (cm - cp) / den, -0.5), 0.5)
            out_d[y, x] = v
        for x in range(w):
            if win[x] is None:
                continue
            yr = x - win[x]
            cand = [d for d in range(lo, hi) if (yr + d, d) in M]
            dr = min(cand, key=lambda d: (M[yr + d, d], -d))
            out_lr[y, x] = abs(dr - win[x]) <= p.lr_tol_px
    return out_d, out_path, out_lr, out_margin


def _random_pair(rng, h, w, shift):
    base = rng.integers(0, 256, (h, w + shift)).astype(np.uint8)
    left = base[:, shift:].copy()
    right = base[:, :w].copy()
    noise = rng.integers(-6, 7, right.shape)
    right = np.clip(right.astype(int) + noise, 0, 255).astype(np.uint8)
    return left, right


CASES = [
    # (h, w, ndisp, radius, kappa_slant, subpixel, threads, prefilter, intensity weight)
    (5, 13, 5, 1, 3.0, False, 1, "none", 0.25),
    (3, 11, 4, 0, -1.0, False, 1, "xsobel", 0.25),
    (18, 12, 6, 1, 2.0, True, 2, "xsobel+intensity", 0.5),  # int16 images at U = 2
    (4, 9, 3, 2, 5.0, True, 1, "xsobel+intensity", 0.25),
    (70, 10, 5, 0, -1.0, True, 2, "none", 0.25),  # two sub-band groups, one per thread
    (6, 12, 5, 3, 2.0, True, 1, "xsobel+intensity", 0.25),  # 7x7 sums overflow int16: float32 images
]


def _random_bounds(rng, h, nd):
    """Per-block ranges (lo, hi) as the kernel takes them, and the per-row ranges they mean."""
    n_blocks = -(-h // K.LANES)
    lo = rng.integers(0, nd - 1, n_blocks)
    hi = np.minimum(lo + rng.integers(2, nd + 1, n_blocks), nd)
    glo, ghi = group_bounds(lo, hi)
    rows = np.arange(h) // K.LANES
    return (lo, hi), glo[rows], ghi[rows]


def _run_case(rng, h, w, nd, radius, ks, subpixel, threads, pre, weight, banded, solver):
    """A random pair, its parameters and the kernel's RawDP; also the per-row ranges it used."""
    left, right = _random_pair(rng, h, w, shift=2)
    p = DepthParams(ndisp=nd, window_radius_px=radius, kappa_slant=ks, subpixel=subpixel,
                    threads=threads, kappa_occ=10.0, kappa_r=20.0, edge_threshold=30.0,
                    prefilter=pre, intensity_weight=weight, dp_solver=solver)
    bounds, row_lo, row_hi = _random_bounds(rng, h, nd) if banded else (None, None, None)
    m = BTDPMatcher(p)
    try:
        raw = m.raw(left, right, bounds)
    finally:
        m.close()
    return left, right, p, raw, row_lo, row_hi


@pytest.mark.parametrize("banded", [False, True])
@pytest.mark.parametrize("h,w,nd,radius,ks,subpixel,threads,pre,weight", CASES)
def test_kernel_equals_reference(rng, h, w, nd, radius, ks, subpixel, threads, pre, weight, banded):
    left, right, p, raw, row_lo, row_hi = _run_case(rng, h, w, nd, radius, ks, subpixel, threads, pre,
                                                    weight, banded, "marginals")
    d_ref, path_ref, lr_ref, margin_ref = reference(left, right, p, row_lo, row_hi)
    if subpixel:
        np.testing.assert_allclose(raw.disparity_px, d_ref, atol=1e-5)
    else:
        np.testing.assert_array_equal(raw.disparity_px, d_ref.astype(np.float32))
    np.testing.assert_array_equal(raw.on_path, path_ref)
    np.testing.assert_array_equal(raw.lr_ok, lr_ref)
    u = 2 * (2 * radius + 1) ** 2
    for y in range(h):
        for x in range(w):
            got = raw.margin[y, x] * u
            if margin_ref[y][x] is None:
                assert got > 1e7
            else:
                assert got == pytest.approx(margin_ref[y][x], abs=1e-3)
    assert path_ref.any()
    if radius < 2 and not banded:  # with small windows, random pairs exercise occlusions as well
        assert not path_ref.all()


def test_int16_kernel_images_only_where_exact():
    """int16 kernel images hold U times the float32 values, U the smallest power of two making
    every channel's envelope integral, and only where every window sum fits in int16."""
    p = DepthParams()  # x-derivative (cap 15) + intensity at 0.25, 5x5
    assert int16_scale(p) == 4  # 25 * 2 * 4 * (30 + 255 / 4) = 18,750
    assert int16_scale(replace(p, intensity_weight=0.5)) == 2  # 25 * 2 * 2 * (30 + 255 / 2)
    assert int16_scale(replace(p, prefilter="none")) == 1  # 25 * 2 * 255
    assert int16_scale(replace(p, intensity_weight=0.3)) == 0  # never integral
    assert int16_scale(replace(p, window_radius_px=3)) == 0  # 49 * 2 * 4 * 93.75 > 32767
    gray = np.random.default_rng(3).integers(0, 256, (20, 24)).astype(np.uint8)
    hp = 32
    as_int = _prepare(gray, p, hp)
    as_float = _prepare(gray, replace(p, window_radius_px=3), hp)  # (3 more padding rows each side)
    assert as_int[0].dtype == np.int16 and as_float[0].dtype == np.float32
    for a, b in zip(as_int, as_float):
        np.testing.assert_array_equal(a.astype(np.float32)[:, :, :hp + 4] / 4, b[:, :, 1:hp + 5])


def test_reference_bt_is_sampling_insensitive():
    # a linear ramp sampled half a pixel apart has zero BT dissimilarity (BT's key property)
    row = np.arange(0, 100, 10, dtype=float)
    shifted = row + 5
    assert all(bt_dissimilarity(shifted, row, x, x) == 0 for x in range(1, 8))
    assert bt_dissimilarity(row + 20, row, 4, 4) == pytest.approx(15.0)


def test_jump_penalties_cheap_only_near_edges():
    img = np.zeros((2, 12), np.uint8)
    img[:, 6:] = 200
    p = DepthParams(window_radius_px=1, edge_reach_px=1, kappa_occ=10.0, untextured_jump_factor=3.0)
    j = jump_penalties(img, p)
    u = 2 * 9
    assert set(np.unique(j)) == {10 * u, 30 * u}
    np.testing.assert_array_equal(np.flatnonzero(j[0] == 10 * u), [5, 6, 7])


def sequence_cost(matches, row, w):
    """Cost of a scanline's match sequence [(x, d), ...] (x increasing) under the reference model:
    match costs, the cheapest allowed transition between consecutive matches, start and end costs.
    Asserts that every transition obeys ordering and uniqueness."""
    c, P, ks, st = row["c"], row["P"], row["ks"], row["st"]
    total = sum(c[m] for m in matches)
    total += (st if matches[0][0] > 0 else 0) + (st if matches[-1][0] < w - 1 else 0)
    for (x1, d1), (x2, d2) in zip(matches, matches[1:]):
        options = []
        if x2 == x1 + 1 and d2 == d1:
            options.append(0)
        if x2 == x1 + 1 and abs(d2 - d1) == 1 and ks is not None:
            options.append(ks)
        if x2 == x1 + 1 and d2 < d1:  # right occlusion
            options.append(P[x2])
        if x2 > x1 + 1 and d2 - d1 == x2 - x1 - 1:  # left occlusion of x2 - x1 - 1 pixels
            options.append(P[x2])
        assert options, f"transition {(x1, d1)} -> {(x2, d2)} breaks ordering/uniqueness"
        total += min(options)
    return total


@pytest.mark.parametrize("banded", [False, True])
@pytest.mark.parametrize("h,w,nd,radius,ks,subpixel,threads,pre,weight", CASES)
def test_path_solver_traces_an_optimal_sequence(rng, h, w, nd, radius, ks, subpixel, threads, pre, weight, banded):
    """The "path" solver returns, per scanline, a valid sequence of exactly the optimal cost E*
    whose matches all lie on optimal paths; unmatched pixels take the smaller neighbouring match;
    the margin is the cost curvature at the match."""
    left, right, p, raw, row_lo, row_hi = _run_case(rng, h, w, nd, radius, ks, False, threads, pre,
                                                    weight, banded, "path")
    rows = []
    reference(left, right, p, row_lo, row_hi, detail=rows)
    u = 2 * (2 * radius + 1) ** 2
    assert raw.lr_ok.all()
    for y, row in enumerate(rows):
        d = raw.disparity_px[y].astype(int)
        matched = [(x, int(d[x])) for x in range(w) if raw.on_path[y, x]]
        assert matched, f"row {y}: no match"
        for x, dx in matched:
            assert row["M"][x, dx] == row["e_star"], f"row {y} x {x}: match not on an optimal path"
        assert sequence_cost(matched, row, w) == row["e_star"]
        xs = [x for x, _ in matched]
        for x in range(w):
            if not raw.on_path[y, x]:
                lo = [dd for xx, dd in matched if xx < x][-1:]
                hi = [dd for xx, dd in matched if xx > x][:1]
                assert d[x] == max(min(lo + hi), 0 if row_lo is None else int(row_lo[y]))
            else:
                c = row["c"]
                dx = int(d[x])
                if (x, dx - 1) in c and (x, dx + 1) in c:
                    want = max(c[x, dx - 1] - 2 * c[x, dx] + c[x, dx + 1], 0)
                    assert raw.margin[y, x] * u == pytest.approx(want, abs=1e-3)
        assert xs == sorted(xs)


def test_envelope_cols_equals_padded_envelope(rng):
    """The kernel's input channel: doubled weighted intensities, rows edge-padded, with the
    half-pixel min/max envelope along the rows, in the transposed layout (W, Hq)."""
    img = rng.integers(0, 256, (7, 9)).astype(np.uint8)
    radius, hq, scale = 2, 7 + 2 * 2 + 5, np.float32(0.5)
    out = [np.full((9, hq), -1, np.float32) for _ in range(3)]
    K.envelope_cols(np.ascontiguousarray(img.T), scale, radius, *out)
    v = img.astype(np.float32) * scale
    left = (v + v[:, np.r_[0, 0:8]]) * np.float32(0.5)
    right = (v + v[:, np.r_[1:9, 8]]) * np.float32(0.5)
    lo, hi = np.minimum(v, np.minimum(left, right)), np.maximum(v, np.maximum(left, right))
    rows = np.clip(np.arange(hq) - radius, 0, 6)
    for o, want in zip(out, (v, lo, hi)):
        np.testing.assert_array_equal(o, want[rows].T)


def reference_jump_penalties(gray, p):
    """Jump penalties in numpy/OpenCV: horizontal steps >= edge_threshold, dilated along rows by
    edge_reach_px, kappa_occ there and kappa_occ * untextured_jump_factor elsewhere (kernel units)."""
    import cv2
    u = 2 * (2 * p.window_radius_px + 1) ** 2
    g = gray.astype(np.int16)
    grad = np.zeros(g.shape, np.int16)
    grad[:, 1:] = np.abs(g[:, 1:] - g[:, :-1])
    edge = (grad >= p.edge_threshold).astype(np.uint8)
    if p.edge_reach_px > 0:
        edge = cv2.dilate(edge, np.ones((1, 2 * p.edge_reach_px + 1), np.uint8))
    return np.where(edge > 0, round(p.kappa_occ * u), round(p.kappa_occ * p.untextured_jump_factor * u)).astype(np.float32)


@pytest.mark.parametrize("reach, threshold", [(0, 8.0), (1, 8.0), (2, 7.5), (4, 8.0), (0, 0.0), (2, 300.0)])
def test_jump_penalties_match_reference_and_pad_rows(rng, reach, threshold):
    p = DepthParams(edge_reach_px=reach, edge_threshold=threshold)
    for trial in range(4):
        h, w = int(rng.integers(1, 30)), int(rng.integers(2, 50))
        img = np.where(rng.random((h, w)) < 0.2, rng.integers(0, 256, (h, w)), 100).astype(np.uint8)
        ref = reference_jump_penalties(img, p)
        np.testing.assert_array_equal(jump_penalties(img, p), ref)
        padded = jump_penalties(img, p, rows=h + 5)
        np.testing.assert_array_equal(padded[:h], ref)
        np.testing.assert_array_equal(padded[h:], np.repeat(ref[-1:], 5, axis=0))
