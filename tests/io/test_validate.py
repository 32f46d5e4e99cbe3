import json
import shutil

import cv2
import numpy as np
import pytest

from casnav.io.clip import ClipWriter
from casnav.io.validate import Problem, errors, validate_clip

from tests.io.clipgen import FPS, HEIGHT, WIDTH, make_frame, small_rig

N = 3


@pytest.fixture(scope="module")
def good_clip(tmp_path_factory):
    p = tmp_path_factory.mktemp("good") / "clip"
    with ClipWriter(p, FPS, small_rig(), source="test") as w:
        for i in range(N):
            w.write(make_frame(i, 4, gt=True))
    return p


@pytest.fixture
def clip(good_clip, tmp_path):
    """A fresh copy of a conforming clip, to break."""
    p = tmp_path / "clip"
    shutil.copytree(good_clip, p)
    return p


def only(problems: list[Problem]) -> Problem:
    errs = errors(problems)
    assert len(errs) == 1, [str(p) for p in problems]
    return errs[0]


def test_good_clip_has_no_problems(good_clip):
    assert validate_clip(good_clip) == []
    assert validate_clip(good_clip, decode=False) == []


def test_clip_from_another_program_validates(tmp_path):
    """BGR PNGs from cv2.imwrite, unknown files/folders/keys, no gt, CRLF timestamps: conforming."""
    p = tmp_path / "other"
    (p / "left").mkdir(parents=True)
    (p / "right").mkdir()
    (p / "thumbnails").mkdir()
    small_rig().save(p / "calib.yaml", extra={"rms_px": 0.3})
    (p / "meta.json").write_text(json.dumps({"format": "casnav-clip", "version": 1, "fps": 30, "frames": 2,
                                             "width": WIDTH, "height": HEIGHT, "rectified": True,
                                             "source": "other", "operator": "x"}))
    (p / "timestamps.csv").write_bytes(b"frame,t_s\r\n0,12.5\r\n1,12.533\r\n")
    (p / "left" / "README").write_text("unknown")
    for i in range(2):
        f = make_frame(i, 5, color=True)
        cv2.imwrite(str(p / "left" / f"{i:06d}.png"), f.left)
        cv2.imwrite(str(p / "right" / f"{i:06d}.png"), f.right)
    assert validate_clip(p) == []


def test_missing_frames(clip):
    (clip / "right" / "000001.png").unlink()
    (clip / "gt" / "moving" / "000002.png").unlink()
    probs = errors(validate_clip(clip))
    assert {(p.file, p.frame) for p in probs} == {(str(clip / "right" / "000001.png"), 1),
                                                  (str(clip / "gt" / "moving" / "000002.png"), 2)}
    assert all("missing frame" in p.message for p in probs)


def test_extra_frames(clip):
    shutil.copy(clip / "left" / "000000.png", clip / "left" / "000003.png")
    shutil.copy(clip / "gt" / "disparity" / "000000.png", clip / "gt" / "disparity" / "000007.png")
    probs = errors(validate_clip(clip))
    assert {(p.file, p.frame) for p in probs} == {(str(clip / "left" / "000003.png"), 3),
                                                  (str(clip / "gt" / "disparity" / "000007.png"), 7)}
    assert "extra frame: meta.json says 3 frames" in probs[0].message
    assert "frame 3: extra frame" in str(probs[0])


def test_left_right_size_mismatch(clip):
    cv2.imwrite(str(clip / "right" / "000002.png"), np.zeros((HEIGHT, WIDTH - 4), np.uint8))
    probs = errors(validate_clip(clip))
    assert any(p.file == str(clip / "right" / "000002.png") and p.frame == 2
               and "left/right size mismatch: right is 60x48, left is 64x48" in p.message for p in probs)


