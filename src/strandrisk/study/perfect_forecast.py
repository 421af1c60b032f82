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


def _start_ttr_h(sol: xr.Dataset, mission: dict) -> float:
    ttr = sol["ttr_h"].isel(time=0)
    return float(ttr.sel(lon=mission["start_lon"], lat=mission["start_lat"],
                         method="nearest"))


def explain_stranding(mission: dict, controller: str, source, obstacles: xr.Dataset, *,
                      refine: int = 2, u_max_mps: float = 0.1,
                      save_every: int = 6) -> dict:
    """Fly one perfect-forecast stranding again, natively and on a finer grid.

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

    Returns
    -------
    dict
        ``mission``, ``controller``, ``native`` and ``refined`` (`simulate` results with
        trajectories), ``native_outcome``, ``refined_outcome``, ``ttr`` (the
        full-horizon time-to-reach on the truth with obstacles, at the start time),
        ``start_ttr_h``, ``min_distance_km`` of both runs and ``verdict``.
    """
    from ..fields.schema import OUTCOME_FLAGS
    from ..reach.reachability import solve_mtr
    from .benchmark import _box

    names = {v: k for k, v in OUTCOME_FLAGS.items()}
    perfect = ScaledForecastError(source, 0.0)
    settings = BenchmarkSettings(controllers=(controller,), u_max_mps=u_max_mps)
    runs = {}
    for kind, src in (("native", perfect), ("refined", RefinedForecast(perfect, refine))):
        res = fly_mission(mission, settings, src, obstacles, save_every=save_every)
        runs[kind] = res[controller][0]
    box = _box(mission)
    t0, tf = np.datetime64(mission["t_start"], "s"), np.datetime64(mission["t_final"], "s")
    truth = source.hindcast(t0, tf, box)
    pad = 1.01 * float(abs(obstacles["lon"][1] - obstacles["lon"][0]))
    obs = obstacles.sel(lon=slice(box.lon_min - pad, box.lon_max + pad),
                        lat=slice(box.lat_min - pad, box.lat_max + pad))
    target = (mission["target_lon"], mission["target_lat"], mission["target_radius_deg"])
    sol = solve_mtr(truth, target, u_max_mps=u_max_mps, obstacles=obs, t_start=t0,
                    t_end=tf, policy=False)
    horizon_h = (tf - t0) / np.timedelta64(1, "h")
    start_ttr = _start_ttr_h(sol, mission)
    out = {"mission": int(mission[MISSION]), "controller": controller, "refine": refine,
           "ttr": sol.isel(time=[0]), "start_ttr_h": start_ttr, **runs}
    for kind in ("native", "refined"):
        r = runs[kind].isel(particle=0)
        out[f"{kind}_outcome"] = names[int(r["outcome"])]
        out[f"{kind}_min_distance_km"] = float(r["min_distance_km"])
    if not np.isfinite(start_ttr) or start_ttr > horizon_h:
        out["verdict"] = "no safe route: the truth with obstacles gives the start no TTR"
    elif out["refined_outcome"] != "stranded":
        out["verdict"] = (f"numerics: planned on a {refine}x finer grid it ends "
                          f"{out['refined_outcome']}")
    else:
        out["verdict"] = f"grazes obstacles: it strands on a {refine}x finer grid too"
    return out


def explain_strandings(stranded: pd.DataFrame, missions: dict, source,
                       obstacles: xr.Dataset, *, refine: int = 2, limit: int | None = None,
                       progress: bool = True) -> list[dict]:
    """`explain_stranding` for each row of `perfect_strandings` (the first ``limit``).

    ``missions``: mission set name -> Dataset; the s = 0 level flies the ``paper`` set.
    """
    from tqdm.auto import tqdm

    rows = {int(m[MISSION]): m for m in mission_rows(missions["paper"])}
    todo = stranded if limit is None else stranded.head(limit)
    return [explain_stranding(rows[int(r[MISSION])], r["controller"], source, obstacles,
                              refine=refine)
            for _, r in tqdm(list(todo.iterrows()), desc="perfect-forecast strandings",
                             disable=not progress)]


def strandings_table(cases: list[dict]) -> pd.DataFrame:
    """One row per explained stranding (no trajectories)."""
    keys = ("mission", "controller", "start_ttr_h", "native_outcome", "native_min_distance_km",
            "refine", "refined_outcome", "refined_min_distance_km", "verdict")
    return pd.DataFrame([{k: c[k] for k in keys} for c in cases], columns=list(keys))
