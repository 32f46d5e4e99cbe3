"""The rendered signal: kernel vs a slow reference, ITD, ILD, pulse rate, no clicks, no allocation."""

import math
import tracemalloc

import numpy as np
import pytest

from casnav.sound.offline import OfflineSonifier, read_wav
from casnav.sound.params import SoundParams
from casnav.sound.scene import SoundScene, SoundSource
from casnav.sound.spatial import binaural_params, head_shadow_coeffs, woodworth_itd_s
from casnav.sound.status import EVENTS, render_status
from casnav.sound.synth import Sonifier

SR = 48000
BLOCK = 480


def source(az_deg=0.0, rate=4.0, pitch=800.0, gain=1.0, pulse_s=0.04, bright=0.0, oid=1):
    return SoundSource(oid, math.radians(az_deg), 0.0, 3.0, rate, pitch, gain, pulse_s, bright, bright > 0, True)


def render(scenes, seconds, params=SoundParams(), sr=SR):
    """scenes: [(t_s, SoundScene)]; rendered with the offline driver (same synth as live)."""
    off = OfflineSonifier(params, sample_rate=sr)
    for t, sc in scenes:
        off.push(t, sc)
    return off.render(seconds)


def slow_reference(src: SoundSource, n: int, params: SoundParams, sr=SR) -> np.ndarray:
    """Obvious per-formula rendering of one constant source (pulses start at 0, 1/rate, ...)."""
    t = np.arange(n)
    plen = src.pulse_s * sr
    # pulse k starts at the first sample where the phase (i * rate/sr, starting at 1) wraps
    starts = [0]
    ph = 1.0
    for i in range(n):
        if ph >= 1.0:
            ph -= math.floor(ph)
            if i:
                starts.append(i)
        ph += src.pulse_rate_hz / sr
    since = np.full(n, 1e12)
    for s in starts:
        since[s:] = t[s:] - s
    env = np.where(since < plen, 0.5 - 0.5 * np.cos(2 * np.pi * since / plen), 0.0)
    phase = 2 * np.pi * ((t * (src.pitch_hz / sr)) % 1.0)
    b = src.brightness
    tone = (np.sin(phase) + b * (0.5 * np.sin(2 * phase) + 0.25 * np.sin(3 * phase))) / (1 + 0.75 * b)
    mono = tone * env * src.gain * params.master_gain
    dl, dr, al, ar = binaural_params(src.azimuth_rad, sr, params.head_radius_m, params.speed_of_sound_mps,
                                     params.shadow_alpha_min, params.shadow_theta_min_deg)
    out = np.zeros((n, 2))
    for c, (d, alpha) in enumerate(((dl, al), (dr, ar))):
        delayed = np.interp(t - d, t, mono, left=0.0)
        b0, b1, a1 = head_shadow_coeffs(alpha, sr, params.head_radius_m, params.speed_of_sound_mps)
        y_prev = x_prev = 0.0
        for i in range(n):
            y_prev = b0 * delayed[i] + b1 * x_prev - a1 * y_prev
            x_prev = delayed[i]
            out[i, c] = y_prev
    return out


@pytest.mark.parametrize("az,bright", [(-50.0, 0.0), (20.0, 1.0)])
def test_kernel_matches_slow_reference(az, bright):
    p = SoundParams()
    src = source(az_deg=az, rate=7.0, pitch=650.0, bright=bright, pulse_s=0.03)
    n = 9000
    got = render([(0.0, SoundScene(0.0, (src,)))], n / SR, p)
    want = slow_reference(src, n, p)
    assert np.abs(got - want).max() < 1e-5


def itd_samples(x: np.ndarray, max_lag: int = 60) -> int:
    """Lag (samples) by which the right channel trails the left, by cross-correlation."""
    l, r = x[:, 0].astype(np.float64), x[:, 1].astype(np.float64)
    lags = np.arange(-max_lag, max_lag + 1)
    n = len(l)
    cc = [np.dot(l[max_lag:n - max_lag], r[max_lag + k:n - max_lag + k]) for k in lags]
    return int(lags[int(np.argmax(cc))])


def phase_delay_samples(alpha, f_hz, p: SoundParams, sr=SR) -> float:
    b0, b1, a1 = head_shadow_coeffs(alpha, sr, p.head_radius_m, p.speed_of_sound_mps)
    w = 2 * np.pi * f_hz / sr
    z = np.exp(-1j * w)
    return float(-np.angle((b0 + b1 * z) / (1 + a1 * z)) / w)


