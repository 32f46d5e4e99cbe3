import numpy as np

from casnav.objects._expansion_kernels import pair_ratio_stats


def reference_pair_ratio_stats(now, then, min_pair):
    """Slow, obvious: every pair i < j, then np.median."""
    ratio, d_then = [], []
    for i in range(len(now)):
        for j in range(i + 1, len(now)):
            db = float(np.sqrt(np.sum((then[i] - then[j]) ** 2)))
            if db >= min_pair:
                ratio.append(float(np.sqrt(np.sum((now[i] - now[j]) ** 2))) / db)
                d_then.append(db)
    if not ratio:
        return 0, None
    e = float(np.median(ratio))
    return len(ratio), (e, float(np.median(np.abs(np.array(ratio) - e))), float(np.median(d_then)))


def test_pair_ratio_stats_matches_reference(rng):
    for trial in range(30):
        k = int(rng.integers(2, 41))
        then = rng.uniform(0, 30 + 3 * trial, (k, 2)) + 100
        now = 1.05 * then + rng.normal(0, 0.4, then.shape) - 4
        if trial % 4 == 0:
            now[: k // 2] = then[: k // 2]  # equal distances: ratios of exactly 1, repeated
        out = np.empty(3)
        n = pair_ratio_stats(now, then, 6.0, out)
        n_ref, ref = reference_pair_ratio_stats(now, then, 6.0)
        assert n == n_ref
        if n:
            assert tuple(out) == ref  # bit for bit
