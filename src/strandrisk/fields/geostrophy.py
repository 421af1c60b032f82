"""Surface geostrophic currents from sea-surface height, on the sphere.

Geostrophic balance at the surface (e.g. Gill 1982, eq. 7.6.4; the DUACS ``ugos`` /
``vgos`` definition):

    u = -(g / f) d(eta)/dy,    v = (g / f) d(eta)/dx,    f = 2 Omega sin(lat),

with dy = R d(lat) and dx = R cos(lat) d(lon) in radians. Derivatives are centred
differences on the native grid. A cell gets a velocity only where its whole stencil
(the cell and its four neighbours) holds a height: nothing is extrapolated into or
next to land, and those cells are reported as ``land`` (cells without a velocity),
as CMEMS leaves its own coastal cells without ``ugos``. Within
`EQUATORIAL_BAND_DEG` of the equator f -> 0 and the balance is not used (no value).
A grid that closes around the globe is differenced periodically in longitude.

`geostrophic_currents` returns the canonical currents Dataset (`strandrisk.fields.schema`)
with what was derived recorded in ``attrs``.
"""

from __future__ import annotations

import os

import numpy as np
import xarray as xr

from .file_lock import load_netcdf
from .grid import EARTH_RADIUS_M, wrap_lon
from .schema import DIMS, LAT, LON, TIME, VELOCITY_UNITS, check_currents

#: Standard gravity (m s-2); DUACS uses 9.81, the 0.03 % difference is immaterial.
GRAVITY_MPS2 = 9.80665
#: Earth's rotation rate (rad s-1), sidereal day.
OMEGA_RAD_S = 7.2921159e-5
#: No geostrophic velocity this close to the equator (f -> 0; DUACS blends a
#: beta-plane solution there, Lagerloef et al. 1999, which this module does not).
EQUATORIAL_BAND_DEG = 5.0
#: Sea-surface height variables accepted, in order of preference.
SSH_NAMES = ("adt", "zos", "ssh")
_LAT_NAMES = ("lat", "latitude", "nav_lat", "y")
_LON_NAMES = ("lon", "longitude", "nav_lon", "x")
_HEIGHT_UNITS = {"m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0,
                 "cm": 0.01, "centimeter": 0.01, "centimeters": 0.01}


def _ssh_variable(ds: xr.Dataset, source: str) -> str:
    for name in SSH_NAMES:
        if name in ds.data_vars:
            return name
    found = ", ".join(map(str, ds.data_vars)) or "none"
    raise ValueError(f"{source}: no sea-surface height variable (looked for "
                     f"{', '.join(SSH_NAMES)}; found: {found})")


def _axis(ds: xr.Dataset, da: xr.DataArray, names, source: str, var: str, what: str) -> str:
    for d in da.dims:
        if str(d).lower() in names:
            return d
    raise ValueError(f"{source}: variable '{var}' has no {what} dimension (dims {da.dims}); "
                     "no usable grid")


def _regular_step(a: np.ndarray, source: str, name: str) -> float:
    if a.size < 3:
        raise ValueError(f"{source}: coordinate '{name}' has {a.size} values, need >= 3 "
                         "for a centred difference; no usable grid")
    d = np.diff(a)
    if not np.all(np.isfinite(a)) or not np.all(d > 0):
        raise ValueError(f"{source}: coordinate '{name}' is not strictly monotonic; "
                         "no usable grid")
    step = (a[-1] - a[0]) / (a.size - 1)
    if np.max(np.abs(d - step)) > 1e-3 * step:
        raise ValueError(f"{source}: coordinate '{name}' is irregular (spacing "
                         f"{d.min():.6g}..{d.max():.6g}); no usable grid")
    return float(step)


