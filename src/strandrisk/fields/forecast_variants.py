"""Forecasts changed on purpose: a scaled error, a finer grid (the sensitivity study).

`ScaledForecastError` makes every forecast ``truth + s (forecast - truth)`` at every
lead, for any current source (the synthetic ocean, persistence, a user's archive):
``s = 0`` is a perfect forecast, ``s = 1`` the source's own, ``s = 2`` twice its error.
The error is scaled, not its statistics imitated, so a forecast's RMSE against the
truth is exactly ``s`` times the source's (the vector correlation falls with ``s`` as
the measurement says, `strandrisk.ocean.forecast_error.skill_table`).

`RefinedForecast` hands the planner each forecast on a grid ``k`` times finer (linear
in space): the HJ solve then runs on that grid, with the same obstacles, so a run that
strands on the native grid and not on the finer one stranded by the numerics, not by
its route (issue 22's grid-refinement check).
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from .schema import LAT, LON, TIME
from .sources import SourceWrapper


def truth_at(forecast: xr.Dataset, source) -> xr.Dataset:
    """The source's truth on a forecast's times and cells.

    Taken as is where the truth has the forecast's times and cells (the synthetic
    ocean, persistence of an archive), else linear in time and space (a forecast on
    its own grid, e.g. HYCOM over a Copernicus truth).

    Raises
    ------
    ValueError
        Where the truth does not cover the forecast (one line naming the issue time).
    """
    t = forecast[TIME].values
    lon, lat = forecast[LON].values, forecast[LAT].values
    issued = forecast.attrs.get("forecast_issued", str(np.datetime64(t[0], "s")))
    last = getattr(source, "end", None)
    if last is not None and t[-1] > np.datetime64(last, "ns"):
        raise ValueError(f"forecast issued {issued}: its last time {np.datetime64(t[-1], 's')} "
                         f"is past the truth's end {np.datetime64(last, 's')}; the error "
                         "(forecast - truth) is unknown there")
    truth = source.hindcast(t[0], t[-1], (lon[0], lon[-1], lat[0], lat[-1]))
    try:
        return truth.sel({TIME: t}).sel({LAT: lat, LON: lon}, method="nearest",
                                        tolerance=1e-6)
    except KeyError:
        out = truth[["u", "v"]].interp({TIME: t, LAT: lat, LON: lon})
        if bool(out["u"].isnull().any() | out["v"].isnull().any()):
            raise ValueError(f"forecast issued {issued}: the truth does not cover its "
                             f"box {lon[0]:g}..{lon[-1]:g} E, {lat[0]:g}..{lat[-1]:g} N "
                             f"and times {np.datetime64(t[0], 's')}..{np.datetime64(t[-1], 's')}"
                             ) from None
        return out


def scaled_error(forecast: xr.Dataset, truth: xr.Dataset, scale: float) -> xr.Dataset:
    """``truth + scale (forecast - truth)`` (``truth``: `truth_at` of the forecast)."""
    out = forecast.copy()
    for name in ("u", "v"):
        f = forecast[name].values.astype(np.float64)
        t = truth[name].values.astype(np.float64)
        out[name] = (forecast[name].dims, (t + scale * (f - t)).astype(forecast[name].dtype),
                     forecast[name].attrs)
    out.attrs["forecast_error_scale"] = float(scale)
    return out


class ScaledForecastError(SourceWrapper):
    """Any current source whose forecasts carry ``scale`` times their error.

    Parameters
    ----------
    source
        A current source with ``hindcast`` and ``forecast``.
    scale : float
        ``s >= 0``: the forecast issued at t is ``truth + s (forecast - truth)`` at every
        lead (0: perfect; 1: the source's own forecasts, returned untouched).

    Raises
    ------
    ValueError
        For a negative or non-finite ``scale``.
    """

    def __init__(self, source, scale: float):
        scale = float(scale)
        if not math.isfinite(scale) or scale < 0:
            raise ValueError(f"forecast error scale must be a finite number >= 0, got {scale:g}")
        super().__init__(source)
        self.scale = scale
        self.label = (f"{getattr(source, 'label', type(source).__name__)}, forecast error "
                      f"x{scale:g}")

    def forecast(self, issued, region=None) -> xr.Dataset:
        """The source's forecast issued at ``issued``, its error scaled by ``scale``."""
        fc = self.source.forecast(issued, region)
        if self.scale == 1.0:
            return fc
        return scaled_error(fc, truth_at(fc, self.source), self.scale)


class RefinedForecast(SourceWrapper):
    """Any current source whose forecasts come on a grid ``factor`` times finer.

    Velocities are linear between the source's cells (so the currents are the same
    field, sampled finer); the land mask is the nearest source cell's. The truth is
    untouched: only what the planner solves on changes.
    """

    def __init__(self, source, factor: int = 2):
        if int(factor) != factor or factor < 1:
            raise ValueError(f"grid refinement factor must be a whole number >= 1, got {factor}")
        super().__init__(source)
        self.factor = int(factor)

    def forecast(self, issued, region=None) -> xr.Dataset:
        """The source's forecast issued at ``issued`` on the finer grid."""
        fc = self.source.forecast(issued, region)
        if self.factor == 1:
            return fc
        fine = {ax: np.linspace(fc[ax].values[0], fc[ax].values[-1],
                                (fc.sizes[ax] - 1) * self.factor + 1) for ax in (LAT, LON)}
        out = fc[["u", "v"]].interp(fine).astype(np.float32)
        for name in ("u", "v"):
            out[name].attrs = fc[name].attrs
        if "land" in fc:
            out["land"] = fc["land"].sel(fine, method="nearest").assign_coords(fine)
        for ax in (LAT, LON, TIME):
            out[ax].attrs = fc[ax].attrs
        out.attrs = {**fc.attrs, "grid_refinement": self.factor}
        return out
