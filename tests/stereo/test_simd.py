"""The lane vectors of the DP kernels do what the scalar float32 code they replace does."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit
from numba.core.errors import TypingError

from casnav.stereo._simd import LANES, vadd, vfloat, vlane, vload, vmax, vmin, vmul, vsplat, vstore, vsub, vzero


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