@pytest.mark.parametrize("az", [-70.0, -30.0, 30.0, 70.0])
def test_itd_by_cross_correlation(az):
    p = SoundParams()
    pitch = 500.0
    x = render([(0.0, SoundScene(0.0, (source(az_deg=az, pitch=pitch, rate=6.0),)))], 1.0, p)
    lag = itd_samples(x)  # > 0: the right channel trails, i.e. the left leads
    # the left channel leads for a source on the left, the right for one on the right
    assert np.sign(lag) == -np.sign(az)
    # Woodworth delay plus the head-shadow filters' phase-delay difference at the tone frequency
    dl, dr, al, ar = binaural_params(math.radians(az), SR)
    assert dl - dr == pytest.approx(woodworth_itd_s(math.radians(az)) * SR)
    expect = (dr - dl) + phase_delay_samples(ar, pitch, p) - phase_delay_samples(al, pitch, p)
    assert abs(lag - expect) <= 1.5


def rms_db(x):
    return 20 * np.log10(np.sqrt(np.mean(np.square(x.astype(np.float64)))))


@pytest.mark.parametrize("az", [-80.0, -40.0, 0.0, 40.0, 80.0])
def test_ild_louder_on_the_source_side(az):
    x = render([(0.0, SoundScene(0.0, (source(az_deg=az, pitch=1000.0, rate=5.0),)))], 1.0)
    ild = rms_db(x[:, 0]) - rms_db(x[:, 1])  # > 0: left louder
    if az == 0:
        assert abs(ild) < 0.01
    else:
        assert np.sign(ild) == -np.sign(az) and abs(ild) > 1.0


def test_ild_grows_with_azimuth():
    ilds = []
    for az in (-10.0, -30.0, -60.0, -90.0):
        x = render([(0.0, SoundScene(0.0, (source(az_deg=az, pitch=1000.0),)))], 0.5)
        ilds.append(rms_db(x[:, 0]) - rms_db(x[:, 1]))
    assert np.all(np.diff(ilds) > 0)


def pulse_onsets(x: np.ndarray, sr: int, thresh_frac=0.1, min_gap_s=0.02) -> np.ndarray:
    env = np.abs(x).max(axis=1)
    above = env > thresh_frac * env.max()
    idx = np.flatnonzero(above)
    gap = int(min_gap_s * sr)
    onsets = [idx[0]] + [b for a, b in zip(idx[:-1], idx[1:]) if b - a > gap]
    return np.array(onsets) / sr


def test_pulse_rate_measured_from_wav_matches_mapping(tmp_path):
    from casnav.rig import Rig
    from casnav.types import TrackedObject

    rig = Rig.from_rectified(400.0, 320.0, 240.0, 0.075, 640, 480)
    for depth in (1.5, 4.0, 7.0):
        o = TrackedObject(1, (100, 200, 140, 240), depth, (-1.0, 0.0, depth), (0.0, 0.0, -1.0), True, None, 0.9)
        off = OfflineSonifier(SoundParams(), rig)
        scene = off.push(0.0, [o])
        wav = tmp_path / f"d{depth}.wav"
        off.write_wav(wav, 2.0)
        x, sr = read_wav(wav)
        assert sr == SR and x.shape == (2 * SR, 2)
        onsets = pulse_onsets(x, sr)
        measured = 1.0 / np.median(np.diff(onsets))
        assert measured == pytest.approx(scene.sources[0].pulse_rate_hz, rel=0.02)
        assert onsets[0] < 0.15 * SoundParams().pulse_s  # Hann pulse crosses 10 % at 10 % of its length


def test_cue_starts_at_push_time():
    x = render([(0.25, SoundScene(0.25, (source(rate=3.0),)))], 0.6)
    at = int(0.25 * SR)
    assert np.all(x[:at] == 0)
    first = int(np.flatnonzero(np.abs(x).max(axis=1) > 0)[0])
    # straight ahead both ears are delayed by a/c (the Brown-Duda delays are shifted to be >= 0)
    ear_delay = SoundParams().head_radius_m / SoundParams().speed_of_sound_mps * SR
    assert at <= first <= at + math.ceil(ear_delay) + 1


def max_slope_bound(p: SoundParams, pitch_max_hz: float, gain_max: float) -> float:
    """Largest per-sample step of a smooth cue: a full-gain tone with 2nd/3rd harmonics at pitch_max.
    The head-shadow filter can boost high frequencies by up to alpha_max = 2 (+6 dB)."""
    harmonic_slope = (1 + 0.5 * 2 + 0.25 * 3) / (1 + 0.75)
    return 2 * np.pi * pitch_max_hz / SR * harmonic_slope * gain_max * p.master_gain * 2.0


