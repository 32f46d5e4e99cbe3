"""Parameters of the dense depth stage (``[depth]`` of the TOML config)."""

from __future__ import annotations

from dataclasses import dataclass

from casnav.params_check import require

# the names the depth stage accepts (the implementations' own tables must match: a test checks)
DEPTH_METHODS = ("bt-dp", "sgbm", "device")
DP_SOLVERS = ("path", "marginals")
PREFILTERS = ("none", "xsobel", "xsobel+intensity")
SGBM_MODE_NAMES = ("sgbm", "3way", "hh")


@dataclass(frozen=True)
class DepthParams:
    """Dense disparity/depth of a rectified pair.

    Cost units of the BT-DP terms (``kappa_*``): gray levels of the mean Birchfield–Tomasi
    dissimilarity over the aggregation window (so they do not change with ``window_radius_px``).
    """

    # "bt-dp" (Birchfield–Tomasi scanline DP, ours), "sgbm" (OpenCV) or "device" (the camera's
    # own disparity, e.g. an OAK-D opened with oak:?disparity=1: no depth work on the CPU)
    method: str = "bt-dp"
    # Disparities searched 0..ndisp-1, px. 48 suits the 320x240 OAK-D-like rig (f ~ 220 px,
    # B = 0.075 m, f*B ~ 16.5 px*m): depth down to ~0.35 m. SGBM rounds it up to a multiple of 16.
    ndisp: int = 48
    # The depth stage (which knows the rig) widens ndisp to reach this depth: f*B / min_depth_m
    # disparities, rounded up (95 for the OAK-D at its native 640x400, f*B ~ 33 px*m, where 48
    # would stop at 0.69 m). Coarse-to-fine bounds each block's range, so the wider search costs
    # little. Metres; 0 = ndisp as given.
    min_depth_m: float = 0.35
    # BT compares "none" (intensity), "xsobel" (x-derivative clipped to +-cap, SGBM's prefilter:
    # robust to exposure differences) or "xsobel+intensity" (sum of both, intensity weighted)
    prefilter: str = "xsobel+intensity"
    prefilter_cap: int = 15  # clip of the x-derivative prefilter, gray levels
    intensity_weight: float = 0.25  # weight of the intensity channel in "xsobel+intensity"
    window_radius_px: int = 2  # BT dissimilarity is summed over a (2r+1)^2 box before the DP
    kappa_occ: float = 12.0  # penalty of one occlusion (disparity jump) at an intensity edge
    kappa_r: float = 6.0  # reward of one match (subtracted from its dissimilarity)
    kappa_slant: float = 6.0  # cost of a +-1 px disparity step between neighbours; < 0 = pure BT
    # (session 30, 12 instead, a slant step as dear as a jump at an edge: bad-1 of the sims' maps
    # 12.8 -> 10.1 % (street, 320x240, three clips) and 4.0 -> 2.7 % (planar development seeds);
    # Middlebury bad-2 up on five of the six cases by 0.04-0.15; e2e F1 / false alarms (counts)
    # at 320x240, seeds 101+102, 103+104, 105+106, 201+202: 0.836 / 7 -> 0.835 / 11, 0.888 / 9 ->
    # 0.877 / 8, 0.865 / 8 -> 0.861 / 13, 0.849 / 4 -> 0.857 / 8, a static-walk event on 101;
    # 640x400 0.897 / 0.932 / 0.909 / 0.937 -> 0.910 / 0.924 / 0.917 / 0.941; the planar pole false
    # alarms not removed (3 -> 4 on seeds 311-316): not kept. Pure BT (< 0): bad-1 2.0 % on the
    # planar seeds, Middlebury bad-2 up by up to 0.42)
    edge_threshold: float = 8.0  # |dI/dx| of the left image (gray levels) that makes a jump "at an edge"
    edge_reach_px: int = 2  # an edge counts for jumps up to this many px away (window fattening)
    untextured_jump_factor: float = 3.0  # jumps away from intensity edges cost this many kappa_occ
    # "path": forward DP + backtracking of one optimal sequence per scanline (BT's formulation);
    # "marginals": forward-backward min-marginals (winner per pixel, LR check of the marginals,
    # marginal-gap confidence) at about twice the DP work
    dp_solver: str = "path"
    occluded_invalid: bool = True  # pixels the DP leaves unmatched (BT occlusions) are invalid
    median: int = 5  # the paper's vertical median across scanlines (streak removal): odd size, <= 1 = off
    lr_check: bool = True  # left-right consistency of the min-marginal winners ("marginals" solver;
    # the "path" solver's matches are one-to-one, consistent by construction)
    lr_tol_px: int = 1  # max |d_left - d_right| accepted by the LR check, px
    subpixel: bool = True  # parabola fit on the aggregated dissimilarity
    # (session 17, the equiangular (V) fit instead, the usual choice for L1-type costs: Middlebury
    # bad-2 within +-0.03 of the parabola's on all six cases; sim dense MAE 0.519 -> 0.527 px; it
    # unlocks the parabola's preference for whole pixels, so object depths (mask medians) erred
    # less, 3.7 / 2.3 / 3.3 -> 2.2 / 1.8 / 2.8 % at 320x240 on seeds 101-106; e2e F1 640x400
    # 0.889 / 0.926 / 0.908 -> 0.899 / 0.938 / 0.912, but 320x240 0.825 / 0.870 / 0.857 / 0.842 ->
    # 0.832 / 0.871 / 0.840 / 0.822 (seeds 101-108) with a new static-walk event on s102: not kept)
    fill: bool = True  # fill invalid pixels (row-wise background fill) to get a dense map
    segment_smoothing: bool = False  # median of the disparity inside Felzenszwalb-Huttenlocher regions
    segment_k: float = 300.0  # FH scale parameter k (larger = bigger regions), gray levels
    segment_min_size_px: int = 40  # FH regions smaller than this are merged, px
    segment_max_size_px: int = 4000  # only regions up to this size are smoothed (planar-ish), px
    # gap (gray levels per window pixel) giving confidence 1: of the min-marginals ("marginals"
    # solver) or of the aggregated cost to the best disparity more than 1 px away ("path")
    confidence_margin: float = 4.0
    # Coarse-to-fine: a full-range BT-DP at half size bounds the disparities searched by each
    # block of 16 rows at full size (cost volume and DP shrink with the range). (Session 27, the
    # full range instead, at 320x240: the depth stage of a replay 14.2-14.7 -> 19.7-19.9 ms;
    # eval F1 / nearest hit / false alarms per min 0.836 / 0.728 / 6.4 -> 0.842 / 0.739 / 5.4 on
    # seeds 101+102, 0.852 / 0.724 / 3.2 -> 0.855 / 0.729 / 3.2 on 201+202, approaching accuracy
    # 0.965 -> 0.956 and 0.998 -> 0.998, static scenes still without false alarms: not kept,
    # a small gain for 1.37x the depth time)
    coarse_to_fine: bool = True
    # the block's range is the robust coarse min/max (full-size px) +- this. (Session 27, 4
    # instead: F1 / nearest hit / false alarms per min at 320x240 0.836 / 0.728 / 6.4 -> 0.841 /
    # 0.739 / 5.4 (seeds 101+102), 0.852 / 0.724 / 3.2 -> 0.855 / 0.729 / 3.2 (201+202); at
    # 640x400 0.900 / 0.841 / 10.7 -> 0.900 / 0.830 / 9.6 and 0.931 / 0.864 / 3.2 -> 0.936 /
    # 0.870 / 0.0; approaching accuracy 0.965 -> 0.956 at 320x240 101+102; Middlebury bad-2
    # mixed (Motorcycle 7.69 -> 7.83 / 7.75 -> 7.81 %, Cones@640 10.13 -> 9.95 %); the depth
    # stage of a replay 15.6-15.9 -> 17.3-18.7 ms: not kept, small and mixed for 1.14x the time)
    coarse_margin_px: int = 2
    coarse_row_margin_px: int = 4  # coarse rows this far above/below a block also count, px
    # narrower images search the full range (the coarse pass itself recurses down to this), px
    coarse_min_width_px: int = 240
    # the coarse pass averages this many rows (and 2 columns) into one coarse pixel: the bounds are
    # ranges over bands of rows, so fewer coarse rows give nearly the same bounds at less cost
    # (nested coarse passes of wide images halve the rows as the columns); >= 1. 4 against 2, one
    # thread, interleaved: 6-14 % less time on the six Middlebury cases and the two sim sizes;
    # Middlebury bad-2 lower on four, equal on cones@320, aloe@640 5.34 -> 5.42 %; sim depth bad-2
    # 3.64 -> 3.63 % (320x240) and 4.52 -> 4.49 % (640x400) over seeds 101-106; eval F1 within
    # +-0.011 on the six dev sets (mean -0.002). 8: aloe@320 bad-2 6.30 -> 7.49 %
    coarse_row_scale: int = 4
    coarse_percentile: float = 1.0  # robust min/max: this percentile of the coarse disparities and 100 - it
    # an unsynchronised pair (StereoFrame.right_offset_s != 0: two free-running cameras) gets its
    # disparities corrected for the camera's rotation between the two captures (casnav.stereo.desync)
    unsync_correction: bool = True
    threads: int = 1  # rows are split into this many bands, each run in its own thread (GIL released)
    sigma_disparity_px: float = 0.5  # 1-sigma disparity noise used for sigma_depth_m, px
    # OpenCV StereoSGBM (method "sgbm"); the sample's customary settings.
    sgbm_mode: str = "sgbm"  # "sgbm" (MODE_SGBM), "3way" (MODE_SGBM_3WAY), "hh" (MODE_HH)
    sgbm_block_px: int = 5  # SGBM blockSize, px (odd)
    sgbm_p1_per_px: int = 8  # P1 = this * channels * block^2
    sgbm_p2_per_px: int = 32  # P2 = this * channels * block^2
    sgbm_uniqueness_pct: int = 10  # uniquenessRatio, percent
    sgbm_disp12_max_diff_px: int = 1  # disp12MaxDiff (its LR check), px
    sgbm_speckle_window_px: int = 100  # speckleWindowSize, px (0 = off)
    sgbm_speckle_range_px: int = 2  # speckleRange (OpenCV multiplies by 16 internally), px

    def __post_init__(self) -> None:
        """Refuse values no stage can work with (a TOML file's mistakes are reported by the config
        loader with the file and section; in code, at construction or ``replace``)."""
        checks = (
            (self.method in DEPTH_METHODS,
             f"unknown depth method {self.method!r}; use one of {', '.join(DEPTH_METHODS)}"),
            (self.ndisp >= 2, f"ndisp must be >= 2, got {self.ndisp}"),
            (self.min_depth_m >= 0, f"min_depth_m must be >= 0 (0 = ndisp as given), got {self.min_depth_m}"),
            (self.prefilter in PREFILTERS, f"unknown prefilter {self.prefilter!r}; use one of {', '.join(PREFILTERS)}"),
            (self.prefilter_cap >= 1, f"prefilter_cap must be >= 1, got {self.prefilter_cap}"),
            (self.intensity_weight >= 0, f"intensity_weight must be >= 0, got {self.intensity_weight}"),
            (self.window_radius_px >= 0, f"window_radius_px must be >= 0, got {self.window_radius_px}"),
            (self.kappa_occ >= 0, f"kappa_occ must be >= 0, got {self.kappa_occ}"),
            (self.kappa_r >= 0, f"kappa_r must be >= 0, got {self.kappa_r}"),
            (self.edge_reach_px >= 0, f"edge_reach_px must be >= 0, got {self.edge_reach_px}"),
            (self.untextured_jump_factor > 0, f"untextured_jump_factor must be > 0, got {self.untextured_jump_factor}"),
            (self.dp_solver in DP_SOLVERS, f"unknown dp_solver {self.dp_solver!r}; use one of {', '.join(DP_SOLVERS)}"),
            (self.median <= 1 or self.median % 2 == 1, f"median must be odd (or <= 1 = off), got {self.median}"),
            (self.lr_tol_px >= 0, f"lr_tol_px must be >= 0, got {self.lr_tol_px}"),
            (self.segment_k > 0, f"segment_k must be > 0, got {self.segment_k}"),
            (self.segment_min_size_px >= 1, f"segment_min_size_px must be >= 1, got {self.segment_min_size_px}"),
            (self.confidence_margin > 0, f"confidence_margin must be > 0, got {self.confidence_margin}"),
            (self.coarse_margin_px >= 0, f"coarse_margin_px must be >= 0, got {self.coarse_margin_px}"),
            (self.coarse_row_margin_px >= 0, f"coarse_row_margin_px must be >= 0, got {self.coarse_row_margin_px}"),
            (self.coarse_row_scale >= 1, f"coarse_row_scale must be >= 1, got {self.coarse_row_scale}"),
            (0 <= self.coarse_percentile < 50, f"coarse_percentile must be in [0, 50), got {self.coarse_percentile}"),
            (self.threads >= 1, f"threads must be >= 1, got {self.threads}"),
            (self.sigma_disparity_px > 0, f"sigma_disparity_px must be > 0, got {self.sigma_disparity_px}"),
            (self.sgbm_mode in SGBM_MODE_NAMES,
             f"unknown sgbm_mode {self.sgbm_mode!r}; use one of {', '.join(SGBM_MODE_NAMES)}"),
            (self.sgbm_block_px >= 1 and self.sgbm_block_px % 2 == 1,
             f"sgbm_block_px must be odd and >= 1, got {self.sgbm_block_px}"),
            (0 <= self.sgbm_p1_per_px < self.sgbm_p2_per_px,
             f"SGBM needs 0 <= sgbm_p1_per_px < sgbm_p2_per_px, got {self.sgbm_p1_per_px} and {self.sgbm_p2_per_px}"),
        )
        require("DepthParams", checks)
