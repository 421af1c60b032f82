"""Mesoscale eddies: a seeded population table and its velocity on a lon/lat grid.

Each eddy is a Gaussian streamfunction psi = (g A / f) exp(-r^2 / (2 L^2)) whose
amplitude A (sea-surface height, m) grows and decays over its lifetime while its
centre drifts westward at about the long baroclinic Rossby-wave speed (Chelton et al.
2011, Prog. Oceanogr. 91, "Global observations of nonlinear mesoscale eddies"). The
Gaussian is separable, so the velocity of E eddies on an (nlat, nlon) grid is two
matrix products (nlat, E) @ (E, nlon) per time step; each factor is cut to zero
beyond ``cutoff_sigma`` L, so a box only needs the eddies whose support meets it and
a sub-box gives exactly the crop of a larger box.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..fields.grid import M_PER_DEG

G_MPS2 = 9.81
OMEGA_EARTH = 7.2921e-5  # rad/s


def coriolis(lat_deg):
    """Coriolis parameter f = 2 Omega sin(lat) in 1/s."""
    return 2.0 * OMEGA_EARTH * np.sin(np.deg2rad(lat_deg))


class EddyTable(NamedTuple):
    """One row per eddy (1-D arrays of equal length); times in s since the ocean's epoch."""

    t_birth_s: np.ndarray
    life_s: np.ndarray
    lon0: np.ndarray  # birth position, degrees
    lat0: np.ndarray
    amp_m: np.ndarray  # signed peak SSH amplitude (> 0 anticyclone in the north)
    radius_m: np.ndarray  # Gaussian e-folding scale L = radius of maximum speed
    cx_mps: np.ndarray  # drift velocity
    cy_mps: np.ndarray

    @property
    def size(self) -> int:
        """Number of eddies."""
        return int(self.t_birth_s.size)

    def take(self, idx) -> "EddyTable":
        """Rows ``idx`` as a new table."""
        return EddyTable(*(np.asarray(a)[idx] for a in self))


def _lerp_lat(lat, at_15n, at_40n):
    """Linear in latitude between the values at 15N and 40N (clipped)."""
    s = np.clip((np.asarray(lat) - 15.0) / 25.0, 0.0, 1.0)
    return at_15n + s * (at_40n - at_15n)


def draw_eddies(rng: np.random.Generator, n: int, settings, *, lon_range, lat_range,
                t_range_s) -> EddyTable:
    """Draw ``n`` eddies born uniformly in a lon/lat box and a time interval.

    ``settings`` is an `strandrisk.ocean.synthetic.OceanSettings` (its ``eddy_*`` fields).
    """
    s = settings
    lon0 = rng.uniform(*lon_range, n)
    lat0 = rng.uniform(*lat_range, n)
    t_birth = rng.uniform(*t_range_s, n)
    life_d = s.eddy_life_min_d + rng.exponential(s.eddy_life_extra_mean_d, n)
    life_d = np.minimum(life_d, s.eddy_life_max_d)
    sign = rng.choice([-1.0, 1.0], n)
    amp = sign * s.eddy_amp_median_m * np.exp(s.eddy_amp_log_sigma * rng.standard_normal(n))
    radius_km = _lerp_lat(lat0, s.eddy_radius_km_15n, s.eddy_radius_km_40n)
    radius_km = radius_km * np.exp(s.eddy_radius_log_sigma * rng.standard_normal(n))
    c_west = _lerp_lat(lat0, s.eddy_drift_mps_15n, s.eddy_drift_mps_40n)
    # Cyclones (amp < 0 in the north) drift poleward, anticyclones equatorward
    # (Morrow et al. 2004; Chelton et al. 2011, Sec. 4.2).
    cx = -c_west + s.eddy_drift_noise_mps * rng.standard_normal(n)
    cy = -np.sign(amp) * s.eddy_meridional_ratio * c_west
    cy = cy + s.eddy_drift_noise_mps * rng.standard_normal(n)
    return EddyTable(t_birth, life_d * 86400.0, lon0, lat0, amp, radius_km * 1e3, cx, cy)


class EddyState(NamedTuple):
    """Eddy centres and strengths at a run of times: arrays (T, E), radius (E,)."""

    lon: np.ndarray
    lat: np.ndarray
    psi_m2ps: np.ndarray  # peak streamfunction g A(t) / f, m^2/s
    radius_m: np.ndarray


