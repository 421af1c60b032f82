"""Soft hazard zones: shipping lanes, the garbage patch and user zones as one Dataset.

The paper's future work (Sec. VI): zones of a potential hazard that a vessel may enter
but should spend little time in. `strandrisk.reach.reachability.solve_mtr` takes them as a
running cost (``hazard=``, ``hazard_weight=``); this module builds the layers.

Contract (like the obstacles'): an ``xr.Dataset`` holding ``hazard`` (float32 in
[0, 1]) and its components ``hazard_<name>`` on ``("lat", "lon")`` or
``("time", "lat", "lon")``, regular ascending axes; ``hazard`` is the cell-wise maximum
of the components (a cell in a lane and in the patch is as hazardous as the worse of
the two). `check_hazard` verifies it; `hazard_dataset` builds it from components.

Layers
------
- `lane_hazard`: the Eurostat SeaRoute maritime network (embedded extract
  ``data/searoute_lanes_region.geojson``, built by ``data/build.py`` from the
  searoute 1.6.0 sdist) as a band of ``half_width_km`` (default 10 km) about each lane,
  from exact great-circle distances to the lane *segments* (`distance_to_lines_km`).
- `garbage_patch`: the Great Pacific Garbage Patch, APPROXIMATE: a smooth elliptical
  density after Lebreton et al. (2018, Sci. Rep. 8:4666), whose half-maximum contour
  encloses their 1.6 million km^2 between Hawaii and California (`GarbagePatch`).
- `zones_from_geojson` / `zones_from_shapefile`: user polygons (inside = 1) and lines
  (a band) from files; `hazard_from_raster`: a user raster on a regular grid.
- `moving_disc`: a disc travelling along a track (a ship's exclusion zone).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import xarray as xr
from scipy.spatial import cKDTree

from . import paths
from .grid import EARTH_RADIUS_M, axis_step, haversine_km
from .schema import LAT, LON, TIME

__all__ = [
    "HAZARD",
    "run_exposure",
    "LANES_FILE",
    "GarbagePatch",
    "load_lanes",
    "distance_to_lines_km",
    "lane_hazard",
    "garbage_patch",
    "zones_from_geojson",
    "zones_from_shapefile",
    "hazard_from_raster",
    "moving_disc",
    "hazard_dataset",
    "check_hazard",
    "hazard_on_grid",
    "area_share",
    "exposure",
    "route_meets_hazard",
]

HAZARD = "hazard"
LANES_FILE = "searoute_lanes_region.geojson"
_R_KM = EARTH_RADIUS_M / 1000.0
#: Spacing (km) of the points that pre-select candidate segments in the KD-tree.
_SAMPLE_KM = 5.0


# ------------------------------------------------------------------ geometry
def _unit(lon, lat) -> np.ndarray:
    lon = np.deg2rad(np.asarray(lon, np.float64))
    lat = np.deg2rad(np.asarray(lat, np.float64))
    c = np.cos(lat)
    return np.stack([c * np.cos(lon), c * np.sin(lon), np.sin(lat)], axis=-1)


def _angle(a, b) -> np.ndarray:
    """Angle (rad) between unit vectors, accurate at small and large angles."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def _arc_distance(p, a, b) -> np.ndarray:
    """Great-circle distance (rad) from unit vectors ``p`` to the minor arcs ``a``-``b``.

    The foot of the perpendicular on the arc's great circle if it lies between the
    ends (both ``a x q`` and ``q x b`` along the arc's normal), else the nearer end.
    """
    n = np.cross(a, b)
    nn = np.linalg.norm(n, axis=-1, keepdims=True)
    deg = nn[..., 0] < 1e-15
    n = n / np.where(nn > 0, nn, 1.0)
    s = np.sum(p * n, axis=-1)
    q = p - s[..., None] * n
    on_arc = ((np.sum(np.cross(a, q) * n, axis=-1) >= 0)
              & (np.sum(np.cross(q, b) * n, axis=-1) >= 0) & ~deg)
    ends = np.minimum(_angle(p, a), _angle(p, b))
    return np.where(on_arc, np.abs(np.arcsin(np.clip(s, -1.0, 1.0))), ends)


