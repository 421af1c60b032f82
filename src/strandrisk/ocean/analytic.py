"""Analytic current fields as canonical Datasets, with their closed-form trajectories.

In the OceanParcels style, every factory returns the canonical currents Dataset
(`strandrisk.fields.schema.currents_dataset`) with its physical parameters in ``attrs``, and
the closed form beside it reads the same ``attrs`` (``moving_eddy`` ->
``moving_eddy_position``), so a test never restates a parameter.

Geometry. Positions are lon/lat degrees. Each flow is defined in a local tangent
plane in metres around a reference point ``(ref_lon, ref_lat)`` (default: the
region's centre)::

    x = (lon - ref_lon) * M_PER_DEG * cos(ref_lat),   y = (lat - ref_lat) * M_PER_DEG

with `strandrisk.fields.grid.M_PER_DEG`. Closed-form plane trajectories are mapped back with
the same metric. A simulator that integrates on the sphere
(``dlon/dt = u / (M_PER_DEG cos(lat))``) sees ``cos(lat)`` instead of ``cos(ref_lat)``,
so the closed forms are exact where the latitude change is small compared with
``cot(lat)`` (near the equator, exact to every tolerance used in the tests). For
flows that are uniform in space (uniform current, inertial eddies) and the highway
(depends on latitude only) the position functions use the particle's own start
latitude for the metric, and the uniform current's rhumb line is exact on the sphere.

Time. ``t_s`` is seconds since ``attrs["time_origin"]`` (an ISO string, by default
the first time of the Dataset); ``t0_s`` is the release time on the same clock.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from ..fields.grid import EARTH_RADIUS_M, M_PER_DEG, as_region, region_axes, wrap_lon
from ..fields.schema import currents_dataset, to_seconds

#: Small default box at the equator, where the tangent-plane closed forms are exact.
DEFAULT_REGION = (-1.0, 1.0, -1.0, 1.0)
DEFAULT_RESOLUTION_DEG = 0.05
DEFAULT_START = np.datetime64("2022-01-01T00:00", "ns")

# OceanParcels' inertial-eddy test parameters (tests/test_advection.py).
CORIOLIS_F_S = 1.0e-4
EDDY_U0_MPS = 0.3
EDDY_UG_MPS = 0.04
EDDY_GAMMA_S = 1.0 / (2.89 * 86400.0)
EDDY_GAMMA_G_S = 1.0 / (28.9 * 86400.0)

_DAY = np.timedelta64(1, "D")
_HOUR = np.timedelta64(1, "h")
#: Default box of the double gyre: 2:1 like Shadden's [0, 2] x [0, 1].
DOUBLE_GYRE_REGION = (-2.0, 2.0, -1.0, 1.0)


# --------------------------------------------------------------------------- helpers
def time_axis(times=None, *, default_end=_DAY, default_step=_HOUR):
    """Return a datetime64[ns] time axis.

    Parameters
    ----------
    times : array_like of datetime64, or tuple (start, end, step), optional
        Explicit times, or ``start`` and ``end`` (inclusive) datetime64 with a
        ``step`` timedelta64. ``None``: from 2022-01-01 for ``default_end`` at
        ``default_step``.
    default_end, default_step : np.timedelta64
        Length and spacing of the default axis.
    """
    if times is None:
        times = (DEFAULT_START, DEFAULT_START + default_end, default_step)
    if isinstance(times, tuple) and len(times) == 3:
        start, end, step = (np.datetime64(times[0], "ns"), np.datetime64(times[1], "ns"),
                            np.timedelta64(times[2]).astype("timedelta64[ns]"))
        if step <= np.timedelta64(0, "ns") or end < start:
            raise ValueError(f"times: need start <= end and step > 0, got {times!r}")
        n = int((end - start) // step) + 1
        return start + np.arange(n) * step
    t = np.atleast_1d(np.asarray(times)).astype("datetime64[ns]")
    if t.size > 1 and not np.all(np.diff(t) > np.timedelta64(0, "ns")):
        raise ValueError("times: duplicate or unsorted values")
    return t


def _attrs(ds_or_attrs) -> dict:
    return dict(ds_or_attrs.attrs) if isinstance(ds_or_attrs, xr.Dataset) else dict(ds_or_attrs)


def seconds_since_origin(ds_or_attrs, t) -> np.ndarray:
    """Seconds from the flow's ``time_origin`` to datetime64 ``t``."""
    return to_seconds(t, np.datetime64(_attrs(ds_or_attrs)["time_origin"], "ns"))


