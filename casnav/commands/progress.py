"""Progress on stderr for long commands (replay, sim, eval, bench): a progress bar, and a notice
while numba compiles kernels (a first run on a machine compiles for minutes before its first
frame, which a bar alone shows as a hang)."""

from __future__ import annotations

import sys
import threading
import time

_open_lines: set = set()  # streams on which a bar's line is drawn and not yet ended


def is_terminal(stream) -> bool:
    """Whether ``stream`` is a terminal (False for a file, a pipe, a closed or odd stream)."""
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # (no isatty, or a closed stream)
        return False


class ProgressBar:
    """``bar = ProgressBar("replay"); bar(done, total)``; prints on stderr.

    On a terminal, one line redrawn at most ~10 times/s. Into a file or a pipe (a log), where a
    redrawn line would pile up as one endless line, a plain line at each tenth of the work and
    at its end. Quiet when ``enabled`` is False. ``close()`` ends the terminal's line.
    """

    WIDTH = 30
    MIN_INTERVAL_S = 0.1
    LOG_STEPS = 10  # lines written into a log over the whole work

    def __init__(self, label: str, enabled: bool = True, stream=None):
        self.label = label
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.terminal = is_terminal(self.stream)
        self._t0 = time.perf_counter()
        self._last = 0.0
        self._logged_step = -1
        self._shown = False

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        frac = done / total if total else 1.0
        if self.terminal:
            if done < total and now - self._last < self.MIN_INTERVAL_S:
                return
            self._last = now
        else:
            step = int(self.LOG_STEPS * min(frac, 1.0))
            if step <= self._logged_step or (step == 0 and done < total):
                return
            self._logged_step = step
        elapsed = now - self._t0
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else 0.0
        if not self.terminal:
            self.stream.write(f"{self.label}: {done}/{total} ({100 * frac:.0f} %) {rate:.1f}/s eta {eta:.0f}s\n")
            self.stream.flush()
            return
        filled = int(self.WIDTH * frac)
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (self.WIDTH - filled)}] "
                          f"{done}/{total} {rate:5.1f}/s eta {eta:4.0f}s ")
        self.stream.flush()
        self._shown = True
        _open_lines.add(id(self.stream))

    def close(self) -> None:
        if self.enabled and self._shown:
            self.stream.write("\n")
            self.stream.flush()
            _open_lines.discard(id(self.stream))


class CompileNotice:
    """``with CompileNotice(): ...``: says on ``stream`` (stderr) when numba starts compiling a
    kernel inside the block, once, and at the end how many it compiled and how long that took.

    numba compiles only on a cache miss (a fresh install, another CPU, an edited kernel), so a
    normal run prints nothing. It listens to numba's ``numba:compile`` events, which fire for
    real compilations only (not for loads from the cache); kernels compiled while compiling
    another (its callees) count with it. Thread-safe (the depth stage compiles on its workers).
    """

    def __init__(self, enabled: bool = True, stream=None):
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.kernels = 0  # top-level compilations seen
        self.seconds = 0.0  # time spent in them (overlapping ones counted once each)
        self._lock = threading.Lock()
        self._local = threading.local()

    def __enter__(self) -> "CompileNotice":
        if self.enabled:
            from numba.core import event  # (here: importing numba takes ~0.6 s)

            notice = self

            class _Listener(event.Listener):
                def on_start(self, ev) -> None:
                    notice.on_start(ev)

                def on_end(self, ev) -> None:
                    notice.on_end(ev)

            self._listener = _Listener()
            event.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc) -> None:
        if not self.enabled:
            return
        from numba.core import event

        event.unregister("numba:compile", self._listener)
        if self.kernels:
            self._say(f"compiled {self.kernels} numba kernel{'s' if self.kernels != 1 else ''} in "
                      f"{self.seconds:.0f} s; they are cached, so later runs start at once")

    def on_start(self, event) -> None:
        depth = getattr(self._local, "depth", 0)
        self._local.depth = depth + 1
        if depth:
            return
        self._local.t0 = time.perf_counter()
        with self._lock:
            first = self.kernels == 0
            self.kernels += 1
        if first:
            self._say("numba is compiling casnav's kernels for this CPU (first run only; this can "
                      "take a few minutes on a slow machine)...")

    def on_end(self, event) -> None:
        self._local.depth = getattr(self._local, "depth", 1) - 1
        if self._local.depth == 0:
            with self._lock:
                self.seconds += time.perf_counter() - self._local.t0

    def _say(self, text: str) -> None:
        with self._lock:
            if id(self.stream) in _open_lines:  # (a bar's line: the bar redraws below)
                self.stream.write("\n")
                _open_lines.discard(id(self.stream))
            self.stream.write(f"casnav: {text}\n")
            self.stream.flush()
