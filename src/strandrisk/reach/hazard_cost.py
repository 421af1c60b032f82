"""The soft hazard cost of `strandrisk.reach.solve_mtr` (``hazard=``, ``hazard_weight=``).

The problem. Minimise the arrival time plus ``w`` times the time spent weighted by the
hazard ``h(x, t)`` in [0, 1] (an hour in full hazard costs ``1 + w`` hours), reaching
the target by ``t_end``, obstacles still hard. In the MTR value (reachability module)
this is the running cost ``l = w h`` outside the target (``l = -1`` inside, frozen):

    dJ/dtau = H(grad J, x, t) + l(x, t),      tau = t_end - t,

so a route that arrives at ``t_a`` with ``H_h`` hours in hazard has
``J = (t_a - t_end) + w H_h`` and the cost-to-reach is ``cost_h = t_end + J - t``.

Reachability and ``J <= 0``. With ``w > 0``, ``J <= 0`` no longer marks the reachable
set: a route that arrives before ``t_end`` can have ``J > 0`` through its hazard
cost, and a route that misses the target (``J = w int h + g(x(t_end))``) could then
look cheaper than one that reaches it. The terminal cost outside the target is
therefore raised by the budget ``B = w (t_end - t_start)``, an upper bound of
``w H_h`` for any route in the horizon (``h <= 1``): every route that reaches
(``J <= B``) beats every route that misses by more than the ramp (``J >= B + 1 s``),
so the cost-optimal route reaches the target whenever it can, and the reachable set
is the same for every weight (what the monotonicity test checks). ``w = 0`` gives
``B = 0``: the plain solve, bit for bit. The obstacle cap and the "unsafe" threshold
are raised by the same bound (no obstacle-free value exceeds ``max g + B + w span``).

The jump of ``B`` at the edge of the reachable set is what a grid smears: a bare jump
(budget outside every target cell) spoiled the cost of starts arriving up to ~6 h
before ``t_end`` by up to 36 h in the time-window test; the budget therefore ramps up
over `strandrisk.reach.reachability.RAMP` (2) cells outside the disc: errors above 2 h are
confined to arrivals within 4.7 h of ``t_end`` there (6 cells: 3.2 h, but a miss by less
than the ramp is cheap, so a wide ramp weakens the deadline). Where the whole reachable
set is a few cells across (short horizons, slow vessels) this edge band is a large part
of it: the hazard solve then reaches fewer starts than the plain one (notebook 07's
smoke demo: 30 of 48 cells at w = 4). The ramp lowers ``J`` just outside
the reachable set, so reachability is not read off ``J <= B``: a start counts as
reachable where its cost-optimal route arrives by ``t_end`` (the arrival indicator
transported with the hours below) and ``J <= B``.

Hours in hazard. ``hazard_h`` is transported along the optimal feedback
``f* = v - u_eff grad J / |grad J|`` (the policy slopes the solver saves, linear in
time between saves, as the controller uses them): ``dH/dtau = f* . grad H + h``,
``H = 0`` in the target, first-order upwind (monotone at CFL <= 1, zero gradient at
unsafe neighbours and the box edge). Then ``ttr_h = cost_h - w hazard_h`` is the travel
time of the cost-optimal route; for ``w = 0`` the solver's own ``ttr_h`` is kept.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr

from ..fields.hazards import HAZARD, check_hazard, hazard_on_grid
from ..fields.schema import TIME, to_seconds
from . import schemes
from .target_edge import frozen_value

__all__ = ["check_weight", "solver_hazard", "running_cost_at", "with_running_cost",
           "raise_terminal", "raise_caps", "hazard_variables"]


def check_weight(hazard, hazard_weight) -> float:
    """The weight as a float; one-line errors for a bad weight (before any compile)."""
    try:
        w = float(hazard_weight)
    except (TypeError, ValueError):
        raise ValueError(f"solve_mtr: hazard_weight must be a number >= 0, "
                         f"got {hazard_weight!r}") from None
    if not np.isfinite(w) or w < 0:
        raise ValueError(f"solve_mtr: hazard_weight must be >= 0 and finite, got {w}")
    if w > 0 and hazard is None:
        raise ValueError(f"solve_mtr: hazard_weight={w} needs a hazard (hazard=None)")
    return w


def solver_hazard(hazard, lat, lon, t0, t1):
    """The hazard on the solver grid as ``(h, t_s)``: (nh, ny, nx) float32, (nh,) seconds.

    A static hazard gives two equal slices at 0 and the span (so one kernel layout
    serves both); a time-varying one must cover ``t0 .. t1`` and is interpolated
    linearly in time inside the kernel, like the currents.
    """
    src = "solve_mtr: hazard"
    da = hazard_on_grid(check_hazard(hazard, src), lat, lon, src)
    span = float(to_seconds(np.datetime64(t1, "ns"), np.datetime64(t0, "ns")))
    if TIME not in da.dims:
        h = np.asarray(da.values, np.float32)
        return np.stack([h, h]), np.asarray([0.0, span], np.float32)
    t = da[TIME].values.astype("datetime64[ns]")
    if da.sizes[TIME] < 2 or t[0] > np.datetime64(t0, "ns") or t[-1] < np.datetime64(t1, "ns"):
        raise ValueError(f"{src}: its times {t[0]} .. {t[-1]} do not cover the horizon "
                         f"{t0} .. {t1} (a time-varying hazard needs >= 2 times around it)")
    return (np.asarray(da.values, np.float32),
            np.asarray(to_seconds(t, np.datetime64(t0, "ns")), np.float32))


def _field_at(f, f_t, t):
    i, w = schemes.time_weights(f_t, t)
    return (1.0 - w) * f[i] + w * f[i + 1]


def running_cost_at(rate, rate_t):
    """``t -> w h(x, t)`` (seconds of cost per second) inside the kernel, or None."""
    if rate is None:
        return lambda t: None
    return functools.partial(_field_at, rate, rate_t)


def with_running_cost(dj, lc):
    """``dj + l`` outside the target (the caller's ``where`` keeps ``-1`` inside)."""
    return dj if lc is None else dj + lc


def cut_cost(cut, lc):
    """The window's slice of the running cost (None stays None)."""
    return None if lc is None else cut(lc)


def raise_terminal(g0, target_mask, budget_s, ramp):
    """Terminal cost raised by the budget ``B`` outside the target (see the module doc).

    ``ramp``: distance outside the disc in units of the ramp width; ``B min(1, ramp)``.
    """
    if budget_s <= 0:
        return g0
    lift = np.float32(budget_s) * np.clip(ramp, 0.0, 1.0).astype(np.float32)
    return np.where(target_mask, g0, g0 + lift).astype(np.float32)


def raise_caps(j_cap, j_high, budget_s):
    """Cap and unsafe threshold above every obstacle-free value with the running cost."""
    if budget_s <= 0:
        return j_cap, j_high
    return j_cap + 4.0 * budget_s, j_high + budget_s


# ------------------------------------------------------------------ hours in hazard
@jax.jit
def _hazard_hours_kernel(u, v, field_t, save_t, inv_dx, inv_dy, target, free, gx, gy,
                         h, h_t, ueff, cfl, tgt_geom, u_edge, v_edge, sigma_min):
    """Hours in hazard and arrival (0..1) along the feedback, (ns, ny, nx) each.

    Backward from ``save_t[-1]``: ``H`` (s) with source ``h``, ``A`` (1 in the target,
    0 elsewhere at ``t_end``) without one: ``A >= 1/2`` where the route arrives in time.
    In the frozen target cells ``H = h x`` the signed-distance extension (s, <= 0, 0 for
    the staircase target), as the value's frozen cells carry ``(1 + w h)`` x it.
    """
    t_end = save_t[-1]
    interval = save_t[1] - save_t[0]
    rate_max = jnp.max((jnp.abs(u) + ueff) * inv_dx + (jnp.abs(v) + ueff) * inv_dy)
    n_sub = jnp.maximum(1, jnp.ceil(interval * rate_max / cfl)).astype(jnp.int32)
    dtau = interval / n_sub.astype(interval.dtype)
    ns = save_t.shape[0]

    def upwind(H, ok, f, axis, inv):
        """Upwind ``f dH/dn`` (downstream side): zero gradient at unsafe cells and edges."""
        pad = [(0, 0), (0, 0)]
        pad[axis] = (1, 1)
        Hp = jnp.pad(H, pad, mode="edge")
        okp = jnp.pad(ok, pad, mode="constant", constant_values=False)
        n = H.shape[axis]
        nxt = jax.lax.slice_in_dim(Hp, 2, n + 2, axis=axis)
        prv = jax.lax.slice_in_dim(Hp, 0, n, axis=axis)
        nxt = jnp.where(jax.lax.slice_in_dim(okp, 2, n + 2, axis=axis), nxt, H)
        prv = jnp.where(jax.lax.slice_in_dim(okp, 0, n, axis=axis), prv, H)
        return jnp.where(f > 0, f * (nxt - H), f * (H - prv)) * inv

    def interval_step(HA, j):
        def sub(i, HA):
            tau = (ns - 1 - j).astype(jnp.float32) * interval + i.astype(jnp.float32) * dtau
            t = t_end - tau
            # Slopes linear in time between saves j - 1 and j (as the controller reads them).
            a = jnp.clip((save_t[j] - t) / interval, 0.0, 1.0)
            sx = (1.0 - a) * gx[j] + a * gx[j - 1]
            sy = (1.0 - a) * gy[j] + a * gy[j - 1]
            norm = jnp.sqrt(sx * sx + sy * sy)
            safe = jnp.where(norm > 1e-9, norm, 1.0)
            vx = _field_at(u, field_t, t)
            vy = _field_at(v, field_t, t)
            fx = vx - jnp.where(norm > 1e-9, ueff * sx / safe, 0.0)
            fy = vy - jnp.where(norm > 1e-9, ueff * sy / safe, 0.0)
            ok = free[j - 1]
            H, A = HA
            dH = upwind(H, ok, fx, 1, inv_dx) + upwind(H, ok, fy, 0, inv_dy)
            dA = upwind(A, ok, fx, 1, inv_dx) + upwind(A, ok, fy, 0, inv_dy)
            h_now = _field_at(h, h_t, t)
            ext = frozen_value(tgt_geom[0], tgt_geom[1], tgt_geom[2],
                               _field_at(u_edge, field_t, t), _field_at(v_edge, field_t, t),
                               ueff, sigma_min, 0.0)
            H = jnp.where(target, h_now * ext, jnp.where(~ok, 0.0, H + dtau * (dH + h_now)))
            A = jnp.where(target, 1.0, jnp.where(ok, A + dtau * dA, 0.0))
            return H, A

        def advance(HA):
            return jax.lax.fori_loop(0, n_sub, sub, HA)

        out = HA
        HA = jax.lax.cond(j > 0, advance, lambda HA: HA, HA)
        return HA, out

    zeros = jnp.zeros(target.shape, jnp.float32)
    hours, arrives = jax.lax.scan(interval_step, (zeros, jnp.where(target, 1.0, zeros)),
                                  jnp.arange(ns), reverse=True)[1]
    return hours / 3600.0, arrives


def hazard_variables(ttr_h, value_h, gxs, gys, *, weight, budget_s, u, v, field_s, save_s,
                     inv_dx, inv_dy, target, hazard_h_in, hazard_t, ueff, cfl, dims,
                     tgt_geom, u_edge, v_edge, sigma_min):
    """``ttr_h``, ``cost_h`` and ``hazard_h`` of a hazard solve (dict of Dataset variables).

    ``ttr_h``, ``value_h`` are the kernel's (hours); ``budget_s`` the raised terminal cost;
    ``tgt_geom``, ``sigma_min`` the target's signed-distance geometry and ``u_edge``,
    ``v_edge`` the currents its frozen cells read (`solve_mtr`).
    """
    f32 = np.float32
    value_h = np.asarray(value_h)
    free = np.isfinite(value_h)
    hours, arrives = (np.asarray(x) for x in _hazard_hours_kernel(
        u, v, np.asarray(field_s, f32), np.asarray(save_s, f32), np.asarray(inv_dx, f32),
        f32(inv_dy), target, jnp.asarray(free), gxs, gys, jnp.asarray(hazard_h_in),
        np.asarray(hazard_t, f32), f32(ueff), f32(0.9), np.asarray(tgt_geom, f32),
        u_edge, v_edge, f32(sigma_min)))
    left_h = ((save_s[-1] - save_s) / 3600.0)[:, None, None]
    # The transported hours are the feedback route's (first-order upwind transport,
    # slower than the value's front): in a lane they ran up to 2x the value's travel
    # time in 15 % of the cells (issue 20), and in the frozen cells they are the
    # signed-distance extension's (<= 0). An hour in hazard is an hour of the trip, so
    # they are held to [0, trip]: hours <= ttr <=> hours <= cost / (1 + w).
    if weight == 0:
        ttr = np.asarray(ttr_h)
        cost = ttr.copy()
        hours = np.clip(hours, 0.0, np.nan_to_num(ttr, nan=0.0))
    else:
        # The route's own arrival decides (the budget's ramp lowers J just outside the
        # reachable set, so ``J <= B`` would admit a band there).
        reach = free & (value_h * 3600.0 <= budget_s) & (arrives >= 0.5)
        cost = np.where(reach, np.maximum(left_h + value_h, 0.0), np.nan).astype(f32)
        hours = np.clip(hours, 0.0, np.nan_to_num(cost, nan=0.0) / (1.0 + weight))
        ttr = np.where(reach, cost - weight * hours, np.nan).astype(f32)
    haz = np.where(np.isfinite(ttr), hours, np.nan).astype(f32)
    return {
        "ttr_h": (dims, ttr, {"units": "h", "long_name": "travel time of the cost-optimal "
                              "route to the target (D*)"}),
        "cost_h": (dims, cost, {"units": "h", "long_name": "cost to reach: hours plus "
                                f"hazard_weight ({weight:g}) x hours in hazard"}),
        "hazard_h": (dims, haz, {"units": "h", "long_name": "hours in hazard (weighted by "
                                 "the hazard) along the cost-optimal route"}),
    }


def hazard_attrs(hazard, weight, budget_s) -> dict:
    """Attributes a hazard solve adds to its Dataset."""
    src = hazard[HAZARD] if isinstance(hazard, xr.Dataset) else hazard
    comps = (hazard.attrs.get("components", "") if isinstance(hazard, xr.Dataset)
             else str(getattr(src, "name", HAZARD)))
    return {"hazard_weight": float(weight), "hazard_budget_s": float(budget_s),
            "hazard_components": comps}
