"""Figures of the synthetic ocean: speed maps, histogram, skill by lead, tidal spectrum."""

from __future__ import annotations

import cmocean
import matplotlib.pyplot as plt
import numpy as np
from scipy import signal

from ..ocean.calibration import TARGETS
from ..ocean.tides import OMEGA_K1, OMEGA_M2
from .legends import legend_beside
from .maps import PLATE, map_axes


def speed_map(ds, time, *, ax=None, region=None, vmax: float = 1.0, title=None,
              quiver_every: int = 24):
    """Speed (colour) and direction (arrows) of a currents Dataset at one time."""
    snap = ds.sel(time=np.datetime64(time, "ns"))
    lon, lat = ds.lon.values, ds.lat.values
    if region is None:
        region = (lon[0], lon[-1], lat[0], lat[-1])
    ax = map_axes(region, ax=ax, title=title)
    sp = np.hypot(snap.u.values, snap.v.values)
    sp = np.where(ds["land"].values, np.nan, sp) if "land" in ds else sp
    pm = ax.pcolormesh(lon, lat, sp, transform=PLATE, shading="nearest",
                       cmap=cmocean.cm.speed, vmin=0.0, vmax=vmax, rasterized=True, zorder=1)
    quiver_every = max(1, min(quiver_every, lon.size // 15))
    s = slice(None, None, quiver_every)
    ax.quiver(lon[s], lat[s], snap.u.values[s, s], snap.v.values[s, s], transform=PLATE,
              scale=12.0, width=0.0015, color="k", zorder=3)
    return ax, pm


def truth_forecast_maps(truth, forecast, time, *, vmax: float = 0.8, figsize=(15, 4.2)):
    """Three maps at ``time``: truth, forecast and the speed of their difference."""
    fig, axes = plt.subplots(1, 3, figsize=figsize, subplot_kw={"projection": PLATE},
                             layout="constrained")
    lead = (np.datetime64(time, "ns") - np.datetime64(forecast.attrs["forecast_issued"], "ns"))
    lead_h = int(lead / np.timedelta64(1, "h"))
    stamp = str(np.datetime64(time, "m")).replace("T", " ")
    _, pm = speed_map(truth, time, ax=axes[0], vmax=vmax, title=f"truth (synthetic) {stamp} UTC")
    speed_map(forecast, time, ax=axes[1], vmax=vmax,
              title=f"forecast issued {forecast.attrs['forecast_issued'][:10]}, lead {lead_h} h")
    t = [np.datetime64(time, "ns")]
    diff = forecast[["u", "v"]].sel(time=t) - truth[["u", "v"]].sel(time=t)
    diff["land"] = forecast["land"]
    speed_map(diff, time, ax=axes[2], vmax=vmax, title="|forecast - truth|")
    fig.colorbar(pm, ax=axes, shrink=0.8, label="speed [m/s]")
    return fig


def speed_histogram(speeds, *, ax=None, max_speed=None, bins=120):
    """Histogram (log count) of current speeds with the paper's ~1.4 m/s marked."""
    if ax is None:
        _, ax = plt.subplots(figsize=(8.5, 4), layout="constrained")
    ax.hist(np.ravel(speeds), bins=bins, range=(0, 2.0), log=True, color="tab:blue")
    paper, lo, hi = TARGETS["max_speed"][:3]
    ax.axvspan(lo, hi, color="0.85", zorder=0, label=f"target band of the maximum {lo}-{hi}")
    ax.axvline(paper, color="k", ls="--", label=f"paper maximum ~{paper} m/s")
    if max_speed is not None:
        ax.axvline(max_speed, color="tab:red", label=f"synthetic maximum {max_speed:.2f} m/s")
    ax.set_xlabel("current speed [m/s]")
    ax.set_ylabel("cells x hours")
    legend_beside(ax)
    return ax


def skill_by_lead(skill, *, axes=None):
    """RMSE and vector correlation against lead time, the paper's numbers marked."""
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    lead = skill["lead_h"].values
    r_paper, r_lo, r_hi = TARGETS["forecast_rmse_mean_over_leads"][:3]
    ax = axes[0]
    ax.plot(lead, skill["rmse_mps"], color="tab:blue", label="synthetic forecast vs truth")
    ax.axhline(float(skill["rmse_mps"].mean()), color="tab:blue", ls=":",
               label=f"mean over leads {float(skill['rmse_mps'].mean()):.3f}")
    ax.axhspan(r_lo, r_hi, color="0.9", zorder=0, label="target band")
    ax.axhline(r_paper, color="k", ls="--", label=f"paper {r_paper} m/s (mean)")
    ax.set(xlabel="lead time [h]", ylabel="RMSE of the vector difference [m/s]")
    legend_beside(ax, side="above")
    c_paper, c_lo, c_hi = TARGETS["vector_correlation_71h"][:3]
    ax = axes[1]
    ax.plot(lead, skill["vector_correlation"], color="tab:green", label="synthetic")
    ax.errorbar([71], [c_paper], yerr=[[c_paper - c_lo], [c_hi - c_paper]], fmt="ko",
                capsize=4, label=f"paper {c_paper} at 71 h (target band)")
    ax.set(xlabel="lead time [h]", ylabel="vector correlation (Crosby 1993, 0..2)", ylim=(0, 2))
    legend_beside(ax, side="above", ncol=1)
    return axes


def tidal_spectrum(truth_point, forecast_point=None, *, ax=None):
    """Power spectral density of u and v at one cell, M2 and K1 marked."""
    if ax is None:
        _, ax = plt.subplots(figsize=(8.5, 4), layout="constrained")
    for ds, colour, name in ((truth_point, "tab:blue", "truth"),
                             (forecast_point, "tab:orange", "forecast")):
        if ds is None:
            continue
        # PSD(u) + PSD(v): the clockwise and anticlockwise power together.
        f, pu = signal.welch(np.ravel(ds.u.values), fs=1.0, nperseg=min(ds.u.size, 240),
                             detrend="linear")
        _, pv = signal.welch(np.ravel(ds.v.values), fs=1.0, nperseg=min(ds.v.size, 240),
                             detrend="linear")
        keep = f > 0
        pw = (pu + pv)[keep]
        ax.loglog(f[keep] * 24.0, pw, color=colour, label=name)
    for omega, name in ((OMEGA_M2, "M2"), (OMEGA_K1, "K1")):
        cpd = omega / (2 * np.pi) * 86400.0
        ax.axvline(cpd, color="0.4", ls=":")
        # at the bottom edge, where the spectra (falling with frequency) leave room:
        # above the axes the name ran into the title
        ax.text(cpd, 0.02, f" {name}", ha="left", va="bottom", fontsize=8,
                transform=ax.get_xaxis_transform())
    ax.set(xlabel="frequency [cycles per day]", ylabel="PSD(u) + PSD(v) [(m/s)^2 per cph]")
    legend_beside(ax)
    return ax
