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
(u_max + max|v|)`` (raised near the edge, below), so ``J <= 0`` is exactly the
reachable set.

Target (signed distance, the default; `SolverSettings.target_margin_cells`). The
frozen cells are those whose centre lies strictly inside the disc. A grid cannot put
the front on the disc's edge by freezing cells at ``D* = 0``: the front would start
from the staircase of frozen centres, on average h/2 inside the edge, and every TTR
would be late by about h / (2 ground speed) (the old default, kept as
``target_margin_cells=0``). Instead each frozen cell holds the linear extension of
the exact J* through the edge,

    J = phi / sigma - tau,      sigma = (u_max - d) - v(x, t) . n,

with ``phi <= 0`` its signed distance to the edge (metres, to first order from the
degree-disc's level function) and ``n`` the edge's outward unit normal. Near a straight
edge J* = distance / sigma outside: the best heading (straight at the edge) closes it
at ``sigma``, and ``grad J* = n / sigma`` solves ``v . grad J - (u_max - d) |grad J| =
-1``. So the cells outside see a value whose zero level is the true edge, and first-
order upwinding across it is exact for that linear profile: no staircase bias. The
cells step with ``l = -1`` and are reset to the formula after every step (it follows
the currents at the target in time). Two guards keep the extension from ever making a
cell reachable that is not:

* where ``sigma < sigma_min`` (default a quarter of the thrust) the slope ``1 / sigma``
  tapers to ``sigma / sigma_min^2`` and to 0 where ``sigma <= 0``: where the current
  leaves the disc as fast as the vessel can enter nothing arrives through the edge, and
  a steep negative extension there would leak into the cells outside through the
  Lax-Friedrichs dissipation. The taper errs late, never early.
* the terminal cost outside is raised to the same extension, ``max(g, phi / sigma +
  1 s)``: else the jump from the flat ``g`` down to the (negative) frozen values at
  ``t_end`` is smeared outward and the cells beside the edge count as reached at once
  for a day or more of the horizon (measured).

Measured against the Zermelo closed form (tests/test_reachability.py,
benchmarks/bench_hj.py): median |TTR error| 0.03 h and p90 1.1 h at 1.39 km over six
currents from 0.3x to 2x the thrust (the staircase: 1.3 h, 3.9 h, mean +2.0 h), order
1.3-1.6 in the mean |error| (1.8-2.1 on a weak current).

Why a vessel that follows the plan ends inside the true disc. The policy slopes are
kept in the frozen cells (they are zeroed only for the staircase), so the heading
``-grad J`` is defined on both sides of the edge: outside, near the edge, it is
``-n``, the heading that closes the edge at ``sigma > 0`` wherever the map says the
start is reachable through there; inside it points inward too (``grad (phi / sigma)``
has the radial component ``1 / sigma > 0``). Where the interpolated slope vanishes
(the value is flat: the disc's centre, all four corners blocked) `policy_thrust` heads
for the centre. Along the plan J decreases at rate 1 (``dJ/dt = -1`` on the optimal
path, the HJ equation) and its zero level is the true edge, so the vessel reaches
``D* = 0`` on or inside the true edge: the simulator's arrival test
(``hypot(dlon, dlat) <= r``) fires there, not at a grid staircase that may lie
outside the disc (``target_margin_cells=0.5``: plans aim at the staircase and may graze
past). With ``target_margin_cells=0`` the staircase lies inside the disc, arrival is
as safe, but the map is late. This is the continuum argument; the discrete map errs
(late, mostly) beside the edge where the current leaves the disc, so it is checked by
flying: the closed-loop test flies the plan from starts one cell outside the disc all
round (current tangent included) and uniform in the box, currents 0.3-1.6x the
thrust: all 275 reachable starts arrive inside the disc within one step + 3 % of the
closed-form time. The map's own time is within max(one step, 3 %) of the flown arrival
for 172 of them at 2.78 km; the misses are starts beside the outflow edge, where TTR
rises by up to 1 / sigma x h per cell (~40 h per 1.39 km cell at sigma = 0.01 m/s), so
a bilinear read of any grid map misses there. They are halved by each doubling of
``refine`` (flown: 49 %, 27 %, 11 % of the starts at 2.78, 1.39, 0.69 km; order 1.0,
tests/test_reachability.py). (At a current equal to the thrust, or twice it, a few
starts were seen to arrive hours late or be swept past: docs/known-limits.md.)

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
form in the tests) and lets nothing leak anywhere else. This walled scheme costs ~2x
the wall-free one per cell; where the unsafe cells fit in a fixed window (a third of
the box a side) it runs there only, and the wall-free scheme elsewhere.

Three guards keep the cap out of the free cells' values (issue 20: without them the
value ran away beside obstacles, J down to -1e19 h, TTR 0 up to 1.4 deg from the disc,
phantom targets that pulled MTR ashore on a perfect forecast):

* the tangential slope that one axis's Godunov maximiser sees comes from the other
  axis's free sides only (`_free_side_slope`): a cap slope there moved the maximiser
  to the cap too, and in a concave corner ``H = P v_x + Q v_y - ueff |(P, Q)|`` of two
  cap slopes fell without bound;
* the walled band (masks and free sides) surrounds every cell above the plain
  terminal's maximum (``j_wall``), not only those above ``j_high``: a shadow smeared
  below ``j_high`` is still no obstacle-free value, and WENO stencils across it gave a
  corridor between two shoals' shadows a steep false slope;
* no ghost cell at the box edge lies below its edge cell (`schemes._pad_linear`): a
  linear ghost through a capped neighbour, or at an outflow edge whose inner cell
  rises, dragged the edge cell down with it.

Obstacle regridding: a solver cell is an obstacle if any obstacle cell of the
`strandrisk.fields.bathymetry.load_obstacles` grid overlaps it with positive area
(conservative: never loses an obstacle, grows it by up to one solver cell).
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr

from ..fields.grid import M_PER_DEG, axis_step
from ..fields.schema import (
    LAT,
    LON,
    TIME,
    bracket,
    check_currents,
    from_seconds,
    obstacles_dataset,
    to_seconds,
)
from . import hazard_cost, schemes, target_edge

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

