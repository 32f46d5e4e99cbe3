import json

import cv2
import numpy as np
import pytest

from casnav.cli import main
from casnav.evaluate.report import evaluate_clip, format_table, hazard_line, nearest_line, startup_line, summarize
from casnav.io.clip import ClipWriter
from casnav.rig import Rig
from casnav.types import FrameGT, FrameResult, GTObject, StereoFrame, TrackedObject

W, H, FPS, N = 96, 72, 10.0, 12


def make_clip(tmp_path, z0_m=9.0):
    """A clip whose one moving object (a 20x30 px box) comes from z0_m (9 m) at 2 m/s."""
    rig = Rig.from_rectified(100.0, 48.0, 36.0, 0.1, W, H)
    path = tmp_path / "walk_clip"
    truth = []
    with ClipWriter(path, FPS, rig, source="test", fsync=False) as w:
        for k in range(N):
            t = k / FPS
            z = z0_m - 2.0 * t
            box = (30 + k, 20, 50 + k, 50)
            ids = np.zeros((H, W), np.uint16)
            ids[box[1]:box[3], box[0]:box[2]] = 4
            obj = GTObject(4, box, z, (0.0, 0.0, z), (0.0, 0.0, -2.0), True, 600)
            img = np.full((H, W), 128, np.uint8)
            w.write(StereoFrame(k, t, img, img, FrameGT(None, ids, (obj,))))
            truth.append((t, box, z, ids))
    return path, truth


def write_detections(out, truth, good=True):
    (out / "masks").mkdir(parents=True)
    with open(out / "detections.jsonl", "w") as f:
        for k, (t, box, z, ids) in enumerate(truth):
            objs = ()
            mask = np.zeros((H, W), np.uint16)
            if good and k >= 2:
                objs = (TrackedObject(9, box, z, (0.0, 0.0, z), (0.0, 0.0, -2.0), True, z / 2, 0.9),)
                mask[ids == 4] = 9
            elif not good:
                objs = (TrackedObject(5, (0, 0, 10, 10), 3.0, (0.0, 0.0, 3.0), None, False, None, 0.5),)
                mask[0:10, 0:10] = 5
            r = FrameResult(k, t, objs, objs[0].id if objs and good else None, 5.0, {})
            f.write(json.dumps(r.to_json()) + "\n")
            cv2.imwrite(str(out / "masks" / f"{k:06d}.png"), mask)


def test_evaluate_clip_with_masks(tmp_path):
    clip, truth = make_clip(tmp_path)
    write_detections(tmp_path / "good", truth)
    s = evaluate_clip(clip, tmp_path / "good")
    o = s.objects
    assert (o.tp, o.fp, o.fn) == (10, 0, 2)           # the first two frames are missed
    assert o.recall == pytest.approx(10 / 12) and o.precision == 1.0
    assert o.nearest_hit_rate == pytest.approx(10 / 12)
    assert o.median_depth_error_rel == pytest.approx(0.0, abs=1e-3)
    assert o.approach_accuracy == 1.0
    assert o.delays_s == (pytest.approx(0.2),)        # within 10 m from t = 0 s (clip start)
    assert o.duration_s == pytest.approx(N / FPS)
    p = s.pixels
    assert p.frames == N and p.n_gt == N and p.fn == 2 and p.fp == 0
    assert p.F == pytest.approx(10 / 12) and p.AO == pytest.approx(10 / 12)


def test_a_clip_analysed_at_half_its_rate(tmp_path):
    """Detections on every other frame (a source thinned to the analysis rate): the scored frames
    still cover the clip's length, and the delay runs from the frame where the object came within
    range, though that frame has no detection line."""
    clip, truth = make_clip(tmp_path, z0_m=10.5)  # within 10 m from frame 3 (t = 0.3 s, 9.9 m)
    write_detections(tmp_path / "all", truth)
    lines = (tmp_path / "all" / "detections.jsonl").read_text().splitlines()
    (tmp_path / "half").mkdir()
    (tmp_path / "half" / "detections.jsonl").write_text("\n".join(lines[0::2]) + "\n")
    o = evaluate_clip(clip, tmp_path / "half").objects
    assert o.frames == N // 2
    assert o.duration_s == pytest.approx(N / FPS)      # not N / 2 frames at 10 fps
    assert o.delays_s == (pytest.approx(0.1),)         # entered at 0.3 s (frame 3), found at frame 4
    full = evaluate_clip(clip, tmp_path / "all").objects
    assert full.duration_s == pytest.approx(N / FPS) and full.delays_s == (pytest.approx(0.0),)