def to_plane(lon, lat, ref_lon, ref_lat):
    """Tangent-plane metres ``(x, y)`` of lon/lat degrees around ``(ref_lon, ref_lat)``."""
    dlon = wrap_lon(np.asarray(lon, dtype=np.float64) - ref_lon)
    x = dlon * M_PER_DEG * np.cos(np.deg2rad(ref_lat))
    y = (np.asarray(lat, dtype=np.float64) - ref_lat) * M_PER_DEG
    return x, y


def from_plane(x, y, ref_lon, ref_lat):
    """Inverse of `to_plane`: lon/lat degrees (lon wrapped to [-180, 180))."""
    lon = ref_lon + np.asarray(x, dtype=np.float64) / (M_PER_DEG * np.cos(np.deg2rad(ref_lat)))
    lat = ref_lat + np.asarray(y, dtype=np.float64) / M_PER_DEG
    return wrap_lon(lon), lat


def _grid(region, resolution_deg, ref):
    r = as_region(region)
    lon, lat = region_axes(r, resolution_deg)
    if lon.max() >= 180.0:
        raise ValueError(f"region {tuple(r)}: lon axis reaches 180, "
                         "the grid must lie in [-180, 180)")
    ref_lon, ref_lat = r.centre if ref is None else (float(ref[0]), float(ref[1]))
    return r, lon, lat, ref_lon, ref_lat


def _build(flow, region, resolution_deg, times, ref, params, *, default_end=_DAY,
           default_step=_HOUR, title=""):
    r, lon, lat, ref_lon, ref_lat = _grid(region, resolution_deg, ref)
    t = time_axis(times, default_end=default_end, default_step=default_step)
    attrs = {
        "flow": flow,
        "title": title or f"analytic {flow.replace('_', ' ')} (synthetic)",
        "source": "strandrisk.ocean.analytic (synthetic, closed form)",
        "time_origin": str(np.datetime_as_string(t[0], unit="s")),
        "ref_lon": ref_lon,
        "ref_lat": ref_lat,
        "resolution_deg": float(resolution_deg),
        "region": np.asarray(tuple(r), dtype=np.float64),
        **{k: float(v) for k, v in params.items()},
    }
    t_s = to_seconds(t, t[0])
    lon2, lat2 = np.meshgrid(lon, lat)
    u, v = analytic_velocity(attrs, lon2[None], lat2[None], t_s[:, None, None])
    shape = (t.size, lat.size, lon.size)
    return currents_dataset(np.broadcast_to(u, shape), np.broadcast_to(v, shape),
                            t, lat, lon, attrs=attrs)


# ------------------------------------------------------------------- velocity fields
def _inertial(t_s, p):
    """Velocity and antiderivative of the OceanParcels inertial eddy family.

    u = ug e^{-gamma_g t} + (u0 - ug) e^{-gamma t} cos(f t),
    v = -(u0 - ug) e^{-gamma t} sin(f t); returns (u, v, X(t), Y(t)) with X' = u, Y' = v.
    """
    t = np.asarray(t_s, dtype=np.float64)
    f, u0, ug = p["coriolis_f_s"], p["u0_mps"], p["ug_mps"]
    g, gg = p["gamma_s"], p["gamma_g_s"]
    du = u0 - ug
    e = np.exp(-g * t)
    c, s = np.cos(f * t), np.sin(f * t)
    u = ug * np.exp(-gg * t) + du * e * c
    v = -du * e * s
    x_drift = -ug / gg * np.exp(-gg * t) if gg > 0 else ug * t
    den = f * f + g * g
    x = x_drift + du * e * (f * s - g * c) / den
    y = du * e * (g * s + f * c) / den
    return u, v, x, y