RAMP = 2.0  # hazard: cells over which the terminal budget ramps up (see hazard_cost)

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
    target_margin_cells : float or None
        None (default): the signed-distance target (module docstring, "Target"): the
        frozen cells are those whose centre lies inside the disc, holding the exact
        J*'s linear extension, so that ``D* = 0`` on the true edge: an unbiased TTR
        map, and plans that end inside the disc. A number selects the old staircase
        target, kept for comparison: the cells whose centre lies within
        ``r + margin * h`` of the centre, frozen at ``D* = 0``. 0 (the paper's grid
        target): a vessel that follows the plan ends inside the disc, but the staircase
        shrinks the target by ~h/2 on average, so TTR is late by about
        h / (2 speed). 0.5 makes the staircase's mean radius ``r``: on average unbiased,
        but plans then aim at the staircase's edge and may graze past the disc.
    target_sigma_min : float
        Signed-distance target only: the least normal entry speed of the frozen
        values, as a fraction of the thrust (``sigma_min`` of the module docstring).
    """

    scheme: str = "weno3"
    rk_order: int = 3
    cfl: float = 0.75
    save_dt_s: float = 3600.0
    refine: int = 1
    target_margin_cells: float | None = None
    target_sigma_min: float = 0.25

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
        if self.target_margin_cells is not None and not self.target_margin_cells >= 0:
            raise ValueError("SolverSettings.target_margin_cells must be None or >= 0, got "
                             f"{self.target_margin_cells}")
        if not 0 < self.target_sigma_min <= 1:
            raise ValueError("SolverSettings.target_sigma_min must be in (0, 1], got "
                             f"{self.target_sigma_min}")
        if int(self.refine) != self.refine or self.refine < 1:
            raise ValueError(f"SolverSettings.refine must be an integer >= 1, got {self.refine}")


# ------------------------------------------------------------------------ the kernel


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


def _wall_masks(unsafe, k, margin):
    """The masks of `_slopes` from the unsafe cells grown by ``margin`` cells.

    Parameters
    ----------
    unsafe : (ny, nx) bool array
        Obstacles and cells above every obstacle-free value.
    k : int
        Half width of the scheme's stencil.
    margin : int
        Cells the unsafe set is grown by on both axes (a box) before the masks are
        taken: 0 gives the masks of ``unsafe`` itself.

    Returns
    -------
    near_x, near_y, on_x, on_y : (ny, nx) bool arrays
        Within ``k`` (``near``: first-order slopes) or 1 (``on``: Godunov slopes) cells
        along the axis of a grown unsafe cell.
    """
    grow_y = schemes.near_blocked(unsafe, 0, margin) if margin else unsafe
    grow_x = schemes.near_blocked(unsafe, 1, margin) if margin else unsafe
    return (schemes.near_blocked(grow_y, 1, k + margin),
            schemes.near_blocked(grow_x, 0, k + margin),
            schemes.near_blocked(grow_y, 1, 1 + margin),
            schemes.near_blocked(grow_x, 0, 1 + margin))


def _free_side_slope(s_m, s_p, unsafe_m, unsafe_p):
    """The slope of one axis as the other axis's Godunov slope sees it: free sides only.

    A one-sided slope toward an unsafe neighbour holds the obstacle cap (``(j_cap - J) /
    h``, ~1e3-1e6 x any real slope). Fed to `_godunov_slope` as the tangential slope of
    the other axis, it moves that axis's maximiser ``p*`` to the cap's end too, and the
    pair of cap slopes gives ``H = P v_x + Q v_y - ueff |(P, Q)|``, hugely negative
    wherever the current into the corner is weaker than the thrust: the cell drops far
    below every neighbour (the scheme loses monotonicity: raising the cap lowers J) and
    the drop spreads as a phantom target (issue 20: J to -1e19 h among one-cell shoals).
    The vessel never heads into an unsafe cell by choice, so only the free sides' slopes
    describe the headings it can take: their average, the one free side, or 0 in a
    one-cell channel (then the other axis sees the thrust left over after cancelling the
    cross-current, ``sqrt(ueff^2 - v^2)``).
    """
    return jnp.where(unsafe_m, jnp.where(unsafe_p, 0.0, s_p),
                     jnp.where(unsafe_p, s_m, 0.5 * (s_m + s_p)))


def _neighbours_unsafe(P, shape, j_wall):
    """West, east, south and north neighbours above ``j_wall`` (obstacles included).

    ``P`` is the padded field of `_slopes`, ``shape`` its interior's: ghost cells are
    linear extrapolations, so beyond an obstacle on the box edge they read unsafe too.
    """
    ny, nx = shape
    k0, k1 = (P.shape[0] - ny) // 2, (P.shape[1] - nx) // 2

    def at(dy, dx):
        return jax.lax.slice(P, (k0 + dy, k1 + dx), (k0 + dy + ny, k1 + dx + nx)) > j_wall

    return at(0, -1), at(0, 1), at(-1, 0), at(1, 0)


def _slopes(P, vx, vy, masks, inv_dx, inv_dy, ueff, scheme, j_wall=None):
    """One-sided slopes (s/m) of the padded field ``P``; Godunov next to unsafe cells.

    ``P`` is `schemes.pad_linear_2d` of J (or a window of it, ghost ring included) with
    the scheme's half width; the slopes are on its interior. *Unsafe* cells are
    obstacles and cells whose value exceeds every obstacle-free value (``J > j_high``,
    only reachable from the obstacle cap). Their values never enter a WENO stencil or
    the Lax-Friedrichs dissipation (which would smear the cap into free water); on an
    axis where a cell or its neighbour is unsafe, both one-sided slopes are first order
    and collapse to the Godunov slope, so the cap travels only along characteristics:
    upstream at the net speed ``|v_n| - ueff`` where the current into the unsafe set
    beats the thrust, not at all where the vessel can hold off.
    ``masks``: `_wall_masks` (None: nothing unsafe here, all of this skipped).
    ``j_wall``: with masks, the threshold above which a neighbour counts as a wall for
    the other axis's tangential slope (`_free_side_slope`).
    """
    fxm, fxp, hxm, hxp = schemes.one_sided_differences(P, 1, scheme, padded=True)
    fym, fyp, hym, hyp = schemes.one_sided_differences(P, 0, scheme, padded=True)
    if masks is None:
        return hxm * inv_dx, hxp * inv_dx, hym * inv_dy, hyp * inv_dy
    near_x, near_y, on_x, on_y = masks
    px_m = jnp.where(near_x, fxm, hxm) * inv_dx
    px_p = jnp.where(near_x, fxp, hxp) * inv_dx
    qy_m = jnp.where(near_y, fym, hym) * inv_dy
    qy_p = jnp.where(near_y, fyp, hyp) * inv_dy
    w_un, e_un, s_un, n_un = _neighbours_unsafe(P, px_m.shape, j_wall)
    q_free = _free_side_slope(qy_m, qy_p, s_un, n_un)
    gx = _godunov_slope(px_m, px_p, vx, q_free, ueff)
    gy = _godunov_slope(qy_m, qy_p, vy,
                        _free_side_slope(jnp.where(on_x, gx, px_m), jnp.where(on_x, gx, px_p),
                                         w_un, e_un), ueff)
    # x again, at the y slope the Hamiltonian is evaluated with: the maximiser p* above
    # assumed the free sides' average, and where y's Godunov then takes another slope
    # (its upwind end: the current beats the thrust along y) H(p*, q) is no maximum
    # over x any more. At a cell lower than all its neighbours (p^- <= 0 <= p^+,
    # q^- <= 0 <= q^+) H(p*(q_avg), 0) = |p*| (|v_x| - ueff) < 0 where H(0, 0) = 0: the
    # cell fell at a constant rate below every neighbour and the drop spread as a
    # phantom target (issue 20: one shoal on the box's edge beside an outflow edge made
    # 9 cells reachable that are not without it).
    gx = _godunov_slope(px_m, px_p, vx, jnp.where(on_y, gy, q_free), ueff)
    px_m = jnp.where(on_x, gx, px_m)
    px_p = jnp.where(on_x, gx, px_p)
    qy_m = jnp.where(on_y, gy, qy_m)
    qy_p = jnp.where(on_y, gy, qy_p)
    return px_m, px_p, qy_m, qy_p


def _padded(J, k):
    """`schemes.pad_linear_2d` of J: the ghost rings of both axes in one array.

    XLA writes it once per stage and the stencils of both axes read offsets of it, in
    place of a one-axis pad per axis whose x-axis ``concatenate`` was fused into the
    stage loop (interleaved A/B, min of 15: zermelo kernel 0.87-0.91x, bit-identical
    results). The barrier keeps that layout (without it: 1.02-1.04x, within noise).
    No ghost lies below its edge cell (``floor``: `schemes._pad_linear`), else a value
    that rises inside an outflow edge runs away below every target value.
    """
    return jax.lax.optimization_barrier(schemes.pad_linear_2d(J, k, floor=True))


def _window_shape(shape):
    """The static window that the walled scheme is confined to, or None.

    Where every unsafe cell fits in the window with a guard ring (`_window_start`),
    the walled scheme (masks and Godunov slopes, ~2x the wall-free cost per cell)
    runs on the window only and the wall-free scheme on the grid. A side of
    ``max(32, n // 3)`` cells, static per grid shape (no recompile when the obstacles
    or the forecast change); None (the walled scheme on the whole grid) where that is
    more than half the grid on an axis, as the window's fixed costs would then
    outweigh what it saves. On the bench's gyre+obstacle problem the unsafe set spans
    at most 38 x 15 cells of the 200 x 200 grid (window 66 x 66).
    """
    side = [max(32, n // 3) for n in shape]
    if any(w > n // 2 for w, n in zip(side, shape, strict=True)):
        return None
    return tuple(side)


def _window_start(unsafe, win, guard):
    """Where a ``win`` window holds every unsafe cell ``guard`` cells from its edges.

    Returns ``(r0, c0, fits)``: the window's first row and column (centred on the
    unsafe cells' bounding box, clamped to the grid) and whether every unsafe cell
    lies at least ``guard`` cells inside each window edge that is not a grid edge.
    """
    def axis(any_unsafe, w):
        n = any_unsafe.shape[0]
        idx = jnp.arange(n)
        lo = jnp.min(jnp.where(any_unsafe, idx, n))
        hi = jnp.max(jnp.where(any_unsafe, idx, -1))
        start = jnp.clip((lo + hi + 1) // 2 - w // 2, 0, n - w)
        ok = (((lo - start >= guard) | (start == 0))
              & ((start + w - 1 - hi >= guard) | (start + w == n)))
        return start, ok

    r0, ok_r = axis(jnp.any(unsafe, axis=1), win[0])
    c0, ok_c = axis(jnp.any(unsafe, axis=0), win[1])
    return r0, c0, ok_r & ok_c


def _descent_slope(s_m, s_p):
    """Slope for the policy: the average, or on a ridge (s^- > 0 > s^+) the steeper side."""
    ridge = (s_m > 0) & (s_p < 0)
    steeper = jnp.where(-s_p > s_m, s_p, s_m)
    return jnp.where(ridge, steeper, 0.5 * (s_m + s_p))


#: XLA CPU fast math for the kernel only, keeping IEEE infinities and NaNs (the value
#: and TTR use them): reassociation and reciprocal division, ~12 % faster per solve, TTR
#: within 1e-4 h of the strict build (benchmarks/bench_hj.py).
_KERNEL_COMPILER_OPTIONS = {
    "xla_cpu_enable_fast_math": True,
    "xla_cpu_fast_math_honor_infs": True,
    "xla_cpu_fast_math_honor_nans": True,
}


@functools.partial(jax.jit, static_argnames=("scheme", "rk_order", "policy"),
                   compiler_options=_KERNEL_COMPILER_OPTIONS)
def _mtr_kernel(u, v, field_t, save_t, inv_dx, inv_dy, target, obstacle, g0, j_cap, j_high,
                j_wall, ueff, cfl, tgt_geom, u_edge, v_edge, sigma_min, target_slopes,
                hazard_rate=None,
                hazard_t=None, *, scheme, rk_order, policy=True):
    """Backward MTR from ``save_t[-1]``; returns TTR (h), J (h) and the policy slopes.

    ``tgt_geom`` (3, ny, nx): the frozen cells' signed distance to the disc edge (m,
    <= 0; all 0 for the old staircase target) and the edge's outward unit normal
    (east, north); the frozen value is ``phi / max(ueff - v . n, sigma_min) - tau``
    (`target_edge.frozen_value`), ``v`` interpolated in time from ``u_edge, v_edge``:
    the currents with the frozen cells' read on the disc's edge
    (`target_edge.edge_fields`). ``target_slopes`` (traced bool): keep the policy
    slopes in the frozen cells (signed-distance target) or zero them (staircase).

    ``policy`` (static) False: no slopes (None in their place), TTR and J only.

    ``u, v`` (nt, ny, nx) m/s; ``field_t`` (nt,) and ``save_t`` (ns,) seconds on one
    clock, ``save_t`` evenly spaced; ``inv_dx`` (ny, 1) and ``inv_dy`` 1/m per cell.
    Outputs are on ``save_t`` ascending.

    Layout (each choice measured, see benchmarks/bench_hj.py): a reversed ``scan`` over
    the saved times stacks TTR, J and the slopes straight into ascending order (no
    reversal or post-pass over the whole tube); with no obstacle cell a wall-free copy
    of the solve runs (``lax.cond`` on the traced mask: both live in one executable, so
    adding or removing obstacles does not recompile), which skips the unsafe masks and
    the Godunov slopes. The walled copy builds its masks once per step, not per stage,
    and confines them to a window around the unsafe cells where those fit in it
    (`step_windowed`; interleaved A/B, min of 20: gyre kernel 0.73-0.85x of the
    whole-grid walled step, TTR within 4e-5 h of it, the same reachable set).
    """
    t_end = save_t[-1]
    interval = save_t[1] - save_t[0]
    # CFL: sum over axes of max |dH/dp_i| / h_i, bounded over the whole window.
    rate_max = jnp.max((jnp.abs(u) + ueff) * inv_dx + (jnp.abs(v) + ueff) * inv_dy)
    n_sub = jnp.maximum(1, jnp.ceil(interval * rate_max / cfl)).astype(jnp.int32)
    kern = _Kernel(
        u=u, v=v, field_t=field_t, save_t=save_t, inv_dx=inv_dx, inv_dy=inv_dy,
        target=target, obstacle=obstacle, j_cap=j_cap, j_high=j_high, j_wall=j_wall,
        ueff=ueff, tgt_geom=tgt_geom, u_edge=u_edge, v_edge=v_edge, sigma_min=sigma_min,
        target_slopes=target_slopes,
        cost_at=hazard_cost.running_cost_at(hazard_rate, hazard_t),  # None: no running cost
        scheme=scheme, rk_order=rk_order, policy=policy, t_end=t_end, interval=interval,
        n_sub=n_sub, dtau=interval / n_sub.astype(interval.dtype))
    out = jax.lax.cond(jnp.any(obstacle), functools.partial(kern.run, True),
                       functools.partial(kern.run, False), g0)
    ttr_h, value_h, gxs, gys = out if policy else (*out, None, None)
    return ttr_h, value_h, gxs, gys, n_sub


class _Kernel:
    """The stages of `_mtr_kernel`, traced once per compile: the upwind Hamiltonian
    (`rate`), the obstacle and target masking (`post`, `frozen`), the time step
    (`step_full`, `step_windowed`, `step`) and the saved outputs (`saved`, `run`).

    Every attribute is a traced array or a static setting of the kernel's call.
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)
        self.k = schemes.HALF_WIDTH[self.scheme]
        self.win = _window_shape(self.obstacle.shape)
        self.a_rk, self.b_rk, self.c_rk = (jnp.asarray(x, jnp.float32)
                                           for x in schemes.TVD_RK[self.rk_order])

    # ------------------------------------------------- obstacle and target masking
    def post(self, J):
        """The hard constraint: the cap in obstacles, nothing above it elsewhere."""
        return jnp.where(self.obstacle, self.j_cap, jnp.minimum(J, self.j_cap))

    def currents_at(self, t, edge=False):
        """The currents at ``t``; ``edge``: with the frozen cells' read on the disc's
        edge (`target_edge.edge_fields`), what their extension's ``sigma`` takes.
        """
        u, v = (self.u_edge, self.v_edge) if edge else (self.u, self.v)
        i, w = schemes.time_weights(self.field_t, t)
        return (1.0 - w) * u[i] + w * u[i + 1], (1.0 - w) * v[i] + w * v[i + 1]

    def frozen(self, J, tau):
        """J with the frozen cells set to their value at ``tau`` (`target_edge.frozen_value`).

        With a running cost the sub-cell way in from the edge costs ``1 + w h`` per
        second too: the scheme charges it over the whole cell outside, so the extension
        inside is scaled alike (else every route pays ``w h`` x the sub-cell time twice).
        """
        t = self.t_end - tau
        vx, vy = self.currents_at(t, edge=True)
        phi, n_x, n_y = self.tgt_geom[0], self.tgt_geom[1], self.tgt_geom[2]
        ext = target_edge.frozen_value(phi, n_x, n_y, vx, vy, self.ueff, self.sigma_min,
                                       0.0)  # s, <= 0
        lc = self.cost_at(t)
        if lc is not None:
            ext = ext * (1.0 + lc)
        return jnp.where(self.target, ext - tau, J)

    # ------------------------------------------------------ the upwind Hamiltonian
    def rate(self, P, vx, vy, masks, tgt, obs, inv_dx_, lc=None):
        """dJ/dtau from the padded J ``P``; ``obs`` None: no obstacle cell in there."""
        ueff = self.ueff
        px_m, px_p, qy_m, qy_p = _slopes(P, vx, vy, masks, inv_dx_, self.inv_dy, ueff,
                                         self.scheme, self.j_wall)
        p = 0.5 * (px_m + px_p)
        q = 0.5 * (qy_m + qy_p)
        ham = p * vx + q * vy - ueff * jnp.sqrt(p * p + q * q)
        # Local Lax-Friedrichs: alpha_i >= |dH/dp_i| = |v_i - ueff p_i/|p|| <= |v_i| + ueff.
        diss = (0.5 * (jnp.abs(vx) + ueff) * (px_p - px_m)
                + 0.5 * (jnp.abs(vy) + ueff) * (qy_p - qy_m))
        dj = jnp.where(tgt, -1.0, hazard_cost.with_running_cost(ham + diss, lc))  # l = -1 in T
        return dj if obs is None else jnp.where(obs, 0.0, dj)

    def policy_slopes(self, P, vx, vy, masks, off):
        """The saved policy slopes: first order (Godunov next to unsafe cells)."""
        px_m, px_p, qy_m, qy_p = _slopes(P, vx, vy, masks, self.inv_dx, self.inv_dy,
                                         self.ueff, "first", self.j_wall)
        return (jnp.where(off, 0.0, _descent_slope(px_m, px_p)),
                jnp.where(off, 0.0, _descent_slope(qy_m, qy_p)))

    # ---------------------------------------------------------------- the time step
    def _stage_time(self, tau, st):
        t = self.t_end - (tau + self.c_rk[st] * self.dtau)
        return self.currents_at(t), self.cost_at(t)  # l = w h outside T

    def step_full(self, J, tau, walled):
        """One TVD-RK step from tau, the walled scheme (if any) on the whole grid."""
        base = J
        masks = None
        if walled:
            # The unsafe set of the step's start, grown by one cell: within one step
            # (CFL < 1) the cap moves less than a cell, so this covers every stage,
            # and the masks are built once per step instead of once per stage
            # (interleaved A/B, min of 15: gyre kernel 0.86x; TTR within 1.5e-5 h of
            # the per-stage masks, the same reachable set).
            masks = _wall_masks(self.obstacle | (J > self.j_wall), self.k, 1)
        def stage(st, J):
            (vx, vy), lc = self._stage_time(tau, st)
            dj = self.rate(_padded(J, self.k), vx, vy, masks, self.target,
                           self.obstacle if walled else None, self.inv_dx, lc)
            # The convex combination of two constrained fields is constrained: no
            # second post (a ``minimum`` after it splits XLA's fusion, 2-10x slower).
            return self.a_rk[st] * base + self.b_rk[st] * self.post(J + self.dtau * dj)

        return self._stages(stage, J)

    def _window_slicers(self, r0, c0):
        """Slicers of the window at (r0, c0): the field, its padded copy, inv_dx."""
        win = self.win

        def cut(x):
            return jax.lax.dynamic_slice(x, (r0, c0), win)

        def cut_padded(P, kk):
            return jax.lax.dynamic_slice(P, (r0, c0), (win[0] + 2 * kk, win[1] + 2 * kk))

        return cut, cut_padded, jax.lax.dynamic_slice(self.inv_dx, (r0, 0), (win[0], 1))

    @staticmethod
    def _paste(full, part, r0, c0, fits):
        """``full`` with ``part`` written at (r0, c0); ``fits`` (traced) is True here.

        The ``cond`` is a fusion boundary: with a plain ``dynamic_update_slice`` XLA
        fuses the whole-grid computation of ``full`` and the window's into one loop
        over the grid that branches per cell (gyre kernel 2.3x slower than without a
        window); here ``full`` is written once and ``part`` copied in place.
        """
        return jax.lax.cond(fits, lambda f, p: jax.lax.dynamic_update_slice(f, p, (r0, c0)),
                            lambda f, p: f, full, part)

    def step_windowed(self, J, tau, r0, c0, fits):
        """`step_full`'s walled step with the walled scheme confined to the window.

        Every unsafe cell lies ``k + 2`` cells inside the window (`_window_start`):
        the cells whose masks are set (within ``k + 1`` of the grown unsafe set) are
        inside it, and the wall-free scheme outside reads no unsafe value during the
        step. The window's results replace the wall-free ones there after every
        stage. (Running the whole step on the window plus a ``3 k`` ring and pasting
        once per step measured no faster: 0.75-0.90x against 0.73-0.85x.)
        """
        k, a_rk, b_rk, j_cap = self.k, self.a_rk, self.b_rk, self.j_cap
        cut, cut_padded, inv_dx_w = self._window_slicers(r0, c0)
        base, base_w = J, cut(J)
        obs_w, tgt_w = cut(self.obstacle), cut(self.target)
        masks = _wall_masks(cut(self.obstacle | (J > self.j_wall)), k, 1)
        def stage(st, J):
            (vx, vy), lc = self._stage_time(tau, st)
            P = _padded(J, k)
            dj = self.rate(P, vx, vy, None, self.target, None, self.inv_dx, lc)
            dj_w = self.rate(cut_padded(P, k), cut(vx), cut(vy), masks, tgt_w, obs_w,
                             inv_dx_w, hazard_cost.cut_cost(cut, lc))
            J_w = a_rk[st] * base_w + b_rk[st] * jnp.where(
                obs_w, j_cap, jnp.minimum(cut(J) + self.dtau * dj_w, j_cap))
            J = a_rk[st] * base + b_rk[st] * self.post(J + self.dtau * dj)
            return self._paste(J, J_w, r0, c0, fits)

        return self._stages(stage, J)

    def _stages(self, stage, J):
        """The RK stages as one ``fori_loop``: one traced stage, not ``rk_order`` copies.

        XLA compiles each stage's WENO slopes once (issue 23): the kernel's first call
        at 81 x 81 took 4.5 s -> 2.6 s (value only) and 5.0 -> 3.6 s (with the policy),
        bench_hj's gyre and mission box alike; TTR and J bit for bit the unrolled
        stages', warm solves within the noise (interleaved A/B: 0.96-1.04x).
        """
        if self.rk_order == 1:
            return stage(0, J)
        return jax.lax.fori_loop(0, self.rk_order, stage, J)

    def step(self, J, tau, walled):
        """One TVD-RK step from tau (windowed where the unsafe cells fit, see above).

        Inside the target the stages integrate ``l = -1``; the step then resets the
        frozen cells to their value at ``tau + dtau`` (which moves with the currents
        at the target, `target_edge.frozen_value`).
        """
        if not walled or self.win is None:
            return self.frozen(self.step_full(J, tau, walled), tau + self.dtau)
        r0, c0, fits = _window_start(self.obstacle | (J > self.j_wall), self.win, self.k + 2)
        return self.frozen(
            jax.lax.cond(fits, lambda J: self.step_windowed(J, tau, r0, c0, fits),
                         lambda J: self.step_full(J, tau, walled), J), tau + self.dtau)

    # ------------------------------------------------------------- saved outputs
    def saved(self, J, j, walled):
        """Saved time ``j``: D* = t_end + J* - t where J* <= 0 (paper), NaN elsewhere.

        J* in hours (+inf where unsafe) and the policy slopes beside it: first-order
        one-sided slopes (Godunov next to unsafe cells, as in the scheme) through
        `_descent_slope`. (The scheme's WENO slopes here cost as much as a stage.)
        """
        vx, vy = self.currents_at(self.save_t[j])
        unsafe = self.obstacle | (J > self.j_high)
        off = unsafe | (self.target & ~self.target_slopes)
        # The walled policy slopes cost ~25 % of the gyre+obstacle kernel; a window
        # here as in `step_windowed` (wall-free slopes on the grid, pasted over by
        # the window's) measured slower still, 1.06-1.07x: the copies and ``cond``
        # cost more than the first-order Godunov slopes they save.
        ttr = self.t_end + J - self.save_t[j]
        ttr_h = jnp.where((J <= 0) & ~unsafe, jnp.maximum(ttr, 0.0) / 3600.0, jnp.nan)
        value_h = jnp.where(unsafe, jnp.inf, J / 3600.0)
        if not self.policy:
            return ttr_h, value_h
        masks = _wall_masks(self.obstacle | (J > self.j_wall), 1, 0) if walled else None
        gx, gy = self.policy_slopes(_padded(J, 1), vx, vy, masks, off)
        return ttr_h, value_h, gx, gy

    def run(self, walled, g0):
        """The tube from ``g0`` at t_end back to the first saved time."""
        ns = self.save_t.shape[0]

        def interval_step(J, j):
            tau0 = (ns - 1 - j).astype(jnp.float32) * self.interval  # saved time j, in tau

            def advance(J):
                return jax.lax.fori_loop(
                    0, self.n_sub,
                    lambda i, Jc: self.step(Jc, tau0 + i.astype(jnp.float32) * self.dtau,
                                            walled), J)

            # Saved time 0 (t_start) needs only its outputs: no step past it.
            return jax.lax.cond(j > 0, advance, lambda J: J, J), self.saved(J, j, walled)

        # reverse=True: the scan starts at t_end and stacks each output at its index,
        # so the tube comes out in ascending time with no reversal or concatenation.
        return jax.lax.scan(interval_step, self.frozen(self.post(g0), jnp.float32(0.0)),
                            jnp.arange(ns), reverse=True)[1]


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
    steps = bracket(t, t0, t1)  # t0 < t1 <= t[-1]: it starts at most at t.size - 2
    steps = slice(steps.start, max(steps.stop, steps.start + 2))  # the kernel needs two
    return t0, t1, currents.isel(time=steps)


