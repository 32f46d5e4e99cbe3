"""OAK-D stereo through depthai (v3 API): the only module of casnav that imports depthai.

Left/right mono cameras (CAM_B, CAM_C) are synchronised and rectified on the device by a
``StereoDepth`` node; a ``Sync`` node groups the rectified pair (and, optionally, the on-device
disparity) into one message. The rectified geometry comes from the device's EEPROM calibration:
the rectified intrinsics from the frame's transformation (falling back to
``CalibrationHandler.getCameraIntrinsics``) and the baseline from ``getBaselineDistance`` (cm).
Frame timestamps (``getTimestamp``) are host-synchronised steady-clock times, i.e. the
``time.monotonic()`` clock, so latency is measured from the real capture instant.

Every depthai name this module uses is listed in :data:`DEPTHAI_NAMES` (a test checks each
exists in the installed depthai, and that the code uses no other ``dai.`` name).
"""

from __future__ import annotations

import datetime
from collections import OrderedDict
from typing import Iterator

import numpy as np

from casnav.errors import DeviceError
from casnav.rig import Rig
from casnav.sources.base import SourceBase, SourceLost
from casnav.types import StereoFrame

DEPTHAI_NAMES = (
    "Device", "Device.getAllAvailableDevices", "Device.readCalibration", "Device.close",
    "DeviceInfo.getDeviceId",
    "Pipeline", "Pipeline.create", "Pipeline.start", "Pipeline.stop", "Pipeline.wait",
    "Pipeline.isRunning",
    "CameraBoardSocket.CAM_B", "CameraBoardSocket.CAM_C",
    "node.Camera", "node.Camera.build", "node.Camera.requestOutput",
    "node.StereoDepth", "node.StereoDepth.build", "node.StereoDepth.PresetMode.FAST_DENSITY",
    "node.StereoDepth.setRectification", "node.StereoDepth.setLeftRightCheck",
    "node.StereoDepth.setSubpixel", "node.StereoDepth.setSubpixelFractionalBits",
    "node.StereoDepth.setDepthAlign", "StereoDepthConfig.AlgorithmControl.DepthAlign.RECTIFIED_LEFT",
    "node.StereoDepth.rectifiedLeft", "node.StereoDepth.rectifiedRight", "node.StereoDepth.disparity",
    "node.Sync", "node.Sync.inputs", "node.Sync.out", "node.Sync.setSyncThreshold",
    "Node.Output.link", "Node.Output.createOutputQueue",
    "ImgFrame.Type.GRAY8", "ImgFrame.getFrame", "ImgFrame.getTimestamp", "ImgFrame.getSequenceNum",
    "ImgFrame.getTransformation", "ImgTransformation.getIntrinsicMatrix",
    "MessageGroup", "MessageGroup.__getitem__",
    "MessageQueue.get",
    "CalibrationHandler.getCameraIntrinsics", "CalibrationHandler.getBaselineDistance",
)

LEFT_SOCKET = "CAM_B"        # OAK-D left mono camera
RIGHT_SOCKET = "CAM_C"       # OAK-D right mono camera
OAK_SIZE = (640, 400)        # mono output size, px (OV9282 native 1280x800 binned)
OAK_FPS = 30.0               # default frame rate, frames/s
SUBPIXEL_BITS = 3            # on-device disparity fixed point: value / 2**bits px
SYNC_THRESHOLD_S = 0.005     # left/right/disparity grouped when within this, s
QUEUE_SIZE = 4               # device output queue length (non-blocking: old messages dropped)
GET_TIMEOUT_S = 1.0          # no message for this long: the camera is lost, s
DISPARITY_KEEP = 8           # on-device disparities kept, by frame index
OAK_HINT = ("plug the OAK-D into a USB3 port; inside a container pass -v /dev/bus/usb:/dev/bus/usb "
            "--device-cgroup-rule='c 189:* rmw'; on Linux install Luxonis' udev rule (80-movidius.rules)")


