"""The HJ-MTR feedback policy u* = -u_max grad J* / |grad J*| (paper Sec. III-C).

`plan_from_solution` turns a `strandrisk.reach.reachability.solve_mtr` Dataset into a `Plan`
(JAX arrays with shapes fixed per box and horizon, so a replanned Plan reuses the
compiled controller), and `policy_thrust` is the pure, jit-traceable feedback law the
simulator calls as a controller's ``thrust(params, lon, lat, t_s)``.

Heading. The slopes of J* (s/m, metric included) that the solver saved at each saved
time are interpolated bilinearly in space over the *free* corners of the particle's
cell (blocked corners are left out and the weights renormalised) and linearly in
time. They are the solver's own one-sided slopes: the average of the left and right
WENO slopes, on a ridge of J* (left slope > 0 > right slope) the steeper side, and next
to an obstacle the Godunov wall slope, at which the heading cancels the current into
the wall -- so a vessel slides along an obstacle edge instead of stalling on it. With
the default (signed-distance) target the frozen cells keep their slopes, which point
into the disc, so the heading is continuous across the disc's edge and the vessel
steers in until the simulator's arrival test fires on the true edge
(`strandrisk.reach.reachability`, "Target").

Fallbacks (in this order). Where the interpolated slope vanishes (|grad J*| < 1e-9 s/m:
where the value is flat -- deep inside the disc, inside the staircase target of
``target_margin_cells`` -- or all four corners blocked), outside the box, and past the
horizon (t later than the last saved time), the heading is straight for the target
centre (local metric). Before the first saved time the first one is used. At the
target centre itself the thrust is zero.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
import xarray as xr

from ..fields.grid import M_PER_DEG
from ..fields.schema import LAT, LON, TIME, to_seconds

_TINY_SLOPE = 1e-9  # s/m; a real slope is ~1/speed ~ 1-100 s/m


class Plan(NamedTuple):
    """Arrays of one HJ-MTR solution for `policy_thrust` (all JAX, float32).

    Attributes
    ----------
    t_s : (nt,)  saved times, seconds since the caller's ``t_ref``
    lat, lon : (ny,), (nx,)  regular cell-centre axes, degrees
    value : (nt, ny, nx)  J*, seconds (arrival time - t_end; a large cap where blocked)
    grad_x, grad_y : (nt, ny, nx)  policy slopes of J*, s/m (east, north)
    free : (nt, ny, nx)  False in obstacles and inescapable cells
    target : (3,)  lon, lat, radius_deg
    u_max_mps : ()  thrust magnitude
    """

    t_s: jnp.ndarray
    lat: jnp.ndarray
    lon: jnp.ndarray
    value: jnp.ndarray
    grad_x: jnp.ndarray
    grad_y: jnp.ndarray
    free: jnp.ndarray
    target: jnp.ndarray
    u_max_mps: jnp.ndarray


def plan_from_solution(ds: xr.Dataset, t_ref) -> Plan:
    """Build a `Plan` from a `solve_mtr` Dataset, times as seconds since ``t_ref``."""
    for name in ("value", "dvalue_dx", "dvalue_dy"):
        if name not in ds:
            hint = (" (solved with policy=False: solve again with policy=True)"
                    if name != "value" and "value" in ds else " (not a solve_mtr result)")
            raise ValueError(f"plan_from_solution: no variable '{name}'{hint}")
    value_h = ds["value"].values
    free = np.isfinite(value_h)
    cap = np.nanmax(np.where(free, value_h, -np.inf)) if free.any() else 0.0
    value_s = np.where(free, value_h, cap + 1.0) * 3600.0
    f32 = jnp.float32
    return Plan(
        t_s=jnp.asarray(to_seconds(ds[TIME].values, t_ref), f32),
        lat=jnp.asarray(ds[LAT].values, f32),
        lon=jnp.asarray(ds[LON].values, f32),
        value=jnp.asarray(value_s, f32),
        grad_x=jnp.asarray(ds["dvalue_dx"].values, f32),
        grad_y=jnp.asarray(ds["dvalue_dy"].values, f32),
        free=jnp.asarray(free),
        target=jnp.asarray([ds.attrs["target_lon"], ds.attrs["target_lat"],
                            ds.attrs["target_radius_deg"]], f32),
        u_max_mps=f32(ds.attrs["u_max_mps"]),
    )


def _toward_target(plan: Plan, lon, lat):
    dx = (plan.target[0] - lon) * M_PER_DEG * jnp.cos(jnp.deg2rad(lat))
    dy = (plan.target[1] - lat) * M_PER_DEG
    n = jnp.hypot(dx, dy)
    safe = jnp.where(n > 0, n, 1.0)
    return jnp.where(n > 0, dx / safe, 0.0), jnp.where(n > 0, dy / safe, 0.0)


def policy_thrust(plan: Plan, lon, lat, t_s):
    """Optimal thrust at positions ``lon, lat`` ((n,) degrees) and time ``t_s`` (s).

    Returns ``(u_east_mps, u_north_mps)``, each (n,), of magnitude ``plan.u_max_mps``
    (zero only exactly at the target centre). Pure and jit-traceable; ``t_s`` may be a
    scalar or (n,). Fallbacks: see the module docstring.
    """
    lon = jnp.asarray(lon, jnp.float32)
    lat = jnp.asarray(lat, jnp.float32)
    t = jnp.broadcast_to(jnp.asarray(t_s, jnp.float32), lon.shape)
    nt, ny, nx = plan.grad_x.shape
    dlon = (plan.lon[-1] - plan.lon[0]) / (nx - 1)
    dlat = (plan.lat[-1] - plan.lat[0]) / (ny - 1)
    fi = (lon - plan.lon[0]) / dlon
    fj = (lat - plan.lat[0]) / dlat
    i0 = jnp.clip(jnp.floor(fi).astype(jnp.int32), 0, nx - 2)
    j0 = jnp.clip(jnp.floor(fj).astype(jnp.int32), 0, ny - 2)
    wx = jnp.clip(fi - i0, 0.0, 1.0)
    wy = jnp.clip(fj - j0, 0.0, 1.0)
    k0 = jnp.clip(jnp.searchsorted(plan.t_s, t, side="right") - 1, 0, nt - 2)
    wt = jnp.clip((t - plan.t_s[k0]) / (plan.t_s[k0 + 1] - plan.t_s[k0]), 0.0, 1.0)

    gx = jnp.zeros_like(lon)
    gy = jnp.zeros_like(lon)
    wsum = jnp.zeros_like(lon)
    for dk, w_t in ((0, 1.0 - wt), (1, wt)):
        for dj, w_y in ((0, 1.0 - wy), (1, wy)):
            for di, w_x in ((0, 1.0 - wx), (1, wx)):
                k, j, i = k0 + dk, j0 + dj, i0 + di
                w = w_t * w_y * w_x * plan.free[k, j, i]
                gx = gx + w * plan.grad_x[k, j, i]
                gy = gy + w * plan.grad_y[k, j, i]
                wsum = wsum + w
    safe = jnp.where(wsum > 0, wsum, 1.0)
    gx, gy = gx / safe, gy / safe
    g = jnp.hypot(gx, gy)
    inside = ((fi >= 0) & (fi <= nx - 1) & (fj >= 0) & (fj <= ny - 1)
              & (t <= plan.t_s[-1]) & (wsum > 0) & (g > _TINY_SLOPE))
    hx, hy = _toward_target(plan, lon, lat)
    gs = jnp.where(g > 0, g, 1.0)
    ex = jnp.where(inside, -gx / gs, hx)
    ey = jnp.where(inside, -gy / gs, hy)
    return plan.u_max_mps * ex, plan.u_max_mps * ey


class SolutionController:
    """A fixed HJ-MTR plan as a `strandrisk.sim.simulation.simulate` controller (no replanning).

    Parameters
    ----------
    solution : xr.Dataset
        A `strandrisk.reach.reachability.solve_mtr` result; its ``u_max_mps`` is the thrust.
    """

    #: the plan is the solution's grids, the same for every vessel (`simulate` pads)
    params_shared_by_vessels = True

    replan_interval = None

    def __init__(self, solution: xr.Dataset):
        self.solution = solution
        self.u_max_mps = float(solution.attrs["u_max_mps"])

    def plan(self, t, t_ref) -> Plan:
        """The Plan of the solution, times as seconds since ``t_ref``."""
        return plan_from_solution(self.solution, t_ref)

    @staticmethod
    def thrust(plan: Plan, lon, lat, t_s):
        """u* = -u_max grad J*/|grad J*| (`policy_thrust`)."""
        return policy_thrust(plan, lon, lat, t_s)