def solve_mtr(currents: xr.Dataset, target, *, u_max_mps: float = 0.1, obstacles=None,
              disturbance_mps: float = 0.0, t_start=None, t_end=None,
              settings: SolverSettings | None = None, policy: bool = True,
              hazard=None, hazard_weight: float = 0.0) -> xr.Dataset:
    """Backward HJ-MTR from ``t_end`` to ``t_start`` on the grid of ``currents``.

    Parameters
    ----------
    currents : xr.Dataset
        Canonical currents (`strandrisk.fields.schema`) over the box to solve on.
    target : (lon, lat, radius_deg)
        The target disc, radius measured in degrees (the paper's convention).
    u_max_mps : float
        Thrust speed (> 0).
    obstacles : xr.Dataset or None
        `strandrisk.fields.bathymetry.load_obstacles` output (``obstacle`` on its own grid);
        None solves MTR-no-Obs.
    disturbance_mps : float
        Bound of an adversarial current disturbance, ``0 <= d < u_max`` (robust HJI).
    t_start, t_end : datetime64, optional
        The horizon (default: the currents' first and last times).
    settings : SolverSettings, optional
        Numerics (default ``SolverSettings()``: WENO3, TVD-RK3, CFL 0.75, hourly).
    policy : bool
        Also compute the policy slopes ``dvalue_dx``/``dvalue_dy`` that
        `plan_from_solution` needs (default). False returns the value function and the
        TTR map only -- what a TTR figure needs, and what hj_reachability computes
        (about 25 % less time with obstacles, half the memory).
    hazard : xr.DataArray or xr.Dataset, optional
        A soft hazard in [0, 1] (`strandrisk.fields.hazards`: ``hazard`` on ("lat", "lon") or
        ("time", "lat", "lon"); on this grid, or on a regular grid covering it, then
        bilinear). A time-varying one must cover the horizon (linear in time).
    hazard_weight : float
        ``w >= 0``: an hour in full hazard costs ``1 + w`` hours (a running cost
        outside the target, `strandrisk.reach.hazard_cost`). 0 (default): the plain solve,
        bit for bit. With a hazard, ``cost_h`` and ``hazard_h`` are added and ``ttr_h``
        is the travel time of the cost-optimal route. A new hazard field or weight of
        the same shape reuses the compiled kernels.

    Returns
    -------
    xr.Dataset
        ``ttr_h`` (hours to reach the target when leaving (lat, lon) at ``time``; NaN
        where it cannot be reached by ``t_end``, in obstacles and inescapable cells),
        ``value`` (J* in hours, +inf where blocked), ``dvalue_dx``/``dvalue_dy``
        (the policy slopes of J*, s/m; only with ``policy``), ``obstacle`` (the regridded mask), on
        ("time", "lat", "lon"); the settings and target in ``attrs``.

    Raises
    ------
    ValueError
        Before any compilation, on NaN in the currents, ``u_max_mps <= 0``, a
        disturbance outside ``[0, u_max)``, a horizon outside the currents, or a target
        outside the box, inside an obstacle, or smaller than one cell; a negative or
        NaN ``hazard_weight``, a weight without a hazard, or a hazard with NaN, outside
        [0, 1], on a grid that does not cover the box or not covering the horizon.
    """
    s = settings or SolverSettings()
    t_lon, t_lat, t_r = _checked_inputs(currents, target, u_max_mps, disturbance_mps)
    w_hazard = hazard_cost.check_weight(hazard, hazard_weight)
    t0, t1, cur = _window(currents, t_start, t_end)
    cur = _refined(cur, s.refine)
    lat = cur[LAT].values.astype(np.float64)
    lon = cur[LON].values.astype(np.float64)
    hz = None if hazard is None else hazard_cost.solver_hazard(hazard, lat, lon, t0, t1)
    p = _setup(cur, lat, lon, (t_lon, t_lat, t_r), obstacles, s, t0, t1, u_max_mps,
               disturbance_mps, w_hazard)
    # Small inputs go in as numpy float32 (the jit's C++ path transfers them): each
    # ``jnp.asarray(x, f32)`` / ``jnp.float32(x)`` with a dtype change is an eager
    # dispatch, ~3 ms per solve for the 13 of them. The large currents go through
    # ``jnp.asarray`` (no copy on CPU; a numpy argument to the jit is copied, ~0.4 ms).
    f32 = np.float32
    ueff = p.ueff
    ttr_h, value_h, gxs, gys, n_sub = _mtr_kernel(
        jnp.asarray(p.u), jnp.asarray(p.v),
        np.asarray(p.field_s, f32), np.asarray(p.save_s, f32), np.asarray(p.inv_dx, f32),
        f32(p.inv_dy), p.target, p.obstacle, p.g0,
        f32(p.j_cap), f32(p.j_high), f32(p.j_wall), f32(ueff), f32(s.cfl),
        p.tgt_geom, jnp.asarray(p.u_edge), jnp.asarray(p.v_edge),
        f32(s.target_sigma_min * ueff), np.bool_(p.signed),
        *(() if w_hazard == 0 else (np.float32(w_hazard) * hz[0], hz[1])),
        scheme=s.scheme, rk_order=s.rk_order, policy=bool(policy) or hz is not None)
    variables = _solution_variables(p, ttr_h, value_h, gxs, gys, policy, hz, w_hazard, s)
    return xr.Dataset(
        {
            **variables,
            "obstacle": ((LAT, LON), p.obstacle,
                         {"long_name": "obstacle cells on the solver grid"}),
        },
        coords={TIME: from_seconds(p.save_s, t0), LAT: lat, LON: lon},
        attrs={
            "target_lon": t_lon, "target_lat": t_lat, "target_radius_deg": t_r,
            "u_max_mps": float(u_max_mps), "disturbance_mps": float(disturbance_mps),
            "obstacles": int(obstacles is not None), "t_end": str(t1),
            "substeps_per_save": int(n_sub),
            **({} if hz is None else hazard_cost.hazard_attrs(hazard, w_hazard,
                                                               p.budget_s)),
            # (netCDF has no None: the target's kind by name, the margin only if any)
            "solver_target": "signed_distance" if p.signed else "cells",
            **{f"solver_{k}": v for k, v in asdict(s).items() if v is not None},
        },
    )


