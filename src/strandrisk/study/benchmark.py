"""The closed-loop controller benchmark (the paper's Table I), resumable and on Dask.

Each mission is one task: its controllers share the mission's truth, forecasts and HJ
solves (`controllers.SolveCache`) and each yields one record per (mission,
controller). Records go to a results store, a folder:

``store.json``
    what the store holds: preset, settings, a hash of the mission set and of the
    package's code. A store made by anything else is refused (never mixed).
``missions.nc``
    the mission set the records refer to.
``records/m00012.json``
    the records of mission 12, written atomically (temporary file + rename) when the
    mission is done; bit-identical between a resumed and an uninterrupted run.
``timings/m00012.json``
    its wall-clock planning and simulation seconds (written just before).

A kill loses at most the missions in flight, which a rerun recomputes; nothing is
duplicated or half-written.

The simulation domain of a mission is its fixed-size box (``missions.mission_box``),
inside the paper's region: a vessel that leaves the box is counted as having left the
region.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from ..fields.file_lock import NETCDF_LOCK
from ..fields.files import write_bytes_atomic
from ..fields.grid import Region
from ..fields.schema import OUTCOME_FLAGS
from .cluster import map_unordered
from .controllers import (
    CONTROLLERS,
    DistanceMap,
    SolveCache,
    controller_spec,
    distance_map,
    make_controller,
)
from .missions import MISSION

FLAG_NAMES = {v: k for k, v in OUTCOME_FLAGS.items()}
#: Wall-clock columns, kept apart from the seed-determined records.
TIMING_COLUMNS = ("planning_s", "simulate_s")
RECORD_COLUMNS = (
    MISSION, "controller", "outcome", "end_time", "end_lon", "end_lat",
    "min_distance_km", "time_near_obstacle_h", "thrust_integral_m",
    "planning_s", "simulate_s", "n_solves",
)


@dataclass(frozen=True)
class BenchmarkSettings:
    """How each mission is flown (defaults: the paper's)."""

    controllers: tuple = tuple(CONTROLLERS)
    u_max_mps: float = 0.1
    dt_s: float = 600.0  # act every 10 minutes
    forecast_hours: float = 120.0  # 5-day forecasts, replanned daily
    hazard_weight: float = 1.0  # the weight of "Hazard-MTR" (strandrisk.reach.hazard_cost)

    def __post_init__(self):
        for name in self.controllers:
            controller_spec(name)


def code_version() -> str:
    """A hash of the package's source: results of different code are never mixed."""
    h = hashlib.sha256()
    package = Path(__file__).parents[1]  # src/strandrisk: every wing
    for p in sorted(package.rglob("*.py")):
        h.update(p.relative_to(package).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def _mission_hash(missions: xr.Dataset) -> str:
    df = missions.to_dataframe().reset_index()
    df = df[sorted(df.columns)]  # a NetCDF round trip may reorder the variables
    return hashlib.sha256(pd.util.hash_pandas_object(df, index=False).values.tobytes()
                          ).hexdigest()[:16]


def _box(m: dict) -> Region:
    return Region(m["box_lon_min"], m["box_lon_max"], m["box_lat_min"], m["box_lat_max"])


def fly_mission(mission: dict, settings: BenchmarkSettings, source, obstacles: xr.Dataset,
                *, save_every: int | None = None, hazard: xr.Dataset | None = None) -> dict:
    """Fly every controller of ``settings`` on one mission.

    Parameters
    ----------
    mission : dict
        A row of the mission set (see `strandrisk.study.missions.draw_mission`).
    source
        Current source with ``hindcast`` (truth the vessel moves in) and ``forecast``
        (what it plans on).
    obstacles : xr.Dataset
        Obstacles with ``distance_km`` over (at least) the mission box.
    save_every : int, optional
        Keep trajectories every this many steps (for plots).
    hazard : xr.Dataset, optional
        Hazard layers (`strandrisk.fields.hazards`) over (at least) the box: Hazard-MTR plans
        with them.

    Returns
    -------
    dict
        controller name -> (`simulate` result Dataset of the one vessel, planning
        seconds, simulation seconds, number of HJ solves it triggered).
    """
    from ..fields.bathymetry import obstacles_around
    from ..fields.grid import crop, one_cell_deg
    from ..sim.simulation import simulate

    box = _box(mission)
    obs = obstacles_around(obstacles, box)
    t0 = np.datetime64(mission["t_start"], "s")
    t_end = np.datetime64(mission["t_final"], "s")
    target = (mission["target_lon"], mission["target_lat"], mission["target_radius_deg"])
    truth = source.hindcast(t0, t_end, box)
    hz = None if hazard is None else crop(  # the obstacles' cell beyond the box, and its own
        hazard, box, one_cell_deg(obstacles) + one_cell_deg(hazard))
    cache = SolveCache(source, box, target, obs, u_max_mps=settings.u_max_mps,
                       forecast_hours=settings.forecast_hours, hazard=hz,
                       hazard_weight=settings.hazard_weight)
    dmap: DistanceMap = distance_map(obs)
    flown = {}
    for name in settings.controllers:
        ctrl = make_controller(name, cache, dmap)
        solve_before, n_before = cache.solve_seconds, cache.n_solves
        t_sim = time.perf_counter()
        res = simulate(truth, np.array([mission["start_lon"]]), np.array([mission["start_lat"]]),
                       t0, duration=t_end - t0, dt=np.timedelta64(int(settings.dt_s), "s"),
                       obstacles=obs, region=tuple(box), target=target, controller=ctrl,
                       save_every=save_every, progress=False)
        elapsed = time.perf_counter() - t_sim
        planning = cache.solve_seconds - solve_before
        flown[name] = (res, planning, elapsed - planning, cache.n_solves - n_before)
    return flown


def hazard_exposure(res: xr.Dataset, hazard: xr.Dataset) -> dict:
    """Hours and km inside each hazard layer of one vessel's run (until its end time)."""
    from ..fields.hazards import run_exposure

    return {k: float(v[0]) for k, v in run_exposure(res.isel(particle=[0]), hazard).items()}


def run_mission(mission: dict, settings: BenchmarkSettings, source,
                obstacles: xr.Dataset, hazard: xr.Dataset | None = None) -> list[dict]:
    """`fly_mission`, reduced to one record per controller (the results-store rows).

    With ``hazard``, each record also holds ``<layer>_h`` and ``<layer>_km``: the hours
    and the distance sailed inside each layer (value >= 0.5; `strandrisk.fields.hazards.exposure`
    on the 10-minute track).
    """
    records = []
    for name, (res, planning, simulating, n_solves) in fly_mission(
            mission, settings, source, obstacles, hazard=hazard,
            save_every=None if hazard is None else 1).items():
        extra = {} if hazard is None else hazard_exposure(res, hazard)
        r = res.isel(particle=0)
        records.append({
            MISSION: int(mission[MISSION]), "controller": name,
            "outcome": FLAG_NAMES[int(r["outcome"])],
            "end_time": str(np.datetime64(r["end_time"].values, "s")),
            "end_lon": float(r["end_lon"]), "end_lat": float(r["end_lat"]),
            "min_distance_km": float(r["min_distance_km"]),
            "time_near_obstacle_h": float(r["time_near_obstacle_h"]),
            "thrust_integral_m": float(r["thrust_integral_m"]),
            "planning_s": planning, "simulate_s": simulating, "n_solves": n_solves,
            **extra,
        })
    return records


class ResultsStore:
    """A folder of per-mission record files; see the module docstring."""

    def __init__(self, path, *, preset: str, settings: BenchmarkSettings,
                 missions: xr.Dataset, hazard: xr.Dataset | None = None):
        self.path = Path(path)
        self.records_dir = self.path / "records"
        self.meta = {
            "preset": preset,
            "settings": dataclasses.asdict(settings),
            "missions": _mission_hash(missions),
            "code_version": code_version(),
            **({} if hazard is None else {"hazard": hashlib.sha256(
                np.ascontiguousarray(hazard["hazard"].values).tobytes()).hexdigest()[:16]}),
        }
        meta_path = self.path / "store.json"
        if meta_path.is_file():
            have = json.loads(meta_path.read_text())
            diff = [k for k in self.meta if have.get(k) != json.loads(json.dumps(self.meta[k]))]
            if diff:
                raise ValueError(
                    f"{self.path}: results store was made with a different {', '.join(diff)} "
                    f"(store: {', '.join(f'{k}={have.get(k)}' for k in diff if k != 'settings')})"
                    f"; refusing to mix. Start fresh with another --results path or delete "
                    f"{self.path}")
        else:
            self.records_dir.mkdir(parents=True, exist_ok=True)
            missions = missions.load()  # no dask compute under the lock
            with NETCDF_LOCK:
                data = missions.to_netcdf()
            write_bytes_atomic(self.path / "missions.nc", data)
            write_bytes_atomic(meta_path, json.dumps(self.meta, indent=1).encode())
        self.records_dir.mkdir(parents=True, exist_ok=True)

    def done(self) -> set[int]:
        """Missions whose records are all stored."""
        return {int(p.stem[1:]) for p in self.records_dir.glob("m*.json")}

    def write(self, mission: int, records: list[dict]) -> None:
        """Store one mission's records atomically.

        Wall-clock timings go to ``timings/`` first, so that ``records/`` holds only
        what the seed determines and is bit-identical between a resumed and an
        uninterrupted run; a mission counts as done once its record file exists.
        """
        timings = [{k: r[k] for k in (MISSION, "controller", *TIMING_COLUMNS)} for r in records]
        det = [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in records]
        (self.path / "timings").mkdir(exist_ok=True)
        write_bytes_atomic(self.path / "timings" / f"m{mission:05d}.json",
                      json.dumps(timings, indent=0).encode())
        write_bytes_atomic(self.records_dir / f"m{mission:05d}.json",
                      json.dumps(det, indent=0).encode())


def load_results(path) -> pd.DataFrame:
    """One row per finished (mission, controller) run of a results store.

    Columns: mission, controller, outcome (``timeout``/``success``/``stranded``/
    ``left_region``), end_time (datetime64), end_lon, end_lat, min_distance_km,
    time_near_obstacle_h, thrust_integral_m, planning_s, simulate_s, n_solves.
    """
    path = Path(path)
    if not (path / "store.json").is_file():
        raise ValueError(f"{path}: not a results store (no store.json)")
    rows = []
    for p in sorted((path / "records").glob("m*.json")):
        recs = json.loads(p.read_text())
        t = path / "timings" / p.name
        times = {(r[MISSION], r["controller"]): r for r in json.loads(t.read_text())} \
            if t.is_file() else {}
        for r in recs:
            timing = times.get((r[MISSION], r["controller"]), {})
            r.update({k: timing.get(k, r.get(k, np.nan)) for k in TIMING_COLUMNS})
        rows.extend(recs)
    extra = sorted({k for r in rows for k in r} - set(RECORD_COLUMNS))  # hazard exposure
    df = pd.DataFrame(rows, columns=list(RECORD_COLUMNS) + extra)
    df["end_time"] = pd.to_datetime(df["end_time"])
    order = {n: i for i, n in enumerate(CONTROLLERS)}
    df = df.sort_values([MISSION, "controller"], key=lambda s: s.map(
        lambda n: (order.get(n, len(order)), n)) if s.name == "controller" else s
                        ).reset_index(drop=True)
    return df


def check_missions(missions: xr.Dataset, source, obstacles: xr.Dataset) -> None:
    """Refuse missions that start on an obstacle or outside the source's coverage.

    Raises
    ------
    ValueError
        Naming the offending mission ids (before anything runs).
    """
    from ..fields.bathymetry import obstacle_at

    ids = missions[MISSION].values
    on = obstacle_at(obstacles, missions.start_lon.values, missions.start_lat.values)
    if on.any():
        raise ValueError(f"missions {ids[on][:10].tolist()} start on an obstacle cell "
                         f"({int(on.sum())} of {ids.size})")
    inside = ((missions.start_lon >= missions.box_lon_min)
              & (missions.start_lon <= missions.box_lon_max)
              & (missions.start_lat >= missions.box_lat_min)
              & (missions.start_lat <= missions.box_lat_max)).values
    if not inside.all():
        raise ValueError(f"missions {ids[~inside][:10].tolist()} start outside their box "
                         f"({int((~inside).sum())} of {ids.size})")
    t0, t1 = getattr(source, "start", None), getattr(source, "end", None)
    if t0 is not None and t1 is not None:
        out = ((missions.t_start.values < np.datetime64(t0, "ns"))
               | (missions.t_final.values > np.datetime64(t1, "ns")))
        if out.any():
            raise ValueError(f"missions {ids[out][:10].tolist()} run outside the current "
                             f"source's coverage {t0} .. {t1} ({int(out.sum())} of {ids.size})")


def mission_rows(missions: xr.Dataset) -> list[dict]:
    """The missions of a mission set as plain dicts (times as datetime64[s])."""
    df = missions.to_dataframe().reset_index()
    rows = []
    for rec in df.to_dict("records"):
        for k in ("t_start", "t_final"):
            rec[k] = np.datetime64(pd.Timestamp(rec[k]).to_datetime64(), "s")
        rows.append(rec)
    return rows


def example_mission(results: pd.DataFrame, missions: xr.Dataset) -> dict:
    """A mission that shows the point of the paper, for the trajectory figure.

    Preference: MTR-no-Obs stranded but MTR did not; else any controller stranded;
    else the mission whose target is closest to an obstacle.
    """
    rows = {r[MISSION]: r for r in mission_rows(missions)}
    by = results.pivot_table(index=MISSION, columns="controller", values="outcome",
                             aggfunc="first")
    for want in (lambda b: (b.get("MTR-no-Obs") == "stranded") & (b.get("MTR") != "stranded"),
                 lambda b: (b == "stranded").any(axis=1)):
        try:
            hit = by[want(by)]
        except (KeyError, TypeError):
            continue
        if len(hit):
            return rows[int(hit.index[0])]
    closest = missions["target_obstacle_distance_deg"].argmin().item()
    return rows[int(missions[MISSION][closest])]


def run_benchmark(missions: xr.Dataset, source, obstacles: xr.Dataset, results, *,
                  preset: str = "custom", settings: BenchmarkSettings = BenchmarkSettings(),
                  client=None, progress: bool = True,
                  hazard: xr.Dataset | None = None) -> pd.DataFrame:
    """Fly every (mission, controller) pair, resuming from ``results``.

    Parameters
    ----------
    missions : xr.Dataset
        From `strandrisk.study.missions.generate_missions`.
    source
        Current source (truth and forecasts).
    obstacles : xr.Dataset
        Region obstacles with ``distance_km``.
    results : path
        Results store folder (created, or resumed when it matches).
    client : dask.distributed.Client, optional
        Runs missions as tasks on it; ``None`` runs them in this process, in order.
    hazard : xr.Dataset, optional
        Hazard layers: Hazard-MTR plans with them, and every record gets the hours and
        km inside each layer (`run_mission`).

    Returns
    -------
    pandas.DataFrame
        `load_results` of the store.
    """
    from tqdm.auto import tqdm

    check_missions(missions, source, obstacles)
    store = ResultsStore(results, preset=preset, settings=settings, missions=missions,
                         hazard=hazard)
    done = store.done()
    rows = mission_rows(missions)
    todo = [m for m in rows if int(m[MISSION]) not in done]
    bar = tqdm(total=len(rows), initial=len(rows) - len(todo), desc="benchmark",
               unit="mission", disable=not progress)
    shared = (settings, source, obstacles) + (() if hazard is None else (hazard,))
    for m, records in map_unordered(run_mission, todo, shared, client=client):
        store.write(int(m[MISSION]), records)
        bar.update()
    bar.close()
    return load_results(results)
