"""Parameters of the synthetic street renderer (``[sim]`` table of the TOML config).

Every field has a default and a comment with its unit and meaning. Ranges ``(lo, hi)`` are
sampled uniformly per clip from the scenario seed. Field types are bool/int/float/str/tuple only.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SimParams:
    # ---------------------------------------------------------------- stereo camera (OAK-D-like)
    hfov_deg: float = 72.0                 # horizontal field of view of the rectified pair, degrees
    baseline_m: float = 0.075              # stereo baseline, m (OAK-D / OAK-D Lite 7.5 cm)
    near_m: float = 0.05                   # rays ignore hits closer than this, m

    # ---------------------------------------------------------------- rendering
    supersample: int = 1                   # rays per pixel side for the images (1 = one centre ray)
    tile_px: int = 16                      # screen tile side for primitive binning, px
    psf_sigma_px: float = 0.5              # Gaussian lens/sensor blur applied to both images, px
    exposure_dn: float = 235.0             # digital number of radiance 1.0 (albedo 1, fully lit)
    ambient: float = 0.5                   # ambient (sky) share of the lighting
    diffuse: float = 0.5                   # sun share of the lighting, × max(0, n·sun)
    sun_elevation_deg: tuple = (25.0, 60.0)  # sun elevation range, degrees above the horizon
    sky_horizon: float = 0.95              # sky radiance at the horizon
    sky_zenith: float = 0.75               # sky radiance straight up

    # ---------------------------------------------------------------- sensor
    noise_sigma_dn: float = 2.0            # Gaussian read/shot noise per pixel, DN (both cameras)
    right_gain_max: float = 0.04           # right camera gain drawn from 1 ± this (left gain is 1)
    right_offset_max_dn: float = 4.0       # right camera offset drawn from ± this, DN
    # auto-exposure at work: both cameras' gain swings as 1 + amp·sin(2π t / period) (0 = constant)
    exposure_wave_amp: float = 0.0
    exposure_wave_period_s: float = 2.0
    # unsynchronised cameras (two free-running UVC cameras paired by timestamp): the right image
    # is captured this long after the left one (the head and the movers have moved on), s; 0 = a
    # synchronised pair (the OAK-D, a side-by-side camera)
    right_time_offset_s: float = 0.0

    # ---------------------------------------------------------------- wearer (head-mounted camera)
    walk_speed_mps: tuple = (1.1, 1.35)    # forward walking speed range, m/s
    eye_height_m: tuple = (1.5, 1.75)      # camera height above the sidewalk, m
    step_hz: tuple = (1.7, 2.1)            # step rate (two steps per stride), Hz
    bob_amp_m: tuple = (0.015, 0.03)       # vertical head bob amplitude at the step rate, m
    sway_amp_m: tuple = (0.01, 0.025)      # lateral sway amplitude at the stride rate, m
    stand_sway_amp_m: float = 0.004        # balance sway while standing, m
    yaw_scan_walk_deg: tuple = (10.0, 15.0)  # slow yaw scanning amplitude while walking, degrees
    yaw_scan_stand_deg: tuple = (14.0, 22.0)  # yaw scanning amplitude while standing, degrees
    yaw_period_s: tuple = (5.0, 8.0)       # period of the yaw scanning, s
    yaw_bias_max_deg: float = 14.0         # the gaze centre turns towards the movers by at most this
    pitch_down_deg: tuple = (4.0, 10.0)    # mean downward head pitch, degrees
    step_pitch_deg: float = 0.8            # pitch oscillation at the step rate, degrees
    step_roll_deg: float = 1.0             # roll oscillation at the stride rate, degrees
    jitter_deg: float = 0.35               # smooth random jitter on yaw/pitch/roll (1-sigma), degrees
    neck_to_camera_m: tuple = (0.0, -0.1, 0.09)  # camera centre from the neck pivot, camera axes, m