def envelope(age_frac):
    """Amplitude over a lifetime, sin(pi s) for s in [0, 1] and 0 outside.

    Eddies grow and decay about symmetrically over their life (Samelson et al. 2014,
    J. Phys. Oceanogr. 44, composite amplitude histories).
    """
    s = np.asarray(age_frac)
    return np.where((s > 0.0) & (s < 1.0), np.sin(np.pi * np.clip(s, 0.0, 1.0)), 0.0)


def eddy_state(table: EddyTable, t_s: np.ndarray) -> EddyState:
    """Positions and streamfunction amplitudes of every eddy of ``table`` at ``t_s``."""
    t = np.asarray(t_s, dtype=np.float64)[:, None]
    age = t - table.t_birth_s[None, :]
    lat = table.lat0 + table.cy_mps * age / M_PER_DEG
    lon = table.lon0 + table.cx_mps * age / (M_PER_DEG * np.cos(np.deg2rad(table.lat0)))
    amp = table.amp_m * envelope(age / table.life_s)
    psi = G_MPS2 * amp / coriolis(lat)
    return EddyState(lon, lat, psi, np.asarray(table.radius_m, dtype=np.float64))


def select(state: EddyState, lon_axis, lat_axis, cutoff_sigma: float) -> EddyState:
    """Keep the eddies that are alive and whose cut-off support meets the grid."""
    r_lat = cutoff_sigma * state.radius_m / M_PER_DEG
    r_lon = r_lat / np.cos(np.deg2rad(np.clip(np.abs(state.lat).max(axis=0), 0.0, 80.0)))
    alive = np.any(state.psi_m2ps != 0.0, axis=0)
    near = (
        (state.lon.max(axis=0) + r_lon >= lon_axis[0])
        & (state.lon.min(axis=0) - r_lon <= lon_axis[-1])
        & (state.lat.max(axis=0) + r_lat >= lat_axis[0])
        & (state.lat.min(axis=0) - r_lat <= lat_axis[-1])
    )
    k = np.flatnonzero(alive & near)
    return EddyState(state.lon[:, k], state.lat[:, k], state.psi_m2ps[:, k], state.radius_m[k])


def eddy_velocity(state: EddyState, lon_axis, lat_axis, cutoff_sigma: float):
    """Velocity (u, v), each (T, nlat, nlon) float32 m/s, of the eddies on a grid.

    u = -d psi/dy = psi (y - y0) / L^2 g,  v = d psi/dx = -psi (x - x0) / L^2 g, with
    g = gx(x) gy(y) the separable Gaussian; x is measured at the eddy's latitude.
    """
    lon_axis = np.asarray(lon_axis, dtype=np.float64)
    lat_axis = np.asarray(lat_axis, dtype=np.float64)
    state = select(state, lon_axis, lat_axis, cutoff_sigma)
    nt = state.lon.shape[0]
    if state.radius_m.size == 0:
        z = np.zeros((nt, lat_axis.size, lon_axis.size), np.float32)
        return z, z.copy()
    rad = state.radius_m[None, :, None]
    coslat = np.cos(np.deg2rad(state.lat))[:, :, None]
    dx = ((lon_axis[None, None, :] - state.lon[:, :, None]) * M_PER_DEG * coslat) / rad
    dy = ((lat_axis[None, None, :] - state.lat[:, :, None]) * M_PER_DEG) / rad
    dx = dx.astype(np.float32)
    dy = dy.astype(np.float32)
    gx = np.exp(-0.5 * dx * dx) * (np.abs(dx) < cutoff_sigma)
    gy = np.exp(-0.5 * dy * dy) * (np.abs(dy) < cutoff_sigma)
    w = (state.psi_m2ps / state.radius_m[None, :]).astype(np.float32)[:, :, None]  # m/s
    # (T, E, nlat)^T @ (T, E, nlon) -> (T, nlat, nlon)
    u = np.matmul(np.swapaxes(w * dy * gy, 1, 2), gx)
    v = -np.matmul(np.swapaxes(gy, 1, 2), w * dx * gx)
    return u.astype(np.float32, copy=False), v.astype(np.float32, copy=False)
