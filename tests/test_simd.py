"""The lane vectors of the DP kernels do what the scalar float32 code they replace does."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit
from numba.core.errors import TypingError

from casnav._simd import (LANES, vadd, vand, vdiv, vdouble, veq, vfill, vfloat, vgather, vgt, viota, vlane, vle,
                          vlike, vload, vlt, vmax, vmin, vmul, vsplat, vstore, vsub, vsum, vwhere, vzero)


@njit
def _round_trip(src, off, dst, dst_off):
    vstore(dst, dst_off, vload(src, off))


@njit
def _to_float(src, off, dst):
    vstore(dst, 0, vfloat(vload(src, off)))


@njit
def _int_ops(a, b, out):
    va, vb = vload(a, 0), vload(b, 0)
    vstore(out, 0 * LANES, vmin(va, vb))
    vstore(out, 1 * LANES, vmax(va, vb))
    vstore(out, 2 * LANES, vadd(va, vb))
    vstore(out, 3 * LANES, vsub(va, vb))
    vstore(out, 4 * LANES, vmul(va, vb))
    vstore(out, 5 * LANES, vzero(va))


@njit
def _ops(a, b, s, out):
    va, vb = vload(a, 0), vload(b, 0)
    vstore(out, 0 * LANES, vmin(va, vb))
    vstore(out, 1 * LANES, vadd(va, vb))
    vstore(out, 2 * LANES, vsub(va, vb))
    vstore(out, 3 * LANES, vmul(va, vb))
    vstore(out, 4 * LANES, vsplat(s))
    vstore(out, 5 * LANES, vmax(va, vb))
    vstore(out, 6 * LANES, vzero(va))


@njit
def _lanes(a):
    v = vload(a, 0)
    out = np.empty(LANES, np.float32)
    for i in range(LANES):
        out[i] = vlane(v, i)
    return out


def test_load_and_store_move_lanes_elements_at_the_given_offsets():
    rng = np.random.default_rng(1)
    src = rng.normal(size=5 * LANES).astype(np.float32)
    dst = np.full(4 * LANES, -1, np.float32)
    _round_trip(src, 3, dst, 7)  # offsets need not be multiples of LANES
    assert np.array_equal(dst[7:7 + LANES], src[3:3 + LANES])
    assert np.all(dst[:7] == -1) and np.all(dst[7 + LANES:] == -1)  # nothing outside is written


def test_int16_loads_convert_exactly_including_the_extremes():
    src = np.array([-32768, 32767, 0, -1, 1, 12345, -12345] + list(range(LANES)), np.int16)
    dst = np.zeros(LANES, np.float32)
    _to_float(src, 0, dst)
    assert np.array_equal(dst, src[:LANES].astype(np.float32))
    _to_float(src, 5, dst)
    assert np.array_equal(dst, src[5:5 + LANES].astype(np.float32))
    same = np.zeros(LANES, np.int16)
    _round_trip(src, 2, same, 0)  # an int16 vector stores into an int16 array unchanged
    assert np.array_equal(same, src[2:2 + LANES])


def test_int16_ops_wrap_like_the_scalar_int16_casts_they_replace():
    rng = np.random.default_rng(3)
    a = rng.integers(-32768, 32768, LANES).astype(np.int16)
    b = rng.integers(-32768, 32768, LANES).astype(np.int16)
    a[0], b[0] = 32767, 1  # overflows
    a[1], b[1] = -32768, 1
    out = np.empty(6 * LANES, np.int16)
    _int_ops(a, b, out)
    wide_a, wide_b = a.astype(np.int64), b.astype(np.int64)
    assert np.array_equal(out[:LANES], np.minimum(a, b))
    assert np.array_equal(out[LANES:2 * LANES], np.maximum(a, b))
    assert np.array_equal(out[2 * LANES:3 * LANES], (wide_a + wide_b).astype(np.int16))  # wraps
    assert np.array_equal(out[3 * LANES:4 * LANES], (wide_a - wide_b).astype(np.int16))
    assert np.array_equal(out[4 * LANES:5 * LANES], (wide_a * wide_b).astype(np.int16))
    assert np.all(out[5 * LANES:] == 0)


def test_elementwise_ops_equal_float32_scalar_arithmetic():
    rng = np.random.default_rng(2)
    a = rng.normal(size=LANES).astype(np.float32) * 100
    b = rng.normal(size=LANES).astype(np.float32) * 100
    b[:3] = a[:3]  # ties
    a[3], b[4] = np.inf, -np.inf
    out = np.empty(7 * LANES, np.float32)
    _ops(a, b, 2.5, out)
    assert np.array_equal(out[:LANES], np.where(a < b, a, b))
    assert np.array_equal(out[LANES:2 * LANES], a + b)
    assert np.array_equal(out[2 * LANES:3 * LANES], a - b)
    assert np.array_equal(out[3 * LANES:4 * LANES], a * b)
    assert np.array_equal(out[4 * LANES:5 * LANES], np.full(LANES, 2.5, np.float32))
    assert np.array_equal(out[5 * LANES:6 * LANES], np.where(a > b, a, b))
    assert np.all(out[6 * LANES:] == 0)


def test_min_takes_the_second_operand_on_ties_and_nan_like_scalar_min():
    a = np.zeros(LANES, np.float32)
    b = np.zeros(LANES, np.float32)
    a[0], b[1] = np.nan, np.nan
    out = np.empty(7 * LANES, np.float32)
    _ops(a, b, 0.0, out)
    expected = [x if x < y else y for x, y in zip(a, b)]  # min(x, y) of the replaced code
    assert np.array_equal(out[:LANES], np.array(expected, np.float32), equal_nan=True)


def test_lane_extraction_returns_each_element():
    a = np.arange(LANES, dtype=np.float32) * 1.5
    assert np.array_equal(_lanes(a), a)


def test_arrays_that_are_not_c_contiguous_float32_or_int16_or_of_another_dtype_are_refused():
    with pytest.raises(TypingError):
        _round_trip(np.zeros(4 * LANES, np.float32)[::2], 0, np.zeros(LANES, np.float32), 0)
    with pytest.raises(TypingError):
        _round_trip(np.zeros(LANES, np.float64), 0, np.zeros(LANES, np.float32), 0)
    with pytest.raises(TypingError):
        _round_trip(np.zeros(LANES, np.float32), 0, np.zeros(LANES, np.int16), 0)  # dtypes must match
    with pytest.raises(TypingError):
        _int_ops(np.zeros(LANES, np.int16), np.zeros(LANES, np.float32), np.zeros(6 * LANES, np.int16))


@njit
def _gather(src, off, idx_arr, out):
    vstore(out, 0, vgather(src, off, vload(idx_arr, 0)))


@njit
def _masks(a, b, out_f, out_u8):
    va, vb = vload(a, 0), vload(b, 0)
    lt, gt, le, eq = vlt(va, vb), vgt(va, vb), vle(va, vb), veq(va, vb)
    one, zero = vfill(1, a), vzero(va)
    vstore(out_f, 0 * LANES, vfloat(vwhere(lt, one, zero)))
    vstore(out_f, 1 * LANES, vfloat(vwhere(gt, one, zero)))
    vstore(out_f, 2 * LANES, vfloat(vwhere(le, one, zero)))
    vstore(out_f, 3 * LANES, vfloat(vwhere(eq, one, zero)))
    vstore(out_f, 4 * LANES, vfloat(vwhere(vand(le, vgt(va, zero)), one, zero)))
    vstore(out_f, 5 * LANES, vfloat(viota()))
    vstore(out_u8, 0, vwhere(lt, vfill(7, out_u8), vfill(250, out_u8)))


@njit
def _doubles(a, b, out32, out64):
    va, vb = vdouble(vload(a, 0)), vdouble(vload(b, 0))
    q = vdiv(va, vb)
    vstore(out64, 0, q)
    vstore(out32, 0, vfloat(q))  # rounded once, to nearest
    vstore(out32, LANES, vdiv(vload(a, 0), vload(b, 0)))


def test_gather_reads_each_lanes_own_element():
    src = (np.arange(100) * 3 - 50).astype(np.int16)
    idx = np.array([0, 5, 5, 1, 60, 2, 3, 9, 10, 11, 70, 0, 4, 8, 16, 7], np.int32)[:LANES]
    out = np.empty(LANES, np.int16)
    _gather(src, 20, idx, out)
    assert np.array_equal(out, src[20 + idx])
    fsrc = np.linspace(-1, 1, 100).astype(np.float32)
    fout = np.empty(LANES, np.float32)
    _gather(fsrc, 3, idx, fout)
    assert np.array_equal(fout, fsrc[3 + idx])


def test_comparisons_masks_and_selection_match_numpy():
    rng = np.random.default_rng(4)
    a = rng.integers(-5, 5, LANES).astype(np.int32)
    b = rng.integers(-5, 5, LANES).astype(np.int32)
    out = np.empty(6 * LANES, np.float32)
    flags = np.empty(LANES, np.uint8)
    _masks(a, b, out, flags)
    assert np.array_equal(out[:LANES], (a < b).astype(np.float32))
    assert np.array_equal(out[LANES:2 * LANES], (a > b).astype(np.float32))
    assert np.array_equal(out[2 * LANES:3 * LANES], (a <= b).astype(np.float32))
    assert np.array_equal(out[3 * LANES:4 * LANES], (a == b).astype(np.float32))
    assert np.array_equal(out[4 * LANES:5 * LANES], ((a <= b) & (a > 0)).astype(np.float32))
    assert np.array_equal(out[5 * LANES:], np.arange(LANES, dtype=np.float32))
    assert np.array_equal(flags, np.where(a < b, 7, 250).astype(np.uint8))


def test_float64_lanes_divide_exactly_and_round_once_to_float32():
    rng = np.random.default_rng(5)
    a = rng.normal(size=LANES).astype(np.float32)
    b = rng.normal(size=LANES).astype(np.float32) + 3
    out32 = np.empty(2 * LANES, np.float32)
    out64 = np.empty(LANES, np.float64)
    _doubles(a, b, out32, out64)
    q = a.astype(np.float64) / b.astype(np.float64)
    assert np.array_equal(out64, q)
    assert np.array_equal(out32[:LANES], q.astype(np.float32))
    assert np.array_equal(out32[LANES:], a / b)  # float32 division, IEEE-rounded


@njit
def _like(a, out_i, out_f):
    v = vload(a, 0)
    vstore(out_i, 0, vadd(vlike(7, v), v))
    vstore(out_f, 0, vlike(2.5, vsplat(0.0)))


def test_like_broadcasts_a_scalar_in_the_type_of_a_vector():
    a = np.arange(LANES, dtype=np.int32)
    out_i = np.empty(LANES, np.int32)
    out_f = np.empty(LANES, np.float32)
    _like(a, out_i, out_f)
    assert np.array_equal(out_i, a + 7)
    assert np.array_equal(out_f, np.full(LANES, 2.5, np.float32))


@njit
def _sum(a, off):
    return vsum(vload(a, off))


def _halves_sum(x):
    """The reference order of ``vsum``: lane l + n/2 onto lane l, halving n."""
    x = x.copy()
    while x.size > 1:
        h = x.size // 2
        x = x[:h] + x[h:]
    return x[0]


def test_lane_sum_adds_in_halves_like_its_reference_order():
    rng = np.random.default_rng(7)
    for dtype in (np.float32, np.float64, np.int32):
        a = (rng.standard_normal(3 * LANES) * 1e3).astype(dtype)
        for off in (0, 5, 2 * LANES):
            got = _sum(a, off)
            assert got == _halves_sum(a[off:off + LANES]), dtype
    big = np.full(LANES, 2 ** 30, np.int32)  # int32 lanes wrap like numpy's int32
    assert _sum(big, 0) == np.int32(_halves_sum(big))
    f = np.array([1e8] + [1.0] * (LANES - 1), np.float32)  # float32 rounding of that order, not float64's
    assert _sum(f, 0) == _halves_sum(f) != np.float32(f.astype(np.float64).sum())
