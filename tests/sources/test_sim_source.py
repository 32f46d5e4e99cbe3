import time

import numpy as np
import pytest

from casnav.sources.spec import SourceSpecError, open_source

SPEC = "sim:crossing?width=80&height=60&seconds=0.6&fps=10&seed=2"


def test_sim_frames_carry_ground_truth_and_geometry():
    with open_source(SPEC) as src:
        frames = list(src)
        assert src.rig.image_size == (80, 60) and src.fps == 10.0 and not src.clock_is_monotonic
    assert len(frames) == 6 and [f.index for f in frames] == list(range(6))
    assert all(f.gt is not None and f.gt.disparity_px.shape == (60, 80) for f in frames)
    assert np.diff([f.t_s for f in frames]) == pytest.approx(np.full(5, 0.1))


def test_a_late_right_camera_is_simulated_and_said():
    with open_source("sim:static_stand?width=80&height=60&seconds=0.3&fps=10&right_delay_ms=8") as src:
        assert "right_delay_ms=8" in src.name
        late = list(src)
    with open_source("sim:static_stand?width=80&height=60&seconds=0.3&fps=10") as src:
        synced = list(src)
    assert all(f.right_offset_s == pytest.approx(0.008) for f in late)
    assert all(f.right_offset_s == 0.0 for f in synced)
    # the same left images; the right camera saw the turning head's later view
    assert all(np.array_equal(a.left, b.left) for a, b in zip(late, synced))
    assert any(not np.array_equal(a.right, b.right) for a, b in zip(late, synced))


def test_paced_sim_is_rendered_first_then_released_in_real_time():
    # for a simulation, --fps is the rate it is rendered at (motion stays physical) and paced at
    calls = []
    with open_source(SPEC, fps=20.0, progress=lambda i, n: calls.append((i, n))) as src:
        t = []
        frames = []
        for f in src:
            t.append(time.monotonic())
            frames.append(f)
    assert calls[-1] == (12, 12) and len(frames) == 12
    assert t[-1] - t[0] == pytest.approx(11 / 20.0, abs=0.04)
    # the same frames as unpaced (deterministic for the seed)
    with open_source(SPEC.replace("fps=10", "fps=20")) as src:
        again = list(src)
    assert all(np.array_equal(a.left, b.left) for a, b in zip(frames, again))


def test_unknown_scenario_lists_the_known_ones():
    with pytest.raises(SourceSpecError, match="car_approach"):
        open_source("sim:moon_landing")
