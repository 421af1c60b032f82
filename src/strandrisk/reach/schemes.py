"""Upwind finite differences and TVD Runge-Kutta steps for Hamilton-Jacobi equations.

One-sided first derivatives of a 2-D field along one axis: first order, WENO3 and
WENO5 (Osher & Fedkiw 2003, Level Set Methods, Sec. 3.3-3.4, Eqs. 3.28-3.35, with the
smoothness indicators of Jiang & Peng 2000). The box edges are extrapolated linearly
(ghost cells), which is what a distance-like value function needs.

Cells next to *blocked* cells (obstacles, inescapable cells) fall back to first-order
differences that never read a blocked value, so the large value kept in blocked
cells never enters a stencil; the solver then applies its wall condition there.

TVD Runge-Kutta of order 1-3 (Shu & Osher 1988) advance ``dphi/dtau = L(phi, tau)``
with a post-processing map applied after every stage (the hard constraints).
"""

from __future__ import annotations

from typing import Callable

import jax.numpy as jnp
from jax import lax

#: Ghost cells each scheme needs on either side.
HALF_WIDTH = {"first": 1, "weno3": 2, "weno5": 3}

# Jiang-Shu epsilon, relative to the squared differences of the stencil, plus a floor
# that keeps the weights finite on flat parts of the field (float32).
_EPS_REL = 1e-6
_EPS_ABS = 1e-10


def _pad_linear(phi: jnp.ndarray, k: int, axis: int, floor: bool = False) -> jnp.ndarray:
    """Pad ``axis`` with ``k`` linearly extrapolated ghost cells on each side.

    ``floor``: no ghost lies below its edge cell (the outward slope is clipped at 0).
    The value solver needs it: at an edge where the current leaves the box, the plain
    ghost ``2 J_edge - J_inner`` falls as the cell inside rises (beside an obstacle's
    shadow, or next to an obstacle cap itself), the edge cell reads the drop as an
    upwind slope and falls with it, and the pair runs away without bound: a phantom
    target on the box edge (issue 20: J to -8e3 h among one-cell shoals, -1e19 h where
    the inner neighbour is a capped obstacle). With the floor a ghost depends on the
    cells inside only through ``max(J_edge, 2 J_edge - J_inner)``: it can never fall
    below the edge cell. The target lies inside the box, so a value that grows outward
    (the distance-like J of every closed form) keeps its linear ghosts unchanged.
    """
    n = phi.shape[axis]
    first = lax.slice_in_dim(phi, 0, 1, axis=axis)
    second = lax.slice_in_dim(phi, 1, 2, axis=axis)
    last = lax.slice_in_dim(phi, n - 1, n, axis=axis)
    before = lax.slice_in_dim(phi, n - 2, n - 1, axis=axis)
    d_lo, d_hi = second - first, last - before
    if floor:
        d_lo, d_hi = jnp.minimum(d_lo, 0.0), jnp.maximum(d_hi, 0.0)
    shape = [1] * phi.ndim
    shape[axis] = k
    i = jnp.arange(1, k + 1, dtype=phi.dtype).reshape(shape)
    lo = first - jnp.flip(i, axis) * d_lo
    hi = last + i * d_hi
    return jnp.concatenate([lo, phi, hi], axis=axis)


def _weno3(dm1, d0, dp1):
    """WENO3 derivative from three consecutive differences, biased toward ``dm1``.

    (The one-division form ``p1 + b1 / (b1 + 2 b0) (p0 - p1)`` is algebraically equal
    but measured up to 8x slower in XLA's CPU fusion of the full solver: kept as is.)
    """
    p0 = 1.5 * d0 - 0.5 * dm1
    p1 = 0.5 * (d0 + dp1)
    eps = _EPS_REL * jnp.maximum(jnp.maximum(dm1 * dm1, d0 * d0), dp1 * dp1) + _EPS_ABS
    b0 = (eps + (d0 - dm1) ** 2) ** 2
    b1 = (eps + (dp1 - d0) ** 2) ** 2
    a0 = (1.0 / 3.0) / b0
    a1 = (2.0 / 3.0) / b1
    return (a0 * p0 + a1 * p1) / (a0 + a1)