def test_no_clicks_across_parameter_changes():
    rng = np.random.default_rng(7)
    p = SoundParams()
    scenes = []
    for k in range(40):  # a new random scene every 50 ms, mid-pulse, with voices coming and going
        n_src = int(rng.integers(0, 4))
        srcs = tuple(source(az_deg=float(rng.uniform(-90, 90)), rate=float(rng.uniform(2, 12)),
                            pitch=float(rng.uniform(500, 1300)), gain=float(rng.uniform(0.2, 1.0)),
                            bright=float(rng.choice([0.0, 1.0])), pulse_s=0.03, oid=int(rng.integers(0, 5)))
                     for _ in range(n_src))
        srcs = tuple({s.id: s for s in srcs}.values())
        scenes.append((0.05 * k + 0.0123, SoundScene(0.05 * k, srcs)))
    x = render(scenes, 2.1, p)
    assert np.abs(x).max() > 0.05  # something played
    jumps = np.abs(np.diff(x.astype(np.float64), axis=0)).max()
    # three voices may add up; a click (a step of the order of the amplitude) would be far larger
    assert jumps <= 3 * max_slope_bound(p, 1300.0, 1.0)


def test_no_clicks_when_a_long_pulse_changes_mid_tone():
    """Gain, direction and pitch jump while a tone sounds: the ramps keep every step below the
    steepest slope of the louder tone; without ramps the same jumps click."""
    p = SoundParams()
    rng = np.random.default_rng(3)
    scenes = []
    for k in range(30):
        az, gain, pitch = (-80.0, 1.0, 500.0) if k % 2 else (80.0, 0.2, 900.0)
        src = source(az_deg=az, rate=1.0, pitch=pitch, gain=gain, pulse_s=2.0)  # one long Hann pulse
        scenes.append((0.5 + 0.03 * k + float(rng.uniform(0, 0.01)), SoundScene(0.0, (src,))))
    scenes.insert(0, (0.0, SoundScene(0.0, (source(rate=1.0, pulse_s=2.0),))))
    bound = max_slope_bound(p, 900.0, 1.0)
    x = render(scenes, 1.5, p).astype(np.float64)
    assert np.abs(np.diff(x, axis=0)).max() <= bound
    unramped = render(scenes, 1.5, SoundParams(ramp_s=1e-6)).astype(np.float64)
    assert np.abs(np.diff(unramped, axis=0)).max() > 1.5 * bound


def test_last_pending_scene_wins_and_render_allocates_nothing():
    son = Sonifier(SR, SoundParams())
    out = np.zeros((BLOCK, 2), np.float32)
    son.set_scene(SoundScene(0.0, (source(az_deg=-60),)))
    son.set_scene(SoundScene(0.0, (source(az_deg=60),)))  # replaces the pending one
    son.render(out)
    son.render(out)
    assert np.abs(out[:, 1]).sum() > np.abs(out[:, 0]).sum()  # the right-hand scene is playing
    # tracemalloc counts the whole process, and under pytest-xdist the worker's own threads (its
    # link to the controller) allocate now and then, ~2.6 KB seen: the least growth over a few
    # rounds is the renderer's, which a buffer allocated per block would show in every round
    grown = []
    tracemalloc.start()
    try:
        for _ in range(5):
            son.render(out)
        for _ in range(5):
            snap0, _ = tracemalloc.get_traced_memory()
            tracemalloc.reset_peak()
            for i in range(200):
                if i % 20 == 0:
                    son.status("overload")
                son.render(out)
            _, peak = tracemalloc.get_traced_memory()
            grown.append(peak - snap0)
    finally:
        tracemalloc.stop()
    assert min(grown) < 1024, grown  # no buffers allocated per block (a block is 3840 bytes)


def test_status_sounds_centred_distinct_and_finite():
    p = SoundParams()
    waves = {e: render_status(e, SR, p) for e in EVENTS}
    assert len({w.tobytes() for w in waves.values()}) == len(EVENTS)
    for e, w in waves.items():
        son = Sonifier(SR, p)
        out = np.zeros((SR, 2), np.float32)
        son.status(e)
        for i in range(0, SR, BLOCK):
            son.render(out[i:i + BLOCK])
        np.testing.assert_array_equal(out[:, 0], out[:, 1])
        np.testing.assert_allclose(out[:len(w), 0], w, atol=1e-7)
        assert np.all(out[len(w):] == 0)
        assert 0.1 < len(w) / SR < 0.5  # short
    with pytest.raises(ValueError, match="camera_lost"):
        Sonifier(SR, p).status("bogus")
