"""Resilient serial output of the haptics protocol.

``HapticsOutput.send`` and ``.status`` never block and never raise because of the port: they hand
the latest state to a writer thread through a single-slot exchange (status messages through a
small bounded queue). The writer opens the port, writes, re-sends the current frame every
``heartbeat_s``, and when the port fails or disappears (unplugged belt) closes it, logs once and
retries every ``reconnect_s`` until it is back.
"""

from __future__ import annotations

import collections
import logging
import threading
import time

import serial

from casnav.haptics.params import HapticsParams
from casnav.haptics.protocol import SEQ_MODULO, MotorFrame, StatusMessage, encode, scene_to_motors
from casnav.sound.scene import SoundScene
from casnav.sound.status import status_event

log = logging.getLogger("casnav.haptics")
STATUS_QUEUE = 8  # pending status messages kept (older ones dropped)


class HapticsOutput:
    """Sends scenes to a vibration device on ``port`` (None or "" = haptics off)."""

    def __init__(self, port: str | None, params: HapticsParams = HapticsParams()):
        self.port = port or params.port or None
        self.params = params
        self.enabled = self.port is not None
        self.frames_sent = 0
        self.write_errors = 0
        self.connects = 0
        self.last_error = ""
        self._ser: serial.Serial | None = None
        self._seq = 0
        self._scene_slot: collections.deque = collections.deque(maxlen=1)
        self._status_q: collections.deque = collections.deque(maxlen=STATUS_QUEUE)
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._thread = None
        if self.enabled:
            self._thread = threading.Thread(target=self._run, name="casnav-haptics", daemon=True)
            self._thread.start()

    # ------------------------------------------------------------------ pipeline side
    def send(self, scene: SoundScene) -> None:
        """Show ``scene`` on the motors (replaces a pending one). Never blocks."""
        if self.enabled:
            self._scene_slot.append(scene_to_motors(scene, self.params))
            self._wake.set()

    def status(self, event) -> None:
        """Send a status message (``casnav.sound.status.StatusEvent``: camera_lost, view_blocked, ...). Never blocks."""
        if self.enabled:
            self._status_q.append(status_event(event).value)
            self._wake.set()

    @property
    def connected(self) -> bool:
        return self._ser is not None

    def close(self) -> None:
        """Stop the writer (sends an all-off frame first if connected) and close the port."""
        if self._thread is not None:
            self._stop.set()
            self._wake.set()
            self._thread.join(timeout=2.0)
            self._thread = None
        self._disconnect("")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ------------------------------------------------------------------ writer thread
    def _next_seq(self) -> int:
        self._seq = (self._seq + 1) % SEQ_MODULO
        return self._seq

    def _connect(self) -> bool:
        try:
            self._ser = serial.Serial(self.port, self.params.baudrate, timeout=0,
                                      write_timeout=self.params.write_timeout_s)
        except (serial.SerialException, OSError, ValueError) as e:
            if self.last_error != str(e):  # log once per kind of outage
                log.warning("haptics: cannot open %s: %s (retrying every %.1f s)", self.port, e,
                            self.params.reconnect_s)
            self.last_error = str(e)
            self._ser = None
            return False
        self.connects += 1
        self.last_error = ""
        log.info("haptics: connected to %s", self.port)
        return True

    def _disconnect(self, why: str) -> None:
        ser, self._ser = self._ser, None
        if ser is not None:
            try:
                ser.close()
            except (serial.SerialException, OSError):
                pass
            if why:
                log.warning("haptics: lost %s: %s (reconnecting)", self.port, why)

    def _write(self, data: bytes) -> bool:
        try:
            self._ser.write(data)
        except (serial.SerialException, OSError) as e:
            self.write_errors += 1
            self.last_error = str(e)
            self._disconnect(str(e) or type(e).__name__)
            return False
        self.frames_sent += 1
        return True

    def _run(self) -> None:
        p = self.params
        current = None  # latest (intensities, pulse_ms, urgent)
        last_sent = -float("inf")
        last_try = -float("inf")
        while not self._stop.is_set():
            self._wake.wait(timeout=min(p.heartbeat_s, p.reconnect_s))
            self._wake.clear()
            fresh = False
            if self._scene_slot:
                current = self._scene_slot.pop()
                fresh = True
            now = time.monotonic()
            if self._ser is None:
                if now - last_try < p.reconnect_s:
                    continue
                last_try = now
                if not self._connect():
                    continue
                fresh = True  # a (re)connected device gets the current state at once
            while self._status_q and self._ser is not None:
                self._write(encode(StatusMessage(self._next_seq(), self._status_q.popleft())))
            if current is not None and self._ser is not None and (fresh or now - last_sent >= p.heartbeat_s):
                levels, pulse_ms, urgent = current
                if self._write(encode(MotorFrame(self._next_seq(), pulse_ms, urgent, levels))):
                    last_sent = now
        if self._ser is not None and current is not None:  # leave the motors off
            self._write(encode(MotorFrame(self._next_seq(), 0, False, tuple([0] * len(current[0])))))
