"""DepthParams refuses values no depth stage can work with, and names the field."""

from dataclasses import replace

import numpy as np
import pytest

from casnav.config import ConfigError, load_config
from casnav.stereo.params import DEPTH_METHODS, DP_SOLVERS, PREFILTERS, SGBM_MODE_NAMES, DepthParams


@pytest.mark.parametrize("field,value", [
    ("method", "bm"), ("ndisp", 1), ("min_depth_m", -0.1), ("prefilter", "sobel"), ("prefilter_cap", 0),
    ("intensity_weight", -1.0), ("window_radius_px", -1), ("kappa_occ", -1.0), ("kappa_r", -0.5),
    ("edge_reach_px", -1), ("untextured_jump_factor", 0.0), ("dp_solver", "viterbi"), ("median", 4),
    ("lr_tol_px", -1), ("segment_k", 0.0), ("segment_min_size_px", 0), ("confidence_margin", 0.0),
    ("coarse_margin_px", -1), ("coarse_row_margin_px", -1), ("coarse_row_scale", 0),
    ("coarse_percentile", 50.0), ("coarse_percentile", -1.0), ("threads", 0), ("sigma_disparity_px", 0.0),
    ("sgbm_mode", "bm"), ("sgbm_block_px", 4), ("sgbm_block_px", 0), ("sgbm_p2_per_px", 8),
])
def test_bad_values_are_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field):
        replace(DepthParams(), **{field: value})


@pytest.mark.parametrize("field,value", [("median", 1), ("median", 0), ("median", 7), ("coarse_percentile", 0.0),
                                         ("kappa_r", 0.0), ("threads", 2), ("coarse_row_scale", 1)])
def test_edge_values_are_accepted(field, value):
    assert getattr(replace(DepthParams(), **{field: value}), field) == value


def test_the_name_tables_match_the_implementations():
    from casnav.stereo.disparity import METHODS, SOLVERS, prefilter
    from casnav.stereo.sgbm import SGBM_MODES

    assert set(DEPTH_METHODS) == set(METHODS) | {"device"}
    assert set(DP_SOLVERS) == set(SOLVERS)
    assert set(SGBM_MODE_NAMES) == set(SGBM_MODES)
    img = np.zeros((4, 6), np.uint8)
    for name in PREFILTERS:
        assert prefilter(img, replace(DepthParams(), prefilter=name))


def test_a_bad_toml_value_names_the_file_section_and_field(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[depth]\ncoarse_row_scale = 0\n")
    with pytest.raises(ConfigError) as e:
        load_config(p)
    msg = str(e.value)
    assert str(p) in msg and "[depth]" in msg and "coarse_row_scale must be >= 1, got 0" in msg