def _weno5(v1, v2, v3, v4, v5):
    """WENO5 derivative from five differences (Osher & Fedkiw Eqs. 3.28-3.35)."""
    f1 = v1 / 3.0 - 7.0 * v2 / 6.0 + 11.0 * v3 / 6.0
    f2 = -v2 / 6.0 + 5.0 * v3 / 6.0 + v4 / 3.0
    f3 = v3 / 3.0 + 5.0 * v4 / 6.0 - v5 / 6.0
    s1 = 13.0 / 12.0 * (v1 - 2 * v2 + v3) ** 2 + 0.25 * (v1 - 4 * v2 + 3 * v3) ** 2
    s2 = 13.0 / 12.0 * (v2 - 2 * v3 + v4) ** 2 + 0.25 * (v2 - v4) ** 2
    s3 = 13.0 / 12.0 * (v3 - 2 * v4 + v5) ** 2 + 0.25 * (3 * v3 - 4 * v4 + v5) ** 2
    vmax = jnp.maximum(jnp.maximum(jnp.maximum(v1 * v1, v2 * v2), jnp.maximum(v3 * v3, v4 * v4)),
                       v5 * v5)
    eps = _EPS_REL * vmax + _EPS_ABS
    a1 = 0.1 / (s1 + eps) ** 2
    a2 = 0.6 / (s2 + eps) ** 2
    a3 = 0.3 / (s3 + eps) ** 2
    return (a1 * f1 + a2 * f2 + a3 * f3) / (a1 + a2 + a3)


def pad_linear_2d(phi: jnp.ndarray, k: int, floor: bool = False) -> jnp.ndarray:
    """``phi`` (ny, nx) with ``k`` linearly extrapolated ghost cells on both axes.

    The corners are extrapolated too but no one-sided difference reads them. Input of
    `one_sided_differences` with ``padded=True``. ``floor``: no ghost below its edge
    cell (`_pad_linear`; what the value solver uses).
    """
    return _pad_linear(_pad_linear(phi, k, 0, floor), k, 1, floor)


def one_sided_differences(phi: jnp.ndarray, axis: int, scheme: str, padded: bool = False):
    """First-order and high-order one-sided differences of ``phi`` along ``axis``.

    Returns ``(first_minus, first_plus, high_minus, high_plus)``, each ``h * phi_x``
    (not divided by h), with linearly extrapolated ghost cells at the box edges. No
    blocked-cell handling: see `upwind_differences` and `near_blocked`.

    Parameters
    ----------
    phi : (ny, nx) array
        The field, or with ``padded`` its `pad_linear_2d` with the scheme's half width.
    axis : int
        0 (lat) or 1 (lon).
    scheme : {"first", "weno3", "weno5"}
    padded : bool
        ``phi`` already holds the ghost cells on both axes; the results are on the
        interior (``phi.shape`` minus the ghosts).
    """
    if scheme not in HALF_WIDTH:
        raise ValueError(f"unknown upwind scheme {scheme!r}; valid: {', '.join(HALF_WIDTH)}")
    k = HALF_WIDTH[scheme]
    if padded:
        other = 1 - axis
        xp = lax.slice_in_dim(phi, k, phi.shape[other] - k, axis=other)
        n = phi.shape[axis] - 2 * k
    else:
        n = phi.shape[axis]
        xp = _pad_linear(phi, k, axis)
    m = xp.shape[axis]
    d = lax.slice_in_dim(xp, 1, m, axis=axis) - lax.slice_in_dim(xp, 0, m - 1, axis=axis)

    def dd(offset):  # D_{i + offset} = phi_{i+offset} - phi_{i+offset-1} for every i
        s = k - 1 + offset
        return lax.slice_in_dim(d, s, s + n, axis=axis)

    first_m, first_p = dd(0), dd(1)
    if scheme == "first":
        return first_m, first_p, first_m, first_p
    if scheme == "weno3":
        dm = _weno3(dd(-1), dd(0), dd(1))
        dp = _weno3(dd(2), dd(1), dd(0))
    else:
        dm = _weno5(dd(-2), dd(-1), dd(0), dd(1), dd(2))
        dp = _weno5(dd(3), dd(2), dd(1), dd(0), dd(-1))
    return first_m, first_p, dm, dp