def _dai():
    try:
        import depthai as dai
    except ImportError as e:  # pragma: no cover - depthai is a dependency
        raise DeviceError(f"oak: depthai is not installed ({e}); pip install depthai") from None
    return dai


def find_device(mxid: str | None = None):
    """The DeviceInfo of the OAK to use (``mxid`` or the first one); DeviceError fast when none."""
    dai = _dai()
    devices = dai.Device.getAllAvailableDevices()
    if not devices:
        raise DeviceError(f"oak{':' + mxid if mxid else ''}: no OAK device found; {OAK_HINT}")
    if mxid is None:
        return devices[0]
    for d in devices:
        if d.getDeviceId() == mxid:
            return d
    ids = ", ".join(d.getDeviceId() for d in devices)
    raise DeviceError(f"oak:{mxid}: no OAK with this id; connected: {ids}")


def rig_from_calibration(calib, size: tuple[int, int], K_rect: np.ndarray | None = None) -> Rig:
    """Rectified Rig of the OAK pair at ``size`` (w, h) from a depthai CalibrationHandler.

    K_rect: (3, 3) intrinsics of the rectified images (from a frame's transformation); when None
    the right camera's intrinsics at ``size`` are used, as the device rectifies onto them.
    Baseline: ``getBaselineDistance(right, left, useSpecTranslation=False)`` in cm -> m.
    """
    dai = _dai()
    left = getattr(dai.CameraBoardSocket, LEFT_SOCKET)
    right = getattr(dai.CameraBoardSocket, RIGHT_SOCKET)
    w, h = int(size[0]), int(size[1])
    if K_rect is None:
        K_rect = np.asarray(calib.getCameraIntrinsics(right, w, h), np.float64)
    K_rect = np.asarray(K_rect, np.float64).reshape(3, 3)
    baseline_m = abs(float(calib.getBaselineDistance(right, left, False))) / 100.0
    if not baseline_m > 0:
        raise DeviceError("oak: the device calibration has no stereo baseline; recalibrate the OAK")
    f_px = 0.5 * (K_rect[0, 0] + K_rect[1, 1])
    return Rig.from_rectified(f_px, K_rect[0, 2], K_rect[1, 2], baseline_m, w, h)


def device_disparity_px(raw: np.ndarray) -> np.ndarray:
    """The OAK's fixed-point disparity frame ((H, W) uint16, SUBPIXEL_BITS fractional bits,
    0 = invalid) as (H, W) float32 px, NaN = invalid."""
    d = np.asarray(raw).astype(np.float32) / np.float32(2 ** SUBPIXEL_BITS)
    d[d <= 0] = np.nan
    return d