def _double_gyre_f(x_nd, t_s, p):
    a = p["epsilon"] * np.sin(p["omega_rad_s"] * t_s)
    b = 1.0 - 2.0 * a
    return a * x_nd ** 2 + b * x_nd, 2.0 * a * x_nd + b


def _double_gyre_nd(lon, lat, p):
    r = p["region"]
    x_nd = 2.0 * (np.asarray(lon, dtype=np.float64) - r[0]) / (r[1] - r[0])
    y_nd = (np.asarray(lat, dtype=np.float64) - r[2]) / (r[3] - r[2])
    return x_nd, y_nd


def analytic_velocity(ds_or_attrs, lon, lat, t_s):
    """Evaluate a flow's velocity ``(u, v)`` in m/s from its ``attrs`` (broadcasts).

    This is the formula the factories sample onto the grid; tests integrate it.
    """
    p = _attrs(ds_or_attrs)
    lon = np.asarray(lon, dtype=np.float64)
    lat = np.asarray(lat, dtype=np.float64)
    t_s = np.asarray(t_s, dtype=np.float64)
    shape = np.broadcast_shapes(lon.shape, lat.shape, t_s.shape)
    zero = np.zeros(shape)
    flow = p.get("flow")
    if flow == "uniform":
        return zero + p["u_mps"], zero + p["v_mps"]
    if flow in ("stationary_eddy", "moving_eddy", "decaying_eddy"):
        u, v, _, _ = _inertial(t_s, p)
        return zero + u, zero + v
    if flow == "highway":
        _, y = to_plane(p["ref_lon"], lat, p["ref_lon"], p["ref_lat"])
        return zero + p["speed_mps"] * _band(y, p), zero
    if flow == "solid_body_rotation":
        x, y = to_plane(lon, lat, p["ref_lon"], p["ref_lat"])
        w = p["omega_rad_s"]
        return zero - w * y, zero + w * x
    if flow == "double_gyre":
        # Shadden et al. (2005): psi = A sin(pi f(x, t)) sin(pi y), f = a x^2 + b x,
        # on x in [0, 2], y in [0, 1] stretched onto the box; v carries the aspect
        # ratio Ly / (Lx / 2) so the physical flow stays divergence-free.
        x_nd, y_nd = _double_gyre_nd(lon, lat, p)
        f, dfdx = _double_gyre_f(x_nd, t_s, p)
        r = p["region"]
        lx = (r[1] - r[0]) * M_PER_DEG * np.cos(np.deg2rad(p["ref_lat"]))
        ly = (r[3] - r[2]) * M_PER_DEG
        a = p["a_mps"]
        u = -np.pi * a * np.sin(np.pi * f) * np.cos(np.pi * y_nd)
        v = np.pi * a * np.cos(np.pi * f) * np.sin(np.pi * y_nd) * dfdx * (2.0 * ly / lx)
        return zero + u, zero + v
    raise ValueError(f"attrs: unknown analytic flow {flow!r}")


def _band(y, p):
    """Jet profile in [0, 1] across the highway (sharp, or tanh edges of ``edge_km``)."""
    yc, hw, e = p["centre_y_m"], p["half_width_km"] * 1e3, p["edge_km"] * 1e3
    d = np.asarray(y, dtype=np.float64) - yc
    if e <= 0.0:
        return (np.abs(d) <= hw).astype(np.float64)
    return 0.5 * (np.tanh((d + hw) / e) - np.tanh((d - hw) / e))


def double_gyre_streamfunction(ds_or_attrs, lon, lat, t_s):
    """Non-dimensional stream function sin(pi f) sin(pi y) of the double gyre."""
    p = _attrs(ds_or_attrs)
    x_nd, y_nd = _double_gyre_nd(lon, lat, p)
    f, _ = _double_gyre_f(x_nd, np.asarray(t_s, dtype=np.float64), p)
    return np.sin(np.pi * f) * np.sin(np.pi * y_nd)


# ----------------------------------------------------------------------- factories
def uniform_current(u_mps: float = 0.5, v_mps: float = 0.0, *, region=DEFAULT_REGION,
                    resolution_deg: float = DEFAULT_RESOLUTION_DEG, times=None) -> xr.Dataset:
    """Spatially and temporally uniform current ``(u_mps, v_mps)``.

    Closed form: `uniform_position` (a rhumb line, exact on the sphere).
    """
    return _build("uniform", region, resolution_deg, times, None,
                  {"u_mps": u_mps, "v_mps": v_mps})


