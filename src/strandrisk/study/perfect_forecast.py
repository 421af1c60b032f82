"""Why a controller strands on a perfect forecast (issue 22).

With the truth as its forecast, a controller that plans around obstacles should never
strand from a start that the full-horizon solve on the truth marks safe and reachable
(the paper's guarantee, Sec. III). Each such stranding of the sensitivity study's
``s = 0`` level is flown again, and told apart:

* **no safe route**: the full-horizon HJ-MTR solve on the truth *with* obstacles gives
  the start no time-to-reach within T_max (the paper draws starts from the tube
  *without* obstacles, so some have none);
* **numerics**: the same run planned on a grid ``refine`` times finer
  (`strandrisk.fields.forecast_variants.RefinedForecast`) does not strand;
* **grazes obstacles**: it strands on the finer grid too: its route runs along the
  obstacles closer than the 10-minute steps and the daily replans can hold.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import xarray as xr

from ..fields.forecast_variants import RefinedForecast, ScaledForecastError
from .benchmark import BenchmarkSettings, fly_mission, mission_rows
from .missions import MISSION
from .sensitivity import OBSTACLE_AWARE


def perfect_strandings(records: pd.DataFrame, controllers=OBSTACLE_AWARE) -> pd.DataFrame:
    """The strandings of obstacle-aware controllers at forecast error scale 0."""
    r = records[(records["factor"] == "forecast_error") & (records["scale"] == 0.0)]
    return r[(r["outcome"] == "stranded") & r["controller"].isin(controllers)
             ].reset_index(drop=True)


def perfect_outcomes(records: pd.DataFrame) -> pd.DataFrame:
    """Every controller's stranding, timeout and success on a perfect forecast (%)."""
    r = records[(records["factor"] == "forecast_error") & (records["scale"] == 0.0)]
    out = (r.groupby("controller", sort=False)["outcome"].value_counts(normalize=True)
           .unstack(fill_value=0.0) * 100.0)
    out = out.reindex(columns=["stranded", "timeout", "success", "left_region"], fill_value=0.0)
    out.columns = [f"{c}_pct" for c in out.columns]
    out.insert(0, "n_missions", r.groupby("controller", sort=False).size())
    return out.reset_index()


NO_ROUTE = "no safe route: the truth with obstacles gives the start no TTR"


def safe_route(mission: dict, source, obstacles: xr.Dataset, *,
               u_max_mps: float = 0.1) -> xr.Dataset:
    """The full-horizon HJ-MTR solve on the truth with obstacles, at the start time.

    Its ``ttr_h`` at the start says whether the start has a safe route at all (the
    paper draws starts from the tube without obstacles).
    """
    from ..fields.bathymetry import obstacles_around
    from ..reach.reachability import solve_mtr
    from .benchmark import _box

    box = _box(mission)
    t0, tf = np.datetime64(mission["t_start"], "s"), np.datetime64(mission["t_final"], "s")
    obs = obstacles_around(obstacles, box)
    target = (mission["target_lon"], mission["target_lat"], mission["target_radius_deg"])
    sol = solve_mtr(source.hindcast(t0, tf, box), target, u_max_mps=u_max_mps,
                    obstacles=obs, t_start=t0, t_end=tf, policy=False)
    return sol.isel(time=[0])


def _start_ttr_h(ttr: xr.Dataset, mission: dict) -> float:
    """The start's time to reach (NaN: none within the horizon)."""
    t = float(ttr["ttr_h"].isel(time=0).sel(lon=mission["start_lon"], lat=mission["start_lat"],
                                            method="nearest"))
    horizon_h = (np.datetime64(mission["t_final"], "s")
                 - np.datetime64(mission["t_start"], "s")) / np.timedelta64(1, "h")
    return t if np.isfinite(t) and t <= horizon_h else float("nan")


