"""HapticsParams refuses values the belt protocol cannot carry."""

import pytest

from casnav.haptics.params import HapticsParams


@pytest.mark.parametrize("changes,words", [
    ({"n_motors": 0}, "n_motors"), ({"span_deg": 0.0}, "span_deg"), ({"min_intensity": 300}, "min_intensity"),
    ({"heartbeat_s": 0.0}, "heartbeat_s"), ({"baudrate": 0}, "baudrate"),
])
def test_haptics_params_refuse_unusable_values(changes, words):
    with pytest.raises(ValueError, match=words):
        HapticsParams(**changes)
