"""Figures of the stranding study: shares vs the paper, rate map, trajectories, drift."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import xarray as xr

from .legends import legend_beside
from .maps import (
    OBSTACLE_COLOUR,
    PLATE,
    coastline_feature,
    data_region,
    land_feature,
    map_axes,
    plot_obstacles,
    set_wrapped_title,
)

_COLOURS = {"stranded": "#c0392b", "left_region": "#2e86c1", "adrift": "0.6"}


def plot_shares(summary: pd.DataFrame, ax=None, *, title=None):
    """Bars of the stranded / left-region shares with 95 % intervals, paper's as markers."""
    if ax is None:
        _, ax = plt.subplots(figsize=(8.0, 4.0))
    sub = summary[summary.outcome != "adrift"].reset_index(drop=True)
    x = np.arange(len(sub))
    cols = [_COLOURS[o] for o in sub.outcome]
    err = np.vstack([sub.share - sub.ci_low, sub.ci_high - sub.share]) * 100
    ax.bar(x, sub.share * 100, color=cols, alpha=0.8, yerr=err, capsize=4,
           label="this run (95 % Wilson)")
    ax.scatter(x, sub.paper_share * 100, marker="D", color="k", zorder=3, label="paper")
    ax.set_xticks(x, [f"{o.replace('_', ' ')}\n{d} days" for o, d in
                      zip(sub.outcome, sub.duration_days, strict=True)])
    ax.set_ylabel("share of floaters [%]")
    legend_beside(ax)
    if title:
        ax.set_title(title, fontsize=10)
    return ax


def plot_rate_map(rates: xr.Dataset, obstacles=None, ax=None, *, region=None, title=None,
                  vmax=None):
    """Map of the stranding rate by start location (binned), empty bins blank.

    ``region``: default the bins' own. The bins are drawn under the land (a 2 deg bin
    holds mountains as well as the water its floaters started in) and the obstacle
    cells in their own colour, named in a legend: with ``magma_r`` a 100 % bin and an
    obstacle were both near-black (issue 24). Rates run pale to purple-red (``PuRd``).
    """
    if region is None:
        half = 0.5 * float(rates.attrs.get("bin_deg", 0.0))
        region = data_region(rates.lon.values, rates.lat.values, pad_deg=half)
    ax = map_axes(region, ax, land=False, coastline=False)
    vmax = vmax or max(float(np.nanmax(rates["rate"].values)), 1e-3)
    m = ax.pcolormesh(rates.lon, rates.lat, rates["rate"] * 100, transform=PLATE,
                      shading="nearest", cmap="PuRd", vmin=0, vmax=vmax * 100, zorder=1)
    ax.add_feature(land_feature(), zorder=2)  # over the bins: rates only at sea
    ax.add_feature(coastline_feature(), zorder=2.5)
    plt.colorbar(m, ax=ax, shrink=0.8, label=f"stranded within {rates.attrs['days']:g} days [%]")
    if obstacles is not None:
        plot_obstacles(ax, obstacles, alpha=1.0, zorder=3)  # opaque: no bin shows through
        from matplotlib.patches import Patch

        from .legends import figure_legend

        figure_legend(ax.figure, [Patch(color=OBSTACLE_COLOUR)],
                      ["obstacle (shallow water)"])
    if title:  # after the colour bar has taken its room: wrapped to the map's width
        set_wrapped_title(ax, title)
    return ax


def plot_trajectories(result: xr.Dataset, particles, obstacles=None, ax=None, *, region=None,
                      title=None):
    """Saved paths (``traj_lon``, ``traj_lat``) of ``particles`` to their end points.

    ``region``: default the paths' own.
    """
    idx = np.atleast_1d(particles)
    if region is None:
        lon = np.r_[result.traj_lon.values[idx].ravel(), result.end_lon.values[idx]]
        lat = np.r_[result.traj_lat.values[idx].ravel(), result.end_lat.values[idx]]
        region = data_region(lon, lat, within=result.attrs.get("region"))
    ax = map_axes(region, ax, title=title)
    if obstacles is not None:
        plot_obstacles(ax, obstacles, alpha=0.6)
    for p in np.atleast_1d(particles):
        x = np.append(result.traj_lon.values[p], result.end_lon.values[p])
        y = np.append(result.traj_lat.values[p], result.end_lat.values[p])
        ok = np.isfinite(x)
        ax.plot(x[ok], y[ok], lw=0.9, transform=PLATE, zorder=3)
        ax.plot(result.start_lon.values[p], result.start_lat.values[p], "o", ms=3, color="k",
                transform=PLATE, zorder=4)
        ax.plot(result.end_lon.values[p], result.end_lat.values[p], "x", ms=5,
                color=_COLOURS["stranded"], transform=PLATE, zorder=4)
    return ax


def plot_drift_before_stranding(drift: pd.DataFrame, axes=None):
    """Histograms of distance (start -> stranding point, and along the path) and time."""
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    bins = np.linspace(0, max(float(drift.path_km.max()) if len(drift) else 1.0, 1.0), 25)
    axes[0].hist(drift.distance_km, bins=bins, alpha=0.7, label="start to stranding point")
    axes[0].hist(drift.path_km, bins=bins, alpha=0.5, label="along the path")
    axes[0].set_xlabel("distance drifted before stranding [km]")
    axes[0].set_ylabel("floaters")
    legend_beside(axes[0], side="above")
    axes[1].hist(drift.days_to_strand, bins=25, color=_COLOURS["stranded"], alpha=0.7)
    axes[1].set_xlabel("days from start to stranding")
    return axes
