"""The live path for real: a JACK dummy device paced in real time, captured with jack_rec.

Fails (not skips) in CI when the device cannot be had: see tests/sound/conftest.py.
"""

import math
import time

import numpy as np

from casnav.sound import live
from casnav.sound._synth_kernels import render_voices
from casnav.sound.live import LiveAudio
from casnav.sound.params import SoundParams
from casnav.sound.scene import SoundScene, SoundSource

from .conftest import PERIOD_FRAMES, SAMPLE_RATE, read_wav_int32, start_capture

RUN_S = 1.2  # how long the sonifier plays (>= 1 s)
SCENE_STEP_S = 0.08  # a new scene this often, so the signal is not periodic (unambiguous alignment)


def sweep_scene(k: int) -> SoundScene:
    az = math.radians(-80 + 160 * (k % 15) / 14)
    src = SoundSource(k % 2, az, 0.0, 3.0, 5.0 + k, 600.0 + 25 * k, 0.9, 0.03, float(k % 2), bool(k % 2), True)
    return SoundScene(k * SCENE_STEP_S, (src,))


def best_offset(haystack: np.ndarray, needle: np.ndarray) -> int:
    """Offset of ``needle`` (m,) in ``haystack`` (n,) with the least squared difference
    (||h_w||^2 - 2 h_w.n + ||n||^2, the cross-correlation term by FFT)."""
    n = len(haystack) + len(needle)
    size = 1 << int(math.ceil(math.log2(n)))
    cc = np.fft.irfft(np.fft.rfft(haystack, size) * np.conj(np.fft.rfft(needle, size)), size)
    valid = len(haystack) - len(needle) + 1
    energy = np.concatenate([[0.0], np.cumsum(haystack ** 2)])
    window = energy[len(needle):len(needle) + valid] - energy[:valid]
    return int(np.argmin(window - 2 * cc[:valid]))


def test_live_output_paced_in_real_time_and_bit_exact(jack_server, tmp_path):
    params = SoundParams(sample_rate_hz=SAMPLE_RATE, blocksize_frames=PERIOD_FRAMES)
    rec_path = tmp_path / "captured.wav"
    audio = LiveAudio(params, device="system", record_s=RUN_S + 2.0)  # (compiles the synth first)
    capture = start_capture(rec_path, seconds=RUN_S + 1.5)
    audio.start()
    try:
        assert audio.available, audio.reason
        assert 0 < audio.output_latency_s < 0.2
        t0, c0 = time.monotonic(), audio.callbacks
        k = 0
        while time.monotonic() - t0 < RUN_S:
            audio.submit(sweep_scene(k))
            k += 1
            time.sleep(SCENE_STEP_S)
        elapsed, n_cb = time.monotonic() - t0, audio.callbacks - c0
    finally:
        audio.stop()
    capture.wait(timeout=10)
    # the callback ran the kernel compiled at construction (no compilation in the audio thread)
    assert len(render_voices.signatures) == 1
    # paced in real time: one callback per 10 ms block
    expected = elapsed * SAMPLE_RATE / PERIOD_FRAMES
    assert abs(n_cb - expected) <= max(3.0, 0.05 * expected), (n_cb, expected)
    # what reached the device equals what the sonifier rendered: every 100 ms chunk of the rendered
    # signal is found, sample for sample, in the capture; all at one offset unless the (shared,
    # busy) machine made the callback late (an underflow), which may insert a gap
    rendered = audio.recorded().astype(np.float64)
    captured = read_wav_int32(rec_path)
    assert captured.shape[1] == 2 and len(rendered) >= SAMPLE_RATE  # >= 1 s played
    chunk = SAMPLE_RATE // 10
    offsets, mismatches, worst = [], 0, 0.0
    for a in range(0, len(rendered) - chunk + 1, chunk):
        piece = rendered[a:a + chunk]
        if np.abs(piece).max() < 0.05:  # (near) silence would match anywhere
            continue
        off = best_offset(captured[:, 0], piece[:, 0])
        diff = np.abs(captured[off:off + chunk] - piece).max()
        if diff < 1e-6:
            offsets.append(off - a)
            worst = max(worst, diff)
        else:
            mismatches += 1
    assert len(offsets) * chunk >= SAMPLE_RATE, (len(offsets), mismatches)  # >= 1 s verified exactly
    assert mismatches <= 2 * audio.underflows, (mismatches, audio.underflows)
    if audio.underflows == 0:
        assert len(set(offsets)) == 1, offsets  # one contiguous stream