def near_blocked(blocked: jnp.ndarray, axis: int, k: int) -> jnp.ndarray:
    """True where a cell within ``k`` cells along ``axis`` (itself included) is blocked.

    Off-grid cells count as free. An OR of shifted boolean copies, which XLA fuses into
    its consumers (a float ``reduce_window`` is a separate, slower pass per call).
    """
    if k == 0:
        return blocked
    n = blocked.shape[axis]
    widths = [(0, 0)] * blocked.ndim
    widths[axis] = (k, k)
    padded = jnp.pad(blocked, widths)
    out = lax.slice_in_dim(padded, 0, n, axis=axis)
    for s in range(1, 2 * k + 1):
        out = out | lax.slice_in_dim(padded, s, s + n, axis=axis)
    return out


def upwind_differences(phi: jnp.ndarray, blocked: jnp.ndarray, axis: int, scheme: str):
    """Left and right one-sided differences of ``phi`` along ``axis`` (not divided by h).

    Parameters
    ----------
    phi : (ny, nx) array
    blocked : (ny, nx) bool array
        Cells whose values must not enter a stencil (obstacles, inescapable cells).
    axis : int
        0 (lat) or 1 (lon).
    scheme : {"first", "weno3", "weno5"}

    Returns
    -------
    d_minus, d_plus : (ny, nx) arrays
        ``h * phi_x^-`` and ``h * phi_x^+``. Where a stencil would read a blocked cell
        they are the first-order ``phi_i - phi_{i-1}`` and ``phi_{i+1} - phi_i``.
    """
    first_m, first_p, dm, dp = one_sided_differences(phi, axis, scheme)
    if scheme == "first":
        return first_m, first_p
    # Any blocked cell within the stencil: first order. (A ghost cell is only read by
    # a cell whose window also holds the edge cell it is extrapolated from.)
    near = near_blocked(blocked, axis, HALF_WIDTH[scheme])
    return jnp.where(near, first_m, dm), jnp.where(near, first_p, dp)


#: TVD Runge-Kutta (Shu & Osher 1988) in stage form: with ``E(phi, t) = phi + dtau
#: L(phi, t)``, stage ``s`` is ``phi_s = a_s phi_0 + b_s E(phi_{s-1}, tau + c_s dtau)``
#: and ``phi_order`` is the step. Rows: (a, b, c) per order; `tvd_rk_step` unrolled.
TVD_RK = {
    1: ((0.0,), (1.0,), (0.0,)),
    2: ((0.0, 0.5), (1.0, 0.5), (0.0, 1.0)),
    3: ((0.0, 0.75, 1.0 / 3.0), (1.0, 0.25, 2.0 / 3.0), (0.0, 1.0, 0.5)),
}


def tvd_rk_step(rate: Callable, post: Callable, phi, tau, dtau, order: int, first=None):
    """One TVD Runge-Kutta step of ``dphi/dtau = rate(phi, tau)`` (Shu & Osher 1988).

    ``rate(phi, tau) -> (dphi_dtau, mask)`` and ``post(phi, mask) -> phi`` applies the
    hard constraints after every stage; ``mask`` (cells forced to the constraint value,
    e.g. inescapable cells) accumulates over the stages so that a convex combination
    of stages cannot undo it. ``first``: ``rate(phi, tau)`` if the caller already has it.
    Returns the new ``phi``.
    """

    def euler(p, t, r_m=None):
        r, m = rate(p, t) if r_m is None else r_m
        return post(p + dtau * r, m), m

    phi1, m1 = euler(phi, tau, first)
    if order == 1:
        return phi1
    if order == 2:
        e2, m2 = euler(phi1, tau + dtau)
        return post(0.5 * phi + 0.5 * e2, m1 | m2)
    if order == 3:
        e2, m2 = euler(phi1, tau + dtau)
        phi2 = post(0.75 * phi + 0.25 * e2, m1 | m2)
        e3, m3 = euler(phi2, tau + 0.5 * dtau)
        return post(phi / 3.0 + 2.0 / 3.0 * e3, m1 | m2 | m3)
    raise ValueError(f"TVD Runge-Kutta order must be 1, 2 or 3, got {order}")


def time_weights(field_t, t):
    """Index ``i`` and weight ``w`` of linear interpolation in time at ``t`` (clamped).

    Shared by the HJ kernel's currents and the hazard's running cost.

    ``compare_all`` search: no while loop per stage (the default scan search is one).
    """
    nt = field_t.shape[0]
    i = jnp.clip(jnp.searchsorted(field_t, t, side="right", method="compare_all") - 1,
                 0, nt - 2)
    w = jnp.clip((t - field_t[i]) / (field_t[i + 1] - field_t[i]), 0.0, 1.0)
    return i, w