class DepthaiSource(SourceBase):
    """Rectified (or, with ``raw``, unrectified) stereo from an OAK-D.

    mxid: device id, or None for the first OAK found. size: (w, h) mono output size, px.
    disparity: also fetch the on-device disparity: each frame carries it as ``disparity_px``
        ((H, W) float32 px, NaN = invalid; depth method "device" uses it), and
        ``device_disparity(index)`` returns it for the last few frames.
    """

    def __init__(self, mxid: str | None = None, *, fps: float | None = None,
                 size: tuple[int, int] = OAK_SIZE, raw: bool = False, disparity: bool = False) -> None:
        self.mxid = mxid
        self.name = f"oak:{mxid or ''}"
        self.fps = float(fps or OAK_FPS)
        self.size = (int(size[0]), int(size[1]))
        self.raw = bool(raw)
        self.with_disparity = bool(disparity) and not raw
        self.clock_is_monotonic = True
        self._disparities: OrderedDict[int, np.ndarray] = OrderedDict()
        self._index = 0
        self._device = None
        self._pipeline = None
        self._queue = None
        self.rig = None
        self._open()

    def _open(self) -> None:
        dai = _dai()
        info = find_device(self.mxid)
        try:
            device = dai.Device(info)
            pipeline = dai.Pipeline(device)
            left_socket = getattr(dai.CameraBoardSocket, LEFT_SOCKET)
            right_socket = getattr(dai.CameraBoardSocket, RIGHT_SOCKET)
            cam_l = pipeline.create(dai.node.Camera).build(left_socket, sensorFps=self.fps)
            cam_r = pipeline.create(dai.node.Camera).build(right_socket, sensorFps=self.fps)
            out_l = cam_l.requestOutput(self.size, type=dai.ImgFrame.Type.GRAY8, fps=self.fps)
            out_r = cam_r.requestOutput(self.size, type=dai.ImgFrame.Type.GRAY8, fps=self.fps)
            sync = pipeline.create(dai.node.Sync)
            sync.setSyncThreshold(datetime.timedelta(seconds=SYNC_THRESHOLD_S))
            if self.raw:
                out_l.link(sync.inputs["left"])
                out_r.link(sync.inputs["right"])
            else:
                stereo = pipeline.create(dai.node.StereoDepth).build(
                    out_l, out_r, presetMode=dai.node.StereoDepth.PresetMode.FAST_DENSITY)
                stereo.setRectification(True)
                stereo.setLeftRightCheck(True)
                stereo.setSubpixel(True)
                stereo.setSubpixelFractionalBits(SUBPIXEL_BITS)
                # the disparity of the rectified *left* image (the one casnav processes); the
                # default alignment differs between depthai releases
                stereo.setDepthAlign(dai.StereoDepthConfig.AlgorithmControl.DepthAlign.RECTIFIED_LEFT)
                stereo.rectifiedLeft.link(sync.inputs["left"])
                stereo.rectifiedRight.link(sync.inputs["right"])
                if self.with_disparity:
                    stereo.disparity.link(sync.inputs["disparity"])
            queue = sync.out.createOutputQueue(QUEUE_SIZE, False)
            pipeline.start()
            calib = device.readCalibration()
        except RuntimeError as e:
            raise DeviceError(f"{self.name}: cannot start the OAK pipeline ({e}); {OAK_HINT}") from None
        self._device, self._pipeline, self._queue, self._calib = device, pipeline, queue, calib
        self.rig = None if self.raw else rig_from_calibration(calib, self.size)

    def device_disparity(self, index: int) -> np.ndarray | None:
        """(H, W) float32 on-device disparity of frame ``index``, px, NaN = invalid (or None)."""
        return self._disparities.get(index)

    def __iter__(self) -> Iterator[StereoFrame]:
        timeout = datetime.timedelta(seconds=GET_TIMEOUT_S)
        while self._pipeline is not None:
            try:
                if not self._pipeline.isRunning():
                    raise SourceLost(f"{self.name}: the OAK pipeline stopped (device unplugged?)")
                group = self._queue.get(timeout)
            except RuntimeError as e:
                raise SourceLost(f"{self.name}: lost the OAK ({e})") from None
            if group is None:
                raise SourceLost(f"{self.name}: no frames for {GET_TIMEOUT_S:g} s (device unplugged?)")
            left, right = group["left"], group["right"]
            t_s = left.getTimestamp().total_seconds()
            if self._index == 0 and not self.raw:
                K = np.asarray(left.getTransformation().getIntrinsicMatrix(), np.float64)
                self.rig = rig_from_calibration(self._calib, self.size, K)
            d = None
            if self.with_disparity:
                d = device_disparity_px(group["disparity"].getFrame())
                self._disparities[self._index] = d
                while len(self._disparities) > DISPARITY_KEEP:
                    self._disparities.popitem(last=False)
            frame = StereoFrame(self._index, t_s, np.ascontiguousarray(left.getFrame()),
                                np.ascontiguousarray(right.getFrame()), disparity_px=d)
            self._index += 1
            yield frame

    def reopen(self) -> None:
        self.close()
        self._open()

    def close(self) -> None:
        p, d = self._pipeline, self._device
        self._pipeline = self._device = self._queue = None
        try:
            if p is not None:
                p.stop()
                p.wait()
            if d is not None:
                d.close()
        except RuntimeError:
            pass  # already gone
