"""Real current files -> the canonical currents Dataset, and a file-backed current source.

`open_currents` reads one or many NetCDF files in one of three layouts and returns the
canonical Dataset of `strandrisk.fields.schema` (``u``, ``v`` float32 m/s on
``("time", "lat", "lon")``, ascending regular axes, lon in [-180, 180), NaN land
filled with 0 and kept as a ``land`` mask):

=========== ============================== ===================================== =========
layout      velocity variables             dims                                  lon
=========== ============================== ===================================== =========
hycom       ``water_u``, ``water_v``       ``time, depth, lat, lon``             0..360
copernicus  ``utotal``/``vtotal`` (tides)  ``time, depth, latitude, longitude``  -180..180
            else ``uo``/``vo``
cf          by ``standard_name`` (eastward/northward_sea_water_velocity, or the
            surface geostrophic ones)
=========== ============================== ===================================== =========

Files are opened lazily: only coordinates and attributes are read on opening, the
velocities are dask arrays (one chunk per ``chunk_time`` steps of the surface level),
so a year of files costs nothing until a window of it is used. The one eager read is
the first time step of the first file, to refuse an all-NaN field early.

`geostrophic_currents` (from `strandrisk.fields.geostrophy`) derives the same Dataset from a
sea-surface height file (DUACS ``adt``), which `open_currents` refuses.

`FileCurrentSource` offers the two calls of the synthetic ocean over a hindcast archive
and a directory of one-file-per-run forecasts (HYCOM FMRC style).

Every bad input raises a one-line `ValueError` that names the file and the variable;
nothing is cached or written.
"""

from __future__ import annotations

import glob
import os
import re
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from .file_lock import NETCDF_LOCK, open_netcdf
from .geostrophy import SSH_NAMES, geostrophic_currents
from .grid import as_region, wrap_lon
from .schema import DIMS, LAT, LON, TIME, VELOCITY_UNITS, bracket, check_currents, held

#: Velocity variable pairs by layout, in order of preference.
LAYOUT_VARIABLES = (
    ("hycom", ("water_u", "water_v")),
    ("copernicus", ("utotal", "vtotal")),
    ("copernicus", ("uo", "vo")),
)
#: CF standard names accepted for the cf layout, in order of preference.
CF_STANDARD_NAMES = (
    ("eastward_sea_water_velocity", "northward_sea_water_velocity"),
    ("surface_eastward_sea_water_velocity", "surface_northward_sea_water_velocity"),
    ("surface_geostrophic_eastward_sea_water_velocity",
     "surface_geostrophic_northward_sea_water_velocity"),
)
_LAT_NAMES = ("lat", "latitude", "nav_lat", "y")
_LON_NAMES = ("lon", "longitude", "nav_lon", "x")
_DEPTH_NAMES = ("depth", "deptht", "depthu", "depthv", "lev", "z", "level")
#: Variables that may carry a forecast run's issue time (CF, THREDDS FMRC, HYCOM).
_ISSUE_VARIABLES = ("forecast_reference_time", "time_run", "reftime", "time_origin",
                    "run_time", "time_run_start")
_ISSUE_ATTRIBUTES = ("forecast_reference_time", "time_origin", "run_time",
                     "forecast_issue_time", "time_coverage_start")

DEFAULT_HORIZON = np.timedelta64(5, "D")  # HYCOM's 5-day forecasts (the paper)
DEFAULT_CHUNK_TIME = None  # adaptive: up to 24 steps, at most ~64 MB per chunk
_CHUNK_BYTES = 64e6


# ------------------------------------------------------------------------ utilities
def unit_scale(units, source: str, variable: str) -> float:
    """Factor that turns a velocity in ``units`` into m/s, or raise.

    m/s and its spellings (``m s-1``, ``m.s-1``, ``meter second-1``, ``meters/second``,
    ...) give 1, cm/s 0.01; anything else (or no ``units``) is refused.
    """
    if units is None:
        raise ValueError(f"{source}: variable '{variable}' has no units attribute "
                         "(need m/s or cm/s)")
    s = str(units).strip().lower()
    s = re.sub(r"centi(met(er|re)s?)", "cm", s)
    s = re.sub(r"met(er|re)s?", "m", s)
    s = re.sub(r"\bsec(ond)?s?\b", "s", s)
    s = s.replace(" per ", "/").replace("**", "").replace("^", "")
    s = re.sub(r"[.*]", " ", s)
    s = re.sub(r"\s+", " ", s).strip()
    compact = s.replace(" ", "")
    if compact in ("m/s", "ms-1"):
        return 1.0
    if compact in ("cm/s", "cms-1"):
        return 0.01
    raise ValueError(f"{source}: variable '{variable}' has unknown units {units!r} "
                     "(accepted: m/s, cm/s and their spellings)")