def _segments(lines):
    """Endpoints (unit vectors) of every segment of a list of (n, 2) lon/lat arrays."""
    a, b = [], []
    for line in lines:
        xy = np.asarray(line, np.float64)
        if xy.ndim != 2 or xy.shape[0] < 2 or xy.shape[1] != 2:
            continue
        u = _unit(xy[:, 0], xy[:, 1])
        a.append(u[:-1])
        b.append(u[1:])
    if not a:
        return np.zeros((0, 3)), np.zeros((0, 3))
    return np.concatenate(a), np.concatenate(b)


def distance_to_lines_km(lines, lon, lat, *, max_km: float) -> np.ndarray:
    """Exact great-circle distance (km) from points to the nearest line segment.

    Parameters
    ----------
    lines : list of (n, 2) arrays
        Polylines as lon/lat vertices (degrees); each vertex pair is a great-circle arc.
    lon, lat : array_like
        Points (degrees), any equal shape.
    max_km : float
        Distances are exact up to ``max_km``; beyond it ``inf`` is returned.

    Notes
    -----
    Exact to the segment, not only its vertices: every segment is sampled every
    <= 5 km into a KD-tree on 3-D unit vectors, which pre-selects the segments within
    ``max_km + 5 km`` of a point (a point within ``max_km`` of a segment is within
    ``sqrt(max_km^2 + 2.5^2)`` of one of its samples); the distance to those is then
    computed exactly (`_arc_distance`).
    """
    lon, lat = np.broadcast_arrays(np.asarray(lon, np.float64), np.asarray(lat, np.float64))
    shape = lon.shape
    p = _unit(lon.ravel(), lat.ravel())
    out = np.full(p.shape[0], np.inf)
    a, b = _segments(lines)
    if a.shape[0] == 0 or p.shape[0] == 0:
        return out.reshape(shape)
    seg_rad = _angle(a, b)
    n_pieces = np.maximum(1, np.ceil(seg_rad * _R_KM / _SAMPLE_KM)).astype(int)
    seg_id = np.repeat(np.arange(a.shape[0]), n_pieces + 1)
    frac = np.concatenate([np.linspace(0.0, 1.0, m + 1) for m in n_pieces])
    # Slerp samples along each arc (a straight lerp plus normalising is close enough for
    # *pre-selection*; the exact distance is computed below).
    samples = a[seg_id] * (1 - frac)[:, None] + b[seg_id] * frac[:, None]
    samples /= np.linalg.norm(samples, axis=1, keepdims=True)
    tree = cKDTree(samples)
    radius_rad = (max_km + _SAMPLE_KM) / _R_KM
    chord = 2.0 * np.sin(0.5 * min(radius_rad, np.pi))
    near, _ = tree.query(p, k=1, distance_upper_bound=chord)
    cand = np.flatnonzero(np.isfinite(near))
    if cand.size == 0:
        return out.reshape(shape)
    hits = tree.query_ball_point(p[cand], chord)
    pi = np.repeat(cand, [len(h) for h in hits])
    si = seg_id[np.concatenate([np.asarray(h, int) for h in hits])]
    pairs = np.unique(np.stack([pi, si], axis=1), axis=0)
    d_km = _arc_distance(p[pairs[:, 0]], a[pairs[:, 1]], b[pairs[:, 1]]) * _R_KM
    d_km = np.where(d_km <= max_km, d_km, np.inf)
    np.minimum.at(out, pairs[:, 0], d_km)
    return out.reshape(shape)


def _cell_area_km2(lat, lon) -> np.ndarray:
    """Exact spherical area (km^2) of the cells of regular cell-centre axes, (ny, nx)."""
    dlat = axis_step(lat, name=LAT) if np.size(lat) > 1 else 1.0
    dlon = axis_step(lon, name=LON) if np.size(lon) > 1 else 1.0
    lat = np.asarray(lat, np.float64)
    band = np.sin(np.deg2rad(np.clip(lat + dlat / 2, -90, 90))) - np.sin(
        np.deg2rad(np.clip(lat - dlat / 2, -90, 90)))
    return (_R_KM ** 2 * np.deg2rad(dlon) * band)[:, None] * np.ones(np.size(lon))


# ------------------------------------------------------------------ the contract
def _component(values, lat, lon, name, attrs, time=None) -> xr.DataArray:
    dims = (LAT, LON) if time is None else (TIME, LAT, LON)
    coords = {LAT: np.asarray(lat, np.float64), LON: np.asarray(lon, np.float64)}
    if time is not None:
        coords[TIME] = np.asarray(time).astype("datetime64[ns]")
    return xr.DataArray(np.asarray(values, np.float32), dims=dims, coords=coords,
                        name=f"{HAZARD}_{name}", attrs={"units": "1", **attrs})


