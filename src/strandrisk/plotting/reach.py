"""Figures of HJ-MTR solutions: time-to-reach maps, the inescapable shadow, tracks.

Plain matplotlib axes in lon/lat degrees (the analytic demo boxes are small and
synthetic: no coastlines). Every function draws on ``ax`` and returns what it drew.
"""

from __future__ import annotations

import cmocean
import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from matplotlib.colors import ListedColormap
from matplotlib.patches import Circle

from ..fields.schema import OUTCOME_FLAGS

OBSTACLE_COLOUR = "0.35"
SHADOW_COLOUR = "#d62728"
OUTCOME_MARKERS = {"success": ("o", "#2ca02c"), "stranded": ("X", "#d62728"),
                   "timeout": ("s", "0.4"), "left_region": ("^", "#9467bd")}


def _at(sol: xr.Dataset, time):
    return sol.isel(time=0) if time is None else sol.sel(time=time, method="nearest")


def plot_ttr(ax, sol: xr.Dataset, time=None, *, vmax_h=None, shadow=True, colorbar=True,
             title=None, cmap=None):
    """Safe time-to-reach map at ``time`` (default: the first), obstacles, the shadow.

    Obstacles are grey, free cells that are inescapable (J* = +inf: the current carries
    every heading into an obstacle before the horizon) red, unreachable cells white.
    """
    s = _at(sol, time)
    cmap = cmap or cmocean.cm.thermal_r
    im = ax.pcolormesh(s.lon, s.lat, s.ttr_h, cmap=cmap, shading="nearest", vmin=0,
                       vmax=vmax_h or float(np.nanmax(sol.ttr_h.values)))
    ob = s["obstacle"].values
    ax.pcolormesh(s.lon, s.lat, np.where(ob, 1.0, np.nan), cmap=ListedColormap([OBSTACLE_COLOUR]),
                  shading="nearest")
    if shadow:
        sh = np.isinf(s["value"].values) & ~ob
        ax.pcolormesh(s.lon, s.lat, np.where(sh, 1.0, np.nan),
                      cmap=ListedColormap([SHADOW_COLOUR]), shading="nearest", alpha=0.8)
    plot_target(ax, (s.attrs["target_lon"], s.attrs["target_lat"], s.attrs["target_radius_deg"]))
    if colorbar:
        plt.colorbar(im, ax=ax, label="time to reach [h]", shrink=0.85)
    ax.set_xlabel("lon [deg]")
    ax.set_ylabel("lat [deg]")
    ax.set_aspect("equal")
    if title:
        ax.set_title(title, fontsize=10)
    return im


def plot_target(ax, target, **kwargs):
    """The target disc (radius in degrees)."""
    kw = dict(fill=False, edgecolor="cyan", linewidth=1.5, zorder=5) | kwargs
    return ax.add_patch(Circle((target[0], target[1]), target[2], **kw))


def plot_currents(ax, currents: xr.Dataset, time=None, *, stride: int = 8, **kwargs):
    """Quiver of the currents at ``time`` (default: the first) every ``stride`` cells."""
    c = _at(currents, time).isel(lat=slice(None, None, stride), lon=slice(None, None, stride))
    kw = dict(color="0.2", alpha=0.6, scale=12.0, width=0.002, zorder=3) | kwargs
    return ax.quiver(c.lon, c.lat, c.u, c.v, **kw)


def plot_tracks(ax, result: xr.Dataset, *, colour="k", label=None, linewidth=1.0):
    """Trajectories of a `simulate` result (needs ``save_every``), end marker by outcome."""
    lon, lat = result["traj_lon"].values, result["traj_lat"].values
    names = {v: k for k, v in OUTCOME_FLAGS.items()}
    for p in range(lon.shape[0]):
        ax.plot(lon[p], lat[p], color=colour, linewidth=linewidth, alpha=0.85,
                label=label if p == 0 else None, zorder=4)
    for code in np.unique(result["outcome"].values):
        m = result["outcome"].values == code
        marker, c = OUTCOME_MARKERS[names[int(code)]]
        ax.scatter(result["end_lon"].values[m], result["end_lat"].values[m], marker=marker,
                   color=c, edgecolor="k", s=40, zorder=6)
    ax.scatter(result["start_lon"].values, result["start_lat"].values, marker=".", color=colour,
               s=25, zorder=6)
    return ax