def _as_time(t, what: str) -> np.datetime64:
    try:
        ts = pd.Timestamp(t)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{what}: cannot read {t!r} as a time") from err
    if ts.tzinfo is not None:
        ts = ts.tz_convert("UTC").tz_localize(None)
    return np.datetime64(ts.to_datetime64(), "ns")


def _expand(paths) -> list[str]:
    """Files named by ``paths``: a path, a glob, a directory (its ``*.nc``) or a list."""
    items = [paths] if isinstance(paths, (str, os.PathLike)) else list(paths)
    if not items:
        raise ValueError("open_currents: no files given")
    out: list[str] = []
    for item in items:
        s = os.fspath(item)
        if os.path.isdir(s):
            found = sorted(glob.glob(os.path.join(s, "*.nc")))
            if not found:
                raise ValueError(f"{s}: directory holds no *.nc files")
            out += found
        elif any(c in s for c in "*?["):
            found = sorted(glob.glob(s))
            if not found:
                raise ValueError(f"{s}: no file matches this pattern")
            out += found
        elif os.path.isfile(s):
            out.append(s)
        else:
            raise ValueError(f"{s}: no such file")
    return out


def _describe(files) -> str:
    files = list(files)
    if len(files) == 1:
        return files[0]
    return f"{files[0]} .. {Path(files[-1]).name} ({len(files)} files)"


def _find_dim(da: xr.DataArray, ds: xr.Dataset, names, standard_names, units=()) -> str | None:
    for d in da.dims:
        if d.lower() in names:
            return d
    for d in da.dims:
        if d in ds.variables:
            a = ds[d].attrs
            if a.get("standard_name") in standard_names or a.get("units") in units:
                return d
    return None


def _regular(values: np.ndarray, source: str, name: str,
             dtype=None) -> tuple[np.ndarray, float]:
    """Check a strictly ascending regular axis; return it rebuilt exactly in float64.

    Coordinates stored as float32 (Copernicus) carry ~1e-5 deg of rounding, so the
    spacing is checked to that precision and the axis rebuilt as ``a0 + i * step``,
    snapped to a multiple of half a step when within rounding of one (HYCOM and
    Copernicus cell centres are), so that `grid.axis_step` accepts it downstream.
    ``dtype`` is the precision the values were stored in (default: theirs).
    """
    a = np.asarray(values, dtype=np.float64)
    if a.size < 2:
        raise ValueError(f"{source}: coordinate '{name}' needs at least 2 values, has {a.size}")
    d = np.diff(a)
    if not (np.all(d > 0) or np.all(d < 0)):
        raise ValueError(f"{source}: coordinate '{name}' is not monotonic")
    if d[0] < 0:
        raise ValueError(f"{source}: coordinate '{name}' is descending")  # flipped by caller
    step = (a[-1] - a[0]) / (a.size - 1)
    top = np.max(np.abs(a))
    stored = np.dtype(dtype or np.asarray(values).dtype)
    ulp = float(np.spacing(np.float32(top)) if stored == np.float32 else np.spacing(top))
    tol = max(1e-4 * step, 4.0 * ulp)
    if np.max(np.abs(d - step)) > tol:
        raise ValueError(f"{source}: coordinate '{name}' is irregular "
                         f"(spacing {d.min():.6g}..{d.max():.6g})")
    step_tol = max(2.0 * ulp / (a.size - 1), 1e-12 * abs(step) + 1e-12)
    for den in (1, 2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 24, 25, 30, 40, 48, 50, 100, 120):
        if abs(step * den - round(step * den)) <= step_tol * den and round(step * den) > 0:
            step = round(step * den) / den
            break
    half = 0.5 * step
    a0 = a[0]
    if abs(a0 / half - round(a0 / half)) * half < max(tol, 1e-7):
        a0 = round(a0 / half) * half
    return a0 + np.arange(a.size) * step, step


