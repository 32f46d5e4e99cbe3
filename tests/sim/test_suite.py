"""The sim evaluation suite: rendered once per (scenario, seed, size, length), reused, redone
when unfinished; ``casnav eval --sim-seeds`` scores it."""

import json

import pytest

from casnav.cli import main
from casnav.errors import CasnavError
from casnav.io.clip import open_clip
from casnav.sim.suite import is_complete, suite_clip_name, suite_clips

SIZE, SECONDS = (64, 48), 0.4  # 6 frames at 15 fps


def test_suite_renders_once_and_reuses(tmp_path):
    clips = suite_clips([5, 6], tmp_path, SIZE, seconds=SECONDS, scenarios=("crossing", "static_stand"))
    assert [c.name for c in clips] == [suite_clip_name(s, seed, SIZE, SECONDS) for seed in (5, 6)
                                       for s in ("crossing", "static_stand")]
    c = open_clip(clips[0])
    assert (c.rig.width, c.rig.height, len(c)) == (64, 48, 6)
    stamp = (clips[0] / "meta.json").stat().st_mtime_ns
    again = suite_clips([5], tmp_path, SIZE, seconds=SECONDS, scenarios=("crossing",))
    assert again == clips[:1] and (clips[0] / "meta.json").stat().st_mtime_ns == stamp


def test_unfinished_clip_is_rendered_again(tmp_path):
    (clip,) = suite_clips([5], tmp_path, SIZE, seconds=SECONDS, scenarios=("crossing",))
    (clip / "gt" / "poses.csv").unlink()  # the last file a render writes
    assert not is_complete(clip, 6)
    suite_clips([5], tmp_path, SIZE, seconds=SECONDS, scenarios=("crossing",))
    assert is_complete(clip, 6)
    meta = json.loads((clip / "meta.json").read_text())
    meta["frames"] = 3  # a render stopped after three frames
    (clip / "meta.json").write_text(json.dumps(meta))
    assert not is_complete(clip, 6)
    suite_clips([5], tmp_path, SIZE, seconds=SECONDS, scenarios=("crossing",))
    assert is_complete(clip, 6)


def test_suite_errors_name_the_problem(tmp_path):
    with pytest.raises(CasnavError, match="seed"):
        suite_clips([], tmp_path)
    with pytest.raises(CasnavError, match="unknown sim scenario 'bus'"):
        suite_clips([1], tmp_path, scenarios=("bus",))


def test_cli_eval_sim_seeds_scores_every_scenario(tmp_path, capsys):
    out = tmp_path / "ev"
    rc = main(["eval", "--sim-seeds", "7", "--size", "160x120", "--seconds", "0.5", "--json", "--quiet",
               "--out", str(out)])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["overall"]["clips"] == 7
    assert len(list((out / "clips").iterdir())) == 7
    assert (out / "eval.json").is_file()
    toml = tmp_path / "hom.toml"
    toml.write_text('[motion]\nmodel = "homography"\n')
    rc = main(["eval", "--sim-seeds", "7", "--size", "160x120", "--seconds", "0.5", "--quiet",
               "--out", str(out), "--config", str(toml)])
    assert rc == 0  # the same clips, reused, replayed with the paper's model
    assert len(list((out / "clips").iterdir())) == 7
    assert main(["eval", "--sim-seeds", "7", "--size", "160by120", "--quiet", "--out", str(out)]) != 0
    assert "WIDTHxHEIGHT" in capsys.readouterr().err
    assert main(["eval", "--quiet"]) != 0


def test_cli_eval_sim_seeds_at_the_cameras_rate(tmp_path, capsys):
    """``--fps 30`` renders the suite at 30 fps (its own clip names) and scores the frames the
    pipeline analyses: every other one, covering the clips' whole length."""
    out = tmp_path / "ev30"
    rc = main(["eval", "--sim-seeds", "7", "--size", "160x120", "--seconds", "0.4", "--fps", "30", "--json",
               "--quiet", "--out", str(out)])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    names = sorted(p.name for p in (out / "clips").iterdir())
    assert len(names) == 7 and all("_30fps_" in n for n in names)
    clip = summary["clips"][0]
    assert clip["objects"]["frames"] == 6  # frames 0, 2, .., 10 of 12
    assert clip["objects"]["duration_s"] == pytest.approx(0.4)
