"""Parameters of the sound stage (mapping, spatialisation, synthesis, live output).

Every field has a default and a comment with its unit; field types are bool/int/float/str/tuple
so the dataclass maps one-to-one onto a TOML table ``[sound]``.
"""

from __future__ import annotations

from dataclasses import dataclass

from casnav.params_check import require


@dataclass(frozen=True)
class SoundParams:
    # ------------------------------------------------------------------ output
    sample_rate_hz: int = 48000  # audio sample rate, Hz
    blocksize_frames: int = 480  # frames per audio callback (480 @ 48 kHz = 10 ms)
    master_gain: float = 0.3  # linear gain of one full-scale cue; 3 cues + status stay below 1.0

    # ------------------------------------------------------------------ which objects sound
    max_sources: int = 3  # at most this many simultaneous cues (Zhong & Yost 2017: ~3)
    hazard_on_depth_m: float = 8.0  # an object starts to sound when nearer than this, metres
    hazard_off_depth_m: float = 10.0  # ... and stops when farther than this (hysteresis), metres
    min_score_on: float = 0.5  # detection confidence needed to start a cue
    min_score_off: float = 0.3  # confidence below which a sounding cue stops
    hold_s: float = 0.4  # a cue whose object vanished keeps sounding this long (dropout bridge), s
    sticky_rank_bonus: int = 1  # a sounding object competes for a slot as if ranked this much higher

    # ------------------------------------------------------------------ urgency
    urgent_on_ttc_s: float = 3.0  # approaching with time to contact below this -> urgent cue, s
    urgent_off_ttc_s: float = 4.0  # urgent cue ends when time to contact rises above this, s
    receding_gain: float = 0.35  # gain factor for objects known to move away (0 = silent)

    # ------------------------------------------------------------------ distance -> cue
    near_depth_m: float = 1.0  # at or nearer than this the cue is at its most intense, metres
    far_depth_m: float = 8.0  # at or farther than this the cue is at its least intense, metres
    rate_near_hz: float = 8.0  # pulse repetition rate at near_depth_m, pulses/s
    rate_far_hz: float = 1.5  # pulse repetition rate at far_depth_m, pulses/s
    urgent_rate_factor: float = 1.5  # urgent cues pulse this much faster
    pitch_near_hz: float = 1000.0  # tone frequency at near_depth_m, Hz
    pitch_far_hz: float = 500.0  # tone frequency at far_depth_m, Hz
    urgent_pitch_factor: float = 1.26  # urgent cues are a major third higher
    gain_near: float = 1.0  # relative loudness at near_depth_m
    gain_far: float = 0.3  # relative loudness at far_depth_m
    pulse_s: float = 0.04  # duration of one Hann-windowed pulse, s
    urgent_pulse_s: float = 0.03  # urgent pulses are shorter and brighter, s
    urgent_brightness: float = 1.0  # weight of the 2nd/3rd harmonics of urgent cues (0 = pure tone)
    max_azimuth_deg: float = 90.0  # azimuths are clipped to +-this, degrees

    # ------------------------------------------------------------------ synthesis
    ramp_s: float = 0.015  # time constant of parameter ramps (gain, pitch, ITD, filter), s
    n_voices: int = 6  # synth voices (2 x max_sources so released cues fade while new ones start)

    # ------------------------------------------------------------------ spherical head (spatial)
    # head radius of the spherical-head model, metres; with it the rendered ITD (delay + head-shadow
    # phase) matches MIT KEMAR's at 500 Hz within 4 % up to 60 degrees (casnav/sound/README.md)
    head_radius_m: float = 0.0875
    speed_of_sound_mps: float = 343.0  # speed of sound, m/s
    shadow_alpha_min: float = 0.1  # Brown-Duda head-shadow minimum alpha (at theta_min)
    shadow_theta_min_deg: float = 150.0  # Brown-Duda angle from the ear of deepest shadow, degrees

    # ------------------------------------------------------------------ status sounds
    status_gain: float = 0.25  # linear gain of status sounds (camera lost/back, overload/recovered)
    status_note_s: float = 0.09  # duration of one status note, s
    status_gap_s: float = 0.04  # silence between status notes, s

    # ------------------------------------------------------------------ live output
    latency: str = "low"  # PortAudio suggested latency: "low", "high" or seconds as a string
    # stopping the output stream may wait this long; a stream whose audio server died (JACK gone)
    # never stops, and the app must still exit (it is then left to the OS), s
    close_timeout_s: float = 1.0
    device: str = ""  # output device name or index ("" = system default)

    def __post_init__(self) -> None:
        """Refuse values the sound stage cannot use (a TOML file's mistakes are then reported by
        the config loader with the file and section)."""
        checks = (
            (self.sample_rate_hz > 0, f"sample_rate_hz must be > 0, got {self.sample_rate_hz}"),
            (self.blocksize_frames >= 1, f"blocksize_frames must be >= 1, got {self.blocksize_frames}"),
            (self.close_timeout_s > 0, f"close_timeout_s must be > 0, got {self.close_timeout_s}"),
            (self.master_gain >= 0, f"master_gain must be >= 0, got {self.master_gain}"),
            (self.max_sources >= 1, f"max_sources must be >= 1, got {self.max_sources}"),
            (self.n_voices >= 1, f"n_voices must be >= 1, got {self.n_voices}"),
            (self.hazard_off_depth_m >= self.hazard_on_depth_m, "hazard_off_depth_m must be >= hazard_on_depth_m"),
            (self.urgent_off_ttc_s >= self.urgent_on_ttc_s, "urgent_off_ttc_s must be >= urgent_on_ttc_s"),
            (self.far_depth_m > self.near_depth_m, "far_depth_m must be > near_depth_m"),
            (self.pulse_s > 0 and self.urgent_pulse_s > 0, "pulse_s and urgent_pulse_s must be > 0"),
            (self.ramp_s > 0, f"ramp_s must be > 0, got {self.ramp_s}"),
            (self.head_radius_m > 0 and self.speed_of_sound_mps > 0,
             "head_radius_m and speed_of_sound_mps must be > 0"),
        )
        require("SoundParams", checks)