def highway(speed_mps: float = 1.0, *, centre_lat: float | None = None,
            half_width_km: float = 20.0, edge_km: float = 0.0, region=DEFAULT_REGION,
            resolution_deg: float = DEFAULT_RESOLUTION_DEG, times=None) -> xr.Dataset:
    """Zonal jet band: ``u = speed_mps`` within ``half_width_km`` of ``centre_lat``, 0 outside.

    ``edge_km = 0`` gives sharp edges, else tanh edges of that width. A negative
    speed flows west. Put an obstacle downstream in the band to test stranding.
    Closed form: `highway_position` (latitude constant, exact on the sphere).
    """
    r = as_region(region)
    clat = r.centre[1] if centre_lat is None else float(centre_lat)
    ref_lat = r.centre[1]
    return _build("highway", r, resolution_deg, times, (r.centre[0], ref_lat),
                  {"speed_mps": speed_mps, "centre_lat": clat,
                   "centre_y_m": (clat - ref_lat) * M_PER_DEG,
                   "half_width_km": half_width_km, "edge_km": edge_km})


def double_gyre(a_mps: float = 0.3, *, epsilon: float = 0.25,
                omega_rad_s: float = 2.0 * np.pi / (10.0 * 86400.0), region=DOUBLE_GYRE_REGION,
                resolution_deg: float = DEFAULT_RESOLUTION_DEG, times=None) -> xr.Dataset:
    """Periodic double gyre (Shadden, Lekien & Marsden 2005) stretched onto ``region``.

    psi = A sin(pi f(x, t)) sin(pi y) with f = a x^2 + b x, a = epsilon sin(omega t),
    b = 1 - 2 epsilon sin(omega t), x in [0, 2] across the box's longitudes and y in
    [0, 1] across its latitudes. ``a_mps`` is A as a velocity: the steady gyres peak
    at ``pi * a_mps`` zonally. No closed-form trajectory (chaotic for epsilon > 0);
    `double_gyre_streamfunction` is conserved along paths when ``epsilon = 0``.
    """
    return _build("double_gyre", region, resolution_deg, times, None,
                  {"a_mps": a_mps, "epsilon": epsilon, "omega_rad_s": omega_rad_s},
                  default_end=np.timedelta64(10, "D"), default_step=np.timedelta64(3, "h"))


def _eddy(flow, u0_mps, ug_mps, gamma_s, gamma_g_s, coriolis_f_s, region, resolution_deg,
          times):
    return _build(flow, region, resolution_deg, times, None,
                  {"u0_mps": u0_mps, "ug_mps": ug_mps, "gamma_s": gamma_s,
                   "gamma_g_s": gamma_g_s, "coriolis_f_s": coriolis_f_s},
                  default_end=_DAY, default_step=np.timedelta64(5, "m"))


def stationary_eddy(u0_mps: float = EDDY_U0_MPS, *, coriolis_f_s: float = CORIOLIS_F_S,
                    region=DEFAULT_REGION, resolution_deg: float = DEFAULT_RESOLUTION_DEG,
                    times=None) -> xr.Dataset:
    """Inertial oscillation u = u0 cos(f t), v = -u0 sin(f t), uniform in space.

    OceanParcels' stationary eddy (f = 1e-4 1/s, u0 = 0.3 m/s): a particle circles
    with radius u0 / f (3 km) and period 2 pi / f (17.45 h). The default time step
    (5 min) keeps linear interpolation in time within 0.03 % of the speed.
    """
    return _eddy("stationary_eddy", u0_mps, 0.0, 0.0, 0.0, coriolis_f_s, region,
                 resolution_deg, times)


