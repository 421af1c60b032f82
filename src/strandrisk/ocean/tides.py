"""Barotropic M2 and K1 tidal currents that grow over shallow water.

A tidal wave of elevation amplitude eta in depth H carries a current of about
eta sqrt(g / H) (shallow-water long wave), so currents are a few cm/s over the deep
ocean and tens of cm/s over the shelf. The ellipses are aligned across the depth
contours (flood and ebb on and off the shelf), turn clockwise with a fixed minor/major
ratio, and their phase varies smoothly like a progressive wave. The field is stored
as cos/sin coefficients per cell, so evaluating T times is one (T, 4) @ (4, cells)
product per component.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..fields.sources import SourceWrapper
from .eddies import G_MPS2

#: Angular frequencies (rad/s) of the principal lunar semidiurnal and lunisolar diurnal
#: constituents: periods 12.4206 h and 23.9345 h.
OMEGA_M2 = 2.0 * np.pi / (12.4206012 * 3600.0)
OMEGA_K1 = 2.0 * np.pi / (23.9344697 * 3600.0)


def tidal_coefficients(depth_m, lon, lat, settings) -> np.ndarray:
    """Cos/sin coefficients (2 components, 4, nlat, nlon) float32 of the tidal current.

    Row order of the 4: cos(w_M2 t), sin(w_M2 t), cos(w_K1 t), sin(w_K1 t).
    ``depth_m`` (nlat, nlon) is positive down, 0 on land (where the current is 0).
    """
    s = settings
    depth = np.asarray(depth_m, dtype=np.float64)
    wet = depth > 0.0
    h = np.maximum(depth, s.tide_min_depth_m)
    speed_per_m = np.sqrt(G_MPS2 / h)  # current per metre of elevation, 1/s * m
    # Major axis across the smoothed depth contours.
    smooth = ndimage.gaussian_filter(depth, sigma=2.0, mode="nearest")
    gy, gx = np.gradient(smooth)
    theta = np.arctan2(gy, gx)
    lon2, lat2 = np.meshgrid(np.asarray(lon, float), np.asarray(lat, float))
    coef = np.zeros((2, 4, *depth.shape), dtype=np.float64)
    for j, (eta, phase0) in enumerate(((s.tide_m2_elevation_m, 0.0),
                                       (s.tide_k1_elevation_m, 1.3))):
        amp = np.minimum(eta * speed_per_m, s.tide_max_mps) * wet
        # A slow progressive phase (a synthetic stand-in for the real cotidal charts).
        phi = phase0 + 2.0 * np.pi * ((lat2 - 15.0) / 40.0 + (lon2 + 160.0) / 110.0)
        a_c, a_s = amp * np.cos(phi), amp * np.sin(phi)  # along the major axis
        eps = s.tide_minor_ratio
        b_c, b_s = eps * amp * np.sin(phi), -eps * amp * np.cos(phi)  # minor axis, clockwise
        c, sn = np.cos(theta), np.sin(theta)
        coef[0, 2 * j], coef[0, 2 * j + 1] = c * a_c - sn * b_c, c * a_s - sn * b_s
        coef[1, 2 * j], coef[1, 2 * j + 1] = sn * a_c + c * b_c, sn * a_s + c * b_s
    return coef.astype(np.float32)


def tidal_basis(t_s) -> np.ndarray:
    """(T, 4) float32 of cos/sin of the M2 and K1 phases at times ``t_s`` (s)."""
    t = np.asarray(t_s, dtype=np.float64)
    return np.stack([np.cos(OMEGA_M2 * t), np.sin(OMEGA_M2 * t),
                     np.cos(OMEGA_K1 * t), np.sin(OMEGA_K1 * t)], axis=1).astype(np.float32)


def tidal_velocity(coef: np.ndarray, t_s):
    """Tidal (u, v), each (T, nlat, nlon) float32, from `tidal_coefficients` output."""
    b = tidal_basis(t_s)
    shape = coef.shape[2:]
    flat = coef.reshape(2, 4, -1)
    return tuple((b @ flat[c]).reshape(b.shape[0], *shape) for c in range(2))



class WithoutTides(SourceWrapper):
    """A synthetic ocean whose truth has no tides; its forecasts unchanged.

    The synthetic forecasts carry no tides (HYCOM's have none), so the tides are part
    of the forecast error: this wrapper is the sensitivity study's "tides off" truth
    (issue 22), on the same eddies, mean flow and wind, hence the same missions.

    Parameters
    ----------
    ocean
        The synthetic ocean (`strandrisk.ocean.synthetic.SyntheticOcean`), or a
        wrapper of it.

    Raises
    ------
    TypeError
        For a source without tides to switch off (real currents).
    """

    def __init__(self, ocean):
        import inspect

        base = ocean
        while isinstance(base, SourceWrapper):
            base = base.source
        if "tides" not in inspect.signature(base.hindcast).parameters:
            raise TypeError(f"{getattr(base, 'label', type(base).__name__)}: no tides to "
                            "switch off (only the synthetic ocean's truth has tides)")
        super().__init__(ocean)
        self.label = f"{getattr(ocean, 'label', 'SYNTHETIC ocean')}, truth without tides"

    def hindcast(self, start, end, region=None, **kwargs):
        """The ocean's truth without its tides."""
        return self.source.hindcast(start, end, region, **{**kwargs, "tides": False})
