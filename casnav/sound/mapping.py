"""Object -> cue mapping: which tracked objects sound, and how.

Pure given its state: ``SoundMapper.update`` depends only on the objects, the time and what it
sounded before (hysteresis). Design (see casnav/sound/README.md):

* direction: azimuth from the box centre and the rig's intrinsics, ``atan2(u - cx, f)``;
* distance: pulse repetition rate (parking-sensor style), pitch and loudness all rise as the
  object comes nearer (linear in depth between ``near_depth_m`` and ``far_depth_m``);
* urgency: approaching with time to contact below ``urgent_on_ttc_s`` -> a faster, higher, shorter
  and brighter (harmonic-rich) pulse;
* receding objects are quieter (``receding_gain``; 0 makes them silent);
* at most ``max_sources`` cues, the top-ranked hazards, with a bonus for already-sounding ones;
* hysteresis on depth, confidence and time to contact, plus a short hold over detection dropouts,
  so cues do not flicker; no hazard -> an empty scene (silence means "clear").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from casnav.rig import Rig
from casnav.sound.params import SoundParams
from casnav.sound.scene import SoundScene, SoundSource
from casnav.types import TrackedObject


@dataclass
class _CueState:
    sounding: bool = False
    urgent: bool = False
    last_seen_t_s: float = -math.inf
    last_rank: int = 0
    last_source: SoundSource | None = None


def box_azimuth_elevation_rad(box: Sequence[float], f_px: float, cx: float, cy: float) -> tuple[float, float]:
    """(azimuth, elevation) in radians of a box centre; azimuth > 0 right, elevation > 0 up.

    box: (x0, y0, x1, y1) left-image px, x1/y1 exclusive; f_px, cx, cy: rectified intrinsics, px.
    """
    x0, y0, x1, y1 = (float(v) for v in box)
    u = 0.5 * (x0 + x1 - 1.0)  # centre of the pixels x0..x1-1
    v = 0.5 * (y0 + y1 - 1.0)
    return math.atan2(u - cx, f_px), math.atan2(cy - v, f_px)


class SoundMapper:
    """Turns ranked tracked objects into a ``SoundScene``; keeps the hysteresis state.

    rig: rectified rig of the left image the boxes refer to (f_px, cx, cy).
    """

    def __init__(self, rig: Rig, params: SoundParams = SoundParams()):
        self.params = params  # (SoundParams checks its hysteresis and range pairs itself)
        self.f_px, self.cx, self.cy = rig.f_px, rig.cx, rig.cy
        self._state: dict[int, _CueState] = {}

    def reset(self) -> None:
        """Forget all hysteresis state (e.g. after the camera was lost)."""
        self._state.clear()

    # ------------------------------------------------------------------ cue parameters
    def cue(self, obj: TrackedObject, urgent: bool) -> SoundSource:
        """The cue of one object (no hysteresis): direction, distance and urgency mapping."""
        p = self.params
        az, el = box_azimuth_elevation_rad(obj.box, self.f_px, self.cx, self.cy)
        max_az = math.radians(p.max_azimuth_deg)
        az = min(max(az, -max_az), max_az)
        u = (float(obj.depth_m) - p.near_depth_m) / (p.far_depth_m - p.near_depth_m)
        u = min(max(u, 0.0), 1.0)
        rate = p.rate_near_hz + (p.rate_far_hz - p.rate_near_hz) * u
        pitch = p.pitch_near_hz * (p.pitch_far_hz / p.pitch_near_hz) ** u
        gain = p.gain_near + (p.gain_far - p.gain_near) * u
        pulse_s, bright = p.pulse_s, 0.0
        if urgent:
            rate *= p.urgent_rate_factor
            pitch *= p.urgent_pitch_factor
            pulse_s, bright = p.urgent_pulse_s, p.urgent_brightness
        if _receding(obj):
            gain *= p.receding_gain
        return SoundSource(id=int(obj.id), azimuth_rad=az, elevation_rad=el, depth_m=float(obj.depth_m),
                           pulse_rate_hz=rate, pitch_hz=pitch, gain=min(max(gain, 0.0), 1.0),
                           pulse_s=pulse_s, brightness=bright, urgent=bool(urgent),
                           approaching=bool(obj.approaching))

    # ------------------------------------------------------------------ per frame
    def update(self, objects: Sequence[TrackedObject], t_s: float) -> SoundScene:
        """The scene for the frame at ``t_s`` (s). ``objects`` are ranked, most urgent first."""
        p = self.params
        candidates: list[tuple[int, int, int, SoundSource]] = []  # (priority, not sounding, rank, source)
        present: set[int] = set()
        for rank, obj in enumerate(objects):
            oid = int(obj.id)
            present.add(oid)
            st = self._state.setdefault(oid, _CueState())
            st.last_seen_t_s, st.last_rank = t_s, rank
            depth = float(obj.depth_m)
            ttc = obj.ttc_s if (obj.approaching and obj.ttc_s is not None) else math.inf
            st.urgent = bool(obj.approaching) and ttc < (p.urgent_off_ttc_s if st.urgent else p.urgent_on_ttc_s)
            depth_ok = math.isfinite(depth) and depth <= (p.hazard_off_depth_m if st.sounding else p.hazard_on_depth_m)
            score_ok = obj.score >= (p.min_score_off if st.sounding else p.min_score_on)
            silent_receding = _receding(obj) and p.receding_gain <= 0.0
            if score_ok and (depth_ok or st.urgent) and not silent_receding and math.isfinite(depth):
                src = self.cue(obj, st.urgent)
                candidates.append((rank - (p.sticky_rank_bonus if st.sounding else 0), int(not st.sounding), rank, src))
            else:
                st.sounding = False
                st.last_source = None
        # objects that vanished for a moment keep sounding for hold_s (detection dropouts)
        for oid, st in list(self._state.items()):
            if oid in present:
                continue
            if st.sounding and st.last_source is not None and t_s - st.last_seen_t_s <= p.hold_s:
                candidates.append((st.last_rank - p.sticky_rank_bonus, 0, st.last_rank, st.last_source))
            elif t_s - st.last_seen_t_s > p.hold_s:
                del self._state[oid]
        candidates.sort(key=lambda c: c[:3])  # ties go to the already-sounding cue
        chosen = candidates[:max(p.max_sources, 0)]
        by_id = {c[3].id: c[3] for c in chosen}
        for oid, st in self._state.items():
            st.sounding = oid in by_id
            if st.sounding:
                st.last_source = by_id[oid]
        chosen.sort(key=lambda c: c[2])
        return SoundScene(t_s=float(t_s), sources=tuple(c[3] for c in chosen))


def _receding(obj: TrackedObject) -> bool:
    """Known to move away: not approaching, with a measured velocity (None = too new to know)."""
    return (not obj.approaching) and obj.velocity_mps is not None