def test_scored_duration():
    from casnav.evaluate.report import scored_duration_s

    assert scored_duration_s([0.0, 0.1, 0.2], 10.0) == pytest.approx(0.3)
    assert scored_duration_s([0.0, 0.2, 0.4, 0.8], 10.0) == pytest.approx(1.0)  # a dropped frame
    assert scored_duration_s([1.5], 10.0) == pytest.approx(0.1)
    assert scored_duration_s([], 10.0) == 0.0


def test_summary_table_and_pooling(tmp_path):
    clip, truth = make_clip(tmp_path)
    write_detections(tmp_path / "good", truth)
    write_detections(tmp_path / "bad", truth, good=False)
    a = evaluate_clip(clip, tmp_path / "good" / "detections.jsonl")
    b = evaluate_clip(clip, tmp_path / "bad")
    assert b.objects.tp == 0 and b.objects.fp == N and b.objects.false_alarms == 1
    summary = summarize([a, b])
    ov = summary["overall"]["objects"]
    assert (ov["tp"], ov["fp"], ov["fn"]) == (10, 12, 14)
    assert ov["false_alarms_per_min"] == pytest.approx(1 / (2 * N / FPS / 60), rel=1e-3)
    table = format_table(summary)
    assert len(table.splitlines()) == 4 and "overall" in table
    json.dumps(summary)  # serialisable


def test_cli_eval_writes_json_and_plot(tmp_path, capsys):
    clip, truth = make_clip(tmp_path)
    write_detections(tmp_path / "good", truth)
    rc = main(["eval", str(clip), "--detections", str(tmp_path / "good"), "--json", "--quiet",
               "--out", str(tmp_path / "ev")])
    assert rc == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["overall"]["objects"]["tp"] == 10
    saved = json.loads((tmp_path / "ev" / "eval.json").read_text())
    assert saved["clips"][0]["objects"]["fn"] == 2
    png = cv2.imread(str(tmp_path / "ev" / "walk_clip_eval.png"))
    assert png is not None and png.shape[1] == 1000
    # the lanes show green (detected) and grey (missed) cells
    assert ((png[..., 1] > 150) & (png[..., 0] < 80)).any()


def test_cli_eval_errors_name_the_file(tmp_path, capsys):
    clip, truth = make_clip(tmp_path)
    rc = main(["eval", str(clip), "--detections", str(tmp_path / "nothing"), "--quiet", "--out", str(tmp_path / "e")])
    assert rc != 0
    assert "nothing" in capsys.readouterr().err
    rc = main(["eval", str(clip), str(clip), "--detections", str(tmp_path), "--quiet"])
    assert rc != 0


def test_clip_with_only_moving_ids_and_disparity(tmp_path):
    """KITTI scene flow style GT: ids and disparity in one frame, no objects.jsonl."""
    rig = Rig.from_rectified(100.0, 48.0, 36.0, 0.1, W, H)
    path = tmp_path / "ids_only"
    with ClipWriter(path, FPS, rig, source="test", fsync=False) as w:
        for k in range(3):
            ids = np.zeros((H, W), np.uint16)
            ids[20:50, 30:50] = 2
            disp = np.full((H, W), 1.0, np.float32)
            disp[ids == 2] = 2.5          # 100 * 0.1 / 2.5 = 4 m
            img = np.full((H, W), 128, np.uint8)
            w.write(StereoFrame(k, k / FPS, img, img, FrameGT(disp, ids, None)))
    out = tmp_path / "det"
    out.mkdir()
    with open(out / "detections.jsonl", "w") as f:
        for k in range(3):
            objs = (TrackedObject(3, (31, 21, 50, 50), 4.2, (0.0, 0.0, 4.2), None, False, None, 0.9),) if k else ()
            f.write(json.dumps(FrameResult(k, k / FPS, objs, 3 if k else None, 1.0, {}).to_json()) + "\n")
    s = evaluate_clip(path, out)
    o = s.objects
    assert (o.tp, o.fp, o.fn) == (2, 0, 1)
    assert o.median_depth_error_rel == pytest.approx(0.05, abs=1e-3)
    assert o.approach_scored == 0 and o.nearest_hit_rate == pytest.approx(2 / 3)


