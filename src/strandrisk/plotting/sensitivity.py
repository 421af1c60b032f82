"""Figures of the sensitivity study (notebook 08): what drives stranding and success."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from ..study.sensitivity import FACTORS, PAPER_POINT
from .benchmark import CONTROLLER_COLOURS
from .legends import figure_legend

_OUTCOME_LABELS = {"success": "success [%]", "stranded": "stranded [%]"}


def _controllers(rates: pd.DataFrame) -> list[str]:
    return list(dict.fromkeys(rates["controller"]))


def _errorbar(ax, x, rows, outcome, colour, label=None, **kw):
    y = rows[f"{outcome}_pct"].to_numpy()
    err = np.vstack([y - rows[f"{outcome}_pct_lo"].to_numpy(),
                     rows[f"{outcome}_pct_hi"].to_numpy() - y])
    return ax.errorbar(x, y, yerr=err, color=colour, marker="o", ms=4, capsize=2, lw=1.0,
                       label=label, **kw)


def plot_skill_response(rates: pd.DataFrame, skill: pd.DataFrame, *, title=None):
    """Success and stranding (95 % Wilson) against the forecast's vector correlation at
    71 h, one line per controller, the paper's point (HYCOM, MTR) marked.

    ``rates``: `strandrisk.study.sensitivity.rates`; ``skill``: `skill_by_scale`.
    """
    r = rates[rates["factor"] == "forecast_error"].copy()
    r["scale"] = r["level"].astype(float)
    r = r.merge(skill[["scale", "vc_71h"]], on="scale").sort_values("vc_71h")
    fig, axs = plt.subplots(1, 2, figsize=(10.5, 3.8))
    for c in _controllers(r):
        rows = r[r["controller"] == c]
        for ax, o in zip(axs, ("success", "stranded"), strict=True):
            _errorbar(ax, rows["vc_71h"].to_numpy(), rows, o, CONTROLLER_COLOURS.get(c, "k"),
                      label=c)
    for ax, o in zip(axs, ("success", "stranded"), strict=True):
        ax.plot([PAPER_POINT["vc_71h"]], [PAPER_POINT[f"{o}_pct"]], marker="*", ms=12,
                color="k", ls="", label="paper: MTR on HYCOM (Table I)")
        ax.set(xlabel="forecast vector correlation at 71 h (Crosby; 2 = perfect)",
               ylabel=_OUTCOME_LABELS[o])
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
    scales = skill.sort_values("vc_71h")
    ticks = ", ".join(f"s={s:g}: {v:.2f}" for s, v in zip(scales["scale"], scales["vc_71h"],
                                                             strict=True))
    handles, labels = axs[0].get_legend_handles_labels()
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    figure_legend(fig, handles, labels, ncol=min(len(labels), 3), fontsize=8,
                  title=f"error scale -> correlation: {ticks}", title_fontsize=8)
    return fig


def plot_factor_effects(rates: pd.DataFrame, *, title=None):
    """Success and stranding (95 % Wilson) at every level of every factor, per controller.

    Columns: the factors; rows: success and stranding; the paper's setting first.
    """
    factors = [f for f in FACTORS if f in set(rates["factor"])]
    controllers = _controllers(rates)
    fig, axs = plt.subplots(2, len(factors), figsize=(2.9 * len(factors) + 1.0, 5.6),
                            squeeze=False)
    width = 0.6 / max(len(controllers), 1)
    for j, f in enumerate(factors):
        rf = rates[rates["factor"] == f]
        names = list(dict.fromkeys(rf["level"]))
        for i, o in enumerate(("success", "stranded")):
            ax = axs[i, j]
            for k, c in enumerate(controllers):
                rows = rf[rf["controller"] == c].set_index("level").reindex(names).reset_index()
                x = np.arange(len(names)) + (k - (len(controllers) - 1) / 2) * width
                _errorbar(ax, x, rows, o, CONTROLLER_COLOURS.get(c, "k"), label=c, ls="")
            ax.set_xticks(np.arange(len(names)))
            ax.set_xticklabels([n.replace(" in ", "\nin ").replace(" obstacles", "\nobstacles")
                                for n in names], fontsize=7)
            ax.set_ylim(bottom=0)
            ax.grid(alpha=0.3, axis="y")
            if j == 0:
                ax.set_ylabel(_OUTCOME_LABELS[o])
            if i == 0:
                ax.set_title(f.replace("_", " "), fontsize=9)
    handles, labels = axs[0, 0].get_legend_handles_labels()
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    figure_legend(fig, handles, labels, ncol=len(labels), fontsize=8,
                  title="the paper's setting: forecast error scale 1, the first level of the "
                        "other factors", title_fontsize=8)
    return fig


def plot_perfect_strandings(cases: list[dict], obstacles, *, ncols: int = 3, title=None):
    """Perfect-forecast strandings (`strandrisk.study.perfect_forecast.explain_stranding`):
    the time-to-reach on the truth with obstacles, the obstacles, the run planned on the
    native grid and on the finer one, and the verdict.
    """
    from cartopy import crs as ccrs

    from .maps import map_axes, plot_obstacles, set_wrapped_title
    from .reach import plot_ttr

    pc = ccrs.PlateCarree()
    n = len(cases)
    ncols = max(1, min(ncols, n))
    nrows = int(np.ceil(n / ncols))
    fig = plt.figure(figsize=(4.6 * ncols, 4.4 * nrows))
    vmax = max(float(np.nanmax(c["ttr"]["ttr_h"].values)) if np.isfinite(
        c["ttr"]["ttr_h"].values).any() else 1.0 for c in cases)
    im = None
    for k, c in enumerate(cases):
        sol = c["ttr"]
        box = (float(sol.lon.min()), float(sol.lon.max()), float(sol.lat.min()),
               float(sol.lat.max()))
        ax = map_axes(box, ax=fig.add_subplot(nrows, ncols, k + 1, projection=pc),
                      land=False)
        im = plot_ttr(ax, sol, vmax_h=vmax, colorbar=False)
        ax.set(xlabel="", ylabel="")  # the map's own degree labels say it
        plot_obstacles(ax, obstacles)
        for kind, colour, ls in (("native", "tab:red", "-"), ("refined", "tab:blue", "--")):
            if c[kind] is None:  # not flown again: no safe route from the start
                continue
            r = c[kind].isel(particle=0)
            ax.plot(r["traj_lon"], r["traj_lat"], color=colour, ls=ls, lw=1.2, transform=pc,
                    zorder=6, label=f"{kind} grid: {c[f'{kind}_outcome']}")
            ax.plot(r["end_lon"], r["end_lat"], marker="x", color=colour, ms=7,
                    transform=pc, zorder=7)
        ax.plot(c["start_lon"], c["start_lat"], "ko", ms=4, transform=pc, zorder=7)
        ttr = (f"start TTR {c['start_ttr_h']:.0f} h" if np.isfinite(c["start_ttr_h"])
               else "the start has no TTR")
        set_wrapped_title(ax, f"mission {c['mission']}, {c['controller']}: {c['verdict']} "
                              f"({ttr})", 8)
    handles = [plt.Line2D([], [], color="tab:red"), plt.Line2D([], [], color="tab:blue",
                                                               ls="--")]
    labels = ["planned on the forecast's grid", f"planned on a {cases[0]['refine']}x finer grid"]
    handles.append(plt.Line2D([], [], color="k", marker="o", ls="", ms=4))
    labels.append("start (red cells: every heading ends on an obstacle)")
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    if im is not None:
        fig.colorbar(im, ax=fig.axes, shrink=0.6, label="time to reach on the truth, with "
                     "obstacles [h]")
    figure_legend(fig, handles, labels, ncol=3, fontsize=8)
    return fig
