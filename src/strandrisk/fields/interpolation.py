"""Bilinear-in-space, linear-in-time interpolation of gridded currents for JAX kernels.

A window of currents is packed once on the host into ``(time - 1, lat * lon, 16)``
float32: for every time interval ``k`` and cell the four corners ``(j, i), (j, i+1),
(j+1, i), (j+1, i+1)`` of ``u``, then of ``v``, at level ``k`` and then at ``k + 1``.
A particle's velocity then needs one gather of 16 contiguous floats instead of
sixteen scalar gathers; XLA's CPU gather costs about the same per row whatever its
width, so this is what makes the particle loop fast. Every particle of a run shares
the simulation clock, so the time index and weight are scalars.

Positions outside the grid are clamped to its edge cells (constant extrapolation);
the simulator stops such particles as ``left_region`` anyway.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np


class GridAxes(NamedTuple):
    """A regular lon/lat grid of cell centres: first value, step, size (degrees)."""

    lon0: float
    dlon: float
    nlon: int
    lat0: float
    dlat: float
    nlat: int

    @classmethod
    def from_axes(cls, lon, lat) -> "GridAxes":
        """Build from ascending regular 1-D axes."""
        lon = np.asarray(lon, dtype=np.float64)
        lat = np.asarray(lat, dtype=np.float64)
        dlon = (lon[-1] - lon[0]) / (lon.size - 1) if lon.size > 1 else 1.0
        dlat = (lat[-1] - lat[0]) / (lat.size - 1) if lat.size > 1 else 1.0
        return cls(float(lon[0]), float(dlon), int(lon.size),
                   float(lat[0]), float(dlat), int(lat.size))


def pack_corners(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Pack ``u, v`` of shape (time >= 2, lat, lon) into the (time - 1, lat * lon, 16) layout.

    The last row and column repeat the edge (their ``i+1``/``j+1`` corners do not
    exist), which with weights clamped to [0, 1] is constant extrapolation. The plain
    NumPy statement of the layout: `strandrisk.sim.simulation.simulate` builds it with the
    compiled `strandrisk.sim.drift.pack_window` (10x faster), tested equal to this.
    """
    out = []
    for f in (u, v):
        f = np.asarray(f, dtype=np.float32)
        g = np.concatenate([f, f[:, -1:, :]], axis=1)
        g = np.concatenate([g, g[:, :, -1:]], axis=2)
        out += [g[:, :-1, :-1], g[:, :-1, 1:], g[:, 1:, :-1], g[:, 1:, 1:]]
    p = np.stack(out, axis=-1)  # (time, lat, lon, 8)
    p = np.concatenate([p[:-1], p[1:]], axis=-1)  # both ends of each time interval
    return p.reshape(p.shape[0], -1, 16)


def locate(grid: GridAxes, k, lon, lat):
    """Row of the packed table and cell fractions of particle positions.

    Returns ``row`` (n,) int32 into ``packed.reshape(-1, 16)`` for time interval ``k``
    and the fractions ``a``, ``b`` (n,) in [0, 1] across the cell in lon and lat.
    """
    fx = (lon - grid.lon0) / grid.dlon
    fy = (lat - grid.lat0) / grid.dlat
    i = jnp.clip(jnp.floor(fx), 0, grid.nlon - 1).astype(jnp.int32)
    j = jnp.clip(jnp.floor(fy), 0, grid.nlat - 1).astype(jnp.int32)
    a = jnp.clip(fx - i, 0.0, 1.0)
    b = jnp.clip(fy - j, 0.0, 1.0)
    return (k * grid.nlat + j) * grid.nlon + i, a, b


def gather_rows(packed, row):
    """The (n, 16) corner rows ``row`` of the packed table."""
    return jnp.take(packed.reshape(-1, 16), row, axis=0, mode="clip")


def blend(c, w, a, b, dtype):
    """Linear in time (weight ``w``), bilinear in space (``a``, ``b``) of (n, 16) rows."""
    c = c[:, :8] + jnp.asarray(w, c.dtype) * (c[:, 8:] - c[:, :8])  # (n, 8)
    a = a.astype(c.dtype)
    b = b.astype(c.dtype)
    wa, wb = 1.0 - a, 1.0 - b
    u = wa * wb * c[:, 0] + a * wb * c[:, 1] + wa * b * c[:, 2] + a * b * c[:, 3]
    v = wa * wb * c[:, 4] + a * wb * c[:, 5] + wa * b * c[:, 6] + a * b * c[:, 7]
    return u.astype(dtype), v.astype(dtype)


def velocity(packed, grid: GridAxes, k, w, lon, lat):
    """Bilinear-in-space, linear-in-time ``(u, v)`` in m/s at particle positions.

    Parameters
    ----------
    packed : array (time - 1, lat * lon, 16)
        From `pack_corners`.
    grid : GridAxes
        Axes of ``packed`` (its values may be traced).
    k, w : scalars
        Time interval and weight in it (``(1 - w) f[k] + w f[k + 1]``).
    lon, lat : arrays (n,)
        Degrees.
    """
    row, a, b = locate(grid, k, lon, lat)
    return blend(gather_rows(packed, row), w, a, b, lon.dtype)


def nearest_cell(values, grid: GridAxes, lon, lat, fill):
    """Values of the nearest cell of ``values`` (lat, lon, m); ``fill`` outside the grid."""
    i = jnp.round((lon - grid.lon0) / grid.dlon).astype(jnp.int32)
    j = jnp.round((lat - grid.lat0) / grid.dlat).astype(jnp.int32)
    inside = (i >= 0) & (i < grid.nlon) & (j >= 0) & (j < grid.nlat)
    got = values[jnp.clip(j, 0, grid.nlat - 1), jnp.clip(i, 0, grid.nlon - 1)]
    return jnp.where(inside[:, None], got, jnp.asarray(fill, values.dtype)[None, :])


def nearest_cell_np(values: np.ndarray, grid: GridAxes, lon, lat, fill) -> np.ndarray:
    """NumPy twin of `nearest_cell` for host-side checks of start positions."""
    lon = np.asarray(lon, dtype=np.float64)
    lat = np.asarray(lat, dtype=np.float64)
    i = np.round((lon - grid.lon0) / grid.dlon).astype(np.int64)
    j = np.round((lat - grid.lat0) / grid.dlat).astype(np.int64)
    inside = (i >= 0) & (i < grid.nlon) & (j >= 0) & (j < grid.nlat)
    got = values[np.clip(j, 0, grid.nlat - 1), np.clip(i, 0, grid.nlon - 1)]
    return np.where(inside[:, None], got, np.asarray(fill, values.dtype)[None, :])