def explain_stranding(mission: dict, controller: str, source, obstacles: xr.Dataset, *,
                      refine: int = 2, u_max_mps: float = 0.1, save_every: int = 6,
                      fly: bool = True, ttr: xr.Dataset | None = None) -> dict:
    """Tell why one perfect-forecast stranding happened; fly it again if ``fly``.

    Parameters
    ----------
    mission : dict
        A row of the mission set (`strandrisk.study.benchmark.mission_rows`).
    controller : str
        The controller that stranded.
    source
        The preset's current source (the perfect forecast is made from its truth).
    refine : int
        How many times finer the planning grid of the check is.
    fly : bool
        Fly the run again on the native and on the finer planning grid (False: only
        the safe-route check, a single solve).
    ttr : xr.Dataset, optional
        The mission's `safe_route`, if already solved (it depends on the mission only).

    Returns
    -------
    dict
        ``mission``, ``controller``, ``ttr`` (`safe_route`), ``start_ttr_h`` (NaN:
        no safe route), ``verdict``; with ``fly`` also ``native`` and ``refined``
        (`simulate` results with trajectories), their ``*_outcome`` and
        ``*_min_distance_km``.
    """
    from ..fields.schema import OUTCOME_FLAGS

    if ttr is None:
        ttr = safe_route(mission, source, obstacles, u_max_mps=u_max_mps)
    out = {"mission": int(mission[MISSION]), "controller": controller, "refine": refine,
           "start_lon": float(mission["start_lon"]), "start_lat": float(mission["start_lat"]),
           "ttr": ttr, "start_ttr_h": _start_ttr_h(ttr, mission)}
    for kind in ("native", "refined"):
        out |= {kind: None, f"{kind}_outcome": "", f"{kind}_min_distance_km": float("nan")}
    if fly:
        names = {v: k for k, v in OUTCOME_FLAGS.items()}
        perfect = ScaledForecastError(source, 0.0)
        settings = BenchmarkSettings(controllers=(controller,), u_max_mps=u_max_mps)
        for kind, src in (("native", perfect), ("refined", RefinedForecast(perfect, refine))):
            res = fly_mission(mission, settings, src, obstacles, save_every=save_every)
            r = res[controller][0]
            out |= {kind: r, f"{kind}_outcome": names[int(r.isel(particle=0)["outcome"])],
                    f"{kind}_min_distance_km": float(r.isel(particle=0)["min_distance_km"])}
    if not np.isfinite(out["start_ttr_h"]):
        out["verdict"] = NO_ROUTE
    elif not fly:
        out["verdict"] = "a safe route exists (not flown again)"
    elif out["refined_outcome"] != "stranded":
        out["verdict"] = (f"numerics: planned on a {refine}x finer grid it ends "
                          f"{out['refined_outcome']}")
    else:
        out["verdict"] = f"grazes obstacles: it strands on a {refine}x finer grid too"
    return out


def explain_strandings(stranded: pd.DataFrame, missions: dict, source,
                       obstacles: xr.Dataset, *, refine: int = 2, limit: int | None = None,
                       progress: bool = True) -> list[dict]:
    """`explain_stranding` for every row of `perfect_strandings`: each gets the
    safe-route check; the first ``limit`` with a safe route are flown again too, in the
    order of `OBSTACLE_AWARE` (MTR's first), then by mission.

    ``missions``: mission set name -> Dataset; the s = 0 level flies the ``paper`` set.
    """
    from tqdm.auto import tqdm

    rows = {int(m[MISSION]): m for m in mission_rows(missions["paper"])}
    rank = {c: i for i, c in enumerate(OBSTACLE_AWARE)}
    todo = stranded.assign(_rank=stranded["controller"].map(rank)).sort_values(
        ["_rank", MISSION], kind="stable")
    cases, flown, routes = [], 0, {}
    for _, r in tqdm(list(todo.iterrows()), desc="perfect-forecast strandings",
                     disable=not progress):
        m = rows[int(r[MISSION])]
        if m[MISSION] not in routes:  # one safe-route solve per mission, not per run
            routes[m[MISSION]] = safe_route(m, source, obstacles)
        ttr = routes[m[MISSION]]
        fly = (np.isfinite(_start_ttr_h(ttr, m)) and (limit is None or flown < limit))
        cases.append(explain_stranding(m, r["controller"], source, obstacles, refine=refine,
                                       fly=fly, ttr=ttr))
        flown += fly
    return cases


def strandings_table(cases: list[dict]) -> pd.DataFrame:
    """One row per stranding (no trajectories)."""
    keys = ("mission", "controller", "start_ttr_h", "native_outcome", "native_min_distance_km",
            "refine", "refined_outcome", "refined_min_distance_km", "verdict")
    return pd.DataFrame([{k: c[k] for k in keys} for c in cases], columns=list(keys))


def shown_cases(cases: list[dict], n_no_route: int = 3) -> list[dict]:
    """What the figure shows: the strandings flown again, then ``n_no_route`` of those
    without a safe route.
    """
    return ([c for c in cases if c["native"] is not None]
            + [c for c in cases if c["verdict"] == NO_ROUTE][:n_no_route])
