"""Writing result tables as CSV, Markdown and LaTeX (the paper's Table I)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd


def _display(table: pd.DataFrame, baseline: str) -> pd.DataFrame:
    def pct(v, lo, hi):
        return f"{v:.2f} [{lo:.2f}, {hi:.2f}]"

    out = pd.DataFrame(index=table.index)
    out["runs"] = table["runs"]
    out["stranded % [95% CI]"] = [
        pct(r.stranded_pct, r.stranded_lo_pct, r.stranded_hi_pct) + r.stars
        for r in table.itertuples()]
    out["paper stranded %"] = table["paper_stranded_pct"].map(lambda v: f"{v:.2f}")
    out["success % [95% CI]"] = [pct(r.success_pct, r.success_lo_pct, r.success_hi_pct)
                                 for r in table.itertuples()]
    out["paper success %"] = table["paper_success_pct"].map(lambda v: f"{v:.2f}")
    out["timeout %"] = table["timeout_pct"].map(lambda v: f"{v:.2f}")
    out["left region %"] = table["left_region_pct"].map(lambda v: f"{v:.2f}")
    out[f"p (vs {baseline})"] = table["p_vs_baseline"].map(
        lambda v: "baseline" if pd.isna(v) else f"{v:.2g}")
    return out


def write_table_one(table: pd.DataFrame, stem, *, baseline: str = "MTR-no-Obs",
                    caption: str = "") -> list[Path]:
    """Write ``stem.csv`` (all numbers), ``stem.md`` and ``stem.tex`` (formatted).

    Stars: * p < 0.05, ** p < 0.01, *** p < 0.001 (one-sided z test against
    ``baseline``).
    """
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = [stem.with_suffix(s) for s in (".csv", ".md", ".tex")]
    table.to_csv(paths[0], float_format="%.6g")
    shown = _display(table, baseline)
    note = ("Stars: one-sided pooled z test of the stranding rate against "
            f"{baseline}; * p<0.05, ** p<0.01, *** p<0.001.")
    md = _markdown(shown)  # pandas' to_markdown needs tabulate, which is not pinned
    paths[1].write_text((f"{caption}\n\n" if caption else "") + md + f"\n\n{note}\n")
    tex = shown.to_latex(escape=True, caption=caption or None, label="tab:table1")
    paths[2].write_text(tex + f"% {note}\n")
    return paths


def _markdown(df: pd.DataFrame) -> str:
    cols = [df.index.name or ""] + list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for idx, row in df.iterrows():
        lines.append("| " + " | ".join([str(idx)] + [str(v) for v in row]) + " |")
    return "\n".join(lines)


def write_markdown(df: pd.DataFrame, path, *, caption: str = "") -> Path:
    """Write a table (no index) as Markdown, with its caption above it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    body = _markdown(df.set_index(df.columns[0]))
    path.write_text((f"{caption}\n\n" if caption else "") + body + "\n")
    return path