def _height(ssh, source: str):
    """(eta (t, y, x) float64 m, time, lat ascending, lon native, variable, attrs)."""
    name = _ssh_variable(ssh, source)
    da = ssh[name]
    units = str(da.attrs.get("units", "")).strip().lower()
    if units not in _HEIGHT_UNITS:
        raise ValueError(f"{source}: variable '{name}' has units {da.attrs.get('units')!r}; "
                         "need m or cm")
    ydim = _axis(ssh, da, _LAT_NAMES, source, name, "latitude")
    xdim = _axis(ssh, da, _LON_NAMES, source, name, "longitude")
    if "time" in da.dims:
        tdim = "time"
    elif "time" in ssh.coords and ssh["time"].ndim == 0:  # one daily map
        da = da.expand_dims("time")
        tdim = "time"
    else:
        raise ValueError(f"{source}: variable '{name}' has no time dimension or time "
                         f"coordinate (dims {da.dims})")
    extra = set(da.dims) - {tdim, ydim, xdim}
    if extra:
        raise ValueError(f"{source}: variable '{name}' has unexpected dims {sorted(extra)}")
    da = da.transpose(tdim, ydim, xdim)
    t = np.asarray(da[tdim].values)
    if not np.issubdtype(t.dtype, np.datetime64):
        raise ValueError(f"{source}: coordinate 'time' of '{name}' is not a decoded time")
    t = t.astype("datetime64[ns]")
    if t.size > 1 and not np.all(np.diff(t) > np.timedelta64(0, "ns")):
        raise ValueError(f"{source}: coordinate 'time' has duplicate or unsorted values")
    lat = np.asarray(da[ydim].values, dtype=np.float64)
    eta = np.asarray(da.values, dtype=np.float64) * _HEIGHT_UNITS[units]
    if lat.size > 1 and lat[1] < lat[0]:
        lat, eta = lat[::-1], eta[:, ::-1]
    lon = np.asarray(da[xdim].values, dtype=np.float64)
    _regular_step(lat, source, str(ydim))
    _regular_step(lon, source, str(xdim))
    empty = np.isnan(eta).all(axis=(1, 2))
    if empty.any():
        k = int(np.argmax(empty))
        raise ValueError(f"{source}: variable '{name}' is NaN everywhere at "
                         f"{np.datetime64(t[k], 's')} (all-NaN day)")
    return eta, t, lat, lon, name, dict(ssh.attrs)


def geostrophic_velocity(eta: np.ndarray, lat: np.ndarray, lon: np.ndarray, *,
                         periodic: bool = False, g: float = GRAVITY_MPS2,
                         equatorial_band_deg: float = EQUATORIAL_BAND_DEG):
    """Surface geostrophic (u, v) in m/s from heights ``eta`` (m) on (..., lat, lon).

    Centred differences on the sphere; NaN where the five-point stencil touches a NaN,
    at the grid's edges (unless ``periodic`` in longitude) and within
    ``equatorial_band_deg`` of the equator.
    """
    eta = np.asarray(eta, dtype=np.float64)
    phi = np.deg2rad(np.asarray(lat, dtype=np.float64))
    dphi = np.deg2rad(lat[1] - lat[0])
    dlam = np.deg2rad(lon[1] - lon[0])
    f = 2.0 * OMEGA_RAD_S * np.sin(phi)
    nan_row = np.full(eta.shape[:-2] + (1, eta.shape[-1]), np.nan)
    # d(eta)/dy: centred in latitude, no value on the first and last rows.
    deta_y = np.concatenate([nan_row, eta[..., 2:, :] - eta[..., :-2, :], nan_row], axis=-2)
    deta_y /= 2.0 * EARTH_RADIUS_M * dphi
    if periodic:
        deta_x = np.roll(eta, -1, axis=-1) - np.roll(eta, 1, axis=-1)
    else:
        nan_col = np.full(eta.shape[:-1] + (1,), np.nan)
        deta_x = np.concatenate([nan_col, eta[..., 2:] - eta[..., :-2], nan_col], axis=-1)
    cos = np.cos(phi)[:, None]
    deta_x = deta_x / (2.0 * EARTH_RADIUS_M * cos * dlam)
    with np.errstate(divide="ignore", invalid="ignore"):
        g_over_f = np.where(np.abs(lat) >= equatorial_band_deg, g / f, np.nan)[:, None]
    u = -g_over_f * deta_y
    v = g_over_f * deta_x
    # The centre cell must hold a height too (a NaN-free stencil around a NaN centre is
    # possible in one-cell holes).
    bad = np.isnan(eta) | np.isnan(u) | np.isnan(v)
    return np.where(bad, np.nan, u), np.where(bad, np.nan, v)


