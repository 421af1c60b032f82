"""Statistics of outcome rates: the paper's one-sided z test and Wilson intervals."""

from __future__ import annotations

import numpy as np


def stranding_z_test(k_baseline: int, n_baseline: int, k: int, n: int) -> tuple[float, float]:
    """One-sided pooled two-sample z test of proportions, as in the paper's Table I.

    H0: the two stranding rates are equal; H_A: the baseline (MTR-no-Obs in the paper)
    strands more often than the controller under test.

    Parameters
    ----------
    k_baseline, n_baseline : int
        Stranded runs and all runs of the baseline controller.
    k, n : int
        Stranded runs and all runs of the controller under test.

    Returns
    -------
    z, p : float
        ``z = (p_b - p) / sqrt(p_pool (1 - p_pool) (1/n_b + 1/n))`` and its upper-tail
        p-value. Equal to ``statsmodels.stats.proportion.proportions_ztest`` with
        ``alternative="larger"`` (tested against it).
    """
    from scipy.stats import norm

    for name, kk, nn in (("baseline", k_baseline, n_baseline), ("controller", k, n)):
        if nn <= 0 or not 0 <= kk <= nn:
            raise ValueError(f"{name}: need 0 <= k <= n and n > 0, got k={kk}, n={nn}")
    p_b, p_c = k_baseline / n_baseline, k / n
    pool = (k_baseline + k) / (n_baseline + n)
    se = np.sqrt(pool * (1.0 - pool) * (1.0 / n_baseline + 1.0 / n))
    if se == 0.0:  # both rates 0 or both 1: no evidence either way
        return 0.0, 0.5
    z = (p_b - p_c) / se
    return float(z), float(norm.sf(z))


def wilson_interval(k, n, confidence: float = 0.95):
    """Wilson score interval for a binomial rate ``k / n`` (arrays broadcast).

    Returns
    -------
    low, high : ndarray
        Bounds in [0, 1].
    """
    from statsmodels.stats.proportion import proportion_confint

    low, high = proportion_confint(np.asarray(k), np.asarray(n), alpha=1.0 - confidence,
                                   method="wilson")
    return np.asarray(low, dtype=float), np.asarray(high, dtype=float)


def significance_stars(p: float) -> str:
    """``***`` p < 0.001, ``**`` p < 0.01, ``*`` p < 0.05, else empty (paper's Table I)."""
    return "***" if p < 1e-3 else "**" if p < 1e-2 else "*" if p < 0.05 else ""