def _checked_inputs(currents, target, u_max_mps, disturbance_mps):
    """The target as floats, after the checks that need no grid."""
    # (NaN is checked below on the plain arrays: xarray's isnull costs ~10 ms per solve;
    # ``np.max`` propagates NaN and is ~1.5x faster than ``np.isnan(x).any()``, which
    # allocates a mask of the whole forecast.)
    check_currents(currents, "solve_mtr: currents", check_nan=False)
    for name in ("u", "v"):
        x = currents[name].values
        if x.size and np.isnan(np.max(x)):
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
    return t_lon, t_lat, t_r


@dataclass(frozen=True)
class _Problem:
    """What the kernel solves: the grid, the frozen and obstacle cells, the terminal and
    the thresholds, in the arrays `_mtr_kernel` takes.
    """

    u: np.ndarray
    v: np.ndarray
    field_s: np.ndarray
    save_s: np.ndarray
    inv_dx: np.ndarray
    inv_dy: float
    ueff: float
    target: np.ndarray
    obstacle: np.ndarray
    g0: np.ndarray
    tgt_geom: np.ndarray
    u_edge: np.ndarray
    v_edge: np.ndarray
    signed: bool
    j_cap: float
    j_high: float
    j_wall: float
    budget_s: float


def _target_cells(lon, lat, target, s):
    """The frozen cells of the disc, its distance (deg) and the grid's 2-D axes."""
    t_lon, t_lat, t_r = target
    dlon, dlat = axis_step(lon, name=LON), axis_step(lat, name=LAT)
    if not (lon[0] <= t_lon <= lon[-1] and lat[0] <= t_lat <= lat[-1]):
        raise ValueError(f"solve_mtr: target ({t_lon}, {t_lat}) is outside the box "
                         f"lon {lon[0]}..{lon[-1]}, lat {lat[0]}..{lat[-1]}")
    LON2, LAT2 = np.meshgrid(lon, lat)
    dist_deg = np.hypot(LON2 - t_lon, LAT2 - t_lat)
    # The frozen cells: centres strictly inside the disc (signed distance) or strictly
    # within the staircase's margin. (Freezing a centre on the circle too would put one
    # more frozen value next to the cells outside, whose leak through the scheme's
    # dissipation is what limits the reachable set where the current leaves the disc.)
    h = min(dlon, dlat)
    margin = 0.0 if s.target_margin_cells is None else s.target_margin_cells
    target_mask = dist_deg <= t_r + (margin - 1e-6) * h
    if not target_mask.any():
        raise ValueError(f"solve_mtr: target radius {t_r} deg holds no cell centre of the "
                         f"{dlon:g} x {dlat:g} deg grid; refine the grid")
    return target_mask, dist_deg, LON2, LAT2, dlon, dlat