# --------------------------------------------------------------------- one file
def _velocity_names(ds: xr.Dataset, source: str) -> tuple[str, str, str]:
    for layout, (un, vn) in LAYOUT_VARIABLES:
        if un in ds.data_vars and vn in ds.data_vars:
            return layout, un, vn
    by_std = {ds[k].attrs.get("standard_name"): k for k in ds.data_vars}
    for us, vs in CF_STANDARD_NAMES:
        if us in by_std and vs in by_std:
            return "cf", by_std[us], by_std[vs]
    found = ", ".join(map(str, ds.data_vars)) or "none"
    ssh = [n for n in SSH_NAMES if n in ds.data_vars]
    hint = (f"; it holds sea-surface height '{ssh[0]}': derive the currents with "
            "strandrisk.fields.currents.geostrophic_currents(path)") if ssh else ""
    raise ValueError(f"{source}: no velocity variables (looked for water_u/water_v, "
                     f"utotal/vtotal, uo/vo or CF standard_name eastward/"
                     f"northward_sea_water_velocity; found: {found}){hint}")


def _open_file(path: str, region=None) -> xr.Dataset:
    """One file -> canonical layout, lazily indexed (not read), NaN kept, not yet scaled.

    Opened and inspected under `file_lock.NETCDF_LOCK`, the lock of its lazy reads.
    """
    with NETCDF_LOCK:
        return _open_file_locked(path, region)


def _open_file_locked(path: str, region) -> xr.Dataset:
    try:
        raw = open_netcdf(path, decode_timedelta=False)
    except (OSError, ValueError) as err:
        raise ValueError(f"{path}: cannot open as NetCDF ({err})") from err
    layout, un, vn = _velocity_names(raw, path)
    u, v = raw[un], raw[vn]
    if u.dims != v.dims:
        raise ValueError(f"{path}: variables '{un}' {u.dims} and '{vn}' {v.dims} differ in dims")
    scale_u = unit_scale(u.attrs.get("units"), path, un)
    scale_v = unit_scale(v.attrs.get("units"), path, vn)

    tdim = "time" if "time" in u.dims else _find_dim(u, raw, ("time", "t"), ("time",))
    ydim = _find_dim(u, raw, _LAT_NAMES, ("latitude",), ("degrees_north", "degree_north"))
    xdim = _find_dim(u, raw, _LON_NAMES, ("longitude",), ("degrees_east", "degree_east"))
    zdim = _find_dim(u, raw, _DEPTH_NAMES, ("depth",))
    # A snapshot (e.g. a DUACS daily map) holds time as a scalar coordinate.
    snapshot = (tdim is None and "time" in raw.variables and raw["time"].ndim == 0
                and np.issubdtype(raw["time"].dtype, np.datetime64))
    if snapshot:
        tdim = TIME
    for what, dim in (("time", tdim), ("latitude", ydim), ("longitude", xdim)):
        if dim is None:
            raise ValueError(f"{path}: variable '{un}' has no {what} dimension (dims {u.dims})")
    extra = set(u.dims) - {tdim, ydim, xdim, zdim}
    if extra:
        raise ValueError(f"{path}: variable '{un}' has unexpected dims {sorted(extra)}")

    sel: dict = {}
    attrs = {"layout": layout, "velocity_variables": f"{un},{vn}",
             "source_units": str(u.attrs.get("units"))}
    if zdim is not None:
        depth = np.asarray(raw[zdim].values, dtype=np.float64) if zdim in raw.variables \
            else np.arange(raw.sizes[zdim], dtype=np.float64)
        k = int(np.argmin(np.abs(depth)))  # surface = the shallowest level
        sel[zdim] = k
        attrs["depth_m"] = float(depth[k])

    # Time: datetime64, strictly increasing within the file.
    t = np.atleast_1d(raw[tdim].values)
    if not np.issubdtype(t.dtype, np.datetime64):
        try:
            t = raw.indexes[tdim].to_datetimeindex(time_unit="ns").values
        except (AttributeError, KeyError, TypeError, ValueError) as err:
            raise ValueError(f"{path}: coordinate '{tdim}' is not a decodable time") from err
    t = t.astype("datetime64[ns]")
    if t.size > 1 and not np.all(np.diff(t) > np.timedelta64(0, "ns")):
        raise ValueError(f"{path}: coordinate '{tdim}' has duplicate or unsorted values")

    # Latitude ascending (flip a descending axis), regular.
    lat_raw = np.asarray(raw[ydim].values)
    if lat_raw.size > 1 and np.all(np.diff(lat_raw.astype(np.float64)) < 0):
        sel[ydim] = slice(None, None, -1)
        lat_raw = lat_raw[::-1]
    lat, _ = _regular(lat_raw, path, ydim)

    # Longitude wrapped to [-180, 180) and sorted; a global 0..360 grid becomes a
    # rotation of itself, a regional one crossing the date line is refused (the
    # canonical grid cannot hold it) unless ``region`` keeps one side.
    lon_raw = np.asarray(raw[xdim].values)
    # The native axis must be regular modulo 360 (a -180..180 file may jump at 180).
    dl = wrap_lon(np.diff(lon_raw.astype(np.float64)))
    _regular(lon_raw[0] + np.concatenate([[0.0], np.cumsum(dl)]), path, xdim, lon_raw.dtype)
    wrapped = wrap_lon(lon_raw.astype(np.float64))
    order = np.argsort(wrapped, kind="stable")
    keep = np.concatenate([[True], np.diff(wrapped[order]) > 1e-9])  # 0 and 360 coincide
    order = order[keep]
    lon_sorted = wrapped[order]
    if region is not None:
        r = as_region(region)
        ilat = _bracket(lat, r.lat_min, r.lat_max, path, ydim, "lat")
        ilon = _bracket(lon_sorted, r.lon_min, r.lon_max, path, xdim, "lon")
        lat = lat[ilat]
        if isinstance(sel.get(ydim), slice):
            n = lat_raw.size
            sel[ydim] = np.arange(n)[::-1][ilat]
        else:
            sel[ydim] = ilat
        order, lon_sorted = order[ilon], lon_sorted[ilon]
    try:
        lon, _ = _regular(lon_sorted, path, xdim, lon_raw.dtype)
    except ValueError as err:
        raise ValueError(f"{path}: coordinate '{xdim}' spans {lon_raw.min():g}..{lon_raw.max():g}"
                         " across the date line; the canonical lon is [-180, 180): pass a "
                         "region on one side of it") from err
    if not np.array_equal(order, np.arange(lon_raw.size)):
        sel[xdim] = order

    ds = xr.Dataset({"u": raw[un].variable, "v": raw[vn].variable})
    ds = ds.isel(sel)  # lazy: composed into one outer-indexed read per chunk
    if snapshot:
        ds = ds.expand_dims(TIME)
    ds = ds.rename({tdim: TIME, ydim: LAT, xdim: LON}).transpose(*DIMS)
    ds = ds.assign_coords({TIME: t, LAT: lat, LON: lon})
    for key in ("title", "institution", "source", "product_id", "license", "licence"):
        if key in raw.attrs:
            attrs[f"source_{key}"] = str(raw.attrs[key])
    ds.attrs = {**attrs, "source_files": path}
    ds.encoding["scales"] = (scale_u, scale_v)
    return ds


