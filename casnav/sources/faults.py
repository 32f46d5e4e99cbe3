"""A fault-injecting wrapper around any source, for tests and demos of the live pipeline's resilience.

Faults are scheduled by the position of the frame in the stream (0 = first frame delivered):
``Disconnect(at, duration_s)`` raises :class:`SourceLost` instead of that frame and refuses
``reopen()`` for ``duration_s``; ``Stall(at, duration_s)`` delivers that frame ``duration_s`` late;
``Corrupt(at, kind)`` replaces that frame by a broken one (``kind`` "shape": left/right differ,
"size": half-height images, "dtype": float images); ``Cover(at, frames, level_dn)`` covers the
lenses for ``frames`` frames from that one: both images become a uniform ``level_dn`` with the
sensor's noise (a hand over the camera; 3 DN is darkness, 250 glare).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Iterator, Sequence

import numpy as np

from casnav.errors import DeviceError
from casnav.sources.base import SourceBase, SourceLost
from casnav.types import StereoFrame

CORRUPT_KINDS = ("shape", "size", "dtype")
_SLEEP_SLICE_S = 0.02  # granularity of interruptible sleeps, s


@dataclass(frozen=True)
class Disconnect:
    at: int            # position of the frame that is replaced by the disconnection
    duration_s: float  # how long reopen() keeps failing, s


@dataclass(frozen=True)
class Stall:
    at: int
    duration_s: float  # extra delay before that frame, s


@dataclass(frozen=True)
class Corrupt:
    at: int
    kind: str = "shape"  # one of CORRUPT_KINDS

    def __post_init__(self):
        if self.kind not in CORRUPT_KINDS:
            raise ValueError(f"Corrupt.kind must be one of {CORRUPT_KINDS}, got {self.kind!r}")


@dataclass(frozen=True)
class Cover:
    at: int
    frames: int               # frames covered, from ``at`` on
    level_dn: float = 90.0    # brightness under the cover, DN
    noise_dn: float = 2.0     # the sensor's noise on it, DN (Gaussian sigma)

    def __post_init__(self):
        if self.frames < 1 or not 0 <= self.level_dn <= 255 or self.noise_dn < 0:
            raise ValueError(f"Cover needs frames >= 1, 0 <= level_dn <= 255 and noise_dn >= 0, got {self}")


def covered_frame(frame: StereoFrame, cover: Cover, rng: np.random.Generator) -> StereoFrame:
    """``frame`` with both lenses covered (``Cover``); images keep their shape and dtype."""
    def blank(img: np.ndarray) -> np.ndarray:
        return np.clip(np.rint(rng.normal(cover.level_dn, cover.noise_dn, img.shape)), 0, 255).astype(img.dtype)

    return replace(frame, left=blank(frame.left), right=blank(frame.right))


def corrupt_frame(frame: StereoFrame, kind: str) -> StereoFrame:
    """A broken copy of ``frame`` (see module docstring for the kinds)."""
    if kind == "shape":
        return replace(frame, right=np.ascontiguousarray(frame.right[:, : frame.right.shape[1] // 2]))
    if kind == "size":
        h = frame.left.shape[0] // 2
        return replace(frame, left=frame.left[:h].copy(), right=frame.right[:h].copy())
    if kind == "dtype":
        return replace(frame, left=frame.left.astype(np.float32), right=frame.right.astype(np.float32))
    raise ValueError(f"unknown corruption {kind!r}; expected one of {CORRUPT_KINDS}")


class FaultySource(SourceBase):
    """Wraps ``inner`` and injects ``faults``; counts what it injected in ``injected``."""

    def __init__(self, inner, faults: Sequence[Disconnect | Stall | Corrupt | Cover],
                 clock=time.monotonic) -> None:
        self.inner = inner
        self.name = f"faulty({inner.name})"
        self.fps = inner.fps
        self.rig = inner.rig
        self.clock_is_monotonic = inner.clock_is_monotonic
        self._faults = {}
        for f in faults:
            self._faults.setdefault(int(f.at), []).append(f)
        self._clock = clock
        self._it: Iterator[StereoFrame] | None = None
        self._pos = 0
        self._down_until: float | None = None
        self._closed = False
        self.injected = {"disconnect": 0, "stall": 0, "corrupt": 0, "covered": 0, "reopen_refused": 0}
        self._covers = [f for f in faults if isinstance(f, Cover)]
        self._rng = np.random.default_rng(0)  # the covers' noise

    def _sleep(self, seconds: float) -> None:
        end = self._clock() + seconds
        while not self._closed and self._clock() < end:
            time.sleep(min(_SLEEP_SLICE_S, max(0.0, end - self._clock())))

    def __iter__(self) -> Iterator[StereoFrame]:
        if self._down_until is not None:
            raise SourceLost(f"{self.name}: camera disconnected; call reopen()")
        if self._it is None:
            self._it = iter(self.inner)
        while not self._closed:
            pos = self._pos
            faults = self._faults.pop(pos, [])
            for f in faults:
                if isinstance(f, Disconnect):
                    self.injected["disconnect"] += 1
                    self._down_until = self._clock() + f.duration_s
                    self._pos += 1
                    next(self._it, None)  # the frame that was lost
                    raise SourceLost(f"{self.name}: camera disconnected at frame position {pos} (injected)")
            try:
                frame = next(self._it)
            except StopIteration:
                return
            self._pos += 1
            for f in faults:
                if isinstance(f, Stall):
                    self.injected["stall"] += 1
                    self._sleep(f.duration_s)
                elif isinstance(f, Corrupt):
                    self.injected["corrupt"] += 1
                    frame = corrupt_frame(frame, f.kind)
            for c in self._covers:
                if c.at <= pos < c.at + c.frames:
                    self.injected["covered"] += 1
                    frame = covered_frame(frame, c, self._rng)
                    break
            yield frame

    def reopen(self) -> None:
        if self._down_until is not None and self._clock() < self._down_until:
            self.injected["reopen_refused"] += 1
            raise DeviceError(f"{self.name}: camera still disconnected (injected)")
        self._down_until = None

    def close(self) -> None:
        self._closed = True
        self.inner.close()


def parse_faults(spec: str) -> list[Disconnect | Stall | Corrupt | Cover]:
    """Faults from a comma-separated string, for demos: ``disconnect@30:2.0`` (at frame position
    30, for 2 s), ``stall@80:1.5``, ``corrupt@50`` or ``corrupt@50:dtype``, ``cover@40:30``
    (frames 40-69 covered) or ``cover@40:30:3`` (in darkness, 3 DN)."""
    from casnav.errors import CasnavError

    usage = "expected e.g. 'disconnect@30:2,stall@80:1.5,corrupt@50:shape,cover@40:30'"
    out = []
    for item in filter(None, (s.strip() for s in spec.split(","))):
        try:
            kind, rest = item.split("@", 1)
            at, _, arg = rest.partition(":")
            kind = kind.strip().lower()
            if kind == "disconnect":
                out.append(Disconnect(int(at), float(arg)))
            elif kind == "stall":
                out.append(Stall(int(at), float(arg)))
            elif kind == "corrupt":
                out.append(Corrupt(int(at), arg or "shape"))
            elif kind == "cover":
                n, _, level = arg.partition(":")
                out.append(Cover(int(at), int(n), float(level)) if level else Cover(int(at), int(n)))
            else:
                raise ValueError(kind)
        except ValueError:
            raise CasnavError(f"bad fault {item!r} in {spec!r}: {usage}") from None
    return out