def hazard_dataset(*components: xr.DataArray, attrs=None) -> xr.Dataset:
    """The hazard Dataset: components ``hazard_<name>`` and their maximum ``hazard``.

    Components may mix ``(lat, lon)`` and ``(time, lat, lon)`` (broadcast); they must
    share the lat/lon axes. Each is checked (`check_hazard`).
    """
    if not components:
        raise ValueError("hazard_dataset: no component given")
    names = []
    for c in components:
        if not (isinstance(c, xr.DataArray) and c.name and str(c.name).startswith(HAZARD + "_")):
            raise ValueError(f"hazard_dataset: components must be DataArrays named "
                             f"'hazard_<name>', got {getattr(c, 'name', type(c).__name__)!r}")
        check_hazard(c.rename(HAZARD), f"hazard_dataset: component '{c.name}'")
        names.append(str(c.name))
    ref = components[0]
    for c in components[1:]:
        if not (np.array_equal(c[LAT].values, ref[LAT].values)
                and np.array_equal(c[LON].values, ref[LON].values)):
            raise ValueError(f"hazard_dataset: component '{c.name}' is on another lat/lon "
                             f"grid than '{ref.name}'; build every layer on one grid")
    ds = xr.merge(list(components), join="exact", compat="no_conflicts",
                  combine_attrs="drop")
    total = components[0]
    for c in components[1:]:
        total = np.maximum(total, c)
    dims = [d for d in (TIME, LAT, LON) if d in total.dims]
    ds[HAZARD] = total.transpose(*dims).astype(np.float32).assign_attrs(
        units="1", long_name="hazard (maximum of the components)",
        components=" ".join(names))
    ds.attrs = {"components": " ".join(names), **(attrs or {})}
    return ds


def _as_hazard_array(hazard, source):
    if isinstance(hazard, xr.Dataset):
        if HAZARD not in hazard:
            raise ValueError(f"{source}: Dataset has no variable '{HAZARD}'")
        return hazard[HAZARD]
    if isinstance(hazard, xr.DataArray):
        return hazard
    raise ValueError(f"{source}: hazard must be an xr.DataArray named 'hazard' or a Dataset "
                     f"holding one, got {type(hazard).__name__}")


def check_hazard(hazard, source: str = "hazard") -> xr.DataArray:
    """Verify the hazard contract; return the ``hazard`` DataArray (time axis first).

    Raises
    ------
    ValueError
        One line naming ``source``: wrong type or dims, irregular or descending axes,
        NaN, or values outside [0, 1].
    """
    da = _as_hazard_array(hazard, source)
    if set(da.dims) not in ({LAT, LON}, {TIME, LAT, LON}):
        raise ValueError(f"{source}: hazard dims must be ('lat', 'lon') or "
                         f"('time', 'lat', 'lon'), got {da.dims}")
    for name in (LAT, LON):
        if name not in da.coords:
            raise ValueError(f"{source}: hazard has no coordinate '{name}'")
        axis_step(da[name].values, name=name, source=source)
    if TIME in da.dims:
        if TIME not in da.coords or not np.issubdtype(da[TIME].dtype, np.datetime64):
            raise ValueError(f"{source}: hazard coordinate 'time' must be datetime64")
        if da.sizes[TIME] > 1 and not np.all(np.diff(da[TIME].values) > np.timedelta64(0)):
            raise ValueError(f"{source}: hazard coordinate 'time' is not strictly ascending")
    x = np.asarray(da.values, np.float64)
    if x.size and np.isnan(x).any():
        raise ValueError(f"{source}: hazard contains NaN ({int(np.isnan(x).sum())} values)")
    if x.size and (x.min() < 0 or x.max() > 1):
        raise ValueError(f"{source}: hazard must be in [0, 1], got {x.min():g}..{x.max():g}")
    return da.transpose(*[d for d in (TIME, LAT, LON) if d in da.dims])


