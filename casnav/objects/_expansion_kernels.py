"""numba kernel of the image expansion of an object's points (``expansion.expansion_ratio``).
Pure: imports only numpy, numba and the shared median (``casnav._stat_kernels``)."""

import numpy as np
from numba import njit

from casnav._stat_kernels import median_sorted


@njit(nogil=True, cache=True)
def pair_ratio_stats(now_px, then_px, min_pair_px, out):
    """Distance ratios now / then of all point pairs i < j whose distance then is at least
    min_pair_px (distances sqrt(dx·dx + dy·dy), float64).

    now_px, then_px: (K, 2) float64 px, the same K points at two times.
    out: (3,) float64: the ratios' median e, the median of |ratio − e| and the median of the
    used pairs' distances then, px (medians as np.median: the mean of the middle two values for
    an even count). Returns the number of pairs used (out untouched when 0)."""
    k = now_px.shape[0]
    n_max = k * (k - 1) // 2
    ratio = np.empty(n_max)
    d_then = np.empty(n_max)
    n = 0
    for i in range(k):
        for j in range(i + 1, k):
            bx = then_px[i, 0] - then_px[j, 0]
            by = then_px[i, 1] - then_px[j, 1]
            db = np.sqrt(bx * bx + by * by)
            if not db >= min_pair_px:
                continue
            ax = now_px[i, 0] - now_px[j, 0]
            ay = now_px[i, 1] - now_px[j, 1]
            ratio[n] = np.sqrt(ax * ax + ay * ay) / db
            d_then[n] = db
            n += 1
    if n == 0:
        return 0
    r = np.sort(ratio[:n])
    e = median_sorted(r)
    out[0] = e
    out[1] = median_sorted(np.sort(np.abs(r - e)))
    out[2] = median_sorted(np.sort(d_then[:n]))
    return n
