"""The host yardstick: its kernel against plain Python, and its timings."""

import pytest

from casnav.bench._host_kernels import spin
from casnav.bench.host import ThreadYardstick


def _spin_reference(n):
    s = 12345
    for _ in range(n):
        s = (s * 1664525 + 1013904223) & 0xFFFFFFFF
    return s


@pytest.mark.parametrize("n", [0, 1, 7, 1000])
def test_spin_equals_reference(n):
    assert spin(n) == _spin_reference(n)


def test_yardstick_job_lasts_about_what_was_asked():
    y = ThreadYardstick(job_ms=4.0)
    try:
        samples = [y.sample() for _ in range(5)]
    finally:
        y.close()
    ms_1t = sorted(a for a, _ in samples)[2]
    # the job is sized from one timed calibration run: within a factor of a few of 4 ms even on a
    # loaded host, and the 2-thread run is never free
    assert 0.5 < ms_1t < 40
    assert all(b > 0 for _, b in samples)


def test_yardstick_refuses_an_empty_job():
    with pytest.raises(ValueError, match="job_ms"):
        ThreadYardstick(job_ms=0)
