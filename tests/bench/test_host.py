"""The host yardstick: its kernel against plain Python, and how it sizes its job."""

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


def test_yardstick_sizes_its_job_from_the_fastest_calibration_run(monkeypatch):
    # a clock under which each calibration run of CALIBRATION_STEPS takes 2 ms, but for one that
    # the host preempted (50 ms, the first): the job is sized from the 2 ms runs
    import casnav.bench.host as H

    durations = iter([0.050, 0.002, 0.002, 0.002, 0.002])
    clock = {"t": 0.0, "start": True}

    def fake_perf_counter():
        if not clock["start"]:
            clock["t"] += next(durations)
        clock["start"] = not clock["start"]
        return clock["t"]

    monkeypatch.setattr(H.time, "perf_counter", fake_perf_counter)
    y = ThreadYardstick(job_ms=4.0)
    monkeypatch.undo()
    try:
        ns_per_step = 0.002 * 1e9 / H.CALIBRATION_STEPS
        assert abs(y.steps - 4.0 * 1e6 / ns_per_step) <= 1  # (not 25x fewer, as from the preempted run)
        a, b = y.sample()  # (real timings: only their sign is certain on a shared host)
        assert a > 0 and b > 0
    finally:
        y.close()


def test_yardstick_refuses_an_empty_job():
    with pytest.raises(ValueError, match="job_ms"):
        ThreadYardstick(job_ms=0)