def test_unreadable_png(clip):
    data = (clip / "left" / "000001.png").read_bytes()
    (clip / "left" / "000001.png").write_bytes(data[: len(data) // 2])  # truncated
    p = only(validate_clip(clip))
    assert (p.file, p.frame) == (str(clip / "left" / "000001.png"), 1)
    assert "unreadable PNG" in p.message
    (clip / "gt" / "moving" / "000000.png").write_text("not a png")
    assert {(q.file, q.frame) for q in validate_clip(clip, decode=False)} == \
        {(str(clip / "gt" / "moving" / "000000.png"), 0)}


def test_non_monotonic_timestamps(clip):
    (clip / "timestamps.csv").write_text("frame,t_s\n0,1.0\n1,1.2\n2,1.1\n")
    p = only(validate_clip(clip))
    assert (p.file, p.frame) == (str(clip / "timestamps.csv"), 2)
    assert "non-monotonic timestamp: t_s 1.1 is not after frame 1's 1.2" in p.message


def test_timestamps_header_and_rows(clip):
    (clip / "timestamps.csv").write_text("index,time\n0,1.0\n1,1.2\n2,1.3\n")
    p = only(validate_clip(clip))
    assert p.file == str(clip / "timestamps.csv") and 'header must be "frame,t_s"' in p.message
    (clip / "timestamps.csv").write_text("frame,t_s\n0,1.0\n1,x\n")
    probs = errors(validate_clip(clip))
    assert [(q.frame, q.message.split(":")[0]) for q in probs] == [(1, "row 3"), (None, "2 rows but meta.json says 3 frames (frames 2..2 have no timestamp)")]


def test_right_capture_times_of_an_unsynchronised_pair(clip):
    """right_timestamps.csv is optional; when there, every frame needs a finite time."""
    (clip / "right_timestamps.csv").write_text("frame,t_s\n0,1.004\n1,1.071\n2,1.138\n")
    assert errors(validate_clip(clip)) == []
    (clip / "right_timestamps.csv").write_text("frame,t_s\n0,1.004\n1,nan\n")
    probs = errors(validate_clip(clip))
    assert [(q.file, q.frame) for q in probs] == [(str(clip / "right_timestamps.csv"), 1),
                                                  (str(clip / "right_timestamps.csv"), None)]
    assert "2 rows but meta.json says 3 frames" in probs[1].message


def test_calib_size_differs_from_images(clip):
    from casnav.rig import Rig

    Rig.from_rectified(50.0, 40.0, 30.0, 0.075, 80, 60).save(clip / "calib.yaml")
    p = only(validate_clip(clip))
    assert p.file == str(clip / "calib.yaml") and p.frame is None
    assert "calibration is for 80x60 images but meta.json says 64x48" in p.message


def test_calib_differs_from_images_when_meta_agrees_with_calib(clip):
    meta = json.loads((clip / "meta.json").read_text())
    meta.update(width=80, height=60)
    (clip / "meta.json").write_text(json.dumps(meta))
    from casnav.rig import Rig

    Rig.from_rectified(50.0, 40.0, 30.0, 0.075, 80, 60).save(clip / "calib.yaml")
    probs = errors(validate_clip(clip))
    assert any(p.file == str(clip / "calib.yaml") and "images are 64x48 (left/000000.png)" in p.message
               for p in probs)
    assert any(p.file == str(clip / "left" / "000001.png") and p.frame == 1
               and "image is 64x48 but meta.json says 80x60" in p.message for p in probs)


def test_missing_meta_keys(clip):
    meta = json.loads((clip / "meta.json").read_text())
    del meta["fps"], meta["rectified"], meta["source"]
    (clip / "meta.json").write_text(json.dumps(meta))
    p = only(validate_clip(clip))
    assert p.file == str(clip / "meta.json") and p.message == "missing key(s) fps, rectified"
    warn = [q for q in validate_clip(clip) if q.severity == "warning"]
    assert len(warn) == 1 and 'no "source" key' in str(warn[0]) and str(warn[0]).startswith("warning: ")


def test_missing_calib_keys(clip):
    fs = cv2.FileStorage(str(clip / "calib.yaml"), cv2.FILE_STORAGE_READ)
    keep = {k: fs.getNode(k).mat() for k in ("K1", "D1", "K2", "D2", "R", "T")}
    fs.release()
    out = cv2.FileStorage(str(clip / "calib.yaml"), cv2.FILE_STORAGE_WRITE)
    out.write("image_width", WIDTH)
    out.write("image_height", HEIGHT)
    for k, v in keep.items():
        if k != "D2":
            out.write(k, v)
    out.release()
    probs = errors(validate_clip(clip))
    assert [(q.file, q.frame) for q in probs] == [(str(clip / "calib.yaml"), None)] * 2
    assert probs[0].message == "missing key(s) D2"
    assert probs[1].message == "missing key(s) R1, R2, P1, P2, Q (meta.json says the clip is rectified)"


def test_frames_count_mismatch(clip):
    meta = json.loads((clip / "meta.json").read_text())
    meta["frames"] = 2
    (clip / "meta.json").write_text(json.dumps(meta))
    probs = errors(validate_clip(clip))
    msgs = {(q.file, q.frame): q.message for q in probs}
    assert msgs[(str(clip / "timestamps.csv"), None)] == "3 rows but meta.json says 2 frames"
    assert msgs[(str(clip / "gt" / "objects.jsonl"), None)] == "3 lines but meta.json says 2 frames"
    assert "extra frame" in msgs[(str(clip / "left" / "000002.png"), 2)]


def test_objects_jsonl_bad_line(clip):
    lines = (clip / "gt" / "objects.jsonl").read_text().splitlines()
    d = json.loads(lines[1])
    del d["objects"][0]["velocity_mps"]
    lines[1] = json.dumps(d)
    lines[2] = lines[2].replace('"frame": 2', '"frame": 5')
    (clip / "gt" / "objects.jsonl").write_text("\n".join(lines) + "\n")
    probs = errors(validate_clip(clip))
    assert [(q.frame, q.file.endswith("objects.jsonl")) for q in probs] == [(1, True), (2, True)]
    assert "velocity_mps" in probs[0].message and '"frame": 5, expected 2' in probs[1].message


def test_gt_must_be_uint16(clip):
    cv2.imwrite(str(clip / "gt" / "disparity" / "000001.png"), np.zeros((HEIGHT, WIDTH), np.uint8))
    p = only(validate_clip(clip))
    assert (p.file, p.frame) == (str(clip / "gt" / "disparity" / "000001.png"), 1)
    assert "uint16" in p.message


def test_not_a_folder_and_missing_files(tmp_path):
    assert "not a folder" in only(validate_clip(tmp_path / "none")).message
    (tmp_path / "empty").mkdir()
    probs = validate_clip(tmp_path / "empty")
    assert {p.file.rsplit("/", 1)[-1] for p in probs} >= {"meta.json", "calib.yaml", "timestamps.csv"}
