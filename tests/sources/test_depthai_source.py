"""The OAK-D code against the real installed depthai (no device here): every name it uses exists,
it uses no ``dai.`` name it does not declare, calibration becomes the right Rig, and with no device
connected opening fails fast with a message that says what to do."""

import ast
import time
from pathlib import Path

import numpy as np
import pytest

dai = pytest.importorskip("depthai")

from casnav.errors import DeviceError  # noqa: E402
from casnav.sources import depthai_source as ds  # noqa: E402
from casnav.sources.spec import open_source  # noqa: E402


def _resolve(name):
    obj = dai
    for part in name.split("."):
        if not hasattr(obj, part):
            return None
        obj = getattr(obj, part)
    return obj


@pytest.mark.parametrize("name", ds.DEPTHAI_NAMES)
def test_every_declared_name_exists_in_installed_depthai(name):
    assert _resolve(name) is not None, f"depthai {dai.__version__} has no {name}"


def test_module_uses_only_declared_names():
    """Every attribute chain ``dai.X.Y`` in the module (and the socket names looked up with
    getattr) is declared in DEPTHAI_NAMES."""
    tree = ast.parse(Path(ds.__file__).read_text())
    used = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute):
            chain, n = [], node
            while isinstance(n, ast.Attribute):
                chain.append(n.attr)
                n = n.value
            if isinstance(n, ast.Name) and n.id == "dai":
                used.add(".".join(reversed(chain)))
    declared = set(ds.DEPTHAI_NAMES)
    prefixes = {".".join(d.split(".")[:k]) for d in declared for k in range(1, d.count(".") + 2)}
    assert used, "the AST scan found no dai.* use at all"
    assert used <= prefixes, f"undeclared depthai names: {sorted(used - prefixes)}"
    for sock in (ds.LEFT_SOCKET, ds.RIGHT_SOCKET):
        assert f"CameraBoardSocket.{sock}" in declared


def test_no_device_fails_fast_with_a_clear_message():
    t0 = time.monotonic()
    with pytest.raises(DeviceError) as e:
        open_source("oak:")
    assert time.monotonic() - t0 < 5.0  # getAllAvailableDevices answers in ~0.5 s; Device() takes ~11 s
    msg = str(e.value)
    assert "no OAK device found" in msg and "USB" in msg


def test_unknown_mxid_fails_fast():
    t0 = time.monotonic()
    with pytest.raises(DeviceError, match="oak:18443010"):
        open_source("oak:18443010")
    assert time.monotonic() - t0 < 5.0


def test_rig_from_a_device_calibration():
    c = dai.CalibrationHandler()
    K_right = [[820.0, 0.0, 644.0], [0.0, 820.0, 396.0], [0.0, 0.0, 1.0]]
    c.setCameraIntrinsics(dai.CameraBoardSocket.CAM_B, [[800.0, 0, 640], [0, 800, 400], [0, 0, 1]], 1280, 800)
    c.setCameraIntrinsics(dai.CameraBoardSocket.CAM_C, K_right, 1280, 800)
    c.setCameraExtrinsics(dai.CameraBoardSocket.CAM_C, dai.CameraBoardSocket.CAM_B, np.eye(3).tolist(),
                          [7.5, 0.0, 0.0], [7.5, 0.0, 0.0])
    rig = ds.rig_from_calibration(c, (640, 400))
    assert rig.image_size == (640, 400)
    assert rig.f_px == pytest.approx(410.0) and rig.cx == pytest.approx(322.0) and rig.cy == pytest.approx(198.0)
    assert rig.baseline_m == pytest.approx(0.075)
    # the rectified intrinsics from a frame's transformation take precedence
    K = np.array([[400.0, 0, 319.5], [0, 400.0, 199.5], [0, 0, 1]])
    rig2 = ds.rig_from_calibration(c, (640, 400), K)
    assert rig2.f_px == 400.0 and rig2.cx == 319.5 and rig2.baseline_m == pytest.approx(0.075)


def test_missing_baseline_is_an_error():
    c = dai.CalibrationHandler()
    c.setCameraIntrinsics(dai.CameraBoardSocket.CAM_C, [[800.0, 0, 640], [0, 800, 400], [0, 0, 1]], 1280, 800)
    with pytest.raises((DeviceError, RuntimeError)):
        ds.rig_from_calibration(c, (640, 400))


def test_casnav_run_oak_without_a_device_says_what_to_do(capsys):
    from casnav.cli import main

    t0 = time.monotonic()
    assert main(["run", "oak:", "--no-audio"]) == 1
    assert time.monotonic() - t0 < 6.0
    err = capsys.readouterr().err
    assert "no OAK device found" in err and "udev" in err


def test_device_disparity_fixed_point_to_px():
    from casnav.sources.depthai_source import SUBPIXEL_BITS, device_disparity_px

    raw = np.array([[0, 2 ** SUBPIXEL_BITS, 3 * 2 ** SUBPIXEL_BITS + 1]], np.uint16)
    d = device_disparity_px(raw)
    assert d.dtype == np.float32 and np.isnan(d[0, 0])
    np.testing.assert_array_equal(d[0, 1:], [1.0, 3.0 + 2.0 ** -SUBPIXEL_BITS])
