"""The free-floater kernel of `strandrisk.sim.simulation.simulate`, compiled with Numba.

Free floaters do not interact, so a window's run can be one tight loop over blocks
of particles (two threads on two halves, the GIL released), steps inside, a cell's
16 corner values (both time levels) read from one row of the packed table
(`pack_window`), which stays in L1 cache while a floater crosses the cell. XLA's vectorised step
instead issues one gather per RK stage over all particles and a dozen loop fusions
per step; on the stranding study's full problem this kernel is about 2x faster than
the JAX loop on one thread (benchmarks/bench_drift.py prints both). Controlled
vessels keep the JAX loop: their controllers are JAX-traceable functions.

The arithmetic is the JAX kernel's: the field blend in float32 (the fields' type),
positions, times and rates in float64, the same RK4 stages with the stage cosines
from the angle-sum rule, the same events in the same order (stranded, success,
left_region) at each step's end point. LLVM's fast-math flags (`_FASTMATH`) reorder
the rounding, so the two engines agree to rounding, not bit for bit (a few 1e-9
degree after 3 days; tests/test_simulation.py).
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["run_floaters", "pack_window"]

_F32 = np.float32
#: LLVM fast-math flags that keep infinities and NaNs (``dist`` is inf off the obstacle
#: grid): reciprocals, contraction, reassociation, approximate libm (~15 % faster).
_FASTMATH = {"arcp", "contract", "afn", "reassoc", "nsz"}
#: Particles advanced together, step by step (independent dependency chains).
_BLOCK = 16


@numba.njit(cache=True, nogil=True)
def pack_window(u, v):
    """`strandrisk.fields.interpolation.pack_corners` in one compiled pass (no temporaries).

    ``u, v`` (time >= 2, lat, lon) -> (time - 1, lat * lon, 16) float32: per time
    interval and cell the 4 corners of ``u`` then of ``v`` at the interval's start,
    then the same 8 at its end; the last row and column repeat the edge.
    """
    nt, ny, nx = u.shape
    out = np.empty((nt - 1, ny * nx, 16), np.float32)
    for k in range(nt - 1):
        for j in range(ny):
            j1 = min(j + 1, ny - 1)
            for i in range(nx):
                i1 = min(i + 1, nx - 1)
                r = j * nx + i
                for e in range(2):
                    for c in range(2):
                        f = u if c == 0 else v
                        o = 8 * e + 4 * c
                        out[k, r, o] = f[k + e, j, i]
                        out[k, r, o + 1] = f[k + e, j, i1]
                        out[k, r, o + 2] = f[k + e, j1, i]
                        out[k, r, o + 3] = f[k + e, j1, i1]
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=_FASTMATH, inline="always")
def _velocity(packed, g, k, w, lon, lat):
    """(u, v) in m/s at one position, as `strandrisk.fields.interpolation.velocity`.

    ``packed`` (rows, 16) from `pack_window`, flattened over (time interval, cell);
    ``g`` = (lon0, dlon, nlon, lat0, dlat, nlat). The blend is in float32 like the
    JAX one. (The 16 values of a row in one cache line: 15 % faster than reading the
    (time, lat, lon) arrays, measured.)
    """
    nlon, nlat = int(g[2]), int(g[5])
    fx = (lon - g[0]) / g[1]
    fy = (lat - g[3]) / g[4]
    i = min(max(int(math.floor(fx)), 0), nlon - 1)
    j = min(max(int(math.floor(fy)), 0), nlat - 1)
    a = _F32(min(max(fx - i, 0.0), 1.0))
    b = _F32(min(max(fy - j, 0.0), 1.0))
    row = (k * nlat + j) * nlon + i
    w = _F32(w)
    one = _F32(1.0)
    wa, wb = one - a, one - b
    # (2-D indexing: a row view ``packed[row]`` would cost two atomic refcounts.)
    c0 = packed[row, 0] + w * (packed[row, 8] - packed[row, 0])
    c1 = packed[row, 1] + w * (packed[row, 9] - packed[row, 1])
    c2 = packed[row, 2] + w * (packed[row, 10] - packed[row, 2])
    c3 = packed[row, 3] + w * (packed[row, 11] - packed[row, 3])
    c4 = packed[row, 4] + w * (packed[row, 12] - packed[row, 4])
    c5 = packed[row, 5] + w * (packed[row, 13] - packed[row, 5])
    c6 = packed[row, 6] + w * (packed[row, 14] - packed[row, 6])
    c7 = packed[row, 7] + w * (packed[row, 15] - packed[row, 7])
    u = wa * wb * c0 + a * wb * c1 + wa * b * c2 + a * b * c3
    v = wa * wb * c4 + a * wb * c5 + wa * b * c6 + a * b * c7
    return float(u), float(v)


@numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=_FASTMATH, inline="always")
def _cos_near(c0, s0, d_deg):
    """cos(lat0 + d) by the angle-sum rule (simulation._cos_near)."""
    d = math.radians(d_deg)
    d2 = d * d
    return c0 * (1.0 - d2 * (0.5 - d2 / 24.0)) - s0 * d * (1.0 - d2 * (1.0 / 6.0 - d2 / 120.0))


@numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=_FASTMATH)
def run_floaters(lon, lat, outcome, end_step, min_d, near_s, path_m, s0, s1, tgt,
                 s_begin, n_steps, packed, g, tk, tw, obs_vals, og, region, consts,
                 flags, rk4, check_target, check_obstacles, track_distance, k_save, ys):
    """Advance free floaters ``n_steps`` steps from global step ``s_begin``, in place.

    Parameters
    ----------
    lon, lat, min_d, near_s, path_m : float64 (n,)
        Particle state (updated in place); ``outcome``, ``end_step`` int32 (n,).
    s0, s1 : int (n,)
        First step and end step of every particle on the shared clock.
    tgt : float64 (3, n)
        Target disc (lon, lat, radius_deg); radius < 0 is none.
    packed : float32 (rows, 16)
        `pack_window` of the window's currents, flattened over (time interval, cell).
    g, og : float64 (6,)
        (lon0, dlon, nlon, lat0, dlat, nlat) of the field and of the obstacle grid.
    tk, tw : (n_steps, 3)
        Time interval index and weight at the start, middle and end of every step.
    obs_vals : float32 (lat, lon, 2)
        [obstacle, distance_km] per obstacle cell.
    region : float64 (4,)
        (lon_min, lon_max, lat_min, lat_max), closed.
    consts : float64 (3,)
        (dt_s, m_per_deg, near_km).
    flags : int (4,)
        Outcome codes (running, stranded, success, left_region).
    k_save : int
        0, or save positions in ``ys`` (2, n_steps // k_save, n) after every k_save steps.
    """
    h, m_per_deg, near_km = consts[0], consts[1], consts[2]
    running, stranded, success, left = flags[0], flags[1], flags[2], flags[3]
    hh = 0.5 * h
    onlon, onlat = int(og[2]), int(og[5])
    n = lon.shape[0]
    # Blocks of particles, steps outer, each RK stage a loop over the block. One
    # particle's stages form a serial chain (position -> cell -> load -> blend ->
    # divide -> position, ~90 cycles a stage) longer than the CPU's reordering window;
    # the block's loops put independent chains side by side (measured ~3x faster than
    # one particle at a time, and than one whole step per particle in a block).
    act = np.empty(_BLOCK, np.bool_)
    c0 = np.empty(_BLOCK)
    sn0 = np.empty(_BLOCK)
    kx = np.zeros((4, _BLOCK))  # the stage rates in lon and lat (deg/s)
    ky = np.zeros((4, _BLOCK))
    for b0 in range(0, n, _BLOCK):
        m = min(_BLOCK, n - b0)
        for q in range(n_steps):
            s = s_begin + q
            any_active = False
            for r in range(m):
                p = b0 + r
                act[r] = s >= s0[p] and s < s1[p] and outcome[p] == running
                any_active |= act[r]
                lat_r = math.radians(lat[p])
                c0[r], sn0[r] = math.cos(lat_r), math.sin(lat_r)
            if any_active:
                for r in range(m):
                    u, v = _velocity(packed, g, tk[q, 0], tw[q, 0], lon[b0 + r], lat[b0 + r])
                    kx[0, r], ky[0, r] = u / (m_per_deg * c0[r]), v / m_per_deg
                if rk4:
                    for st in range(1, 4):
                        f = hh if st < 3 else h
                        col = 1 if st < 3 else 2
                        for r in range(m):
                            dy = f * ky[st - 1, r]
                            cs = _cos_near(c0[r], sn0[r], dy)
                            u, v = _velocity(packed, g, tk[q, col], tw[q, col],
                                             lon[b0 + r] + f * kx[st - 1, r],
                                             lat[b0 + r] + dy)
                            kx[st, r], ky[st, r] = u / (m_per_deg * cs), v / m_per_deg
            for r in range(m):
                p = b0 + r
                if act[r]:
                    x, y = lon[p], lat[p]
                    if rk4:
                        nx = x + h / 6.0 * (kx[0, r] + 2.0 * kx[1, r] + 2.0 * kx[2, r]
                                            + kx[3, r])
                        ny = y + h / 6.0 * (ky[0, r] + 2.0 * ky[1, r] + 2.0 * ky[2, r]
                                            + ky[3, r])
                    else:
                        nx, ny = x + h * kx[0, r], y + h * ky[0, r]
                    # Events at the step's end point, in the documented order.
                    strand = False
                    dist = np.inf
                    if check_obstacles:
                        i = int(np.rint((nx - og[0]) / og[1]))
                        j = int(np.rint((ny - og[3]) / og[4]))
                        if i >= 0 and i < onlon and j >= 0 and j < onlat:
                            strand = obs_vals[j, i, 0] > 0.5
                            dist = float(obs_vals[j, i, 1])
                    hit = (check_target
                           and math.hypot(nx - tgt[0, p], ny - tgt[1, p]) <= tgt[2, p])
                    out = not (nx >= region[0] and nx <= region[1]
                               and ny >= region[2] and ny <= region[3])
                    code = running
                    if strand:
                        code = stranded
                    elif hit:
                        code = success
                    elif out:
                        code = left
                    if code != running:
                        outcome[p] = code
                        end_step[p] = s + 1
                    if track_distance:
                        min_d[p] = min(min_d[p], dist)
                        if dist < near_km:
                            near_s[p] += h
                    path_m[p] += m_per_deg * math.hypot((nx - x) * c0[r], ny - y)
                    lon[p], lat[p] = nx, ny
                if k_save and (q + 1) % k_save == 0:
                    ys[0, (q + 1) // k_save - 1, p] = lon[p]
                    ys[1, (q + 1) // k_save - 1, p] = lat[p]