def _obstacle_cells(obstacles, lat, lon, target_mask, t_lon, t_lat):
    """The obstacle mask on the solver grid, and the frozen cells free of it."""
    if obstacles is None:
        return np.zeros_like(target_mask), target_mask
    obstacle = regrid_obstacles(obstacles, lat, lon)
    # "Inside an obstacle" is judged on the obstacle data itself: the regridded mask
    # grows obstacles by up to a solver cell, so on a grid coarser than the data (e.g.
    # HYCOM's 0.08 x 0.04 deg) the solver cell of a target just off the coast is
    # blocked although the target is in free water. Then only its free cells count.
    ob = obstacles_dataset(obstacles, "solve_mtr")["obstacle"]
    centre = bool(ob.sel({LON: t_lon, LAT: t_lat}, method="nearest"))
    if centre or obstacle[target_mask].all():
        raise ValueError(f"solve_mtr: target ({t_lon}, {t_lat}) lies inside an obstacle")
    return obstacle, target_mask & ~obstacle


def _setup(cur, lat, lon, target, obstacles, s, t0, t1, u_max_mps, disturbance_mps,
           w_hazard) -> _Problem:
    """The cells, the terminal cost and the thresholds of one solve."""
    t_lon, t_lat, t_r = target
    target_mask, dist_deg, LON2, LAT2, dlon, dlat = _target_cells(lon, lat, target, s)
    obstacle, target_mask = _obstacle_cells(obstacles, lat, lon, target_mask, t_lon, t_lat)
    signed = s.target_margin_cells is None
    span_s = float(to_seconds(t1, t0))
    n_save = int(np.ceil(span_s / s.save_dt_s - 1e-9)) + 1
    save_s = np.linspace(0.0, span_s, max(n_save, 2))
    field_s = to_seconds(cur[TIME].values, t0)
    # Terminal cost: distance to the disc as a time at the fastest possible speed, so
    # that its slope matches the slopes of J* on the reachable side of the front (a
    # steeper g would make a strong kink at J* = 0 that the scheme smears into the tube).
    u_arr = np.asarray(cur["u"].values, np.float32)
    v_arr = np.asarray(cur["v"].values, np.float32)
    # The speed bound in float32 with one scratch array: the float64 copies cost ~3.5 ms
    # per 200 x 200 x 41 solve; float32 rounding moves g0 by ~1e-7 relative (nothing).
    speed2 = np.multiply(u_arr, u_arr)
    speed2 += v_arr * v_arr
    v_max = float(np.sqrt(np.float64(speed2.max())))
    del speed2
    # (+1 s outside the frozen cells, so that J <= 0 at t_end exactly on the target.)
    g0 = np.where(target_mask, 0.0, np.maximum(dist_deg - t_r, 0.0) * M_PER_DEG
                  / (u_max_mps + v_max) + 1.0).astype(np.float32)
    ueff = u_max_mps - disturbance_mps
    inv_dx = 1.0 / (dlon * M_PER_DEG * np.cos(np.deg2rad(lat)))[:, None]
    inv_dy = 1.0 / (dlat * M_PER_DEG)
    g0_plain_max = float(g0.max())
    if signed:
        h_m = 1.0 / min(inv_dx.min(), inv_dy)  # the largest cell side, m
        tgt_geom = target_edge.edge_geometry(LON2, LAT2, (t_lon, t_lat, t_r), h_m=h_m)
        g0 = target_edge.steepened_terminal(g0, tgt_geom, target_mask, u_arr, v_arr,
                                            field_s, span_s, ueff,
                                            s.target_sigma_min * ueff, h_m)
    else:  # the staircase: frozen at D* = 0 (phi = 0), no slopes inside
        tgt_geom = np.zeros((3, *target_mask.shape), np.float32)
    frozen = target_mask & signed  # the staircase's frozen values take no current
    u_edge, v_edge = target_edge.edge_fields(
        u_arr, v_arr, frozen,
        *target_edge.edge_stencil(LON2, LAT2, (t_lon, t_lat, t_r), frozen, obstacle))
    budget_s = w_hazard * span_s  # hazard: J <= budget is the reachable set (hazard_cost)
    g0 = hazard_cost.raise_terminal(g0, target_mask, budget_s,
                                    (dist_deg - t_r) / (RAMP * min(dlon, dlat)))
    # The obstacle cap, and the threshold above every obstacle-free value (J <= max g0).
    j_cap = float(2.0 * g0.max() + span_s + 3600.0)
    j_high = float(g0.max() + 0.25 * (j_cap - g0.max()))
    j_cap, j_high = hazard_cost.raise_caps(j_cap, j_high, budget_s)
    # The walled scheme (first-order, Godunov next to the wall) runs around every cell
    # above the plain terminal's maximum too: a free value there came from the cap
    # (a shadow smeared by the scheme, below j_high) or from the steepened edge. WENO
    # stencils across such a ridge gave a two-cell corridor between two shoals' shadows
    # a steep false slope and a phantom target (issue 20).
    j_wall = min(j_high, g0_plain_max + 3600.0 + budget_s)
    return _Problem(u=u_arr, v=v_arr, field_s=field_s, save_s=save_s, inv_dx=inv_dx,
                    inv_dy=inv_dy, ueff=ueff, target=target_mask, obstacle=obstacle, g0=g0,
                    tgt_geom=tgt_geom, u_edge=u_edge, v_edge=v_edge, signed=signed,
                    j_cap=j_cap, j_high=j_high,
                    j_wall=j_wall, budget_s=budget_s)


