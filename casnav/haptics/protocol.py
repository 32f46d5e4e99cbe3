"""The casnav haptics line protocol (version 1), host -> device, ASCII over a serial port.

Every message is one line, NMEA style::

    $<body>*<CS>\\n

``CS`` is the XOR of all bytes of ``<body>`` as two upper-case hex digits. The device drops lines
whose checksum does not match. ``<body>`` is comma-separated, first field the message type:

``H,<seq>,<pulse_ms>,<urgent>,<i_0>,...,<i_{n-1}>``  -- motor frame
    seq: 0..65535, +1 per message (wraps), so the device can count lost lines;
    pulse_ms: vibration pulse period of the most urgent cue, ms (0 = no cue);
    urgent: 1 if the most urgent cue is a collision risk (the device may use a distinct pattern);
    i_k: intensity of motor k, 0..255 (0 = off), motors numbered left to right.
    An all-zero frame means "clear". The host re-sends the current frame at least every
    ``heartbeat_s``; a device that receives nothing for ``device_timeout_ms`` turns every motor off.

``S,<seq>,<event>``  -- status: camera_lost, camera_back, overload, recovered, view_blocked, view_clear.

Examples: ``$H,17,125,1,0,0,230,90,0,0,0,0*5D`` (an urgent cue slightly left of centre, pulsing
every 125 ms, on an 8-motor belt); ``$S,18,camera_lost*18``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from casnav.haptics.params import HapticsParams
from casnav.sound.scene import SoundScene

PROTOCOL_VERSION = 1
SEQ_MODULO = 1 << 16
MAX_INTENSITY = 255


def checksum(body: str) -> str:
    """XOR of the body's bytes, two upper-case hex digits."""
    c = 0
    for b in body.encode("ascii"):
        c ^= b
    return f"{c:02X}"


@dataclass(frozen=True)
class MotorFrame:
    """One ``H`` message. intensities: per motor 0..255, left to right."""

    seq: int
    pulse_ms: int
    urgent: bool
    intensities: tuple[int, ...]


@dataclass(frozen=True)
class StatusMessage:
    """One ``S`` message."""

    seq: int
    event: str


def encode(msg: "MotorFrame | StatusMessage") -> bytes:
    """The wire bytes of a message (one line, ``\\n`` terminated)."""
    if isinstance(msg, MotorFrame):
        if any(not 0 <= i <= MAX_INTENSITY for i in msg.intensities):
            raise ValueError(f"intensities must be 0..{MAX_INTENSITY}: {msg.intensities}")
        body = ",".join(["H", str(msg.seq % SEQ_MODULO), str(int(msg.pulse_ms)), str(int(bool(msg.urgent)))]
                        + [str(int(i)) for i in msg.intensities])
    elif isinstance(msg, StatusMessage):
        if not msg.event.isidentifier():
            raise ValueError(f"bad status event {msg.event!r}")
        body = f"S,{msg.seq % SEQ_MODULO},{msg.event}"
    else:
        raise TypeError(f"cannot encode {type(msg).__name__}")
    return f"${body}*{checksum(body)}\n".encode("ascii")


def decode(line: "bytes | str") -> "MotorFrame | StatusMessage":
    """Parse one line; ValueError on a bad frame or checksum."""
    s = line.decode("ascii") if isinstance(line, bytes) else line
    s = s.strip()
    if not s.startswith("$") or "*" not in s:
        raise ValueError(f"not a casnav haptics line: {s!r}")
    body, cs = s[1:].rsplit("*", 1)
    if checksum(body) != cs.upper():
        raise ValueError(f"checksum mismatch in {s!r} (expected {checksum(body)})")
    f = body.split(",")
    if f[0] == "H" and len(f) >= 4:
        return MotorFrame(int(f[1]), int(f[2]), f[3] == "1", tuple(int(v) for v in f[4:]))
    if f[0] == "S" and len(f) == 3:
        return StatusMessage(int(f[1]), f[2])
    raise ValueError(f"unknown message {s!r}")


def scene_to_motors(scene: SoundScene, params: HapticsParams = HapticsParams()) -> tuple[tuple[int, ...], int, bool]:
    """(intensities per motor, pulse_ms, urgent) for a scene.

    Each cue vibrates the two motors nearest its azimuth (linear panning between motor centres,
    scaled so that the nearer motor gets the cue's full level), with an intensity from its gain (at least ``min_intensity``; urgent cues at least
    ``urgent_min_intensity``); overlapping cues take the maximum. pulse_ms and urgent come from
    the most urgent (first) cue. Silence -> all zeros.
    """
    n = max(int(params.n_motors), 1)
    levels = [0.0] * n
    for src in scene.sources:
        level = max(src.gain * MAX_INTENSITY, params.min_intensity)
        if src.urgent:
            level = max(level, params.urgent_min_intensity)
        level = min(level, MAX_INTENSITY)
        half = math.radians(params.span_deg) / 2
        u = (min(max(src.azimuth_rad, -half), half) + half) / (2 * half) if half > 0 else 0.5
        x = u * (n - 1)  # position in motor units
        k = min(int(math.floor(x)), n - 1)
        frac = x - k
        peak = max(frac, 1 - frac)  # the nearer motor gets the full level, the other its share
        levels[k] = max(levels[k], level * (1 - frac) / peak)
        if k + 1 < n:
            levels[k + 1] = max(levels[k + 1], level * frac / peak)
    if not scene.sources:
        return tuple([0] * n), 0, False
    top = scene.sources[0]
    pulse_ms = int(round(1000.0 / top.pulse_rate_hz)) if top.pulse_rate_hz > 0 else 0
    return tuple(int(round(v)) for v in levels), pulse_ms, bool(top.urgent)
