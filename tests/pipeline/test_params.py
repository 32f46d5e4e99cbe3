"""LiveParams refuses values the live loop cannot use."""

import pytest

from casnav.pipeline.params import LiveParams


@pytest.mark.parametrize("changes,words", [
    ({"capture_queue_size": 0}, "queue sizes"), ({"output_queue_size": 0}, "queue sizes"),
    ({"frame_timeout_s": 0.0}, "frame_timeout_s"), ({"recover_drop_ratio": 0.3}, "recover_drop_ratio"),
    ({"poll_interval_s": 0.0}, "poll_interval_s"), ({"preview_fps": -1.0}, "preview_fps"),
])
def test_live_params_refuse_unusable_values(changes, words):
    with pytest.raises(ValueError, match=words):
        LiveParams(**changes)