def test_no_device_means_silent_but_running(jack_server):
    audio = LiveAudio(SoundParams(), device="no such device 12345")
    audio.start()
    assert not audio.available and "no such device" in audio.reason
    audio.submit(sweep_scene(0))  # the pipeline keeps calling it: nothing raises
    audio.status("camera_lost")
    audio.stop()
    assert audio.callbacks == 0


def test_device_listing_names_the_jack_device(jack_server):
    devs = live.list_output_devices()
    assert any(d["name"] == "system" and "JACK" in d["hostapi"] and d["channels"] >= 2 for d in devs)
    text = live.format_devices(devs)
    assert "system" in text and "JACK" in text


def test_cli_devices_and_live_sweep_test(jack_server, tmp_path, capsys):
    from casnav.cli import main
    from casnav.sound.offline import read_wav

    assert main(["audio", "devices"]) == 0
    assert "system" in capsys.readouterr().out
    wav = tmp_path / "played.wav"
    assert main(["audio", "test", "--device", "system", "--seconds", "1", "--record", str(wav)]) == 0
    err = capsys.readouterr().err
    assert "audio callbacks in" in err and "underflows" in err
    x, sr = read_wav(wav)
    assert len(x) >= sr  # at least the 1 s sweep was played
    loud = x[np.abs(x).max(axis=1) > 0]
    first, last = loud[: len(loud) // 4], loud[-len(loud) // 4:]
    assert np.abs(first[:, 0]).sum() > np.abs(first[:, 1]).sum()  # starts on the left
    assert np.abs(last[:, 1]).sum() > np.abs(last[:, 0]).sum()  # ends on the right


def test_bench_measures_output_latency_on_the_device(jack_server):
    from casnav.bench.sound import measure_output_latency

    r = measure_output_latency(SoundParams(), device="system", seconds=0.2)
    assert r["available"] and r["callbacks"] > 5
    assert 0 < r["reported_output_latency_s"] < 0.2 and 0 < r["dac_latency_s"] < 0.2


def test_stream_dying_mid_run_leaves_the_pipeline_running(jack_server):
    audio = LiveAudio(SoundParams(), device="system").start()
    try:
        assert audio.available, audio.reason
        time.sleep(0.1)
        audio._stream.abort()  # what PortAudio does when the device goes away under the stream
        deadline = time.monotonic() + 2.0
        while audio.available and time.monotonic() < deadline:
            time.sleep(0.01)
        assert not audio.available and "device lost" in audio.reason
        audio.submit(sweep_scene(1))  # the pipeline keeps going
        audio.status("overload")
    finally:
        audio.stop()  # and shutting down does not raise


def test_a_stream_whose_audio_server_died_does_not_hang_the_shutdown(monkeypatch, caplog):
    """PortAudio's stop waits for the server's acknowledgement, which never comes once the JACK
    server is gone (measured: `casnav run` then hung at exit for good). stop() returns after
    close_timeout_s, says so, and takes sounddevice's exit handler off (it would stop the stream
    again at exit and hang there)."""
    import threading

    release = threading.Event()

    class DeadServerStream:
        def stop(self):
            release.wait(30)

        def close(self):
            pass

    unregistered = []
    monkeypatch.setattr("atexit.unregister", unregistered.append)
    audio = LiveAudio(SoundParams(close_timeout_s=0.2))
    audio._stream = DeadServerStream()
    t0 = time.monotonic()
    with caplog.at_level("WARNING", logger="casnav.sound"):
        audio.stop()
    took = time.monotonic() - t0
    release.set()
    assert 0.2 <= took < 1.0 and not audio.available
    assert "did not close within 0.2 s" in caplog.text
    assert unregistered == [live.sd._exit_handler]
