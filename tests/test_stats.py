import numpy as np
import pytest
from statsmodels.stats.proportion import proportions_ztest

from strandrisk.study.stats import significance_stars, stranding_z_test, wilson_interval


@pytest.mark.parametrize("kb,nb,k,n", [(54, 1146, 11, 1146), (54, 1146, 56, 1146),
                                        (3, 40, 9, 60), (0, 10, 1, 10)])
def test_z_test_equals_statsmodels(kb, nb, k, n):
    z, p = stranding_z_test(kb, nb, k, n)
    z_ref, p_ref = proportions_ztest([kb, k], [nb, n], alternative="larger")
    assert z == pytest.approx(z_ref, rel=1e-12)
    assert p == pytest.approx(p_ref, rel=1e-9)


def test_z_test_reproduces_paper_table_one():
    # Paper: MTR strands 0.96 % vs 4.71 % for MTR-no-Obs over 1146 missions, p = 3.1e-8.
    n = 1146
    z, p = stranding_z_test(round(0.0471 * n), n, round(0.0096 * n), n)
    assert z > 5 and 1e-9 < p < 1e-7
    # Floating strands about as often as MTR-no-Obs: not significant.
    _, p_float = stranding_z_test(round(0.0471 * n), n, round(0.0489 * n), n)
    assert p_float > 0.5


def test_z_test_one_sided_direction_and_bad_input():
    z, p = stranding_z_test(5, 100, 20, 100)  # the tested controller strands more
    assert z < 0 and p > 0.99
    assert stranding_z_test(0, 10, 0, 10) == (0.0, 0.5)
    with pytest.raises(ValueError, match="baseline"):
        stranding_z_test(11, 10, 0, 10)


def test_wilson_interval_covers_rate_and_shrinks_with_n():
    lo1, hi1 = wilson_interval(5, 100)
    lo2, hi2 = wilson_interval(50, 1000)
    assert lo1 < 0.05 < hi1 and lo2 < 0.05 < hi2
    assert hi2 - lo2 < hi1 - lo1
    lo, hi = wilson_interval(np.array([0, 10]), np.array([10, 10]))
    assert lo[0] == 0.0 and hi[1] == pytest.approx(1.0) and 0 < hi[0] < 0.35


def test_stars():
    assert [significance_stars(p) for p in (1e-4, 5e-3, 0.02, 0.2)] == ["***", "**", "*", ""]


def test_wilson_bounds_hold_the_rate_exactly_at_none_and_at_all():
    # the formula's rounding put the lower bound 8.7e-17 above a rate of 0 (0 of 300),
    # and notebook 08's error bars (rate - bound) came out negative
    n = np.full(301, 300)
    k = np.arange(301)
    lo, hi = wilson_interval(k, n)
    assert lo[0] == 0.0 and hi[-1] == 1.0
    assert wilson_interval(0, 100)[0] == 0.0 and wilson_interval(300, 300)[1] == 1.0
    assert (lo <= k / n).all() and (k / n <= hi).all()
    assert (lo[1:] > 0).all() and (hi[:-1] < 1).all()
