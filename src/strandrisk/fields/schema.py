"""The one xarray boundary: dimension names, the canonical currents Dataset, checks.

Everything downstream of the readers and the synthetic ocean accepts only the
canonical currents Dataset (``u``, ``v`` float32 m/s on ``("time", "lat", "lon")``,
ascending regular axes, lon in [-180, 180), no NaN). `currents_dataset` builds it from
arrays, `check_currents` verifies it, and `field_arrays` is the one place that turns it
into the plain arrays the JAX kernels take.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import xarray as xr

from .grid import axis_step

TIME, LAT, LON = "time", "lat", "lon"
DIMS = (TIME, LAT, LON)
PARTICLE = "particle"
VELOCITY_UNITS = "m s-1"

#: CF flags of a run's outcome (DESIGN.md data contract).
OUTCOME_FLAGS = {"timeout": 0, "success": 1, "stranded": 2, "left_region": 3}
OUTCOME_MEANINGS = " ".join(OUTCOME_FLAGS)


def currents_dataset(u, v, time, lat, lon, *, land=None, attrs=None) -> xr.Dataset:
    """Assemble the canonical currents Dataset from arrays.

    Parameters
    ----------
    u, v : array_like, shape (time, lat, lon)
        Eastward / northward surface velocity in m/s.
    time : array_like of datetime64
    lat, lon : array_like
        Ascending regular cell-centre axes in degrees.
    land : array_like of bool, shape (lat, lon), optional
        Cells that were NaN (land) in the source and were filled with 0.
    attrs : dict, optional
        Global attributes (provenance, parameters of a synthetic field).
    """
    u = np.asarray(u, dtype=np.float32)
    v = np.asarray(v, dtype=np.float32)
    coords = {
        TIME: np.asarray(time).astype("datetime64[ns]"),
        LAT: np.asarray(lat, dtype=np.float64),
        LON: np.asarray(lon, dtype=np.float64),
    }
    vel = {"units": VELOCITY_UNITS}
    ds = xr.Dataset(
        {
            "u": (DIMS, u, {**vel, "standard_name": "eastward_sea_water_velocity"}),
            "v": (DIMS, v, {**vel, "standard_name": "northward_sea_water_velocity"}),
        },
        coords=coords,
        attrs=dict(attrs or {}),
    )
    ds[LAT].attrs.update(units="degrees_north", standard_name="latitude")
    ds[LON].attrs.update(units="degrees_east", standard_name="longitude")
    if land is not None:
        ds["land"] = ((LAT, LON), np.asarray(land, dtype=bool),
                      {"long_name": "cells that were NaN in the source, filled with 0"})
    return ds


def check_currents(ds: xr.Dataset, source: str = "<dataset>", *, check_nan: bool = True) -> None:
    """Raise a one-line `ValueError` unless ``ds`` meets the currents contract."""
    for name in ("u", "v"):
        if name not in ds:
            raise ValueError(f"{source}: no variable '{name}' in the currents dataset")
        if ds[name].dims != DIMS:
            raise ValueError(f"{source}: variable '{name}' has dims {ds[name].dims}, need {DIMS}")
        units = ds[name].attrs.get("units")
        if units != VELOCITY_UNITS:
            raise ValueError(f"{source}: variable '{name}' has units {units!r}, need 'm s-1'")
    axis_step(ds[LAT].values, name=LAT, source=source)
    axis_step(ds[LON].values, name=LON, source=source)
    lon = ds[LON].values
    if lon.min() < -180 or lon.max() >= 180:
        raise ValueError(f"{source}: coordinate 'lon' must lie in [-180, 180)")
    t = ds[TIME].values
    if not np.issubdtype(t.dtype, np.datetime64):
        raise ValueError(f"{source}: coordinate 'time' is not datetime64")
    if t.size > 1 and not np.all(np.diff(t) > np.timedelta64(0, "ns")):
        raise ValueError(f"{source}: coordinate 'time' has duplicate or unsorted values")
    if check_nan:
        for name in ("u", "v"):
            if bool(ds[name].isnull().any()):
                raise ValueError(f"{source}: variable '{name}' contains NaN")


def obstacles_dataset(obstacles, caller: str) -> xr.Dataset:
    """Check an obstacles argument and return it as a Dataset with a bool ``obstacle``.

    Accepts a `strandrisk.fields.bathymetry.load_obstacles` Dataset or a bare boolean
    DataArray on ``("lat", "lon")`` regular ascending axes (any resolution).

    Raises
    ------
    ValueError
        One line naming ``caller``: no ``obstacle`` variable, wrong dims, irregular axes.
    """
    if isinstance(obstacles, xr.DataArray):
        obstacles = obstacles.to_dataset(name="obstacle")
    if "obstacle" not in obstacles:
        raise ValueError(f"{caller}: obstacles has no variable 'obstacle'")
    ob = obstacles["obstacle"]
    if ob.dims != (LAT, LON):
        raise ValueError(f"{caller}: obstacles 'obstacle' has dims {ob.dims}, need ('lat', 'lon')")
    axis_step(ob[LAT].values, name=LAT, source=f"{caller}: obstacles")
    axis_step(ob[LON].values, name=LON, source=f"{caller}: obstacles")
    return obstacles


class FieldArrays(NamedTuple):
    """Plain arrays of a currents Dataset for the JAX kernels.

    ``t_s`` is seconds since ``t_ref`` (a datetime64), so kernels work in float time.
    """

    u: np.ndarray  # (time, lat, lon) float32, m/s
    v: np.ndarray
    t_s: np.ndarray  # (time,) float64, seconds since t_ref
    lat: np.ndarray  # (lat,) degrees
    lon: np.ndarray  # (lon,) degrees
    t_ref: np.datetime64


def bracket(axis, lo, hi) -> slice:
    """The slice of the ascending ``axis`` that covers ``[lo, hi]`` with its neighbours.

    The last level at or before ``lo`` to the first at or after ``hi`` (clamped to the
    axis), so that linear interpolation anywhere in ``[lo, hi]`` has both its levels.
    """
    i0 = max(int(np.searchsorted(axis, lo, side="right")) - 1, 0)
    i1 = min(int(np.searchsorted(axis, hi, side="left")), len(axis) - 1)
    return slice(i0, max(i1, i0) + 1)


def held(ds, issued, horizon, step):
    """Persistence: the level ``issued`` of ``ds`` repeated every ``step`` over ``horizon``.

    Time levels ``issued, issued + step, ..., issued + horizon``; ``ds`` must hold the
    level ``issued`` exactly. Shared by the persistence forecasts of an in-memory truth
    (`sources.PersistenceSource`) and of a file archive (`currents.FileCurrentSource`
    without forecast runs).
    """
    issued = np.datetime64(issued, "ns")
    snap = ds.sel({TIME: [issued]})
    n = int(np.timedelta64(horizon, "ns") // np.timedelta64(step, "ns")) + 1
    times = issued + np.arange(n) * np.timedelta64(step, "ns")
    return snap.isel({TIME: np.zeros(n, dtype=int)}).assign_coords({TIME: times})


def to_seconds(t, t_ref) -> np.ndarray:
    """Seconds from ``t_ref`` to datetime64 ``t`` (float64)."""
    dt = np.asarray(t).astype("datetime64[ns]") - np.datetime64(t_ref, "ns")
    return dt.astype(np.int64) / 1e9


def from_seconds(s, t_ref) -> np.ndarray:
    """Inverse of `to_seconds`: datetime64[ns] at ``t_ref + s`` seconds."""
    return np.datetime64(t_ref, "ns") + np.round(np.asarray(s) * 1e9).astype("timedelta64[ns]")


def field_arrays(ds: xr.Dataset, t_ref=None) -> FieldArrays:
    """Load a canonical currents Dataset into `FieldArrays` (``t_ref`` default: first time)."""
    t = ds[TIME].values
    t_ref = np.datetime64(t[0] if t_ref is None else t_ref, "ns")
    return FieldArrays(
        u=np.asarray(ds["u"].values, dtype=np.float32),
        v=np.asarray(ds["v"].values, dtype=np.float32),
        t_s=to_seconds(t, t_ref),
        lat=np.asarray(ds[LAT].values, dtype=np.float64),
        lon=np.asarray(ds[LON].values, dtype=np.float64),
        t_ref=t_ref,
    )