def _to_dask(ds: xr.Dataset, chunk_time: int | None) -> xr.Dataset:
    """Chunk a lazily indexed file Dataset and scale it to float32 m/s (still lazy)."""
    scales = ds.encoding["scales"]
    if chunk_time is None:
        chunk_time = int(np.clip(_CHUNK_BYTES // (4 * ds.sizes[LAT] * ds.sizes[LON]), 1, 24))
    out = ds.chunk({TIME: chunk_time, LAT: -1, LON: -1})
    # Only where needed: a bare dask getter lets later slices be fused into the read.
    for name, scale in zip(("u", "v"), scales, strict=True):
        if scale != 1.0:
            out[name] = out[name] * np.float32(scale)
        if out[name].dtype != np.float32:
            out[name] = out[name].astype(np.float32)
    return out


def _bracket(axis, lo, hi, source, name, canonical):
    """Slice of ``axis`` covering [lo, hi], with the bracketing cell beyond each end."""
    eps = 1e-9
    if lo < axis[0] - eps or hi > axis[-1] + eps:
        raise ValueError(f"{source}: coordinate '{name}': asked {canonical} {lo:g}..{hi:g}, "
                         f"the data cover {axis[0]:g}..{axis[-1]:g}")
    return bracket(axis, lo + eps, hi - eps)


def _fill_land(ds: xr.Dataset, source: str) -> xr.Dataset:
    """Fill NaN with 0 and add ``land`` (NaN at every time), lazily; canonical attrs."""
    nan = ds["u"].isnull() | ds["v"].isnull()
    land = nan.all(TIME)
    out = xr.Dataset(
        {
            "u": ds["u"].fillna(0.0).astype(np.float32),
            "v": ds["v"].fillna(0.0).astype(np.float32),
            "land": land,
        },
        attrs=dict(ds.attrs),
    )
    out["u"].attrs = {"units": VELOCITY_UNITS, "standard_name": "eastward_sea_water_velocity"}
    out["v"].attrs = {"units": VELOCITY_UNITS, "standard_name": "northward_sea_water_velocity"}
    out["land"].attrs = {"long_name": "cells that were NaN in the source, filled with 0"}
    out[LAT].attrs.update(units="degrees_north", standard_name="latitude")
    out[LON].attrs.update(units="degrees_east", standard_name="longitude")
    check_currents(out, source, check_nan=False)
    return out


def _check_not_all_nan(ds: xr.Dataset, files, file_of_time, names: str) -> None:
    """Refuse a window that is NaN everywhere, or NaN everywhere at some time step.

    ``file_of_time`` maps each time step of ``ds`` to an entry of ``files``.
    """
    un = names.split(",")[0]
    all_nan = np.asarray(ds["u"].isnull().all((LAT, LON)).values)
    if all_nan.all():
        which = _describe([files[i] for i in np.unique(file_of_time)])
        raise ValueError(f"{which}: variable '{un}' is NaN everywhere (all-NaN field)")
    if all_nan.any():
        k = int(np.argmax(all_nan))
        raise ValueError(f"{files[int(file_of_time[k])]}: variable '{un}' is NaN everywhere "
                         f"at {ds[TIME].values[k]} (all-NaN field)")


# ------------------------------------------------------------------- many files
def _open_parts(files: list[str], region=None) -> list[xr.Dataset]:
    """Open files lazily (nothing read), sorted by first time, checked to fit together."""
    parts = [_open_file(f, region) for f in files]
    parts.sort(key=lambda d: d[TIME].values[0])
    first = parts[0]
    # Refuse an all-NaN field early, reading one surface slice of the first file only.
    _check_not_all_nan(first.isel({TIME: slice(0, 1)}), [first.attrs["source_files"]], [0],
                       first.attrs["velocity_variables"])
    for prev, cur in zip(parts, parts[1:], strict=False):
        if cur.attrs["velocity_variables"] != first.attrs["velocity_variables"]:
            raise ValueError(f"{cur.attrs['source_files']}: variables "
                             f"'{cur.attrs['velocity_variables']}' differ from "
                             f"'{first.attrs['velocity_variables']}' in "
                             f"{first.attrs['source_files']}")
        if cur[TIME].values[0] <= prev[TIME].values[-1]:
            raise ValueError(f"{cur.attrs['source_files']}: coordinate 'time' overlaps "
                             f"{prev.attrs['source_files']} (duplicate or unsorted times "
                             f"{cur[TIME].values[0]} <= {prev[TIME].values[-1]})")
        for name in (LAT, LON):
            a, b = cur[name].values, first[name].values
            if a.shape != b.shape or not np.allclose(a, b, atol=1e-6):
                raise ValueError(f"{cur.attrs['source_files']}: coordinate '{name}' differs "
                                 f"from {first.attrs['source_files']}")
    return [p.assign_coords({LAT: first[LAT].values, LON: first[LON].values}) for p in parts]


def _combine(parts: list[xr.Dataset], chunk_time: int | None) -> xr.Dataset:
    """Join lazily indexed parts along time as dask arrays; provenance in attrs."""
    chunked = [_to_dask(p, chunk_time) for p in parts]
    if len(chunked) == 1:
        ds = chunked[0]
    else:
        ds = xr.concat(chunked, dim=TIME, data_vars="all", coords="minimal",
                       compat="override", join="override", combine_attrs="override")
    names = [p.attrs["source_files"] for p in parts]
    ds.attrs = {**parts[0].attrs, "source_files": "\n".join(names),
                "n_source_files": len(names)}
    # Which file each time step comes from, for error messages naming the file.
    ds.encoding["file_of_time"] = np.repeat(np.arange(len(parts)),
                                            [p.sizes[TIME] for p in parts])
    ds.encoding["files"] = names
    return ds


def _window(parts: list[xr.Dataset], i0: int, i1: int, sel_space: dict) -> list[xr.Dataset]:
    """Steps ``i0..i1`` (inclusive, over all parts) and cells ``sel_space``, still lazy.

    Cutting the lazily indexed files (not the dask arrays) makes each read exactly the
    window: dask does not push a slice into the files' reads.
    """
    out, k = [], 0
    for p in parts:
        n = p.sizes[TIME]
        lo, hi = max(i0 - k, 0), min(i1 - k, n - 1)
        if lo <= hi:
            out.append(p.isel({TIME: slice(lo, hi + 1), **sel_space}))
        k += n
    return out


def open_currents(paths, *, region=None,
                  chunk_time: int | None = DEFAULT_CHUNK_TIME) -> xr.Dataset:
    """Open HYCOM, Copernicus or CF NetCDF file(s) as the canonical currents Dataset.

    Parameters
    ----------
    paths : str, Path, or sequence of them
        Files, glob patterns or directories (all their ``*.nc``). Several files are
        joined along time in the order of their first time; they must share one grid
        and must not overlap in time.
    region : (lon_min, lon_max, lat_min, lat_max), optional
        Keep only the cells covering this box (plus one bracketing cell each side).
        Needed for a regional 0..360 grid that crosses the date line.
    chunk_time : int, optional
        Time steps per dask chunk (default: up to 24, keeping chunks under ~64 MB).

    Returns
    -------
    xr.Dataset
        Canonical currents (surface level, lon in [-180, 180) ascending, lat
        ascending, float32 m/s, NaN land filled with 0) with ``land`` (bool, cells NaN
        at every time), dask-backed, with ``layout``, ``source_files``,
        ``velocity_variables``, ``source_units`` and ``depth_m`` in ``attrs``.

    Raises
    ------
    ValueError
        One line naming the file and the variable: no velocity variables, unknown
        units, a non-monotonic or irregular lat/lon, duplicate or unsorted times,
        an all-NaN first time step, a region outside the data.
    """
    files = _expand(paths)
    raw = _combine(_open_parts(files, region), chunk_time)
    return _fill_land(raw, _describe(files))


# ------------------------------------------------------------------ issue times
def issue_time(path: str) -> np.datetime64:
    """The issue (run) time of a forecast file, read from its metadata.

    In order: a variable named or standard-named ``forecast_reference_time`` (CF,
    THREDDS FMRC ``time_run`` / ``reftime``), then a global attribute
    (``forecast_reference_time``, ``time_origin``, ...), then the first valid time.
    A candidate more than a horizon before the first valid time (such as HYCOM's
    ``time_origin`` epoch on the time axis) or after the last is ignored.
    """
    try:
        ds = open_netcdf(path, decode_timedelta=False)
    except (OSError, ValueError) as err:
        raise ValueError(f"{path}: cannot open as NetCDF ({err})") from err
    with NETCDF_LOCK, ds:
        layout, un, _ = _velocity_names(ds, path)
        tdim = "time" if "time" in ds[un].dims else None
        if tdim is None or ds.sizes[tdim] == 0:
            raise ValueError(f"{path}: variable '{un}' has no time dimension")
        t = ds[tdim].values.astype("datetime64[ns]")
        lo, hi = t[0] - DEFAULT_HORIZON, t[-1]
        candidates = []
        std = [k for k in ds.variables if ds[k].attrs.get("standard_name")
               == "forecast_reference_time"]
        for name in std + [n for n in _ISSUE_VARIABLES if n in ds.variables]:
            vals = np.atleast_1d(ds[name].values)
            if np.issubdtype(vals.dtype, np.datetime64) and vals.size:
                candidates.append((name, np.datetime64(vals.min(), "ns")))
        for name in _ISSUE_ATTRIBUTES:
            if name in ds.attrs:
                try:
                    candidates.append((name, _as_time(ds.attrs[name], path)))
                except ValueError:
                    continue
        for _, c in candidates:
            if lo <= c <= hi:
                return c
        return t[0]


# ------------------------------------------------------------------------ source
class FileCurrentSource:
    """Truth from a hindcast archive and forecasts from one-file-per-run files.

    The two calls of `strandrisk.ocean.synthetic.SyntheticOcean`, over real files:
    ``hindcast(start, end, region)`` and ``forecast(issued, region)``.

    Parameters
    ----------
    hindcast_paths : str, Path or sequence
        Hindcast (truth) files, globs or a directory (see `open_currents`), e.g. a
        year of Copernicus hourly files.
    forecast_dir : str or Path, optional
        Directory of forecast runs (HYCOM FMRC style, one file per run; issue time
        read from each file's metadata, see `issue_time`). ``None``: forecasts are
        cut from the hindcast (a perfect forecast), issued daily at 00 UTC.
    horizon : np.timedelta64
        Forecast length (5 days, as HYCOM's).
    forecast_glob : str
        Which files of ``forecast_dir`` are runs.
    chunk_time : int, optional
        Time steps per dask chunk (see `open_currents`).
    persistence : bool
        Without ``forecast_dir``: forecasts are the hindcast at the issue time held
        over the horizon (persistence, what a user without a forecast archive can
        plan on) instead of the hindcast itself (a perfect forecast).
    """

    def __init__(self, hindcast_paths, forecast_dir=None, *, horizon=DEFAULT_HORIZON,
                 forecast_glob: str = "*.nc", chunk_time: int | None = DEFAULT_CHUNK_TIME,
                 persistence: bool = False):
        self.persistence = bool(persistence) and forecast_dir is None
        self.hindcast_files = _expand(hindcast_paths)
        self.forecast_dir = None if forecast_dir is None else Path(forecast_dir)
        if self.forecast_dir is not None and not self.forecast_dir.is_dir():
            raise ValueError(f"{self.forecast_dir}: forecast directory does not exist")
        self.horizon = np.timedelta64(horizon).astype("timedelta64[ns]")
        self.forecast_glob = forecast_glob
        self.chunk_time = None if chunk_time is None else int(chunk_time)
        self._archive = None
        self._runs = None

    # --- the archive ---------------------------------------------------------------
    @property
    def _parts(self) -> list[xr.Dataset]:
        if self._archive is None:
            self._archive = _open_parts(self.hindcast_files)
        return self._archive

    @property
    def archive(self) -> xr.Dataset:
        """The whole hindcast archive as one lazy (dask) Dataset, with NaN."""
        return _combine(self._parts, self.chunk_time)

    @property
    def times(self) -> np.ndarray:
        """All times of the hindcast archive (datetime64[ns])."""
        return np.concatenate([p[TIME].values for p in self._parts])

    @property
    def start(self) -> np.datetime64:
        """First time of the hindcast archive."""
        return np.datetime64(self._parts[0][TIME].values[0], "ns")

    @property
    def end(self) -> np.datetime64:
        """Last time of the hindcast archive."""
        return np.datetime64(self._parts[-1][TIME].values[-1], "ns")

    def land_mask(self, region=None) -> xr.DataArray:
        """Cells without a velocity (NaN) at the archive's first time: its land.

        An ocean model's land is fixed, so one time step is read, not the archive;
        `strandrisk.repro.scenario.Scenario.obstacles` makes these cells obstacles.
        """
        t0 = self.start
        sub = self._cut(self._parts, t0, t0, region, "hindcast", _describe(self.hindcast_files))
        return sub["land"].compute()

    @property
    def region(self):
        """The archive's box ``(lon_min, lon_max, lat_min, lat_max)`` (cell centres)."""
        a = self._parts[0]
        return (float(a[LON].values[0]), float(a[LON].values[-1]),
                float(a[LAT].values[0]), float(a[LAT].values[-1]))

    def _cut(self, parts, start, end, region, what: str, source: str) -> xr.Dataset:
        t = np.concatenate([p[TIME].values for p in parts])
        if start > end:
            raise ValueError(f"{source}: coordinate 'time': {what} asked {start}..{end}, "
                             "end before start")
        if start < t[0] or end > t[-1]:
            raise ValueError(f"{source}: coordinate 'time': {what} asked {start}..{end}, "
                             f"the data cover {t[0]}..{t[-1]}")
        # Keep the bracketing time levels so interpolation over [start, end] works.
        steps = bracket(t, start, end)
        i0, i1 = steps.start, steps.stop - 1
        space = {}
        if region is not None:
            r = as_region(region)
            lat, lon = parts[0][LAT].values, parts[0][LON].values
            space[LAT] = _bracket(lat, r.lat_min, r.lat_max, source, LAT, "lat")
            space[LON] = _bracket(lon, r.lon_min, r.lon_max, source, LON, "lon")
        sub = _combine(_window(parts, i0, i1, space), self.chunk_time)
        _check_not_all_nan(sub, sub.encoding["files"], sub.encoding["file_of_time"],
                           sub.attrs["velocity_variables"])
        out = _fill_land(sub, source)
        out.attrs.update(kind=what, requested_start=str(start), requested_end=str(end))
        return out

    def hindcast(self, start, end, region=None) -> xr.Dataset:
        """The truth over [start, end] and ``region``, bracketing times and cells included.

        Lazy (dask): only the window's cells and steps are read, once here to check
        for all-NaN steps and again when used.
        """
        start, end = _as_time(start, "hindcast start"), _as_time(end, "hindcast end")
        return self._cut(self._parts, start, end, region, "hindcast",
                         _describe(self.hindcast_files))

    # --- forecasts -----------------------------------------------------------------
    def _run_table(self) -> tuple[np.ndarray, list[str]]:
        if self._runs is None:
            if self.forecast_dir is None:
                t0 = self.start.astype("datetime64[D]")
                if t0 < self.start:
                    t0 = t0 + np.timedelta64(1, "D")
                issues = np.arange(t0, self.end.astype("datetime64[D]") + np.timedelta64(1, "D"),
                                   np.timedelta64(1, "D")).astype("datetime64[ns]")
                issues = issues[issues <= self.end]
                self._runs = (issues, [None] * issues.size)
            else:
                files = sorted(glob.glob(str(self.forecast_dir / self.forecast_glob)))
                if not files:
                    raise ValueError(f"{self.forecast_dir}: no forecast files "
                                     f"matching {self.forecast_glob!r}")
                times = np.array([issue_time(f) for f in files], dtype="datetime64[ns]")
                order = np.argsort(times, kind="stable")
                times, files = times[order], [files[i] for i in order]
                dup = np.nonzero(np.diff(times) == np.timedelta64(0, "ns"))[0]
                if dup.size:
                    i = int(dup[0])
                    raise ValueError(f"{files[i + 1]}: issue time {times[i]} duplicates "
                                     f"{files[i]}")
                self._runs = (times, files)
        return self._runs

    def forecast_issue_times(self) -> np.ndarray:
        """Issue times of the forecast runs that exist, ascending (datetime64[ns])."""
        return self._run_table()[0].copy()

    @property
    def issue_times(self) -> np.ndarray:
        """Alias of `forecast_issue_times` (the synthetic ocean's spelling)."""
        return self.forecast_issue_times()

    def latest_issue(self, t) -> np.datetime64:
        """The issue time of the most recent run at or before ``t``."""
        t = _as_time(t, "forecast issued")
        times, _ = self._run_table()
        k = int(np.searchsorted(times, t, side="right")) - 1
        if k < 0:
            where = self.forecast_dir or _describe(self.hindcast_files)
            raise ValueError(f"{where}: no forecast issued at or before {t}; runs exist "
                             f"from {times[0]} to {times[-1]}")
        return times[k]

    def forecast(self, issued, region=None) -> xr.Dataset:
        """The most recent forecast run issued at or before ``issued``, over its horizon.

        Times run from the run's issue time to issue + horizon; ``attrs`` record the
        run (``forecast_issued``), the file and the time asked.
        """
        asked = _as_time(issued, "forecast issued")
        t_run = self.latest_issue(asked)
        times, files = self._run_table()
        path = files[int(np.searchsorted(times, t_run))]
        if path is None and self.persistence:  # the analysis at t_run, held
            snap = self._cut(self._parts, t_run, t_run, region, "forecast",
                             _describe(self.hindcast_files))
            out = held(snap, t_run, self.horizon, np.timedelta64(1, "h"))
            out.attrs["forecast_kind"] = "persistence of the hindcast"
        elif path is None:  # perfect forecast cut from the hindcast
            end = min(t_run + self.horizon, self.end)
            out = self._cut(self._parts, t_run, end, region, "forecast",
                            _describe(self.hindcast_files))
            out.attrs["forecast_kind"] = "hindcast as a perfect forecast"
        else:
            run = _open_parts([path])
            t = run[0][TIME].values
            end = min(t_run + self.horizon, t[-1])
            start = max(t_run, t[0])
            out = self._cut(run, start, end, region, "forecast", path)
            out.attrs["forecast_kind"] = "forecast run file"
        out.attrs.update(forecast_issued=str(np.datetime64(t_run, "s")),
                         requested_issued=str(np.datetime64(asked, "s")))
        return out


__all__ = ["FileCurrentSource", "geostrophic_currents", "issue_time", "open_currents",
           "unit_scale"]