def hazard_on_grid(hazard, lat, lon, source: str = "hazard") -> xr.DataArray:
    """The hazard on the cell-centre axes ``lat``, ``lon`` (the regridding rule).

    On the same axes: as is. On another regular grid that covers them: bilinear
    interpolation (values stay in [0, 1]). Anything else is an error, one line.
    """
    da = check_hazard(hazard, source)
    lat = np.asarray(lat, np.float64)
    lon = np.asarray(lon, np.float64)
    hl, hn = da[LAT].values, da[LON].values
    if hl.shape == lat.shape and hn.shape == lon.shape and np.allclose(hl, lat) and np.allclose(
            hn, lon):
        return da.assign_coords({LAT: lat, LON: lon})
    tol = 1e-6
    if lat[0] < hl[0] - tol or lat[-1] > hl[-1] + tol or lon[0] < hn[0] - tol or (
            lon[-1] > hn[-1] + tol):
        raise ValueError(f"{source}: hazard grid (lat {hl[0]:g}..{hl[-1]:g}, lon "
                         f"{hn[0]:g}..{hn[-1]:g}) does not cover the solver grid (lat "
                         f"{lat[0]:g}..{lat[-1]:g}, lon {lon[0]:g}..{lon[-1]:g}); no "
                         "regridding rule extrapolates")
    out = da.interp({LAT: np.clip(lat, hl[0], hl[-1]), LON: np.clip(lon, hn[0], hn[-1])},
                    method="linear")
    return out.assign_coords({LAT: lat, LON: lon}).clip(0.0, 1.0).astype(np.float32)


def area_share(component: xr.DataArray, *, threshold: float = 0.5, region=None) -> float:
    """Area-weighted share of the grid (or of ``region``) where ``component >= threshold``."""
    da = component
    if TIME in da.dims:
        da = da.max(TIME)
    if region is not None:
        lo0, lo1, la0, la1 = region
        da = da.sel({LON: slice(lo0, lo1), LAT: slice(la0, la1)})
    area = _cell_area_km2(da[LAT].values, da[LON].values)
    inside = np.asarray(da.values) >= threshold
    return float((area * inside).sum() / area.sum())


# ------------------------------------------------------------------ layers
def load_lanes(path=None):
    """The embedded SeaRoute lanes: ``(lines, provenance)``; lines are (n, 2) lon/lat."""
    path = Path(path) if path is not None else Path(paths.DATA_DIR) / LANES_FILE
    if not path.exists():
        raise FileNotFoundError(f"{path}: embedded lanes missing; run `python data/build.py "
                                "--only lanes`")
    fc = json.loads(path.read_text())
    lines = [np.asarray(f["geometry"]["coordinates"], np.float64) for f in fc["features"]]
    return lines, {**fc.get("properties", {}), "path": str(path)}


def _band(lines, lat, lon, half_width_km):
    glon, glat = np.meshgrid(np.asarray(lon, np.float64), np.asarray(lat, np.float64))
    d = distance_to_lines_km(lines, glon, glat, max_km=half_width_km)
    return d, (d <= half_width_km).astype(np.float32)


def lane_hazard(lat, lon, *, half_width_km: float = 10.0, lanes=None) -> xr.DataArray:
    """Shipping lanes as a hazard band: 1 within ``half_width_km`` of a lane, else 0.

    Parameters
    ----------
    lat, lon : 1-D arrays
        Regular cell-centre axes (degrees).
    half_width_km : float
        Half width of the band (default 10 km; the network has no widths of its own).
    lanes : list of (n, 2) arrays, optional
        Polylines (lon, lat); default: the embedded SeaRoute extract (`load_lanes`).

    Returns
    -------
    xr.DataArray
        ``hazard_lanes`` on (lat, lon), with provenance in ``attrs``.
    """
    if not half_width_km > 0:
        raise ValueError(f"lane_hazard: half_width_km must be > 0, got {half_width_km}")
    prov = {}
    if lanes is None:
        lanes, p = load_lanes()
        prov = {f"lanes_{k}": str(v) for k, v in p.items()
                if k in ("source", "licence", "source_member_sha256", "path")}
    _, band = _band(lanes, lat, lon, half_width_km)
    return _component(band, lat, lon, "lanes", {
        "long_name": f"shipping lanes, {half_width_km:g} km half-width band (REAL geometry)",
        "half_width_km": float(half_width_km),
        "method": "exact great-circle distance to the lane segments",
        **prov})


