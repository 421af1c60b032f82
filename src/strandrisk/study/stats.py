"""Statistics of outcome rates: the paper's one-sided z test and Wilson intervals."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd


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


def wilson_interval(k, n, confidence: float = 0.95, *, alpha: float | None = None):
    """Wilson score interval for a binomial rate ``k / n`` (arrays broadcast).

    ``alpha`` (1 - confidence) instead of ``confidence``, passed on as given.

    Returns
    -------
    low, high : ndarray
        Bounds in [0, 1].
    """
    from statsmodels.stats.proportion import proportion_confint

    k, n = np.asarray(k), np.asarray(n)
    alpha = 1.0 - confidence if alpha is None else alpha
    low, high = proportion_confint(k, n, alpha=alpha, method="wilson")
    # The bounds are exactly 0 at k = 0 and 1 at k = n; the formula's rounding gave
    # 8.7e-17 above a rate of 0 (the sensitivity preset's Switch-MTR, no stranding),
    # a negative error bar that matplotlib refuses.
    low = np.where(k == 0, 0.0, np.asarray(low, dtype=float))
    high = np.where(k == n, 1.0, np.asarray(high, dtype=float))
    return low, high


def significance_stars(p: float) -> str:
    """``***`` p < 0.001, ``**`` p < 0.01, ``*`` p < 0.05, else empty (paper's Table I)."""
    return "***" if p < 1e-3 else "**" if p < 1e-2 else "*" if p < 0.05 else ""


#: The paper's Table I: stranding % and success % per controller (1146 missions).
PAPER_TABLE_ONE = {
    "MTR": (0.96, 37.26),
    "Switch-MTR": (1.31, 37.17),
    "SmallDist-MTR": (1.92, 33.16),
    "Switch-MTR-no-Obs": (2.53, 36.82),
    "MTR-no-Obs": (4.71, 36.91),
    "Floating": (4.89, 2.53),
}


def outcome_table(results, baseline: str = "MTR-no-Obs", confidence: float = 0.95):
    """The paper's Table I from benchmark records.

    Parameters
    ----------
    results : pandas.DataFrame
        `strandrisk.study.benchmark.load_results` rows (``controller``, ``outcome``).
    baseline : str
        The controller every stranding rate is tested against (one-sided z test).

    Returns
    -------
    pandas.DataFrame
        One row per controller (paper order first): runs, stranded / success / timeout /
        left-region percentages with Wilson intervals, z and p against the baseline,
        significance stars, and the paper's stranding and success percentages.
    """
    import pandas as pd

    counts = (results.groupby(["controller", "outcome"]).size().unstack(fill_value=0))
    for col in ("success", "stranded", "timeout", "left_region"):
        if col not in counts:
            counts[col] = 0
    n = counts[["success", "stranded", "timeout", "left_region"]].sum(axis=1)
    if baseline not in counts.index:
        raise ValueError(f"baseline controller {baseline!r} has no runs; have "
                         f"{', '.join(counts.index)}")
    order = [c for c in PAPER_TABLE_ONE if c in counts.index]
    order += sorted(c for c in counts.index if c not in PAPER_TABLE_ONE)
    rows = []
    for c in order:
        k_s, k_ok = int(counts.at[c, "stranded"]), int(counts.at[c, "success"])
        lo, hi = wilson_interval(k_s, int(n[c]), confidence)
        slo, shi = wilson_interval(k_ok, int(n[c]), confidence)
        if c == baseline:
            z, p = np.nan, np.nan
        else:
            z, p = stranding_z_test(int(counts.at[baseline, "stranded"]), int(n[baseline]),
                                    k_s, int(n[c]))
        paper = PAPER_TABLE_ONE.get(c, (np.nan, np.nan))
        rows.append({
            "controller": c, "runs": int(n[c]),
            "stranded_pct": 100 * k_s / n[c], "stranded_lo_pct": 100 * float(lo),
            "stranded_hi_pct": 100 * float(hi),
            "success_pct": 100 * k_ok / n[c], "success_lo_pct": 100 * float(slo),
            "success_hi_pct": 100 * float(shi),
            "timeout_pct": 100 * int(counts.at[c, "timeout"]) / n[c],
            "left_region_pct": 100 * int(counts.at[c, "left_region"]) / n[c],
            "z_vs_baseline": z, "p_vs_baseline": p,
            "stars": "" if c == baseline else significance_stars(p),
            "paper_stranded_pct": paper[0], "paper_success_pct": paper[1],
        })
    return pd.DataFrame(rows).set_index("controller")


def paper_orderings(table) -> "pd.DataFrame":
    """Which of the paper's Table I orderings hold in a measured `outcome_table`.

    Claims: the stranding order MTR < Switch-MTR < SmallDist-MTR < Switch-MTR-no-Obs <
    MTR-no-Obs < Floating (pair by pair), MTR strands significantly less than
    MTR-no-Obs (p < 0.05), and Floating has the lowest success rate. ``held`` is
    ``yes``, ``no`` or (for equal rates) ``tie``.
    """
    import pandas as pd

    order = [c for c in PAPER_TABLE_ONE if c in table.index]
    rows = []
    for a, b in zip(order, order[1:], strict=False):
        rows.append({"claim": f"{a} strands less than {b}",
                     "paper": f"{PAPER_TABLE_ONE[a][0]:.2f} < {PAPER_TABLE_ONE[b][0]:.2f}",
                     "measured": f"{table.at[a, 'stranded_pct']:.2f} vs "
                                 f"{table.at[b, 'stranded_pct']:.2f}",
                     "held": _order(table.at[a, "stranded_pct"], table.at[b, "stranded_pct"])})
    if {"MTR", "MTR-no-Obs"} <= set(table.index):
        p = table.at["MTR", "p_vs_baseline"]
        rows.append({"claim": "MTR strands significantly less than MTR-no-Obs (p < 0.05)",
                     "paper": "p = 3.1e-8", "measured": f"p = {p:.2g}",
                     "held": "yes" if p < 0.05 else "no"})
    if "Floating" in table.index and len(table) > 1:
        lowest = table["success_pct"].idxmin()
        rows.append({"claim": "Floating has the lowest success rate",
                     "paper": "2.53 %", "measured": f"lowest: {lowest}",
                     "held": "yes" if lowest == "Floating" else "no"})
    return pd.DataFrame(rows)


def _order(a: float, b: float) -> str:
    return "yes" if a < b else "tie" if a == b else "no"