def _solution_variables(p: _Problem, ttr_h, value_h, gxs, gys, policy, hz, w_hazard,
                        s) -> dict:
    """The kernel's outputs as the solution's variables (and the hazard solve's)."""
    ueff = p.ueff
    dims = (TIME, LAT, LON)
    variables = {
        "ttr_h": (dims, np.asarray(ttr_h),
                  {"units": "h", "long_name": "safe time to reach the target (D*)"}),
        "value": (dims, np.asarray(value_h),
                  {"units": "h", "long_name": "J*: arrival time minus t_end where <= 0; "
                   "+inf in obstacles and inescapable cells"}),
    }
    if hz is not None:  # cost_h, hazard_h and the cost-optimal route's ttr_h
        variables.update(hazard_cost.hazard_variables(
            ttr_h, value_h, gxs, gys, weight=w_hazard, budget_s=p.budget_s, u=p.u, v=p.v,
            field_s=p.field_s, save_s=p.save_s, inv_dx=p.inv_dx, inv_dy=p.inv_dy,
            target=p.target, hazard_h_in=hz[0], hazard_t=hz[1],
            ueff=ueff, cfl=s.cfl, dims=dims, tgt_geom=p.tgt_geom,
            u_edge=p.u_edge, v_edge=p.v_edge,
            sigma_min=s.target_sigma_min * ueff))
    if policy:
        variables["dvalue_dx"] = (dims, np.asarray(gxs), {
            "units": "s m-1", "long_name": "eastward slope of J* for the policy"})
        variables["dvalue_dy"] = (dims, np.asarray(gys), {
            "units": "s m-1", "long_name": "northward slope of J* for the policy"})
    return variables


def backward_reachable_tube(ds: xr.Dataset) -> xr.DataArray:
    """Boolean BRT: (lat, lon) cells from which the target is reached by t_end, per time."""
    return ds["ttr_h"].notnull().rename("reachable")


from .policy import (  # noqa: E402  (re-export)
    Plan,
    SolutionController,
    plan_from_solution,
    policy_thrust,
)
