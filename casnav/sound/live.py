"""Live audio through sounddevice (PortAudio).

``LiveAudio`` owns one ``sounddevice.OutputStream`` (float32, 2 channels, fixed blocksize) whose
callback runs ``Sonifier.render`` on the stream's buffer. Without PortAudio (``OSError`` at import)
or without a usable device (``PortAudioError`` at open) it stays *silent but running*:
``available`` is False, ``reason`` says why (also logged), and ``submit``/``status`` keep working, so
the pipeline never stops because of audio. If the device disappears mid-run the stream's finished
callback marks it unavailable; nothing raises into the pipeline.
"""

from __future__ import annotations

import logging
import threading
import time

import numpy as np

from casnav.errors import DeviceError
from casnav.sound.params import SoundParams
from casnav.sound.scene import SoundScene
from casnav.sound.synth import Sonifier

try:  # PortAudio is a system library: its absence is an OSError, not an ImportError
    import sounddevice as sd
    IMPORT_ERROR = ""
except OSError as e:  # pragma: no cover - depends on the machine
    sd = None
    IMPORT_ERROR = f"{e} (install the system package libportaudio2, e.g. via tools/setup.sh)"

log = logging.getLogger("casnav.sound")


def portaudio_error_types() -> tuple:
    """Exceptions PortAudio raises when a device cannot be had."""
    return (sd.PortAudioError, ValueError) if sd is not None else (ValueError,)


def reinitialize_portaudio() -> None:
    """Re-enumerate host APIs and devices (PortAudio lists a JACK server only if it ran at init)."""
    if sd is None:
        raise DeviceError(f"no audio: {IMPORT_ERROR}")
    sd._terminate()
    sd._initialize()


def _close_stream(stream) -> None:
    try:
        stream.stop()
        stream.close()
    except Exception as e:  # a vanished device must not crash the shutdown
        log.warning("audio: error while closing the stream: %s", e)


def _forget_portaudio_at_exit() -> None:
    """Take sounddevice's atexit handler off (it stops the last stream and terminates PortAudio,
    which hangs for a stream whose server is gone)."""
    import atexit

    handler = getattr(sd, "_exit_handler", None)
    if handler is not None:
        atexit.unregister(handler)


def list_output_devices() -> list[dict]:
    """Output devices: [{index, name, hostapi, channels, default_samplerate, low_latency_s,
    high_latency_s, default}]. Raises DeviceError when PortAudio is missing."""
    if sd is None:
        raise DeviceError(f"no audio: {IMPORT_ERROR}")
    try:
        default_out = sd.default.device[1]
        hostapis = sd.query_hostapis()
        devices = sd.query_devices()
    except sd.PortAudioError as e:
        raise DeviceError(f"cannot list audio devices: {e}") from None
    out = []
    for d in devices:
        if d["max_output_channels"] < 1:
            continue
        out.append(dict(index=d["index"], name=d["name"], hostapi=hostapis[d["hostapi"]]["name"],
                        channels=d["max_output_channels"], default_samplerate=d["default_samplerate"],
                        low_latency_s=d["default_low_output_latency"],
                        high_latency_s=d["default_high_output_latency"], default=d["index"] == default_out))
    return out


def format_devices(devices: list[dict]) -> str:
    """Human-readable table of ``list_output_devices()`` (the ``--list-audio-devices`` output)."""
    if not devices:
        return "no audio output devices found (casnav would run silent)"
    lines = [f"{'':2}{'#':>3}  {'name':<32} {'host API':<26} {'ch':>3} {'rate':>7} {'low lat ms':>10}"]
    for d in devices:
        mark = "*" if d["default"] else " "
        lines.append(f"{mark:2}{d['index']:>3}  {d['name'][:32]:<32} {d['hostapi'][:26]:<26} {d['channels']:>3} "
                     f"{d['default_samplerate']:>7.0f} {1000 * d['low_latency_s']:>10.1f}")
    lines.append("* = default output device; pass --device NAME-OR-INDEX")
    return "\n".join(lines)


def _device_arg(device):
    if device is None or device == "":
        return None
    if isinstance(device, str) and device.strip().isdigit():
        return int(device)
    return device


