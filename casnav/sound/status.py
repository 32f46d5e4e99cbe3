"""Status sounds: short, centred (both ears), lower-register note patterns, so silence is never
ambiguous. They differ from cues (short high sine pulses, spatialised) in register, length and
contour:

* ``camera_lost``: two falling notes (D5 -> G4);   ``camera_back``: the same two notes rising;
* ``overload`` (the pipeline cannot keep up): three quick low notes (E4 E4 E4);
* ``recovered``: two low rising notes (E4 -> A4);
* ``view_blocked`` (frames come, but the camera sees nothing: a covered lens, darkness, glare):
  three falling notes (G4 E4 C4);   ``view_clear``: the same three notes rising.
"""

from __future__ import annotations

from enum import Enum

import numpy as np

from casnav.sound.params import SoundParams

ATTACK_FRACTION = 0.2  # raised-cosine attack and release, as a fraction of a note
HARMONICS = (1.0, 0.3, 0.15)  # amplitudes of the 1st, 2nd, 3rd harmonic of a status note


class StatusEvent(str, Enum):
    CAMERA_LOST = "camera_lost"
    CAMERA_BACK = "camera_back"
    OVERLOAD = "overload"
    RECOVERED = "recovered"
    VIEW_BLOCKED = "view_blocked"
    VIEW_CLEAR = "view_clear"


# note frequencies (Hz) of each event, in order
STATUS_NOTES_HZ: dict[StatusEvent, tuple[float, ...]] = {
    StatusEvent.CAMERA_LOST: (587.33, 392.0),
    StatusEvent.CAMERA_BACK: (392.0, 587.33),
    StatusEvent.OVERLOAD: (329.63, 329.63, 329.63),
    StatusEvent.RECOVERED: (329.63, 440.0),
    StatusEvent.VIEW_BLOCKED: (392.0, 329.63, 261.63),
    StatusEvent.VIEW_CLEAR: (261.63, 329.63, 392.0),
}

EVENTS: tuple[StatusEvent, ...] = tuple(StatusEvent)


def status_event(event: "StatusEvent | str") -> StatusEvent:
    """Parse an event name; ValueError names the valid ones."""
    try:
        return StatusEvent(event)
    except ValueError:
        raise ValueError(f"unknown status event {event!r}; one of {', '.join(e.value for e in EVENTS)}") from None


def render_status(event: "StatusEvent | str", sample_rate_hz: int, params: SoundParams = SoundParams()) -> np.ndarray:
    """(n,) float32 mono waveform of one status sound, scaled by ``params.status_gain``."""
    notes = STATUS_NOTES_HZ[status_event(event)]
    n_note = int(round(params.status_note_s * sample_rate_hz))
    n_gap = int(round(params.status_gap_s * sample_rate_hz))
    t = np.arange(n_note) / sample_rate_hz
    n_ramp = max(1, int(ATTACK_FRACTION * n_note))
    env = np.ones(n_note)
    ramp = 0.5 - 0.5 * np.cos(np.pi * np.arange(n_ramp) / n_ramp)
    env[:n_ramp] = ramp
    env[-n_ramp:] = ramp[::-1]
    norm = sum(HARMONICS)
    parts = []
    for f in notes:
        tone = sum(a * np.sin(2 * np.pi * (h + 1) * f * t) for h, a in enumerate(HARMONICS)) / norm
        parts += [tone * env, np.zeros(n_gap)]
    return (np.concatenate(parts[:-1]) * params.status_gain).astype(np.float32)


def status_table(sample_rate_hz: int, params: SoundParams = SoundParams()) -> tuple[np.ndarray, np.ndarray]:
    """All status sounds as ((E, M) float32 zero-padded table, (E,) int64 lengths), rows in EVENTS order."""
    waves = [render_status(e, sample_rate_hz, params) for e in EVENTS]
    m = max(len(w) for w in waves)
    table = np.zeros((len(waves), m), np.float32)
    for i, w in enumerate(waves):
        table[i, :len(w)] = w
    return table, np.array([len(w) for w in waves], np.int64)
