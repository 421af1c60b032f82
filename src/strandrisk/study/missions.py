"""The paper's mission generator.

A mission is a target disc, a final time and a start (place and time) from which the
target is reachable on the *true* currents (MTR without obstacles) in 5 to 9 days:

1. the target centre is uniform in the region, at least 0.5 deg from its boundary,
   at least 0.025 deg and at most 3 deg from the nearest obstacle;
2. the final time t_f is uniform (on the hour) over the year, leaving a full horizon
   T_max = 240 h before it;
3. the backward reachable tube of the target on the hindcast without obstacles is
   solved over [t_f - T_max, t_f]; the start is a cell drawn uniformly from those
   outside obstacles, inside the mission box, whose time-to-reach at
   t_0 = t_f - T_max lies in 5..9 days. (``feasible_with_obstacles``: the tube with
   the obstacles instead, so that every start has a safe route; the sensitivity
   study's feasibility factor, issue 22.)

Each mission is drawn from its own PRNG stream ``SeedSequence([seed, index])``, so a
mission set is reproducible, extendable, and can be generated in parallel. The solving
and simulation box is a fixed-size square around the target, shifted (not clipped) to
stay inside the region, so every mission has the same array shapes and the JAX code
compiles once.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from ..fields.file_lock import NETCDF_LOCK, load_netcdf
from ..fields.files import atomic_path
from ..fields.grid import M_PER_DEG, PAPER_REGION, Region, as_region

MISSION = "mission"


@dataclass(frozen=True)
class MissionSettings:
    """Parameters of the mission generator (defaults: the paper's)."""

    n_missions: int = 1146
    seed: int = 0
    region: tuple = tuple(PAPER_REGION)
    period_start: str = "2022-01-01"  # final times are drawn in this period
    period_end: str = "2023-01-01"
    horizon_h: float = 240.0  # T_max, and the BRT horizon before t_f
    ttr_min_h: float = 120.0  # 5 days
    ttr_max_h: float = 216.0  # 9 days
    boundary_margin_deg: float = 0.5
    obstacle_min_deg: float = 0.025
    obstacle_max_deg: float = 3.0
    target_radius_deg: float = 0.1
    box_half_deg: float = 3.0  # half side of the square solve/simulation box
    u_max_mps: float = 0.1
    max_tries: int = 50  # target draws per mission before giving up
    #: starts from the tube solved with the obstacles (False: without, the paper's)
    feasible_with_obstacles: bool = False

    def to_attrs(self) -> dict:
        """The settings as NetCDF-safe attributes."""
        d = dataclasses.asdict(self)
        d["region"] = list(d["region"])
        return {"mission_settings": json.dumps(d, sort_keys=True)}

    @classmethod
    def from_attrs(cls, attrs: dict) -> "MissionSettings":
        """Inverse of `to_attrs`."""
        d = json.loads(attrs["mission_settings"])
        d["region"] = tuple(d["region"])
        return cls(**d)


def mission_box(lon: float, lat: float, half_deg: float, region) -> Region:
    """A square box of half side ``half_deg`` around a point, shifted into ``region``."""
    r = as_region(region)
    if 2 * half_deg > min(r.lon_max - r.lon_min, r.lat_max - r.lat_min):
        raise ValueError(f"box of side {2 * half_deg} deg does not fit in region {tuple(r)}")
    lon0 = float(np.clip(lon - half_deg, r.lon_min, r.lon_max - 2 * half_deg))
    lat0 = float(np.clip(lat - half_deg, r.lat_min, r.lat_max - 2 * half_deg))
    return Region(lon0, lon0 + 2 * half_deg, lat0, lat0 + 2 * half_deg)


def _obstacle_distance_deg(obstacles: xr.Dataset, lon, lat) -> float:
    d_km = obstacles["distance_km"].sel(lon=lon, lat=lat, method="nearest").item()
    return d_km * 1000.0 / M_PER_DEG


def draw_mission(index: int, settings: MissionSettings, source, obstacles: xr.Dataset) -> dict:
    """Draw mission ``index`` (deterministic in ``settings.seed`` and ``index``).

    Parameters
    ----------
    source
        A current source with ``hindcast(start, end, region)`` (the truth).
    obstacles : xr.Dataset
        `strandrisk.fields.bathymetry.load_obstacles` over the region (``obstacle``,
        ``distance_km``).

    Returns
    -------
    dict
        One mission: ids, target, times, start, the true time-to-reach, the box, and
        how many target draws it took.

    Raises
    ------
    RuntimeError
        When no admissible mission was found within ``settings.max_tries`` draws.
    """
    from ..fields.bathymetry import obstacle_at, obstacles_around
    from ..reach.reachability import solve_mtr

    rng = np.random.default_rng(np.random.SeedSequence([settings.seed, index]))
    r = as_region(settings.region)
    inner = r.pad(-settings.boundary_margin_deg)
    p0 = np.datetime64(settings.period_start, "h")
    p1 = np.datetime64(settings.period_end, "h")
    horizon = np.timedelta64(int(round(settings.horizon_h)), "h")
    n_hours = int((p1 - (p0 + horizon)) / np.timedelta64(1, "h"))
    for attempt in range(1, settings.max_tries + 1):
        lon = rng.uniform(inner.lon_min, inner.lon_max)
        lat = rng.uniform(inner.lat_min, inner.lat_max)
        t_f = p0 + horizon + np.timedelta64(int(rng.integers(0, n_hours)), "h")  # < p1
        d_deg = _obstacle_distance_deg(obstacles, lon, lat)
        if not settings.obstacle_min_deg <= d_deg <= settings.obstacle_max_deg:
            continue
        box = mission_box(lon, lat, settings.box_half_deg, r)
        t_0 = t_f - horizon
        truth = source.hindcast(t_0, t_f, box)
        target = (lon, lat, settings.target_radius_deg)
        brt = solve_mtr(truth, target, u_max_mps=settings.u_max_mps,
                        obstacles=obstacles_around(obstacles, (  # the solve's grid
                            truth.lon.min(), truth.lon.max(), truth.lat.min(), truth.lat.max()))
                        if settings.feasible_with_obstacles else None,
                        t_start=t_0, t_end=t_f)
        ttr0 = brt["ttr_h"].sel(time=t_0, method="nearest")
        # The simulator's own rule (the obstacle cell containing the point), also when
        # the currents' cells are offset from the obstacle grid's (real 1/8 deg data).
        glon, glat = np.meshgrid(ttr0.lon, ttr0.lat)
        obs = obstacle_at(obstacles, glon, glat)
        ok = ((ttr0 >= settings.ttr_min_h) & (ttr0 <= settings.ttr_max_h)
              & ~obs & xr.DataArray(box.contains(glon, glat), dims=ttr0.dims))
        iy, ix = np.nonzero(ok.values)
        if iy.size == 0:
            continue
        k = int(rng.integers(iy.size))
        return {
            MISSION: index,
            "target_lon": lon, "target_lat": lat,
            "target_radius_deg": settings.target_radius_deg,
            "t_start": t_0, "t_final": t_f,
            "start_lon": float(ttr0.lon[ix[k]]), "start_lat": float(ttr0.lat[iy[k]]),
            "ttr_true_h": float(ttr0.values[iy[k], ix[k]]),
            "target_obstacle_distance_deg": d_deg,
            "box_lon_min": box.lon_min, "box_lon_max": box.lon_max,
            "box_lat_min": box.lat_min, "box_lat_max": box.lat_max,
            "draws": attempt,
        }
    raise RuntimeError(f"mission {index}: no admissible target/start in {settings.max_tries} "
                       "draws; widen the obstacle band or the time-to-reach window")


def draw_mission_or_none(index: int, settings: MissionSettings, source,
                         obstacles: xr.Dataset) -> dict | None:
    """`draw_mission`, or None where no admissible mission exists in its draws."""
    try:
        return draw_mission(index, settings, source, obstacles)
    except RuntimeError:
        return None


def missions_dataset(rows: list[dict], settings: MissionSettings) -> xr.Dataset:
    """Mission rows -> a Dataset on dim ``mission`` with the settings in attrs."""
    df = pd.DataFrame(rows).sort_values(MISSION).set_index(MISSION)
    ds = xr.Dataset.from_dataframe(df)
    for name in ("t_start", "t_final"):
        ds[name] = ds[name].astype("datetime64[ns]")
    ds.attrs.update(settings.to_attrs())
    ds.attrs["description"] = "strandrisk missions (Doering et al. generator)"
    return ds


def clip_period(settings: MissionSettings, source) -> MissionSettings:
    """The settings with their period cut to what ``source`` covers (if it says).

    Missions need the truth over ``[t_f - T_max, t_f]`` and forecasts issued up to
    ``t_f`` for their 5-day horizon, so final times lie in
    ``[start + T_max, end - forecast horizon)``. A source without ``start``/``end``
    (or covering the whole period, as the synthetic ocean does) leaves them unchanged.

    Raises
    ------
    ValueError
        If the source's coverage leaves no room for one mission.
    """
    first, last = getattr(source, "start", None), getattr(source, "end", None)
    if first is None or last is None:
        return settings
    fc = np.timedelta64(getattr(source, "horizon", np.timedelta64(5, "D")), "h")
    p0 = max(np.datetime64(settings.period_start, "h"), np.datetime64(first, "h"))
    p1 = min(np.datetime64(settings.period_end, "h"), np.datetime64(last, "h") - fc)
    horizon = np.timedelta64(int(round(settings.horizon_h)), "h")
    if p1 - p0 <= horizon:
        name = getattr(source, "hindcast_files", [type(source).__name__])[0]
        raise ValueError(
            f"missions: {name} covers {np.datetime64(first, 'h')} .. {np.datetime64(last, 'h')}"
            f", too short for missions of {settings.horizon_h:g} h with {fc} forecasts in "
            f"{settings.period_start} .. {settings.period_end}")
    changed = {}
    if p0 != np.datetime64(settings.period_start, "h"):
        changed["period_start"] = str(p0)
    if p1 != np.datetime64(settings.period_end, "h"):
        changed["period_end"] = str(p1)
    return dataclasses.replace(settings, **changed)


def generate_missions(settings: MissionSettings, source, obstacles: xr.Dataset, *,
                      client=None, progress: bool = True,
                      skip_failures: bool = False) -> xr.Dataset:
    """Draw ``settings.n_missions`` missions, on a Dask ``client`` if given.

    The period is first cut to the source's coverage (`clip_period`).
    ``skip_failures``: a mission index without an admissible mission in its draws is
    left out (its id is missing) instead of stopping the generator; the attribute
    ``n_failed`` says how many. A set left empty raises `ValueError`.

    Returns
    -------
    xr.Dataset
        Dim ``mission``; see `draw_mission` for the variables.
    """
    from tqdm.auto import tqdm

    from .cluster import map_unordered

    clipped = clip_period(settings, source)
    if clipped != settings:
        print(f"missions: period cut to the source's coverage: {clipped.period_start} .. "
              f"{clipped.period_end}")
    settings = clipped
    draw = draw_mission_or_none if skip_failures else draw_mission
    tasks = map_unordered(draw, range(settings.n_missions),
                          (settings, source, obstacles), client=client)
    rows = [row for _, row in tqdm(tasks, total=settings.n_missions, desc="missions",
                                   disable=not progress)]
    found = [row for row in rows if row is not None]
    if not found:
        raise ValueError(f"missions: none of {settings.n_missions} mission draws found an "
                         f"admissible target and start ({settings.max_tries} tries each)")
    ds = missions_dataset(found, settings)
    ds.attrs["n_failed"] = len(rows) - len(found)
    return ds


def save_missions(ds: xr.Dataset, path) -> tuple[Path, Path]:
    """Write the mission set as NetCDF and CSV (same stem); atomically."""
    path = Path(path)
    nc, csv = path.with_suffix(".nc"), path.with_suffix(".csv")
    ds = ds.load()  # no dask compute under the lock (`file_lock`)
    with atomic_path(nc) as tmp, NETCDF_LOCK:
        ds.to_netcdf(tmp)
    with atomic_path(csv) as tmp:
        ds.to_dataframe().to_csv(tmp)
    return nc, csv


def load_missions(path) -> xr.Dataset:
    """Read a mission set written by `save_missions`."""
    path = Path(path).with_suffix(".nc")
    return load_netcdf(path)