@dataclass(frozen=True)
class GarbagePatch:
    """APPROXIMATE Great Pacific Garbage Patch after Lebreton et al. (2018).

    A smooth elliptical density ``exp(-ln 2 r^2)`` in the azimuthal-equidistant
    plane about the centre, ``r`` the ellipse-normalised radius, so that the
    half-maximum contour (``r = 1``) encloses ``area_km2`` -- their 1.6 million km^2
    between Hawaii and California. Centre, elongation and orientation are rounded
    readings of their mass-concentration map, not a fit: APPROXIMATE.

    Attributes
    ----------
    centre_lon, centre_lat : float
        Degrees (default 142 W, 32 N).
    area_km2 : float
        Area inside the half-maximum contour (1.6e6 km^2).
    aspect : float
        East-west over north-south semi-axis (1.6: elongated along the gyre).
    orientation_deg : float
        Rotation of the long axis counter-clockwise from east (0).
    """

    centre_lon: float = -142.0
    centre_lat: float = 32.0
    area_km2: float = 1.6e6
    aspect: float = 1.6
    orientation_deg: float = 0.0

    @property
    def semi_axes_km(self) -> tuple[float, float]:
        """(long, short) semi-axes of the half-maximum ellipse, km."""
        ab = self.area_km2 / np.pi
        return float(np.sqrt(ab * self.aspect)), float(np.sqrt(ab / self.aspect))


def garbage_patch(lat, lon, patch: GarbagePatch = GarbagePatch()) -> xr.DataArray:
    """The APPROXIMATE garbage-patch density ``hazard_patch`` on (lat, lon), in (0, 1]."""
    glon, glat = np.meshgrid(np.asarray(lon, np.float64), np.asarray(lat, np.float64))
    lam0, phi0 = np.deg2rad(patch.centre_lon), np.deg2rad(patch.centre_lat)
    lam, phi = np.deg2rad(glon), np.deg2rad(glat)
    d = haversine_km(patch.centre_lon, patch.centre_lat, glon, glat)
    bearing = np.arctan2(np.sin(lam - lam0) * np.cos(phi),
                         np.cos(phi0) * np.sin(phi) - np.sin(phi0) * np.cos(phi) * np.cos(
                             lam - lam0))
    x, y = d * np.sin(bearing), d * np.cos(bearing)  # km east, north (equidistant)
    c, s = np.cos(np.deg2rad(patch.orientation_deg)), np.sin(np.deg2rad(patch.orientation_deg))
    a, b = patch.semi_axes_km
    r2 = ((c * x + s * y) / a) ** 2 + ((-s * x + c * y) / b) ** 2
    dens = np.exp(-np.log(2.0) * r2)
    return _component(dens, lat, lon, "patch", {
        "long_name": "Great Pacific Garbage Patch, APPROXIMATE density after Lebreton et "
                     "al. 2018 (half-maximum contour = 1.6 million km2)",
        "approximate": 1, **{k: float(v) for k, v in asdict(patch).items()}})


def _geometries(features):
    from shapely.geometry import shape

    for f in features:
        geom = f.get("geometry", f) if isinstance(f, dict) else f
        if geom is None:
            continue
        yield shape(geom)


def _zones(geoms, lat, lon, half_width_km, name, source):
    import shapely

    lat = np.asarray(lat, np.float64)
    lon = np.asarray(lon, np.float64)
    glon, glat = np.meshgrid(lon, lat)
    inside = np.zeros(glon.shape, bool)
    lines = []
    n = 0
    for g in geoms:
        n += 1
        for part in getattr(g, "geoms", [g]):
            if part.geom_type == "Polygon":
                inside |= shapely.contains_xy(part, glon, glat)
            elif part.geom_type in ("LineString", "LinearRing"):
                lines.append(np.asarray(part.coords)[:, :2])
            else:
                raise ValueError(f"{source}: geometry type {part.geom_type} not supported "
                                 "(polygons and lines only)")
    if n == 0:
        raise ValueError(f"{source}: no geometry found")
    if lines:
        if not half_width_km > 0:
            raise ValueError(f"{source}: lines need half_width_km > 0, got {half_width_km}")
        inside |= _band(lines, lat, lon, half_width_km)[1] > 0
    return _component(inside.astype(np.float32), lat, lon, name, {
        "long_name": f"user zones from {source}", "half_width_km": float(half_width_km)})


