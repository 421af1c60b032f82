"""Wind-driven surface drift: a divergent random field of travelling plane waves.

Ekman and windage drift follow the weather, so it varies on synoptic scales (days,
hundreds to thousands of km) and, unlike geostrophic flow, has divergence. It is
synthesised as a sum of K plane waves exp(i (kx lon + ky lat - omega t + phi)) with
independent random complex amplitudes for u and v (hence divergent), isotropic
wave vectors over a band of wavelengths, and frequencies of systems carried eastward
plus a random spread (the decorrelation time). Being analytic in (lon, lat, t), any
window and box is evaluated alone and agrees with any other: per time step it is one
(nlat, 2K) @ (2K, nlon) matrix product.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..fields.grid import M_PER_DEG

#: Latitude (deg) at which a degree of longitude is scaled for isotropy of the modes.
_LAT_REF = 27.5


class WindModes(NamedTuple):
    """K plane waves: wavenumbers per degree, frequency rad/s, complex amplitudes m/s."""

    kx_per_deg: np.ndarray
    ky_per_deg: np.ndarray
    omega_rps: np.ndarray
    a_u: np.ndarray  # complex (K,), phase included
    a_v: np.ndarray

    def concat(self, other: "WindModes") -> "WindModes":
        """Both sets of modes together (their fields add)."""
        return WindModes(*(np.concatenate([a, b]) for a, b in zip(self, other, strict=True)))


def draw_modes(rng: np.random.Generator, n_modes: int, rms_mps: float, *,
               wavelength_km: tuple[float, float], eastward_mps: float,
               decorrelation_d: float) -> WindModes:
    """Draw ``n_modes`` plane waves whose sum has ``rms_mps`` per velocity component.

    Wavelengths are log-uniform in ``wavelength_km``; the frequency is the eastward
    advection ``eastward_mps`` times kx plus a Gaussian spread whose width gives the
    temporal correlation exp(-tau^2 / decorrelation_d^2) of a fixed point.
    """
    lam_km = np.exp(rng.uniform(*np.log(wavelength_km), n_modes))
    theta = rng.uniform(0.0, 2.0 * np.pi, n_modes)
    k_per_m = 2.0 * np.pi / (lam_km * 1e3)
    kx_m, ky_m = k_per_m * np.cos(theta), k_per_m * np.sin(theta)
    kx_deg = kx_m * M_PER_DEG * np.cos(np.deg2rad(_LAT_REF))
    ky_deg = ky_m * M_PER_DEG
    sigma_omega = np.sqrt(2.0) / (decorrelation_d * 86400.0)
    omega = eastward_mps * kx_m + sigma_omega * rng.standard_normal(n_modes)
    # E|a|^2 = 2 rms^2 / K so that Re(sum a e^{i.}) has variance rms^2.
    scale = rms_mps * np.sqrt(1.0 / n_modes)
    a_u = scale * (rng.standard_normal(n_modes) + 1j * rng.standard_normal(n_modes))
    a_v = scale * (rng.standard_normal(n_modes) + 1j * rng.standard_normal(n_modes))
    return WindModes(kx_deg, ky_deg, omega, a_u, a_v)


def wind_velocity(modes: WindModes, t_s, lon_axis, lat_axis, *, modulation=None):
    """Velocity (u, v), each (T, nlat, nlon) float32 m/s, of the modes on a grid.

    ``modulation``: optional complex (T, K) factor on each mode's amplitude at each time
    (a forecast's phase error exp(i delta) or its fading memory of the truth).
    """
    t = np.asarray(t_s, dtype=np.float64)
    lon = np.asarray(lon_axis, dtype=np.float64)
    lat = np.asarray(lat_axis, dtype=np.float64)
    nt, k = t.size, modes.omega_rps.size
    phase_t = -np.outer(t, modes.omega_rps)  # float64: omega t reaches 1e3 rad
    rot_t = np.exp(1j * phase_t)  # (T, K)
    if modulation is not None:
        rot_t = rot_t * modulation
    ey = np.exp(1j * np.outer(lat, modes.ky_per_deg))  # (nlat, K)
    ex = np.exp(1j * np.outer(modes.kx_per_deg, lon))  # (K, nlon)
    y = np.concatenate([ey.real, -ey.imag], axis=1).astype(np.float32)  # (nlat, 2K)
    out = []
    for amp in (modes.a_u, modes.a_v):
        x = (rot_t * amp[None, :])[:, :, None] * ex[None, :, :]  # (T, K, nlon)
        xs = np.concatenate([x.real, x.imag], axis=1).astype(np.float32)  # (T, 2K, nlon)
        xs = np.ascontiguousarray(np.swapaxes(xs, 0, 1)).reshape(2 * k, nt * lon.size)
        f = (y @ xs).reshape(lat.size, nt, lon.size)
        out.append(np.ascontiguousarray(np.swapaxes(f, 0, 1)))
    return out[0], out[1]