def moving_eddy(u0_mps: float = EDDY_U0_MPS, ug_mps: float = EDDY_UG_MPS, *,
                coriolis_f_s: float = CORIOLIS_F_S, region=DEFAULT_REGION,
                resolution_deg: float = DEFAULT_RESOLUTION_DEG, times=None) -> xr.Dataset:
    """Inertial eddy drifting east: u = ug + (u0 - ug) cos(f t), v = -(u0 - ug) sin(f t)."""
    return _eddy("moving_eddy", u0_mps, ug_mps, 0.0, 0.0, coriolis_f_s, region,
                 resolution_deg, times)


def decaying_eddy(u0_mps: float = EDDY_U0_MPS, ug_mps: float = EDDY_UG_MPS, *,
                  gamma_s: float = EDDY_GAMMA_S, gamma_g_s: float = EDDY_GAMMA_G_S,
                  coriolis_f_s: float = CORIOLIS_F_S, region=DEFAULT_REGION,
                  resolution_deg: float = DEFAULT_RESOLUTION_DEG, times=None) -> xr.Dataset:
    """Decaying moving eddy (OceanParcels, gamma = 1/2.89 d, gamma_g = 1/28.9 d).

    u = ug e^{-gamma_g t} + (u0 - ug) e^{-gamma t} cos(f t),
    v = -(u0 - ug) e^{-gamma t} sin(f t).
    """
    return _eddy("decaying_eddy", u0_mps, ug_mps, gamma_s, gamma_g_s, coriolis_f_s, region,
                 resolution_deg, times)


def solid_body_rotation(omega_rad_s: float = 2.0 * np.pi / (10.0 * 86400.0), *, centre=None,
                        region=DEFAULT_REGION, resolution_deg: float = DEFAULT_RESOLUTION_DEG,
                        times=None) -> xr.Dataset:
    """Rigid rotation u = -omega y, v = omega x about ``centre`` (lon, lat; default box centre).

    Positive omega is anticlockwise. Closed form: `solid_body_rotation_position`.
    """
    return _build("solid_body_rotation", region, resolution_deg, times, centre,
                  {"omega_rad_s": omega_rad_s})


# --------------------------------------------------------------------- closed forms
def _release(lon0, lat0, t_s, t0_s):
    lon0, lat0, t_s, t0_s = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64)
                                                  for a in (lon0, lat0, t_s, t0_s)))
    return lon0, lat0, t_s, t0_s


def uniform_position(lon0, lat0, t_s, attrs, t0_s=0.0):
    """Position at ``t_s`` of a particle released at ``(lon0, lat0)`` at ``t0_s``.

    A rhumb line, exact on the sphere: lat = lat0 + v dt / R and
    dlon = (u / v) (atanh(sin lat) - atanh(sin lat0)) (-> u dt / (R cos lat0) as v -> 0).
    """
    p = _attrs(attrs)
    lon0, lat0, t_s, t0_s = _release(lon0, lat0, t_s, t0_s)
    dt = t_s - t0_s
    phi0 = np.deg2rad(lat0)
    dphi = p["v_mps"] * dt / EARTH_RADIUS_M
    phi = phi0 + dphi
    small = np.abs(dphi) < 1e-9
    safe = np.where(small, 1.0, dphi)
    inv_cos_mean = np.where(small, 1.0 / np.cos(phi0),
                            (np.arctanh(np.sin(phi)) - np.arctanh(np.sin(phi0))) / safe)
    dlam = p["u_mps"] * dt / EARTH_RADIUS_M * inv_cos_mean
    return wrap_lon(lon0 + np.rad2deg(dlam)), np.rad2deg(phi)


def highway_position(lon0, lat0, t_s, attrs, t0_s=0.0):
    """Return the highway position: latitude constant, lon advancing at u(lat0)/(R cos lat0)."""
    p = _attrs(attrs)
    lon0, lat0, t_s, t0_s = _release(lon0, lat0, t_s, t0_s)
    u, _ = analytic_velocity(p, lon0, lat0, 0.0)
    dlon = u * (t_s - t0_s) / (M_PER_DEG * np.cos(np.deg2rad(lat0)))
    return wrap_lon(lon0 + dlon), lat0.copy()