def geostrophic_currents(ssh, *, g: float = GRAVITY_MPS2,
                         equatorial_band_deg: float = EQUATORIAL_BAND_DEG) -> xr.Dataset:
    """Canonical surface geostrophic currents from sea-surface height.

    Parameters
    ----------
    ssh : str, Path or xr.Dataset
        A CMEMS/DUACS-style file or Dataset holding sea-surface height (`SSH_NAMES`:
        ``adt``, ``zos`` or ``ssh``, m or cm) on (time, latitude, longitude) or
        (time, lat, lon) (a single map may carry time as a scalar coordinate); lon
        0..360 or -180..180, lat ascending or descending, regular.

    Returns
    -------
    xr.Dataset
        ``u``, ``v`` (float32, m s-1) on ``("time", "lat", "lon")``, lon in [-180, 180)
        ascending, NaN filled with 0; ``land`` (bool): cells without a velocity at
        every time (land, coast-adjacent cells, grid edges, the equatorial band).
        ``attrs`` record the derivation, the SSH variable, the file and the share of
        cells with a velocity.

    Raises
    ------
    ValueError
        One line naming the file and variable: no SSH variable, no usable grid (missing,
        too short, irregular or non-monotonic lat/lon), unknown units, an all-NaN day.
    """
    if isinstance(ssh, (str, os.PathLike)):
        source = os.fspath(ssh)
        try:
            loaded = load_netcdf(source).assign_attrs(path=source)
        except OSError as err:
            raise ValueError(f"{source}: cannot open as NetCDF ({err})") from err
        # (the derivation outside the lock: only the file I/O is serialised)
        return geostrophic_currents(loaded, g=g, equatorial_band_deg=equatorial_band_deg)
    if not isinstance(ssh, xr.Dataset):
        raise ValueError(f"geostrophic_currents: need a path or an xr.Dataset, got "
                         f"{type(ssh).__name__}")
    source = str(ssh.attrs.get("path", ssh.encoding.get("source", "<ssh dataset>")))
    eta, t, lat, lon, name, src_attrs = _height(ssh, source)
    step = lon[1] - lon[0]
    periodic = abs(lon.size * step - 360.0) < 1e-3 * step
    u, v = geostrophic_velocity(eta, lat, lon, periodic=periodic, g=g,
                                equatorial_band_deg=equatorial_band_deg)
    # Canonical longitude: wrap to [-180, 180) and sort (a global 0..360 grid rotates).
    wrapped = wrap_lon(lon)
    order = np.argsort(wrapped, kind="stable")
    lon_c = wrapped[order]
    if np.max(np.abs(np.diff(lon_c) - step)) > 1e-3 * step:
        raise ValueError(f"{source}: coordinate longitude {lon.min():g}..{lon.max():g} "
                         "crosses the date line in a regional grid; the canonical lon is "
                         "[-180, 180): cut the file on one side of it")
    u, v = u[..., order], v[..., order]
    has = np.isfinite(u) & np.isfinite(v)
    land = ~has.any(axis=0)
    n_ssh = int(np.isfinite(eta[0]).sum())
    attrs = {
        "title": "surface geostrophic currents derived from sea-surface height",
        "derived": "geostrophic_currents: u = -(g/f) d(eta)/dy, v = (g/f) d(eta)/dx, "
                   "f = 2 Omega sin(lat), centred differences on the sphere "
                   f"(R = {EARTH_RADIUS_M:.1f} m)",
        "derived_from_variable": name,
        "source_files": source,
        "gravity_mps2": float(g),
        "omega_rad_s": OMEGA_RAD_S,
        "equatorial_band_deg": float(equatorial_band_deg),
        "periodic_lon": int(periodic),
        "land_comment": "land = cells without a velocity: no height in the five-point "
                        "stencil (land and the cells next to it), the grid edges, the "
                        "equatorial band; u, v are 0 there",
        "ssh_cells": n_ssh,
        "velocity_cells": int((~land).sum()),
        "physics": "geostrophic only: no Ekman (wind) drift, no tides, no ageostrophic "
                   "flow",
    }
    for key in ("title", "institution", "product_id", "source", "license", "licence",
                "references"):
        if key in src_attrs:
            attrs[f"source_{key}"] = str(src_attrs[key])
    ds = xr.Dataset(
        {"u": (DIMS, np.nan_to_num(u, nan=0.0).astype(np.float32),
               {"units": VELOCITY_UNITS,
                "standard_name": "surface_geostrophic_eastward_sea_water_velocity"}),
         "v": (DIMS, np.nan_to_num(v, nan=0.0).astype(np.float32),
               {"units": VELOCITY_UNITS,
                "standard_name": "surface_geostrophic_northward_sea_water_velocity"}),
         "land": ((LAT, LON), land, {"long_name": "cells without a geostrophic velocity "
                                                  "(u, v filled with 0)"})},
        coords={TIME: t, LAT: lat, LON: lon_c},
        attrs=attrs,
    )
    ds[LAT].attrs.update(units="degrees_north", standard_name="latitude")
    ds[LON].attrs.update(units="degrees_east", standard_name="longitude")
    check_currents(ds, source, check_nan=False)
    return ds


__all__ = ["geostrophic_currents", "geostrophic_velocity"]
