"""``casnav depth``, ``casnav eval-depth`` and ``casnav bench depth`` from Python."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from casnav.bench.depth import bench_pair, format_table, run_bench, verdict
from casnav.cli import main
from casnav.stereo.disparity_png import read_disparity
from casnav.stereo.pairs import REPO_DATA, load_cones, scale_pair


@pytest.fixture(scope="session")
def small_cones():
    return scale_pair(load_cones(REPO_DATA / "cones"), 160)


@pytest.fixture
def pair_files(tmp_path, small_cones):
    lp, rp = tmp_path / "l.png", tmp_path / "r.png"
    cv2.imwrite(str(lp), small_cones.left)
    cv2.imwrite(str(rp), small_cones.right)
    return lp, rp


def test_depth_writes_kitti_png_and_json(tmp_path, pair_files, small_cones, capsys):
    out = tmp_path / "d.png"
    assert main(["depth", str(pair_files[0]), str(pair_files[1]), "--out", str(out), "--ndisp", "32",
                 "--repeat", "2", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["repeat"] == 2 and info["median_ms"] > 0 and info["method"] == "bt-dp"
    raw = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw.shape == small_cones.left.shape
    d = read_disparity(out)
    assert 0 < np.nanmedian(d) < 32


def test_depth_errors_name_the_file(tmp_path, pair_files, capsys):
    small = tmp_path / "small.png"
    cv2.imwrite(str(small), np.zeros((10, 10), np.uint8))
    assert main(["depth", str(pair_files[0]), str(small), "--out", str(tmp_path / "x.png")]) != 0
    assert "small.png" in capsys.readouterr().err
    assert main(["depth", str(tmp_path / "nope.png"), str(small), "--out", str(tmp_path / "x.png")]) != 0
    assert "nope.png" in capsys.readouterr().err


def test_eval_depth_on_files(tmp_path, pair_files, small_cones, capsys):
    gt = tmp_path / "gt.png"
    raw = np.round(np.nan_to_num(small_cones.gt_px) * 256).astype(np.uint16)
    cv2.imwrite(str(gt), raw)
    assert main(["eval-depth", str(pair_files[0]), str(pair_files[1]), str(gt), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["ndisp"] == 32 and set(s["all"]) >= {"bad1", "bad2", "bad4", "mae_px", "density"}
    assert s["all"]["bad2"] < 25 and s["all"]["density"] == 100
    assert main(["eval-depth", "--pair", "cones", "--width", "160", "--method", "sgbm"]) == 0
    assert "bad-2" in capsys.readouterr().out


def test_bench_pair_table_and_files(tmp_path, small_cones):
    rows = bench_pair(small_cones, repeat=1)
    assert set(rows) == {"bt-dp", "sgbm-sgbm", "sgbm-3way", "host", "twin"}
    assert all(r["ms_1t"] > 0 and r["ms_2t"] > 0 for k, r in rows.items() if k != "twin")
    assert all(rows[k]["cpu_ms_1t"] > 0 for k in ("bt-dp", "sgbm-sgbm", "sgbm-3way"))
    v = verdict(rows)
    assert set(v) >= {"quality_ok", "time_ok", "threads_ok", "cpu_ratio_vs_sgbm_1t", "host_ideal_speedup_2t",
                      "bt_independent_speedup_2t"}
    assert v["host_ideal_speedup_2t"] == rows["host"]["ms_1t"] / rows["host"]["ms_2t"]
    # two independent 1-thread calls at once: their throughput over the 1-thread call's of the same rounds
    twin = rows["twin"]
    assert twin["ms_1t"] == rows["bt-dp"]["ms_1t"] and twin["ms_both"] > 0
    assert v["bt_independent_speedup_2t"] == 2 * twin["ms_1t"] / twin["ms_both"]
    report = run_bench(("cones",), (160,), repeat=1, out_dir=tmp_path, log=None)
    table = format_table(report)
    assert "bt-dp" in table and "sgbm-3way" in table and "cones@160" in table
    assert "ideally parallel job" in table and report["results"][0]["host"]["ms_2t"] > 0
    assert "two independent BT-DP calls at once" in table and report["results"][0]["twin"]["ms_both"] > 0
    assert all(r["method"] != "bt-dp-twin" for r in report["results"][0]["rows"])
    assert json.loads((tmp_path / "bench_depth.json").read_text())["results"][0]["pair"] == "cones@160"
    assert cv2.imread(str(tmp_path / "bench_depth.png")) is not None
