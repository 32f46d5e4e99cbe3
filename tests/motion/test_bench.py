"""``casnav bench motion`` on a very short sim clip: the report's contents and the CLI."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("casnav.sim")

from casnav.bench.motion import format_table, run_bench  # noqa: E402
from casnav.cli import main  # noqa: E402


@pytest.fixture(scope="module")
def report():
    return run_bench("car_approach", seed=2, seconds=0.8, repeat=1)


def test_report_has_both_models_with_times_and_scores(report):
    assert set(report["models"]) == {"stereo6dof", "homography", "stereo6dof-dense"}
    assert report["baseline_lk_ms"] > 0 and report["threads"] == 1
    # the stage's own LK round trip alone is a part of its tracking step (which also finds corners)
    assert 0 < report["lk_round_trip_ms"] < 2 * report["models"]["stereo6dof-dense"]["track_ms"]
    assert report["opencv_round_trip_ms"] > 0  # the baseline it is compared with
    for r in report["models"].values():
        assert 0 < r["track_ms"] and 0 < r["classify_ms"]
        assert abs(r["motion_ms"] - (r["track_ms"] + r["classify_ms"])) < 0.5 * r["motion_ms"]
        assert r["total_ms"] >= r["motion_ms"] - 1e-9
        assert 50 < r["tracks_median"] <= 500
        assert r["scores"]["frames"] == report["frames"]
        assert r["meets_target"] == (r["total_ms"] <= report["target_ms"])
    # the dense row's weaker, closer corners carry more tracks
    assert report["models"]["stereo6dof-dense"]["tracks_median"] > report["models"]["stereo6dof"]["tracks_median"]
    table = format_table(report)
    assert "stereo6dof" in table and "homography" in table and "stereo6dof-dense" in table and "baseline" in table
    assert "forward + backward" in table and "calcOpticalFlowPyrLK" in table


def test_cli_writes_json(tmp_path, capsys):
    assert main(["bench", "motion", "--seconds", "0.6", "--repeat", "1", "--json", "--out", str(tmp_path)]) == 0
    printed = json.loads(capsys.readouterr().out)
    saved = json.loads((tmp_path / "bench_motion.json").read_text())
    assert printed["models"].keys() == saved["models"].keys()


def test_cli_times_another_frame_size(capsys):
    assert main(["bench", "motion", "--size", "160x100", "--seconds", "0.4", "--repeat", "1", "--tracks", "100",
                 "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["size"] == [160, 100] and report["max_tracks"] == 100
    assert all(r["tracks_median"] <= 100 for r in report["models"].values())


def test_cli_refuses_a_malformed_size(capsys):
    assert main(["bench", "motion", "--size", "640by400"]) != 0
    assert "WIDTHxHEIGHT" in capsys.readouterr().err