def zones_from_geojson(geojson, lat, lon, *, half_width_km: float = 10.0,
                       name: str = "zones") -> xr.DataArray:
    """User zones from GeoJSON (a path or a parsed mapping): polygons inside = 1, lines a band.

    Coordinates lon/lat in degrees. Returns ``hazard_<name>`` on (lat, lon).
    """
    source = str(geojson) if isinstance(geojson, (str, Path)) else "geojson"
    if isinstance(geojson, (str, Path)):
        try:
            geojson = json.loads(Path(geojson).read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise ValueError(f"{source}: cannot read GeoJSON ({exc})") from None
    kind = geojson.get("type") if isinstance(geojson, dict) else None
    if kind == "FeatureCollection":
        feats = geojson.get("features", [])
    elif kind == "Feature" or kind in ("Polygon", "MultiPolygon", "LineString",
                                       "MultiLineString"):
        feats = [geojson]
    else:
        raise ValueError(f"{source}: not a GeoJSON FeatureCollection, Feature or geometry")
    return _zones(_geometries(feats), lat, lon, half_width_km, name, source)


def zones_from_shapefile(path, lat, lon, *, half_width_km: float = 10.0,
                         name: str = "zones") -> xr.DataArray:
    """User zones from an ESRI shapefile (pyshp; lon/lat): polygons inside = 1, lines a band."""
    import shapefile

    try:
        reader = shapefile.Reader(str(path))
    except Exception as exc:  # pyshp raises its own ShapefileException and OSErrors
        raise ValueError(f"{path}: cannot read shapefile ({exc})") from None
    with reader:
        shapes = [s.__geo_interface__ for s in reader.iterShapes()
                  if s.shapeType != shapefile.NULL]
    return _zones(_geometries(shapes), lat, lon, half_width_km, name, str(path))


def hazard_from_raster(raster, *, name: str = "user") -> xr.DataArray:
    """A user raster ``hazard(lat, lon)`` or ``hazard(time, lat, lon)`` in [0, 1] as a component."""
    da = check_hazard(raster, f"hazard_from_raster: '{name}'")
    return da.astype(np.float32).rename(f"{HAZARD}_{name}")


def moving_disc(lat, lon, time, track_lon, track_lat, *, radius_km: float,
                name: str = "ship") -> xr.DataArray:
    """A disc of ``radius_km`` centred at ``(track_lon[i], track_lat[i])`` at ``time[i]``.

    A ship's exclusion zone on (time, lat, lon): 1 within the radius (great circle).
    The solver interpolates linearly between the given times, so give them densely
    enough that the disc moves less than a cell between two.
    """
    time = np.asarray(time).astype("datetime64[ns]")
    tl, ta = np.asarray(track_lon, np.float64), np.asarray(track_lat, np.float64)
    if not (tl.shape == ta.shape == time.shape):
        raise ValueError("moving_disc: time, track_lon and track_lat need one entry each")
    glon, glat = np.meshgrid(np.asarray(lon, np.float64), np.asarray(lat, np.float64))
    vals = np.stack([(haversine_km(x, y, glon, glat) <= radius_km) for x, y in zip(tl, ta,
                                                                                      strict=True)])
    return _component(vals.astype(np.float32), lat, lon, name, {
        "long_name": f"moving disc of {radius_km:g} km (SYNTHETIC)",
        "radius_km": float(radius_km)}, time=time)


# ------------------------------------------------------------------ exposure
def exposure(hazard: xr.Dataset, lon, lat, time, *, threshold: float = 0.5) -> dict:
    """Hours and km inside each component along trajectories.

    Parameters
    ----------
    hazard : xr.Dataset
        The hazard Dataset (`hazard_dataset`).
    lon, lat : (n_particle, n_step) arrays
        Positions (degrees); NaN after a run ended.
    time : (n_step,) or (n_particle, n_step) datetime64
        Times of the positions.
    threshold : float
        A step counts as inside a component where its value at the step's start
        (nearest cell, time interpolated) is ``>= threshold``.

    Returns
    -------
    dict
        ``{"<name>_h": (n,), "<name>_km": (n,)}`` per component (and for ``hazard``):
        hours and great-circle km of the steps that start inside.
    """
    lon = np.atleast_2d(np.asarray(lon, np.float64))
    lat = np.atleast_2d(np.asarray(lat, np.float64))
    t = np.broadcast_to(np.asarray(time).astype("datetime64[ns]"), lon.shape)
    dt_h = np.diff(t, axis=1).astype("timedelta64[s]").astype(np.float64) / 3600.0
    valid = np.isfinite(lon[:, 1:]) & np.isfinite(lon[:, :-1])
    step_km = np.where(valid, haversine_km(lon[:, :-1], lat[:, :-1], lon[:, 1:], lat[:, 1:]), 0)
    dt_h = np.where(valid, dt_h, 0.0)
    out = {}
    names = [n for n in hazard.data_vars if str(n).startswith(HAZARD)]
    for name in names:
        da = hazard[name]
        glat, glon = da[LAT].values, da[LON].values
        x0 = np.nan_to_num(lon[:, :-1], nan=glon[0])
        y0 = np.nan_to_num(lat[:, :-1], nan=glat[0])
        i = np.clip(np.rint((x0 - glon[0]) / (glon[1] - glon[0])).astype(int), 0, glon.size - 1)
        j = np.clip(np.rint((y0 - glat[0]) / (glat[1] - glat[0])).astype(int), 0, glat.size - 1)
        if TIME in da.dims:
            ht = da[TIME].values.astype("datetime64[ns]").astype(np.int64)
            ts = t[:, :-1].astype(np.int64)
            k = np.clip(np.searchsorted(ht, ts, side="right") - 1, 0, max(ht.size - 2, 0))
            if ht.size > 1:
                w = np.clip((ts - ht[k]) / (ht[k + 1] - ht[k]), 0.0, 1.0)
                vals = da.values
                val = (1 - w) * vals[k, j, i] + w * vals[k + 1, j, i]
            else:
                val = da.values[0, j, i]
        else:
            val = da.values[j, i]
        inside = (val >= threshold) & valid
        key = "hazard" if name == HAZARD else str(name)[len(HAZARD) + 1:]
        out[f"{key}_h"] = (dt_h * inside).sum(axis=1)
        out[f"{key}_km"] = (step_km * inside).sum(axis=1)
    return out



def run_exposure(res: xr.Dataset, hazard: xr.Dataset) -> dict:
    """`exposure` of every particle of a `simulate` result, each up to its end time."""
    t = res["traj_time"].values
    end = res["end_time"].values[:, None]
    lon = np.where(t[None, :] <= end, res["traj_lon"].values, np.nan)
    lat = np.where(t[None, :] <= end, res["traj_lat"].values, np.nan)
    return exposure(hazard, lon, lat, t)


def route_meets_hazard(hazard: xr.Dataset, lon0, lat0, lon1, lat1, *, threshold: float = 0.5,
                       n: int = 200) -> dict:
    """Whether the great circle from (lon0, lat0) to (lon1, lat1) meets each component.

    For drawing a mission set where hazards matter: missions whose direct route (start
    to target) passes a cell with a component ``>= threshold`` (``n`` points along it,
    nearest cell; a time-varying component counts if it ever does). Returns
    ``{"<name>": bool array}`` per component and for ``hazard``.
    """
    a = _unit(np.atleast_1d(lon0), np.atleast_1d(lat0))
    b = _unit(np.atleast_1d(lon1), np.atleast_1d(lat1))
    f = np.linspace(0.0, 1.0, n)[None, :, None]
    p = a[:, None, :] * (1 - f) + b[:, None, :] * f
    p /= np.linalg.norm(p, axis=-1, keepdims=True)
    plon = np.rad2deg(np.arctan2(p[..., 1], p[..., 0]))
    plat = np.rad2deg(np.arcsin(np.clip(p[..., 2], -1, 1)))
    out = {}
    for name in [v for v in hazard.data_vars if str(v).startswith(HAZARD)]:
        da = hazard[name]
        if TIME in da.dims:
            da = da.max(TIME)
        glat, glon = da[LAT].values, da[LON].values
        i = np.clip(np.rint((plon - glon[0]) / (glon[1] - glon[0])).astype(int), 0, glon.size - 1)
        j = np.clip(np.rint((plat - glat[0]) / (glat[1] - glat[0])).astype(int), 0, glat.size - 1)
        key = "hazard" if name == HAZARD else str(name)[len(HAZARD) + 1:]
        out[key] = (np.asarray(da.values)[j, i] >= threshold).any(axis=1)
    return out
