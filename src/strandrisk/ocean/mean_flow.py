"""The mean flow of the synthetic ocean: a known large-scale part and a moving mesoscale one.

The real CMEMS snapshot (one day, 2019-02-23) carries the gyre and the California
Current but also eddies and meanders of up to 0.9 m/s. Kept frozen for a year and
known to every forecast, those mesoscale features would be a perfectly predicted part
of the flow at exactly the scale of a mission (issue 12). So the snapshot is split by
a Gaussian low-pass (normalised over ocean cells, so the coast does not leak land
zeros into it):

- the **large-scale part** (scales of several degrees and more) is the ocean's
  steady mean, in the truth and, exactly, in every forecast;
- the **mesoscale part** (the rest) lives in the truth as a sequence of
  *generations*: generation k is the snapshot's mesoscale field displaced by a random
  offset (generation 0 in place, peaking on the ocean's first day), drifting westward
  at the long Rossby-wave speed of the eddies, with the amplitude envelope
  sin(pi s) over a lifetime T. A new generation is born every T/2, so two overlap and
  their weights sin and cos keep the variance constant while every feature appears,
  drifts and fades (nothing stays frozen). A forecast knows each generation born
  before its issue time with a position error and an amplitude error that grow with
  lead time; generations born later are missing from it.

Evaluation is a gather from the field at shifted positions: each destination row of a
generation maps to one source row and one zonal shift (the drift depends only on
latitude and the offsets are uniform), so a box costs two bilinear gathers per
generation and time step and a sub-box is exactly the crop of a larger box. The
field is periodic over the domain (it is tapered to zero at the edges first, so the
wrap leaves no seam).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..fields.grid import M_PER_DEG


def split(u, v, ocean, lat, *, sigma_deg: float, resolution_deg: float):
    """(u_large, v_large, u_meso, v_meso) of a mean flow on a regular grid.

    ``u_large`` is the Gaussian low-pass (standard deviation ``sigma_deg`` in km-
    isotropic form: the zonal width in cells grows as 1/cos(lat) at the mid-latitude)
    over the ``ocean`` cells only; ``u_meso = u - u_large`` on ocean cells, 0 on land.
    """
    m = np.asarray(ocean, dtype=np.float64)
    lat_mid = float(np.mean(lat))
    sig = (sigma_deg / resolution_deg,
           sigma_deg / resolution_deg / np.cos(np.deg2rad(lat_mid)))
    den = ndimage.gaussian_filter(m, sig, mode="nearest")
    out = []
    for a in (u, v):
        a = np.where(ocean, np.asarray(a, dtype=np.float64), 0.0)
        num = ndimage.gaussian_filter(a, sig, mode="nearest")
        large = np.where(den > 1e-6, num / np.maximum(den, 1e-6), 0.0) * m
        out.append((large, (a - large) * m))
    (ul, um), (vl, vm) = out
    return ul, vl, um, vm


def edge_taper(shape, taper_cells: int) -> np.ndarray:
    """(ny, nx) weight: 1 inside, a cosine ramp to 0 over ``taper_cells`` at each edge."""
    def ramp(n):
        w = np.ones(n)
        k = min(taper_cells, n // 2)
        if k > 0:
            x = (np.arange(k) + 0.5) / k
            w[:k] = 0.5 - 0.5 * np.cos(np.pi * x)
            w[n - k:] = w[:k][::-1]
        return w
    return np.outer(ramp(shape[0]), ramp(shape[1]))


@dataclass(frozen=True)
class Generations:
    """The truth's mesoscale generations.

    Mid-life times (s since the ocean's start), zonal and meridional offsets (deg) of
    the field each samples, and the common lifetime (s).
    """

    t_mid_s: np.ndarray
    dlon_deg: np.ndarray
    dlat_deg: np.ndarray
    life_s: float

    @property
    def t_birth_s(self) -> np.ndarray:
        """Birth times (s since the ocean's start)."""
        return self.t_mid_s - 0.5 * self.life_s

    def weight(self, t_s) -> np.ndarray:
        """(T, G) envelope sin(pi s) of every generation at ``t_s`` (0 outside its life)."""
        s = (np.asarray(t_s, dtype=np.float64)[:, None] - self.t_birth_s[None, :]) / self.life_s
        return np.where((s > 0.0) & (s < 1.0), np.sin(np.pi * np.clip(s, 0.0, 1.0)), 0.0)


def draw_generations(rng: np.random.Generator, *, t_end_s: float, life_d: float,
                     offset_lon_deg: float, offset_lat_deg: float) -> Generations:
    """Generations peaking every ``life_d / 2`` days from before the start to ``t_end_s``.

    Generation 0 peaks at t = 0 in place (the snapshot's own features); the others
    sample the field at offsets uniform in +-``offset_lon_deg``, +-``offset_lat_deg``.
    """
    life_s = life_d * 86400.0
    k = np.arange(-1, int(np.ceil(t_end_s / (0.5 * life_s))) + 2)
    dlon = rng.uniform(-offset_lon_deg, offset_lon_deg, k.size)
    dlat = rng.uniform(-offset_lat_deg, offset_lat_deg, k.size)
    dlon[k == 0] = 0.0
    dlat[k == 0] = 0.0
    return Generations(k * 0.5 * life_s, dlon, dlat, life_s)


def westward_deg_per_s(lat, at_15n_mps: float, at_40n_mps: float) -> np.ndarray:
    """Westward drift (deg of longitude per s, > 0) of features at ``lat``.

    Linear in latitude between the speeds at 15N and 40N (the eddies' Rossby-wave drift).
    """
    s = np.clip((np.asarray(lat, dtype=np.float64) - 15.0) / 25.0, 0.0, 1.0)
    c = at_15n_mps + s * (at_40n_mps - at_15n_mps)
    return c / (M_PER_DEG * np.cos(np.deg2rad(lat)))


def periodic_field(u_meso, v_meso) -> np.ndarray:
    """The field u + i v as complex64 (ny, 2 nx): twice side by side (the zonal wrap)."""
    w = (np.asarray(u_meso) + 1j * np.asarray(v_meso)).astype(np.complex64)
    return np.concatenate([w, w], axis=1)


def shifted(field2: np.ndarray, rows: np.ndarray, col0: int, nlon: int, row_off,
            col_off) -> np.ndarray:
    """Bilinear samples of a periodic field at shifted positions, (T, nlat, nlon) complex.

    ``field2`` is `periodic_field` output (ny, 2 nx); destination cell (i, j) at time
    t takes the value at source row ``rows[i] + row_off[t]`` and source column
    ``col0 + j + col_off[t, i]`` (both in cells, wrapped periodically).
    """
    ny, nx = field2.shape[0], field2.shape[1] // 2
    if nlon > nx:
        raise ValueError(f"mean_flow.shifted: box of {nlon} columns wider than the field ({nx})")
    row_off = np.asarray(row_off, dtype=np.float64)
    steady = bool(np.all(row_off == row_off[0]))  # the truth: one source row per row
    r = rows[None, :] + (row_off[:1] if steady else row_off)[:, None]  # (T or 1, nlat)
    r0 = np.floor(r)
    fr = (r - r0).astype(np.float32)[:, :, None]
    r0 = r0.astype(np.int64) % ny
    r1 = (r0 + 1) % ny
    c = col0 + np.asarray(col_off, dtype=np.float64)  # (T, nlat)
    c0 = np.floor(c)
    fc = (c - c0).astype(np.float32)[:, :, None]
    start = c0.astype(np.int64) % nx
    # One contiguous window of nlon + 1 columns per (time, row) of a source row.
    if steady:  # blend the two source rows once over the whole width, then gather
        blended = field2[r0[0]]
        blended += fr[0] * (field2[r1[0]] - blended)
        windows = np.lib.stride_tricks.sliding_window_view(blended, nlon + 1, axis=1)
        a = windows[np.arange(rows.size)[None, :], start]  # (T, nlat, nlon + 1)
    else:  # a forecast: the source rows move with lead; gather both, then blend
        windows = np.lib.stride_tricks.sliding_window_view(field2, nlon + 1, axis=1)
        a = windows[r0, start]
        a += fr * (windows[r1, start] - a)
    return a[:, :, :-1] + fc * (a[:, :, 1:] - a[:, :, :-1])
