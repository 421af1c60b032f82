"""Lon/lat geometry: regions, regular axes and metres <-> degrees on the sphere.

Convention: a spherical Earth of mean radius 6371.0088 km (IUGG), so one degree of
latitude is 111.195 km. OceanParcels uses 1852 m per arc-minute (111.12 km per
degree, R = 6366.7 km); the 0.07 % difference is far below every tolerance here and
the mean radius is the one that makes haversine distances and the metric agree.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

EARTH_RADIUS_M = 6_371_008.8
M_PER_DEG = EARTH_RADIUS_M * np.pi / 180.0  # metres per degree of latitude


class Region(NamedTuple):
    """A lon/lat box in degrees, lon in [-180, 180)."""

    lon_min: float
    lon_max: float
    lat_min: float
    lat_max: float

    def contains(self, lon, lat):
        """Return a boolean array: inside the closed box."""
        lon = np.asarray(lon)
        lat = np.asarray(lat)
        return (
            (lon >= self.lon_min) & (lon <= self.lon_max)
            & (lat >= self.lat_min) & (lat <= self.lat_max)
        )

    def holds(self, other, eps: float = 1e-6) -> bool:
        """Whether the box ``other`` lies inside this one (degrees, to ``eps``)."""
        lo0, lo1, la0, la1 = other
        return (lo0 >= self.lon_min - eps and lo1 <= self.lon_max + eps
                and la0 >= self.lat_min - eps and la1 <= self.lat_max + eps)

    def pad(self, deg: float) -> "Region":
        """Grow the box by ``deg`` on every side."""
        return Region(self.lon_min - deg, self.lon_max + deg,
                      self.lat_min - deg, self.lat_max + deg)

    @property
    def centre(self) -> tuple[float, float]:
        """(lon, lat) of the box centre."""
        return 0.5 * (self.lon_min + self.lon_max), 0.5 * (self.lat_min + self.lat_max)


#: The paper's region: 15N-40N, 160W-105W.
PAPER_REGION = Region(-160.0, -105.0, 15.0, 40.0)
#: The paper's grid spacing (HYCOM 1/12 degree).
PAPER_RESOLUTION_DEG = 1.0 / 12.0


def as_region(region) -> Region:
    """Coerce a 4-sequence ``(lon_min, lon_max, lat_min, lat_max)`` to a `Region`.

    Raises
    ------
    ValueError
        If the box is empty or outside lon [-180, 180], lat [-90, 90].
    """
    if region is None:
        return PAPER_REGION
    try:
        r = Region(*(float(x) for x in region))
    except TypeError as err:
        raise ValueError(
            f"region must be (lon_min, lon_max, lat_min, lat_max), got {region!r}"
        ) from err
    if not (r.lon_min < r.lon_max and r.lat_min < r.lat_max):
        raise ValueError(f"region {tuple(r)} is empty: need lon_min < lon_max and "
                         "lat_min < lat_max")
    if r.lon_min < -180 or r.lon_max > 180 or r.lat_min < -90 or r.lat_max > 90:
        raise ValueError(f"region {tuple(r)} is outside lon [-180, 180], lat [-90, 90]")
    return r


def one_cell_deg(ds) -> float:
    """Just over one cell of ``ds``'s regular lon axis (degrees): a crop widened by it
    keeps the cell beyond a box's edge that interpolation on the box reads.
    """
    return 1.01 * float(abs(ds["lon"][1] - ds["lon"][0]))


def crop(ds, box, pad_deg: float = 0.0):
    """``ds`` (any xarray object on ascending ``lon``, ``lat``) over ``box``
    (lon_min, lon_max, lat_min, lat_max), widened by ``pad_deg`` on every side.
    """
    lon_min, lon_max, lat_min, lat_max = (float(x) for x in box)
    return ds.sel(lon=slice(lon_min - pad_deg, lon_max + pad_deg),
                  lat=slice(lat_min - pad_deg, lat_max + pad_deg))


def regular_axis(start: float, stop: float, step: float) -> np.ndarray:
    """Cell-centre coordinates covering ``[start, stop]`` with spacing ``step``.

    Cells are aligned to multiples of ``step`` (as HYCOM's 1/12 degree grid is), so two
    boxes on the same resolution share cell centres.
    """
    i0 = int(np.floor(start / step + 1e-9))
    i1 = int(np.ceil(stop / step - 1e-9))
    return (np.arange(i0, i1 + 1) * step).astype(np.float64)


def region_axes(region, resolution_deg: float = PAPER_RESOLUTION_DEG):
    """Return ``(lon, lat)`` regular cell-centre axes covering ``region``."""
    r = as_region(region)
    return (regular_axis(r.lon_min, r.lon_max, resolution_deg),
            regular_axis(r.lat_min, r.lat_max, resolution_deg))


def wrap_lon(lon):
    """Wrap longitudes to [-180, 180)."""
    return (np.asarray(lon, dtype=np.float64) + 180.0) % 360.0 - 180.0


def m_per_deg_lon(lat_deg):
    """Metres per degree of longitude at latitude ``lat_deg``."""
    return M_PER_DEG * np.cos(np.deg2rad(lat_deg))


def haversine_km(lon1, lat1, lon2, lat2):
    """Great-circle distance in km between points given in degrees (broadcasts)."""
    lon1, lat1, lon2, lat2 = (np.deg2rad(np.asarray(a, dtype=np.float64))
                              for a in (lon1, lat1, lon2, lat2))
    a = (np.sin(0.5 * (lat2 - lat1)) ** 2
         + np.cos(lat1) * np.cos(lat2) * np.sin(0.5 * (lon2 - lon1)) ** 2)
    return 2.0 * EARTH_RADIUS_M / 1000.0 * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0)))


def axis_step(axis: np.ndarray, *, name: str = "axis", source: str = "<array>",
              rtol: float = 1e-4) -> float:
    """Return the spacing of a strictly ascending regular axis, or raise.

    Raises
    ------
    ValueError
        One line naming ``source`` and ``name`` if the axis is too short, not strictly
        ascending, or irregular.
    """
    a = np.asarray(axis, dtype=np.float64)
    if a.ndim != 1 or a.size < 2:
        raise ValueError(f"{source}: coordinate '{name}' needs at least 2 values, has {a.size}")
    d = np.diff(a)
    if not np.all(d > 0):
        raise ValueError(f"{source}: coordinate '{name}' is not strictly ascending")
    step = float(np.median(d))
    if np.max(np.abs(d - step)) > rtol * abs(step) + 1e-9:
        raise ValueError(
            f"{source}: coordinate '{name}' is irregular (spacing {d.min():.6g}..{d.max():.6g})"
        )
    return step
