"""HJ multi-time reachability (MTR) with obstacles: value function, time-to-reach, tube.

The paper's method (Doering et al. 2023, Sec. III; Doshi et al. 2022 for MTR). With
the augmented dynamics ``f_a = f(x, u, t)`` outside the target ``T`` and ``0`` inside
(frozen), running cost ``l = -1`` inside the target and ``0`` outside, and terminal
cost ``g`` = distance to the target, the value

    J*(x, t) = min_u  int_t^T l(x(s)) ds + g(x(T))

solves ``dJ/dt + min_u grad J . f_a + l = 0`` backward from ``t_end``, and equals
(arrival time) - ``t_end`` wherever the target is reached, so that the safe
time-to-reach is ``D*(x, t) = t_end + J*(x, t) - t`` where ``J* <= 0``. Obstacles are a
hard constraint: ``J* = +inf`` there at every time (kept as a finite cap inside).

Units and metric. Time in seconds, ``J`` in seconds, the gradient in s/m:
``dJ/dx = dJ/dlon / (M_PER_DEG cos lat)``, ``dJ/dy = dJ/dlat / M_PER_DEG``. The
terminal cost outside the target is the degree distance to the disc converted to
seconds at the largest ground speed, ``g = max(0, |x - x_c|_deg - r) M_PER_DEG /
(u_max + max|v|)``, and 0 inside, so ``J <= 0`` is exactly the reachable set. The
frozen target is the cells whose centre lies strictly inside the disc
(`SolverSettings.target_margin_cells`), so a vessel that follows the plan ends inside it.

Hamiltonian (robust HJI for a disturbance of bound ``d``, which maximises):

    H(p, x, t) = p . v(x, t) - (u_max - d) |p|,     dJ/dtau = H + l,  tau = t_end - t.

Scheme. WENO3 (default, hj_reachability's "high") or WENO5 one-sided derivatives,
local Lax-Friedrichs with the exact bound ``|dH/dp_x| <= |v_x| + u_max - d`` per cell
(Osher & Shu 1991), TVD Runge-Kutta 3 and a CFL step chosen once per solve from the
largest current in the window (so currents 10x the thrust are fine, only smaller
steps). All shapes are fixed per box size; the fields are traced arguments, so a new
forecast of the same shape reuses the compiled kernel.

Obstacles as state constraints. Obstacle cells hold a cap above every obstacle-free
value (the continuum's +inf) at every stage. Cells above the obstacle-free maximum
are *unsafe*; their values never enter a WENO stencil or the Lax-Friedrichs
dissipation (which would smear the cap into free water, one cell per step). On an
axis where a cell or its neighbour is unsafe, both one-sided slopes are first order
and collapse to the 1-D Godunov slope of the concave Hamiltonian: where the thrust
beats the current into the unsafe set, the maximiser ``p* = v_n |p_t| /
sqrt(u_eff^2 - v_n^2)`` (the heading that cancels the normal current: the vessel
slides along the edge, nothing of the cap is transported); where the current wins,
the upwind slope (the cap travels upstream at the net speed ``|v_n| - u_eff``). This
carves the inescapable "shadow" upstream of an obstacle (matched against its closed
form in the tests) and lets nothing leak anywhere else.

Obstacle regridding: a solver cell is an obstacle if any obstacle cell of the
`strandrisk.bathymetry.load_obstacles` grid overlaps it with positive area
(conservative: never loses an obstacle, grows it by up to one solver cell).
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr

from . import schemes
from .grid import M_PER_DEG, axis_step
from .schema import LAT, LON, TIME, check_currents, from_seconds, obstacles_dataset, to_seconds

__all__ = [
    "SolverSettings",
    "solve_mtr",
    "backward_reachable_tube",
    "regrid_obstacles",
    "Plan",
    "plan_from_solution",
    "policy_thrust",
    "SolutionController",
]

_ACCURACY = {
    "low": ("first", 1),
    "medium": ("weno3", 2),
    "high": ("weno3", 3),
    "very_high": ("weno5", 3),
}


@dataclass(frozen=True)
class SolverSettings:
    """Numerical settings of `solve_mtr` (named presets: `with_accuracy`).

    Attributes
    ----------
    scheme : {"first", "weno3", "weno5"}
        Upwind first-derivative scheme.
    rk_order : {1, 2, 3}
        TVD Runge-Kutta order.
    cfl : float
        CFL number (<= 1 for monotonicity of the first-order parts).
    save_dt_s : float
        Spacing of the saved times in seconds (the horizon is split evenly).
    refine : int
        Solve on the currents' grid refined by this integer factor (bilinear currents).
    target_margin_cells : float
        The frozen target is the cells whose centre lies within ``r + margin * h`` of
        the target centre. 0 (default, the paper's grid target): every frozen centre is
        inside the true disc, so a vessel that follows the plan ends inside it; the
        staircase shrinks the target by ~h/2 on average, so TTR is conservative by
        about h / (2 speed). 0.5 makes the discrete target's mean radius ``r``: an
        unbiased TTR map (first-order convergent), but plans then aim at the disc's
        edge and may graze past it.
    """

    scheme: str = "weno3"
    rk_order: int = 3
    cfl: float = 0.75
    save_dt_s: float = 3600.0
    refine: int = 1
    target_margin_cells: float = 0.0

    @classmethod
    def with_accuracy(cls, accuracy: str, **kwargs) -> "SolverSettings":
        """Preset as hj_reachability names them: low, medium, high (default), very_high."""
        if accuracy not in _ACCURACY:
            raise ValueError(f"unknown accuracy {accuracy!r}; valid: {', '.join(_ACCURACY)}")
        scheme, order = _ACCURACY[accuracy]
        return cls(scheme=scheme, rk_order=order, **kwargs)

    def __post_init__(self):
        if self.scheme not in schemes.HALF_WIDTH:
            raise ValueError(f"SolverSettings.scheme {self.scheme!r} not in "
                             f"{list(schemes.HALF_WIDTH)}")
        if self.rk_order not in (1, 2, 3):
            raise ValueError(f"SolverSettings.rk_order must be 1, 2 or 3, got {self.rk_order}")
        if not 0 < self.cfl <= 1:
            raise ValueError(f"SolverSettings.cfl must be in (0, 1], got {self.cfl}")
        if not self.save_dt_s > 0:
            raise ValueError(f"SolverSettings.save_dt_s must be > 0, got {self.save_dt_s}")
        if not self.target_margin_cells >= 0:
            raise ValueError("SolverSettings.target_margin_cells must be >= 0, got "
                             f"{self.target_margin_cells}")
        if int(self.refine) != self.refine or self.refine < 1:
            raise ValueError(f"SolverSettings.refine must be an integer >= 1, got {self.refine}")


# ------------------------------------------------------------------------ the kernel
def _time_weights(field_t, t):
    """Index ``i`` and weight ``w`` of linear interpolation at ``t`` (clamped to the window).

    ``compare_all`` search: no while loop per stage (the default scan search is one).
    """
    nt = field_t.shape[0]
    i = jnp.clip(jnp.searchsorted(field_t, t, side="right", method="compare_all") - 1,
                 0, nt - 2)
    w = jnp.clip((t - field_t[i]) / (field_t[i + 1] - field_t[i]), 0.0, 1.0)
    return i, w


def _godunov_slope(p_m, p_p, v_n, q_other, ueff):
    """The slope at which the 1-D Godunov flux of the concave H is attained.

    ``H(p) = p v_n + q v_t - ueff |(p, q)|`` on the interval of the one-sided slopes:
    for ``p^- <= p^+`` the maximiser over ``[p^-, p^+]`` -- the interior one
    ``p* = v_n |q| / sqrt(ueff^2 - v_n^2)`` (the heading cancels the normal current)
    when ``|v_n| < ueff``, else the upwind end -- and for ``p^- > p^+`` the minimising end.
    """
    p_star = v_n * jnp.abs(q_other) * jax.lax.rsqrt(jnp.maximum(ueff * ueff - v_n * v_n, 1e-12))
    up = jnp.where(v_n >= ueff, p_p, jnp.where(v_n <= -ueff, p_m, jnp.clip(p_star, p_m, p_p)))
    # p^- > p^+: H(p^+) <= H(p^-)  <=>  (p^+ - p^-) v_n <= ueff (|(p^+, q)| - |(p^-, q)|).
    q2 = q_other * q_other
    norm_p, norm_m = jnp.sqrt(p_p * p_p + q2), jnp.sqrt(p_m * p_m + q2)
    down = jnp.where((p_p - p_m) * v_n <= ueff * (norm_p - norm_m), p_p, p_m)
    return jnp.where(p_m <= p_p, up, down)


def _slopes(J, vx, vy, obstacle, j_high, inv_dx, inv_dy, ueff, scheme, walled):
    """One-sided slopes (s/m); Godunov next to unsafe cells. Returns them and the mask.

    *Unsafe* cells are obstacles and cells whose value exceeds every obstacle-free value
    (``J > j_high``, only reachable from the obstacle cap). Their values never enter a
    WENO stencil or the Lax-Friedrichs dissipation (which would smear the cap into free
    water); on an axis where a cell or its neighbour is unsafe, both one-sided slopes
    are first order and collapse to the Godunov slope, so the cap travels only along
    characteristics: upstream at the net speed ``|v_n| - ueff`` where the current into
    the unsafe set beats the thrust, not at all where the vessel can hold off.
    ``walled`` (static): False skips all of this (no obstacle, so nothing is unsafe).
    """
    fxm, fxp, hxm, hxp = schemes.one_sided_differences(J, 1, scheme)
    fym, fyp, hym, hyp = schemes.one_sided_differences(J, 0, scheme)
    if not walled:
        unsafe = jnp.zeros_like(obstacle)
        return hxm * inv_dx, hxp * inv_dx, hym * inv_dy, hyp * inv_dy, unsafe
    unsafe = obstacle | (J > j_high)
    k = schemes.HALF_WIDTH[scheme]
    near_x = schemes.near_blocked(unsafe, 1, k)
    near_y = schemes.near_blocked(unsafe, 0, k)
    px_m = jnp.where(near_x, fxm, hxm) * inv_dx
    px_p = jnp.where(near_x, fxp, hxp) * inv_dx
    qy_m = jnp.where(near_y, fym, hym) * inv_dy
    qy_p = jnp.where(near_y, fyp, hyp) * inv_dy
    on_x = schemes.near_blocked(unsafe, 1, 1)
    on_y = schemes.near_blocked(unsafe, 0, 1)
    gx = _godunov_slope(px_m, px_p, vx, 0.5 * (qy_m + qy_p), ueff)
    px_m = jnp.where(on_x, gx, px_m)
    px_p = jnp.where(on_x, gx, px_p)
    gy = _godunov_slope(qy_m, qy_p, vy, 0.5 * (px_m + px_p), ueff)
    qy_m = jnp.where(on_y, gy, qy_m)
    qy_p = jnp.where(on_y, gy, qy_p)
    return px_m, px_p, qy_m, qy_p, unsafe


def _descent_slope(s_m, s_p):
    """Slope for the policy: the average, or on a ridge (s^- > 0 > s^+) the steeper side."""
    ridge = (s_m > 0) & (s_p < 0)
    steeper = jnp.where(-s_p > s_m, s_p, s_m)
    return jnp.where(ridge, steeper, 0.5 * (s_m + s_p))


@functools.partial(jax.jit, static_argnames=("scheme", "rk_order"))
def _mtr_kernel(u, v, field_t, save_t, inv_dx, inv_dy, target, obstacle, g0, j_cap, j_high,
                ueff, cfl, *, scheme, rk_order):
    """Backward MTR from ``save_t[-1]``; returns TTR (h), J (h) and the policy slopes.

    ``u, v`` (nt, ny, nx) m/s; ``field_t`` (nt,) and ``save_t`` (ns,) seconds on one
    clock, ``save_t`` evenly spaced; ``inv_dx`` (ny, 1) and ``inv_dy`` 1/m per cell.
    Outputs are on ``save_t`` ascending.

    Layout (each choice measured, see benchmarks/bench_hj.py): a reversed ``scan`` over
    the saved times stacks TTR, J and the slopes straight into ascending order (no
    reversal or post-pass over the whole tube); with no obstacle cell a wall-free copy
    of the solve runs (``lax.cond`` on the traced mask: both live in one executable, so
    adding or removing obstacles does not recompile), which skips the unsafe masks and
    the Godunov slopes, about half of each stage's cost.
    """
    f32 = jnp.float32
    t_end = save_t[-1]
    interval = save_t[1] - save_t[0]
    # CFL: sum over axes of max |dH/dp_i| / h_i, bounded over the whole window.
    rate_max = jnp.max((jnp.abs(u) + ueff) * inv_dx + (jnp.abs(v) + ueff) * inv_dy)
    n_sub = jnp.maximum(1, jnp.ceil(interval * rate_max / cfl)).astype(jnp.int32)
    dtau = interval / n_sub.astype(interval.dtype)
    a_rk, b_rk, c_rk = (jnp.asarray(x, f32) for x in schemes.TVD_RK[rk_order])
    ns = save_t.shape[0]

    def post(J):  # the hard constraint: the cap in obstacles, nothing above it elsewhere
        return jnp.where(obstacle, j_cap, jnp.minimum(J, j_cap))

    def solve(walled):
        def evaluate(J, tau):
            """dJ/dtau and the policy slopes of J at tau."""
            t = t_end - tau
            i, w = _time_weights(field_t, t)
            vx = (1.0 - w) * u[i] + w * u[i + 1]
            vy = (1.0 - w) * v[i] + w * v[i + 1]
            px_m, px_p, qy_m, qy_p, unsafe = _slopes(J, vx, vy, obstacle, j_high, inv_dx,
                                                     inv_dy, ueff, scheme, walled)
            p = 0.5 * (px_m + px_p)
            q = 0.5 * (qy_m + qy_p)
            ham = p * vx + q * vy - ueff * jnp.sqrt(p * p + q * q)
            # Local Lax-Friedrichs: alpha_i >= |dH/dp_i| = |v_i - ueff p_i/|p|| <= |v_i| + ueff.
            diss = (0.5 * (jnp.abs(vx) + ueff) * (px_p - px_m)
                    + 0.5 * (jnp.abs(vy) + ueff) * (qy_p - qy_m))
            dj = jnp.where(target, -1.0, ham + diss)  # l = -1 in T
            if walled:
                dj = jnp.where(obstacle, 0.0, dj)
            off = unsafe | target
            gx = jnp.where(off, 0.0, _descent_slope(px_m, px_p))
            gy = jnp.where(off, 0.0, _descent_slope(qy_m, qy_p))
            return dj, gx, gy

        def step(J, tau, dj=None):
            """One TVD-RK step from tau (``dj``: the first stage's rate, if known)."""
            base = J
            for st in range(rk_order):
                if st > 0 or dj is None:
                    dj = evaluate(J, tau + c_rk[st] * dtau)[0]
                J = post(a_rk[st] * base + b_rk[st] * post(J + dtau * dj))
            return J

        def saved(J, j, gx, gy):
            """Saved time ``j``: D* = t_end + J* - t where J* <= 0 (paper), NaN elsewhere.

            J* in hours (+inf where unsafe) and the policy slopes beside it.
            """
            unsafe = obstacle | (J > j_high)
            ttr = t_end + J - save_t[j]
            ttr_h = jnp.where((J <= 0) & ~unsafe, jnp.maximum(ttr, 0.0) / 3600.0, jnp.nan)
            value_h = jnp.where(unsafe, jnp.inf, J / 3600.0)
            return ttr_h, value_h, gx, gy

        def interval_step(J, j):
            tau0 = (ns - 1 - j).astype(f32) * interval  # saved time j, backward in tau
            # The first stage's evaluation also gives the policy slopes at this saved time.
            dj, gx, gy = evaluate(J, tau0)

            def advance(J):
                J = step(J, tau0, dj)
                return jax.lax.fori_loop(
                    1, n_sub, lambda i, Jc: step(Jc, tau0 + i.astype(f32) * dtau), J)

            # Saved time 0 (t_start) needs only its slopes: no step past it.
            return jax.lax.cond(j > 0, advance, lambda J: J, J), saved(J, j, gx, gy)

        def run(_):
            # reverse=True: the scan starts at t_end and stacks each output at its index,
            # so the tube comes out in ascending time with no reversal or concatenation.
            return jax.lax.scan(interval_step, post(g0), jnp.arange(ns), reverse=True)[1]

        return run

    ttr_h, value_h, gxs, gys = jax.lax.cond(jnp.any(obstacle), solve(True), solve(False), None)
    return ttr_h, value_h, gxs, gys, n_sub


# ---------------------------------------------------------------------- host side
def regrid_obstacles(obstacles, lat, lon) -> np.ndarray:
    """Obstacle mask on the cell-centre axes ``lat``, ``lon`` (any positive-area overlap).

    Parameters
    ----------
    obstacles : xr.Dataset or xr.DataArray
        With a boolean ``obstacle`` on ("lat", "lon"), any regular grid.
    lat, lon : 1-D arrays
        Regular ascending cell-centre axes of the solver grid (degrees).
    """
    ob = obstacles_dataset(obstacles, "solve_mtr")["obstacle"]

    def overlap(src, dst):
        hs = 0.5 * axis_step(src, name="obstacle axis", source="solve_mtr: obstacles")
        hd = 0.5 * (axis_step(dst, name="solver axis") if dst.size > 1 else 1.0)
        tol = 1e-9 * max(hs, hd)
        return ((src[None, :] - hs < dst[:, None] + hd - tol)
                & (src[None, :] + hs > dst[:, None] - hd + tol))

    src_lat, src_lon = ob[LAT].values, ob[LON].values
    if (src_lat.shape == np.shape(lat) and src_lon.shape == np.shape(lon)
            and np.allclose(src_lat, lat) and np.allclose(src_lon, lon)):
        return np.asarray(ob.values, dtype=bool)  # already on the solver grid
    a_lat = overlap(np.asarray(ob[LAT].values, float), np.asarray(lat, float))
    a_lon = overlap(np.asarray(ob[LON].values, float), np.asarray(lon, float))
    m = np.asarray(ob.values, dtype=np.float32)
    return (a_lat.astype(np.float32) @ m @ a_lon.T.astype(np.float32)) > 0


def _refined(currents: xr.Dataset, refine: int) -> xr.Dataset:
    if refine == 1:
        return currents
    lat, lon = currents[LAT].values, currents[LON].values
    new_lat = np.linspace(lat[0], lat[-1], (lat.size - 1) * refine + 1)
    new_lon = np.linspace(lon[0], lon[-1], (lon.size - 1) * refine + 1)
    out = currents[["u", "v"]].interp(lat=new_lat, lon=new_lon)
    for name in ("u", "v"):
        out[name] = out[name].astype(np.float32)
        out[name].attrs = currents[name].attrs
    return out


def _window(currents, t_start, t_end):
    t = currents[TIME].values
    if t.size < 2:
        raise ValueError("solve_mtr: currents need at least 2 times (the horizon)")
    t0 = np.datetime64(t[0] if t_start is None else t_start, "ns")
    t1 = np.datetime64(t[-1] if t_end is None else t_end, "ns")
    if not t0 < t1:
        raise ValueError(f"solve_mtr: need t_start < t_end, got {t0} .. {t1}")
    if t0 < t[0] or t1 > t[-1]:
        raise ValueError(f"solve_mtr: horizon {t0} .. {t1} is longer than the currents "
                         f"({t[0]} .. {t[-1]})")
    i0 = max(int(np.searchsorted(t, t0, side="right")) - 1, 0)
    i1 = min(int(np.searchsorted(t, t1, side="left")), t.size - 1)
    return t0, t1, currents.isel(time=slice(i0, max(i1, i0 + 1) + 1))


def solve_mtr(currents: xr.Dataset, target, *, u_max_mps: float = 0.1, obstacles=None,
              disturbance_mps: float = 0.0, t_start=None, t_end=None,
              settings: SolverSettings | None = None) -> xr.Dataset:
    """Backward HJ-MTR from ``t_end`` to ``t_start`` on the grid of ``currents``.

    Parameters
    ----------
    currents : xr.Dataset
        Canonical currents (`strandrisk.schema`) over the box to solve on.
    target : (lon, lat, radius_deg)
        The target disc, radius measured in degrees (the paper's convention).
    u_max_mps : float
        Thrust speed (> 0).
    obstacles : xr.Dataset or None
        `strandrisk.bathymetry.load_obstacles` output (``obstacle`` on its own grid);
        None solves MTR-no-Obs.
    disturbance_mps : float
        Bound of an adversarial current disturbance, ``0 <= d < u_max`` (robust HJI).
    t_start, t_end : datetime64, optional
        The horizon (default: the currents' first and last times).
    settings : SolverSettings, optional
        Numerics (default ``SolverSettings()``: WENO3, TVD-RK3, CFL 0.75, hourly).

    Returns
    -------
    xr.Dataset
        ``ttr_h`` (hours to reach the target when leaving (lat, lon) at ``time``; NaN
        where it cannot be reached by ``t_end``, in obstacles and inescapable cells),
        ``value`` (J* in hours, +inf where blocked), ``dvalue_dx``/``dvalue_dy``
        (the policy slopes of J*, s/m), ``obstacle`` (the regridded mask), on
        ("time", "lat", "lon"); the settings and target in ``attrs``.

    Raises
    ------
    ValueError
        Before any compilation, on NaN in the currents, ``u_max_mps <= 0``, a
        disturbance outside ``[0, u_max)``, a horizon outside the currents, or a target
        outside the box, inside an obstacle, or smaller than one cell.
    """
    s = settings or SolverSettings()
    # (NaN is checked below on the plain arrays: xarray's isnull costs ~10 ms per solve.)
    check_currents(currents, "solve_mtr: currents", check_nan=False)
    for name in ("u", "v"):
        if np.isnan(currents[name].values).any():
            raise ValueError(f"solve_mtr: currents: variable '{name}' contains NaN")
    if not np.isfinite(u_max_mps) or u_max_mps <= 0:
        raise ValueError(f"solve_mtr: u_max_mps must be > 0, got {u_max_mps}")
    if not 0 <= disturbance_mps < u_max_mps:
        raise ValueError(f"solve_mtr: disturbance_mps must be in [0, u_max_mps), "
                         f"got {disturbance_mps}")
    try:
        t_lon, t_lat, t_r = (float(x) for x in target)
    except (TypeError, ValueError):
        raise ValueError(f"solve_mtr: target must be (lon, lat, radius_deg), "
                         f"got {target!r}") from None
    if not t_r > 0:
        raise ValueError(f"solve_mtr: target radius must be > 0, got {t_r}")
    t0, t1, cur = _window(currents, t_start, t_end)
    cur = _refined(cur, s.refine)
    lat = cur[LAT].values.astype(np.float64)
    lon = cur[LON].values.astype(np.float64)
    dlon, dlat = axis_step(lon, name=LON), axis_step(lat, name=LAT)
    if not (lon[0] <= t_lon <= lon[-1] and lat[0] <= t_lat <= lat[-1]):
        raise ValueError(f"solve_mtr: target ({t_lon}, {t_lat}) is outside the box "
                         f"lon {lon[0]}..{lon[-1]}, lat {lat[0]}..{lat[-1]}")
    LON2, LAT2 = np.meshgrid(lon, lat)
    dist_deg = np.hypot(LON2 - t_lon, LAT2 - t_lat)
    # Arrival is when the front reaches a frozen cell centre (see target_margin_cells).
    # (A centre exactly on the circle is not inside: its cell pokes half out of the disc.)
    h = min(dlon, dlat)
    target_mask = dist_deg <= t_r + (s.target_margin_cells - 1e-6) * h
    if not target_mask.any():
        raise ValueError(f"solve_mtr: target radius {t_r} deg holds no cell centre of the "
                         f"{dlon:g} x {dlat:g} deg grid; refine the grid")
    if obstacles is not None:
        obstacle = regrid_obstacles(obstacles, lat, lon)
        j, i = np.unravel_index(np.argmin(dist_deg), dist_deg.shape)
        if obstacle[j, i] or obstacle[target_mask].all():
            raise ValueError(f"solve_mtr: target ({t_lon}, {t_lat}) lies inside an obstacle")
        target_mask &= ~obstacle
    else:
        obstacle = np.zeros_like(target_mask)

    span_s = float(to_seconds(t1, t0))
    n_save = int(np.ceil(span_s / s.save_dt_s - 1e-9)) + 1
    save_s = np.linspace(0.0, span_s, max(n_save, 2))
    field_s = to_seconds(cur[TIME].values, t0)
    # Terminal cost: distance to the disc as a time at the fastest possible speed, so
    # that its slope matches the slopes of J* on the reachable side of the front (a
    # steeper g would make a strong kink at J* = 0 that the scheme smears into the tube).
    u_arr = np.asarray(cur["u"].values, np.float32)
    v_arr = np.asarray(cur["v"].values, np.float32)
    v_max = float(np.sqrt(np.max(u_arr.astype(np.float64) ** 2 + v_arr.astype(np.float64) ** 2)))
    # (+1 s outside the frozen cells, so that J <= 0 at t_end exactly on the target.)
    g0 = np.where(target_mask, 0.0, np.maximum(dist_deg - t_r, 0.0) * M_PER_DEG
                  / (u_max_mps + v_max) + 1.0).astype(np.float32)
    # The obstacle cap, and the threshold above every obstacle-free value (J <= max g0).
    j_cap = float(2.0 * g0.max() + span_s + 3600.0)
    j_high = float(g0.max() + 0.25 * (j_cap - g0.max()))
    inv_dx = 1.0 / (dlon * M_PER_DEG * np.cos(np.deg2rad(lat)))[:, None]
    inv_dy = 1.0 / (dlat * M_PER_DEG)

    f32 = jnp.float32
    ttr_h, value_h, gxs, gys, n_sub = _mtr_kernel(
        jnp.asarray(u_arr), jnp.asarray(v_arr),
        jnp.asarray(field_s, f32), jnp.asarray(save_s, f32), jnp.asarray(inv_dx, f32),
        f32(inv_dy), jnp.asarray(target_mask), jnp.asarray(obstacle), jnp.asarray(g0),
        f32(j_cap), f32(j_high), f32(u_max_mps - disturbance_mps), f32(s.cfl),
        scheme=s.scheme, rk_order=s.rk_order)
    dims = (TIME, LAT, LON)
    ds = xr.Dataset(
        {
            "ttr_h": (dims, np.asarray(ttr_h),
                      {"units": "h", "long_name": "safe time to reach the target (D*)"}),
            "value": (dims, np.asarray(value_h),
                      {"units": "h", "long_name": "J*: arrival time minus t_end where <= 0; "
                       "+inf in obstacles and inescapable cells"}),
            "dvalue_dx": (dims, np.asarray(gxs),
                          {"units": "s m-1", "long_name": "eastward slope of J* for the policy"}),
            "dvalue_dy": (dims, np.asarray(gys),
                          {"units": "s m-1", "long_name": "northward slope of J* for the policy"}),
            "obstacle": ((LAT, LON), obstacle, {"long_name": "obstacle cells on the solver grid"}),
        },
        coords={TIME: from_seconds(save_s, t0), LAT: lat, LON: lon},
        attrs={
            "target_lon": t_lon, "target_lat": t_lat, "target_radius_deg": t_r,
            "u_max_mps": float(u_max_mps), "disturbance_mps": float(disturbance_mps),
            "obstacles": int(obstacles is not None), "t_end": str(t1),
            "substeps_per_save": int(n_sub),
            **{f"solver_{k}": v for k, v in asdict(s).items()},
        },
    )
    return ds


def backward_reachable_tube(ds: xr.Dataset) -> xr.DataArray:
    """Boolean BRT: (lat, lon) cells from which the target is reached by t_end, per time."""
    return ds["ttr_h"].notnull().rename("reachable")


from .policy import (  # noqa: E402  (re-export)
    Plan,
    SolutionController,
    plan_from_solution,
    policy_thrust,
)
