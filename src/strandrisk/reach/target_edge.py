"""The signed-distance target of the HJ-MTR solve: edge geometry and frozen values.

The frozen cells of the target disc hold the exact value's linear extension through
the disc's edge, ``J = phi / sigma - tau`` with ``sigma = (u_max - d) - v . n``, so the
zero level of the value (``D* = 0``) is the true edge and not the staircase of frozen
cell centres; the terminal cost just outside is raised to the same extension. ``v``
is the current on the edge, at the point nearest the frozen cell, over water
(`edge_stencil`). The argument (why the map is unbiased and why a vessel following
the plan arrives inside the true disc) and the measurements are in
`strandrisk.reach.reachability`'s docstring. Shared by the value solve
(`strandrisk.reach.reachability`) and the hours-in-hazard transport
(`strandrisk.reach.hazard_cost`), which carries the same extension.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from scipy import ndimage

from ..fields.grid import M_PER_DEG


def tapered_slope(sigma, sigma_min, xp):
    """``dJ/dn`` at the edge: ``1 / sigma``, tapered to ``sigma / sigma_min^2`` below
    ``sigma_min`` and to 0 where ``sigma <= 0`` (`frozen_value`); ``xp`` is numpy (the
    terminal, float64) or jax.numpy (the kernel).
    """
    return xp.maximum(sigma, 0.0) / xp.square(xp.maximum(sigma, sigma_min))


def edge_geometry(lon2, lat2, target, h_m):
    """Signed distance (m) and outward unit normal of the disc edge at the frozen cells.

    The disc is ``hypot(dlon, dlat) <= r`` in degrees (the paper's, and the
    simulator's, arrival test). Its level function ``f = hypot(dlon, dlat) - r`` has
    the metric gradient ``(f_lon / (M cos lat), f_lat / M)``; the signed distance is
    ``f / |grad f|`` (exact to first order at the edge, where it matters) and the normal
    ``grad f / |grad f|``. The distance is clipped at ``-4 h_m``, deeper than any
    stencil reaches from outside (WENO5: 3 cells), so the value is bounded inside.

    Returns
    -------
    (3, ny, nx) float32
        ``phi`` (negative in the frozen cells, positive outside: `steepened_terminal`
        uses it there), ``n_east``, ``n_north`` (0 at the centre, where the normal is
        undefined).
    """
    t_lon, t_lat, t_r = target
    d_lon, d_lat = lon2 - t_lon, lat2 - t_lat
    dist = np.hypot(d_lon, d_lat)
    safe = np.where(dist > 0, dist, 1.0)
    g_x = d_lon / safe / (M_PER_DEG * np.cos(np.deg2rad(lat2)))
    g_y = d_lat / safe / M_PER_DEG
    g = np.hypot(g_x, g_y)
    centre = dist == 0
    g = np.where(centre, 1.0 / M_PER_DEG, g)
    phi = np.maximum((dist - t_r) / g, -4.0 * h_m)
    use = ~centre
    return np.stack([phi, np.where(use, g_x / g, 0.0),
                     np.where(use, g_y / g, 0.0)]).astype(np.float32)


def steepened_terminal(g0, geom, frozen, u, v, field_s, t_end_s, ueff, sigma_min, h_m):
    """``g0`` raised to the edge's extension ``phi / sigma + 1 s`` outside the disc.

    The extension of `frozen_value` (positive outside), with the currents at
    ``t_end``: the cells next to the edge start at the slope that J* takes there (steep
    where the current leaves the disc: ``1 / sigma``), not at the much flatter ``g0``,
    whose jump down to the negative frozen values the scheme's dissipation would smear
    outward, making those cells reachable at once (optimistic, for a day or more of
    the horizon). Elsewhere ``g0`` stays (``phi / sigma <= g0`` or ``sigma <= 0``).

    The raise is a tent over the first ``2 band`` of distance (``phi`` rising to
    ``band``, 3 cells of ``h_m``, then back to 0): beyond it ``g`` is ``g0`` exactly, so
    where a start cannot reach, the plan still steers to end as near the disc as it can
    (``g0`` is the distance), not toward wherever the local current at ``t_end`` points
    at the disc (``1 / sigma`` far out: steeper by up to 60x where it does).

    The slope is averaged over each 3 x 3 block of cells: cell by cell it jumps where
    ``sigma`` crosses ``sigma_min`` or 0 between neighbours (a shear, or the normal
    turning round the disc), and the raise left one- or two-cell valleys between spikes
    of tens of hours. The WENO stencils undershot into such a valley at the first
    steps: in a turning current a cell 2.7 cells outside the disc reached it at once,
    J below the disc's own value, one hour before ``t_end`` (issue 20; 0 cells with the
    average, and 2.95 -> 1.80 cells at most over 150 strong turning currents).
    """
    i = int(np.clip(np.searchsorted(field_s, t_end_s, side="right") - 1, 0, len(field_s) - 2))
    w = float(np.clip((t_end_s - field_s[i]) / (field_s[i + 1] - field_s[i]), 0.0, 1.0))
    vx = (1.0 - w) * u[i].astype(np.float64) + w * u[i + 1]
    vy = (1.0 - w) * v[i].astype(np.float64) + w * v[i + 1]
    slope = tapered_slope(ueff - (vx * geom[1] + vy * geom[2]), sigma_min, np)
    slope = ndimage.uniform_filter(slope, size=3, mode="nearest")  # no valleys (above)
    band = 3.0 * h_m
    phi = np.maximum(geom[0], 0.0)
    steep = np.minimum(phi, np.maximum(2.0 * band - phi, 0.0)) * slope + 1.0
    return np.where(frozen, g0, np.maximum(g0, steep)).astype(np.float32)


def frozen_value(phi, n_x, n_y, vx, vy, ueff, sigma_min, tau):
    """J in a frozen target cell at ``tau``: ``phi / sigma - tau`` (seconds).

    ``phi`` (m, <= 0) is the cell's signed distance to the disc edge and ``(n_x, n_y)``
    the edge's outward unit normal. ``sigma = ueff - v . n`` is the speed at which the
    best heading closes a straight edge against the local current ``v``: the slope of
    the exact J* where it meets the edge from outside (``dJ/dn = 1 / sigma``, from
    ``v . grad J - ueff |grad J| = -1`` with ``grad J`` normal to the edge). So J is the
    exact J*'s linear extension into the disc and its zero level (``D* = 0``) is the
    true edge, not the staircase of frozen centres.

    Where ``sigma`` falls below ``sigma_min`` the slope ``1 / sigma`` is tapered to
    ``sigma / sigma_min^2``, down to 0 (the staircase's ``D* = 0``) where the current
    leaves the disc at least as fast as the vessel can enter it (``sigma <= 0``). No
    arrival crosses that part of the edge, and a steep extension there would leak
    through the scheme's dissipation into the cells outside, reaching them from where
    they cannot reach (optimistic); tapered, it errs late there, never early.
    """
    return phi * tapered_slope(ueff - (vx * n_x + vy * n_y), sigma_min, jnp) - tau


def edge_stencil(lon2, lat2, target, frozen, obstacle):
    """Where each frozen cell reads the current of its extension: the disc's edge.

    ``sigma = ueff - v . n`` is the speed at which the best heading crosses the edge,
    so ``v`` is the current on the edge (at the point nearest the cell), not at the
    cell's centre up to 4 cells inside, where a short wave may run the other way
    (issue 20: 5.1 cells' crossing time early in a turning current). Bilinear in the
    solver's cells, over water only: corners in obstacles are dropped and the rest
    renormalised (a coast's cells hold no current, and a disc beside one would read
    its zeros); a cell with no water corner, and the centre (no normal), read their own.

    ``lon2``, ``lat2``: the cell centres (ny, nx), as `edge_geometry` takes them.

    Returns
    -------
    idx : (4, ny, nx) int32
        Flat cell indices of the four corners (the cell itself outside the frozen set).
    w : (4, ny, nx) float32
        Their weights (1, 0, 0, 0 outside the frozen set).
    """
    ny, nx = frozen.shape
    t_lon, t_lat, t_r = target
    lon, lat = lon2[0], lat2[:, 0]
    d_lon, d_lat = lon2 - t_lon, lat2 - t_lat
    dist = np.hypot(d_lon, d_lat)
    use = frozen & (dist > 0)
    safe = np.where(dist > 0, dist, 1.0)
    e_lon = np.where(use, t_lon + t_r * d_lon / safe, lon2)
    e_lat = np.where(use, t_lat + t_r * d_lat / safe, lat2)
    fx = (e_lon - lon[0]) / ((lon[-1] - lon[0]) / (nx - 1))  # the mean spacing: axes
    fy = (e_lat - lat[0]) / ((lat[-1] - lat[0]) / (ny - 1))  # may wobble (`axis_step`)
    i0 = np.clip(np.floor(fx).astype(int), 0, nx - 2)
    j0 = np.clip(np.floor(fy).astype(int), 0, ny - 2)
    a = np.clip(fx - i0, 0.0, 1.0)
    b = np.clip(fy - j0, 0.0, 1.0)
    jj = np.stack([j0, j0, j0 + 1, j0 + 1])
    ii = np.stack([i0, i0 + 1, i0, i0 + 1])
    w = np.stack([(1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b])
    w = np.where(obstacle[jj, ii], 0.0, w)
    total = w.sum(axis=0)
    use &= total > 0
    w = np.where(use, w / np.where(total > 0, total, 1.0), 0.0)
    own = np.arange(ny * nx).reshape(ny, nx)
    idx = np.where(use, jj * nx + ii, own)
    w[0] = np.where(use, w[0], 1.0)
    return idx.astype(np.int32), w.astype(np.float32)


def edge_fields(u, v, frozen, idx, w):
    """``u, v`` (nt, ny, nx) with each frozen cell's current read on the edge.

    Copies (float32) of the currents, the frozen cells' values replaced by their
    `edge_stencil` average at every field time: the kernels interpolate them in time
    as they do the currents, so the extension costs no gather per step (a gather on
    the whole grid made the gyre's solve 4.7x slower).
    """
    u, v = np.asarray(u, np.float32), np.asarray(v, np.float32)
    if not frozen.any():  # the staircase target: nothing to replace, no copies
        return u, v
    out = []
    for f in (u, v):
        e = f.copy()
        e[:, frozen] = np.einsum("kc,tkc->tc", w[:, frozen],
                                 f.reshape(f.shape[0], -1)[:, idx[:, frozen]]
                                 ).astype(np.float32)
        out.append(e)
    return tuple(out)