def test_eval_without_detections_runs_the_replay(tmp_path, monkeypatch):
    import casnav.pipeline.replay as replay

    clip, truth = make_clip(tmp_path)
    calls = []

    def fake_replay(clip_path, out_dir, config=None, progress=None):
        calls.append((str(clip_path), str(out_dir)))
        write_detections(out_dir, truth)
        return out_dir

    monkeypatch.setattr(replay, "replay_clip", fake_replay)
    from casnav.commands.evaluate import evaluate_clips

    summary = evaluate_clips([str(clip)], None, tmp_path / "ev")
    assert calls == [(str(clip), str(tmp_path / "ev" / "walk_clip"))]
    assert summary["overall"]["objects"]["tp"] == 10
    assert (tmp_path / "ev" / "eval.json").is_file() and (tmp_path / "ev" / "walk_clip_eval.png").is_file()


def test_hazard_line_says_how_many_approached_and_the_worst_warning():
    def summary(**o):
        base = {"approaching_objects": 0, "missed_approaching": 0, "min_warning_ttc_s": None,
                "median_warning_ttc_s": None}
        return {"overall": {"objects": dict(base, **o)}}

    assert hazard_line(summary()) is None
    line = hazard_line(summary(approaching_objects=6, min_warning_ttc_s=3.507, median_warning_ttc_s=5.284))
    assert line == ("approaching objects: 6, reported while approaching: 6; time to contact when first "
                    "reported: worst 3.51 s, median 5.28 s")
    line = hazard_line(summary(approaching_objects=2, missed_approaching=2))
    assert line == "approaching objects: 2, reported while approaching: 0 (MISSED 2)"


def test_startup_line_gives_the_scores_after_the_start_up():
    def summary(**o):
        base = {"f1_after_startup": None, "precision_after_startup": None, "recall_after_startup": None,
                "fn": 0, "fp": 0, "startup_fn": 0, "startup_fp": 0}
        return {"overall": {"objects": dict(base, **o)}}

    assert startup_line(summary()) is None
    line = startup_line(summary(f1_after_startup=0.9391, precision_after_startup=0.9673,
                                recall_after_startup=0.9123, fn=600, fp=68, startup_fn=415, startup_fp=3))
    assert line == ("after the first 1 s of each clip: F1 0.939 (P 0.967, R 0.912); 415 of the 600 missed "
                    "object-frames and 3 of the 68 false ones fell into the start-up")
    assert "(P -, R -)" in startup_line(summary(f1_after_startup=0.0))


def test_nearest_line_says_why_the_nearest_object_was_missed():
    def summary(**o):
        base = {"nearest_frames": 0, "nearest_miss_nothing": 0, "nearest_miss_others": 0,
                "nearest_miss_ranked": 0, "startup_nearest_misses": 0, "nearest_hit_rate_after_startup": None}
        return {"overall": {"objects": dict(base, **o)}}

    assert nearest_line(summary()) is None
    assert nearest_line(summary(nearest_frames=50, nearest_hit_rate_after_startup=1.0)) is None
    line = nearest_line(summary(nearest_frames=586, nearest_miss_nothing=71, nearest_miss_others=9,
                                startup_nearest_misses=60, nearest_hit_rate_after_startup=0.9562))
    assert line == ("nearest-object misses: 80 of 586 frames (nothing reported 71, others but not it 9, it "
                    "but another named nearest 0); 60 in the first 1 s of a clip, hit rate after it 0.956")
