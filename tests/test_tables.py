import numpy as np
import pandas as pd
import pytest

from strandrisk.study.stats import PAPER_TABLE_ONE, outcome_table, stranding_z_test
from strandrisk.study.tables import write_table_one


def _records(rates: dict, n: int, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    rows = []
    for c, (strand, success) in rates.items():
        k_s, k_ok = round(strand / 100 * n), round(success / 100 * n)
        outcomes = (["stranded"] * k_s + ["success"] * k_ok
                    + ["timeout"] * (n - k_s - k_ok))
        rng.shuffle(outcomes)
        rows += [{"mission": i, "controller": c, "outcome": o} for i, o in enumerate(outcomes)]
    return pd.DataFrame(rows)


def test_table_one_counts_rates_and_tests():
    df = _records(PAPER_TABLE_ONE, 1146)
    t = outcome_table(df)
    assert list(t.index) == list(PAPER_TABLE_ONE)
    assert (t["runs"] == 1146).all()
    for c, (s, ok) in PAPER_TABLE_ONE.items():
        assert t.at[c, "stranded_pct"] == pytest.approx(s, abs=0.05)
        assert t.at[c, "success_pct"] == pytest.approx(ok, abs=0.05)
        assert t.at[c, "stranded_lo_pct"] <= t.at[c, "stranded_pct"] <= t.at[c, "stranded_hi_pct"]
    rates = t[["stranded_pct", "success_pct", "timeout_pct", "left_region_pct"]].sum(axis=1)
    assert np.allclose(rates, 100.0)
    z, p = stranding_z_test(54, 1146, 11, 1146)
    assert t.at["MTR", "p_vs_baseline"] == pytest.approx(p)
    assert t.at["MTR", "stars"] == "***" and t.at["Floating", "stars"] == ""
    assert np.isnan(t.at["MTR-no-Obs", "p_vs_baseline"])


def test_table_one_needs_baseline():
    with pytest.raises(ValueError, match="baseline controller 'MTR-no-Obs' has no runs"):
        outcome_table(_records({"MTR": (1.0, 30.0)}, 100))


def test_write_table_one(tmp_path):
    t = outcome_table(_records(PAPER_TABLE_ONE, 200))
    paths = write_table_one(t, tmp_path / "table1", caption="Table I (synthetic test)")
    csv, md, tex = paths
    back = pd.read_csv(csv, index_col=0)
    assert back.loc["MTR", "runs"] == 200
    assert "Switch-MTR" in md.read_text() and "paper stranded %" in md.read_text()
    assert "\\begin{table}" in tex.read_text() and "tab:table1" in tex.read_text()


def test_paper_orderings_hold_on_paper_numbers_and_fail_when_swapped():
    from strandrisk.study.stats import paper_orderings

    t = outcome_table(_records(PAPER_TABLE_ONE, 1146))
    checks = paper_orderings(t)
    assert (checks["held"] == "yes").all() and len(checks) == 7
    swapped = dict(PAPER_TABLE_ONE, MTR=(6.0, 37.26))
    checks = paper_orderings(outcome_table(_records(swapped, 1146)))
    assert checks.set_index("claim").at["MTR strands less than Switch-MTR", "held"] == "no"
    assert checks.iloc[-2]["held"] == "no"  # significance against MTR-no-Obs is gone
    tied = dict(PAPER_TABLE_ONE, MTR=(1.31, 37.26))
    checks = paper_orderings(outcome_table(_records(tied, 1146)))
    assert checks.iloc[0]["held"] == "tie"
