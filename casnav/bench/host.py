"""The host yardstick: how much faster two threads can be than one on this machine right now.

On a shared host the second vCPU is not always there. A benchmark that reports a 2-thread
speed-up therefore also measures, in the same rounds, an *ideally* parallel job: pure arithmetic
with no memory traffic and the GIL released (``_host_kernels.spin``), split in two equal halves
run by the calling thread and one pool worker (the hand-over pattern of ``BTDPMatcher``), against
the whole job on the calling thread. Its speed-up is the ceiling any 2-thread code could show in
those rounds (2.0 on two free cores).
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor

from casnav.bench._host_kernels import spin

CALIBRATION_STEPS = 200_000  # steps per calibration run (converts a job's duration into steps)
CALIBRATION_RUNS = 5  # calibration runs; the fastest counts (a run the host preempted reads slow)


class ThreadYardstick:
    """Ideal 2-thread speed-up of a job lasting ``job_ms`` on one thread; reusable, keeps one
    worker thread. ``sample()`` times one 1-thread and one 2-thread run and returns
    (ms_1t, ms_2t)."""

    def __init__(self, job_ms: float):
        if job_ms <= 0:
            raise ValueError(f"job_ms must be > 0, got {job_ms}")
        spin(1)  # compile / load the cache
        runs_s = []
        for _ in range(CALIBRATION_RUNS):
            t0 = time.perf_counter()
            spin(CALIBRATION_STEPS)
            runs_s.append(time.perf_counter() - t0)
        ns_per_step = min(runs_s) * 1e9 / CALIBRATION_STEPS
        self.steps = max(2, int(job_ms * 1e6 / max(ns_per_step, 1e-3)))
        self._pool = ThreadPoolExecutor(1)

    def sample(self) -> tuple[float, float]:
        t0 = time.perf_counter()
        spin(self.steps)
        t1 = time.perf_counter()
        half = self.steps // 2
        other = self._pool.submit(spin, self.steps - half)
        spin(half)
        other.result()
        t2 = time.perf_counter()
        return (t1 - t0) * 1e3, (t2 - t1) * 1e3

    def close(self) -> None:
        self._pool.shutdown(wait=True)
