"""Parameters of the haptic output (vibration belt or wristband on a serial port)."""

from __future__ import annotations

from dataclasses import dataclass

from casnav.params_check import require


@dataclass(frozen=True)
class HapticsParams:
    port: str = ""  # serial port (e.g. /dev/ttyACM0 or a /dev/serial/by-id/ link); "" = no haptics
    baudrate: int = 115200  # serial speed, baud
    n_motors: int = 8  # vibration motors, numbered 0 (leftmost) .. n_motors-1 (rightmost)
    span_deg: float = 180.0  # azimuth range the motors cover, centred straight ahead, degrees
    min_intensity: int = 60  # weakest level a wearer can feel (any sounding cue is at least this), 0..255
    urgent_min_intensity: int = 200  # urgent cues vibrate at least this strongly, 0..255
    heartbeat_s: float = 0.5  # an unchanged frame is re-sent this often (the device's keep-alive), s
    device_timeout_ms: int = 1500  # the device stops its motors after this long without a frame, ms
    reconnect_s: float = 1.0  # a missing port is re-tried this often, s
    write_timeout_s: float = 0.05  # a write that takes longer means the device is stuck, s

    def __post_init__(self) -> None:
        """Refuse values the belt protocol cannot carry (reported with the TOML file and section)."""
        checks = (
            (self.baudrate > 0, f"baudrate must be > 0, got {self.baudrate}"),
            (self.n_motors >= 1, f"n_motors must be >= 1, got {self.n_motors}"),
            (0 < self.span_deg <= 360, f"span_deg must be in (0, 360], got {self.span_deg}"),
            (0 <= self.min_intensity <= 255 and 0 <= self.urgent_min_intensity <= 255,
             "min_intensity and urgent_min_intensity must be in 0..255"),
            (self.heartbeat_s > 0, f"heartbeat_s must be > 0, got {self.heartbeat_s}"),
            (self.device_timeout_ms > 0, f"device_timeout_ms must be > 0, got {self.device_timeout_ms}"),
            (self.reconnect_s > 0 and self.write_timeout_s > 0, "reconnect_s and write_timeout_s must be > 0"),
        )
        require("HapticsParams", checks)