def _eddy_position(lon0, lat0, t_s, attrs, t0_s):
    p = _attrs(attrs)
    lon0, lat0, t_s, t0_s = _release(lon0, lat0, t_s, t0_s)
    _, _, x1, y1 = _inertial(t_s, p)
    _, _, x0, y0 = _inertial(t0_s, p)
    # Metric at the particle's start latitude (module docstring).
    lon = lon0 + (x1 - x0) / (M_PER_DEG * np.cos(np.deg2rad(lat0)))
    return wrap_lon(lon), lat0 + (y1 - y0) / M_PER_DEG


def stationary_eddy_position(lon0, lat0, t_s, attrs, t0_s=0.0):
    """Return the closed form (OceanParcels ``truth_stationary``): a circle of radius u0/f."""
    return _eddy_position(lon0, lat0, t_s, attrs, t0_s)


def moving_eddy_position(lon0, lat0, t_s, attrs, t0_s=0.0):
    """Return the closed form (OceanParcels ``truth_moving``): a circle drifting east at ug."""
    return _eddy_position(lon0, lat0, t_s, attrs, t0_s)


def decaying_eddy_position(lon0, lat0, t_s, attrs, t0_s=0.0):
    """Return the closed form (OceanParcels ``truth_decaying``) of the decaying eddy."""
    return _eddy_position(lon0, lat0, t_s, attrs, t0_s)


def solid_body_rotation_position(lon0, lat0, t_s, attrs, t0_s=0.0):
    """Return the plane position rotated by omega (t - t0) about the centre."""
    p = _attrs(attrs)
    lon0, lat0, t_s, t0_s = _release(lon0, lat0, t_s, t0_s)
    x, y = to_plane(lon0, lat0, p["ref_lon"], p["ref_lat"])
    a = p["omega_rad_s"] * (t_s - t0_s)
    c, s = np.cos(a), np.sin(a)
    return from_plane(c * x - s * y, s * x + c * y, p["ref_lon"], p["ref_lat"])


_CLOSED_FORMS = {
    "uniform": uniform_position,
    "highway": highway_position,
    "stationary_eddy": stationary_eddy_position,
    "moving_eddy": moving_eddy_position,
    "decaying_eddy": decaying_eddy_position,
    "solid_body_rotation": solid_body_rotation_position,
}


def has_closed_form(ds_or_attrs) -> bool:
    """Whether `closed_form_position` knows this flow."""
    return _attrs(ds_or_attrs).get("flow") in _CLOSED_FORMS


def closed_form_position(ds, lon0, lat0, t_s, t0_s=0.0):
    """Dispatch on ``ds.attrs["flow"]`` to the flow's closed-form position.

    Parameters
    ----------
    ds : xr.Dataset or dict
        A Dataset from one of the factories (or its ``attrs``).
    lon0, lat0 : array_like
        Release positions in degrees.
    t_s, t0_s : array_like
        Time of the answer and release time, seconds since ``attrs["time_origin"]``
        (see `seconds_since_origin`).

    Returns
    -------
    (lon, lat) : tuple of ndarray
        Degrees, lon wrapped to [-180, 180).
    """
    p = _attrs(ds)
    flow = p.get("flow")
    if flow not in _CLOSED_FORMS:
        raise ValueError(f"attrs: flow {flow!r} has no closed-form trajectory "
                         f"(known: {', '.join(_CLOSED_FORMS)})")
    return _CLOSED_FORMS[flow](lon0, lat0, t_s, p, t0_s)


FACTORIES: dict[str, Any] = {
    "uniform": uniform_current,
    "highway": highway,
    "double_gyre": double_gyre,
    "stationary_eddy": stationary_eddy,
    "moving_eddy": moving_eddy,
    "decaying_eddy": decaying_eddy,
    "solid_body_rotation": solid_body_rotation,
}

__all__ = [
    "FACTORIES", "analytic_velocity", "closed_form_position", "decaying_eddy",
    "decaying_eddy_position", "double_gyre", "double_gyre_streamfunction", "from_plane",
    "has_closed_form", "highway", "highway_position", "moving_eddy", "moving_eddy_position",
    "seconds_since_origin", "solid_body_rotation", "solid_body_rotation_position",
    "stationary_eddy", "stationary_eddy_position", "time_axis", "to_plane",
    "uniform_current", "uniform_position",
]
