"""Figures of the mission set and the controller benchmark (notebooks 04-06)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.patches import Patch

from ..fields.grid import Region
from ..study.controllers import CONTROLLERS
from .legends import figure_legend, legend_beside

#: One colour per controller, stable across figures.
CONTROLLER_COLOURS = dict(zip(CONTROLLERS, ("tab:green", "tab:olive", "tab:cyan",
                                            "tab:orange", "tab:red", "tab:gray"), strict=True))
OUTCOME_COLOURS = {"success": "tab:green", "stranded": "tab:red", "timeout": "tab:gray",
                   "left_region": "tab:purple"}


def _map(region, ax=None, title=None, fontsize=10):
    from .maps import map_axes, set_wrapped_title

    ax = map_axes(tuple(region), ax=ax)
    if title:
        set_wrapped_title(ax, title, fontsize)
    return ax


def missions_region(missions):
    """The region a map of ``missions`` shows: the union of the missions' boxes.

    Each box is the waters its mission is solved and flown in; where boxes are not
    recorded, the starts and targets padded by half a degree.
    """
    from .maps import data_region

    if "box_lon_min" in missions:
        lon = np.r_[missions.box_lon_min.values, missions.box_lon_max.values]
        lat = np.r_[missions.box_lat_min.values, missions.box_lat_max.values]
        return data_region(lon, lat, pad_deg=0.0)
    return data_region(np.r_[missions.start_lon.values, missions.target_lon.values],
                       np.r_[missions.start_lat.values, missions.target_lat.values])


def plot_missions(missions, obstacles, *, region=None, ax=None, title=None):
    """Map of the mission set: obstacles, targets, starts and the start-target segments.

    ``region``: default the missions' own (`missions_region`).
    """
    from cartopy import crs as ccrs

    from .maps import plot_obstacles

    ax = _map(missions_region(missions) if region is None else region, ax, title)
    plot_obstacles(ax, obstacles)
    pc = ccrs.PlateCarree()
    for m in range(missions.sizes["mission"]):
        row = missions.isel(mission=m)
        ax.plot([row.start_lon, row.target_lon], [row.start_lat, row.target_lat],
                color="0.4", lw=0.5, transform=pc)
    ax.scatter(missions.start_lon, missions.start_lat, s=6, color="tab:blue",
               transform=pc, label="start", zorder=3)
    ax.scatter(missions.target_lon, missions.target_lat, s=14, marker="*",
               color="tab:red", transform=pc, label="target", zorder=3)
    legend_beside(ax)
    return ax


def plot_mission_trajectories(flown: dict, mission: dict, obstacles, *, ax=None, title=None):
    """Trajectories of each controller on one mission (from `benchmark.fly_mission`
    with ``save_every``), with the target disc, the start and the obstacles.
    """
    from cartopy import crs as ccrs

    from .maps import plot_obstacles

    box = Region(mission["box_lon_min"], mission["box_lon_max"],
                 mission["box_lat_min"], mission["box_lat_max"])
    ax = _map(box, ax, title)
    plot_obstacles(ax, obstacles)
    pc = ccrs.PlateCarree()
    circle = plt.Circle((mission["target_lon"], mission["target_lat"]),
                        mission["target_radius_deg"], color="tab:red", alpha=0.4,
                        transform=pc, zorder=4)
    ax.add_patch(circle)
    ax.plot(mission["start_lon"], mission["start_lat"], "ko", ms=4, transform=pc, zorder=5)
    for name, (res, *_rest) in flown.items():
        r = res.isel(particle=0)
        outcome = int(r["outcome"])
        from ..fields.schema import OUTCOME_FLAGS

        meaning = {v: k for k, v in OUTCOME_FLAGS.items()}[outcome]
        ax.plot(r["traj_lon"], r["traj_lat"], color=CONTROLLER_COLOURS.get(name, "k"),
                lw=1.2, transform=pc, label=f"{name}: {meaning}", zorder=4)
        ax.plot(r["end_lon"], r["end_lat"], marker="x" if meaning == "stranded" else ".",
                color=CONTROLLER_COLOURS.get(name, "k"), ms=7, transform=pc, zorder=6)
    legend_beside(ax, fontsize=7)
    return ax


def plot_outcome_maps(results: pd.DataFrame, missions, obstacles, *, region=None,
                      controllers=None, ncols: int = 3):
    """One map per controller: each mission's start coloured by its outcome.

    The counts go in each panel's title and the colours in one legend below the
    panels: a legend inside a map covers islands and missions. ``region``: default the
    missions' own (`missions_region`).
    """
    region = missions_region(missions) if region is None else region
    from cartopy import crs as ccrs

    from .maps import plot_obstacles, set_wrapped_title

    controllers = [c for c in (controllers or CONTROLLERS) if c in set(results.controller)]
    nrows = int(np.ceil(len(controllers) / ncols))
    fig = plt.figure(figsize=(5.2 * ncols, 3.0 * nrows))
    starts = missions[["start_lon", "start_lat"]].to_dataframe()
    for i, name in enumerate(controllers):
        ax = fig.add_subplot(nrows, ncols, i + 1, projection=ccrs.PlateCarree())
        _map(region, ax, name)
        plot_obstacles(ax, obstacles)
        sub = results[results.controller == name].set_index("mission").join(starts)
        counts = []
        for outcome, colour in OUTCOME_COLOURS.items():
            pts = sub[sub.outcome == outcome]
            ax.scatter(pts.start_lon, pts.start_lat, s=8, color=colour,
                       transform=ccrs.PlateCarree(), zorder=3)
            counts.append(f"{len(pts)} {outcome.replace('_', ' ')}")
        set_wrapped_title(ax, f"{name}: {', '.join(counts)}", 9)
    fig.tight_layout()
    handles = [plt.Line2D([], [], ls="", marker="o", ms=5, color=c)
               for c in OUTCOME_COLOURS.values()]
    labels = [f"start of a mission ending {o.replace('_', ' ')}" for o in OUTCOME_COLOURS]
    figure_legend(fig, handles, labels)
    return fig


def plot_rates(table: pd.DataFrame, *, ax=None):
    """Bar chart of stranding and success rates with Wilson intervals and the paper's.

    One legend, to the right of the success panel (the two panels share it).
    """
    if ax is None:
        _, ax = plt.subplots(1, 2, figsize=(11, 3.6))
    names = list(table.index)
    x = np.arange(len(names))
    for a, key, label in ((ax[0], "stranded", "stranded (%)"), (ax[1], "success", "success (%)")):
        v = table[f"{key}_pct"].to_numpy()
        err = np.vstack([v - table[f"{key}_lo_pct"], table[f"{key}_hi_pct"] - v])
        a.bar(x - 0.2, v, 0.4, yerr=err, capsize=3,
              color=[CONTROLLER_COLOURS.get(n, "k") for n in names])
        a.bar(x + 0.2, table[f"paper_{key}_pct"], 0.4, color="none", edgecolor="k",
              hatch="//")
        a.set_xticks(x, names, rotation=30, ha="right", fontsize=8)
        a.set_ylabel(label)
    # proxies: the measured bars are coloured by controller, the legend shows the kind
    handles = [Patch(facecolor="0.6"), Patch(facecolor="none", edgecolor="k", hatch="//")]
    legend_beside(ax[1], handles, ["strandrisk (measured),\n95 % Wilson interval",
                                   "paper (Table I)"], fontsize=7)
    return ax