class LiveAudio:
    """Real-time sonification on an audio device.

    params: SoundParams (sample_rate_hz, blocksize_frames, latency, device).
    device: PortAudio device name or index (None: ``params.device`` or the system default).
    record_s: keep the last ``record_s`` seconds of what was rendered in a preallocated ring
        (``recorded()``), e.g. to save what the wearer heard; 0 = off.
    """

    def __init__(self, params: SoundParams = SoundParams(), device=None, record_s: float = 0.0):
        self.params = params
        self.device = _device_arg(device if device is not None else params.device)
        self.sample_rate = int(params.sample_rate_hz)
        self.blocksize = int(params.blocksize_frames)
        self.sonifier = Sonifier(self.sample_rate, params)
        self.available = False
        self.reason = "not started"
        self.callbacks = 0
        self.underflows = 0
        self.callback_error: BaseException | None = None
        self.last_dac_latency_s = float("nan")  # outputBufferDacTime - currentTime of the last callback
        self.started_at_s = float("nan")  # time.monotonic() at start
        self._stream = None
        self._stopping = threading.Event()
        n_rec = int(round(record_s * self.sample_rate))
        self._rec = np.zeros((n_rec, 2), np.float32) if n_rec > 0 else None
        self._rec_pos = 0  # total frames recorded

    # ------------------------------------------------------------------ life cycle
    def start(self) -> "LiveAudio":
        """Open and start the stream; on failure stay silent-but-running (``available`` False)."""
        if sd is None:
            self._unavailable(f"no audio: {IMPORT_ERROR}")
            return self
        try:
            latency = self.params.latency
            latency = float(latency) if latency not in ("low", "high") else latency
            self._stream = sd.OutputStream(samplerate=self.sample_rate, blocksize=self.blocksize, channels=2,
                                           dtype="float32", device=self.device, latency=latency,
                                           callback=self._callback, finished_callback=self._finished)
            self._stopping.clear()
            self.started_at_s = time.monotonic()
            self._stream.start()
        except portaudio_error_types() as e:
            self._stream = None
            dev = "default device" if self.device is None else f"device {self.device!r}"
            self._unavailable(f"cannot open audio {dev}: {e} (list devices with `casnav audio devices`)")
            return self
        self.available = True
        self.reason = ""
        log.info("audio: %s, %d Hz, blocksize %d, output latency %.1f ms", self.device_name,
                 self.sample_rate, self.blocksize, 1000 * self.output_latency_s)
        return self

    def stop(self) -> None:
        """Stop and close the stream (never raises, returns within ``params.close_timeout_s``).

        PortAudio's stop waits for the audio server to acknowledge; when the server died (a JACK
        server killed with the app, measured: the app then hung at exit for good), it never
        does. So the stream is closed on a daemon thread; one that does not finish in time is
        left to the OS, and sounddevice's exit handler (which would stop it again and hang the
        interpreter's exit) is taken off."""
        self._stopping.set()
        stream, self._stream = self._stream, None
        if stream is not None:
            closer = threading.Thread(target=_close_stream, args=(stream,), name="casnav-audio-close", daemon=True)
            closer.start()
            closer.join(self.params.close_timeout_s)
            if closer.is_alive():
                log.warning("audio: the output stream did not close within %.1f s (its audio server gone?); "
                            "leaving it to the OS", self.params.close_timeout_s)
                _forget_portaudio_at_exit()
        if self.callback_error is not None:
            log.warning("audio: the callback failed and played silence: %r", self.callback_error)
        self.available = False
        self.reason = self.reason or "stopped"

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def _unavailable(self, reason: str) -> None:
        self.available = False
        self.reason = reason
        log.warning("audio: %s; running silent", reason)

    # ------------------------------------------------------------------ producer side
    def submit(self, scene: SoundScene) -> None:
        """Play ``scene`` from the next audio block (pipeline thread)."""
        self.sonifier.set_scene(scene)

    def status(self, event) -> None:
        """Play a status sound (``casnav.sound.status.StatusEvent``: camera_lost, view_blocked, ...)."""
        self.sonifier.status(event)

    # ------------------------------------------------------------------ measurements
    @property
    def output_latency_s(self) -> float:
        """Output latency PortAudio reports for the open stream, s (0 when not open)."""
        stream = self._stream
        return float(stream.latency) if stream is not None else 0.0

    @property
    def device_name(self) -> str:
        stream = self._stream
        if stream is None or sd is None:
            return "none"
        try:
            return str(sd.query_devices(stream.device)["name"])
        except Exception:
            return str(stream.device)

    def recorded(self) -> np.ndarray:
        """(n, 2) float32 copy of the last rendered frames, oldest first (empty if record_s = 0)."""
        if self._rec is None:
            return np.zeros((0, 2), np.float32)
        pos, n = self._rec_pos, len(self._rec)
        if pos <= n:
            return self._rec[:pos].copy()
        k = pos % n
        return np.concatenate([self._rec[k:], self._rec[:k]])

    @property
    def recorded_frames(self) -> int:
        """Total frames rendered into the ring since start."""
        return self._rec_pos

    # ------------------------------------------------------------------ audio thread
    def _callback(self, outdata, frames, time_info, status) -> None:
        try:
            self.sonifier.render(outdata)
            if status.output_underflow:
                self.underflows += 1
            self.last_dac_latency_s = time_info.outputBufferDacTime - time_info.currentTime
            rec = self._rec
            if rec is not None:
                n = len(rec)
                k = self._rec_pos % n
                m = min(frames, n - k)
                rec[k:k + m] = outdata[:m]
                if m < frames:
                    rec[:frames - m] = outdata[m:frames]
                self._rec_pos += frames
        except Exception as e:  # never let the device thread die; keep playing silence, report at stop
            outdata.fill(0)
            if self.callback_error is None:
                self.callback_error = e
        self.callbacks += 1

    def _finished(self) -> None:
        if not self._stopping.is_set():
            self.available = False
            self._unavailable("audio stream stopped unexpectedly (device lost?)")
