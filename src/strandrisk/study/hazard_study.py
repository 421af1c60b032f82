"""Notebook 07's computations: hazard layers over the region, plans and routes by weight.

Everything notebook ``07_hazard_zones`` shows is computed here (the notebook only
calls, plots and saves), so a test can call it too.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import xarray as xr

from ..fields import hazards
from ..fields.grid import region_axes
from ..reach.reachability import SolutionController, solve_mtr

__all__ = ["region_layers", "layer_shares", "reachable_starts", "fly_weights",
           "fly_weights_on_forecasts", "route_table", "ship_track_zone"]

#: How each component is labelled in tables and figures ("approximate" where it is).
LABELS = {"lanes": "shipping lanes (REAL SeaRoute geometry)",
          "patch": "garbage patch (APPROXIMATE, after Lebreton et al. 2018)",
          "hazard": "any hazard (max of the layers)"}


def region_layers(region, resolution_deg: float, *, half_width_km: float = 10.0,
                  patch: hazards.GarbagePatch | None = None) -> xr.Dataset:
    """Lanes (band of ``half_width_km``) and the approximate patch on a regular grid."""
    patch = hazards.GarbagePatch() if patch is None else patch
    lon, lat = region_axes(region, resolution_deg)
    return hazards.hazard_dataset(
        hazards.lane_hazard(lat, lon, half_width_km=half_width_km),
        hazards.garbage_patch(lat, lon, patch),
        attrs={"region": str(tuple(region)), "resolution_deg": float(resolution_deg)})


def layer_shares(layers: xr.Dataset, region=None, *, threshold: float = 0.5) -> pd.DataFrame:
    """Area share (%) and area (km^2) of the region inside each layer (value >= threshold)."""
    rows = []
    for name in [v for v in layers.data_vars if str(v).startswith(hazards.HAZARD)]:
        key = "hazard" if name == hazards.HAZARD else str(name)[len(hazards.HAZARD) + 1:]
        da = layers[name]
        share = hazards.area_share(da, threshold=threshold, region=region)
        sub = da if region is None else da.sel(lon=slice(region[0], region[1]),
                                                 lat=slice(region[2], region[3]))
        area = float(hazards._cell_area_km2(sub.lat.values, sub.lon.values).sum())
        rows.append({"layer": LABELS.get(key, key), "share_pct": 100 * share,
                     "area_km2": share * area})
    return pd.DataFrame(rows).set_index("layer")


def reachable_starts(sol: xr.Dataset, n: int, *, seed: int, ttr_min_h: float,
                     ttr_max_h: float, hazard: xr.Dataset | None = None,
                     target=None) -> tuple[np.ndarray, np.ndarray]:
    """``n`` cell centres (seeded) whose plain TTR at the first time is in the range.

    With ``hazard`` and ``target`` (lon, lat, ...): only the cells whose straight route
    to the target meets the hazard (`hazards.route_meets_hazard`), so that a demo's
    routes have a hazard to avoid.
    """
    ttr = sol["ttr_h"].isel(time=0).values
    ok = np.isfinite(ttr) & (ttr >= ttr_min_h) & (ttr <= ttr_max_h)
    rule = f"TTR in {ttr_min_h}..{ttr_max_h} h"
    if hazard is not None:
        if target is None:
            raise ValueError("reachable_starts: a hazard filter needs the target (lon, lat)")
        lon2, lat2 = np.meshgrid(sol.lon.values, sol.lat.values)
        meets = np.zeros(ttr.shape, bool)
        meets[ok] = hazards.route_meets_hazard(hazard, lon2[ok], lat2[ok], target[0],
                                               target[1])["hazard"]
        ok &= meets
        rule += " whose straight route to the target meets the hazard"
    j, i = np.nonzero(ok)
    if j.size == 0:
        raise ValueError(f"reachable_starts: no cell with {rule}")
    pick = np.random.default_rng(seed).choice(j.size, size=min(n, j.size), replace=False)
    return sol.lon.values[i[pick]], sol.lat.values[j[pick]]


def fly_weights(currents: xr.Dataset, target, starts, weights, *, hazard, obstacles,
                u_max_mps: float, save_every: int = 6, dt_s: float = 600.0) -> dict:
    """Plan on ``currents`` (the true field) per weight and fly the starts in it.

    Returns ``{weight: (solution, simulate result)}``; the weight 0 plan is the plain
    one (MTR with obstacles).
    """
    from ..sim.simulation import simulate

    t0, t1 = currents.time.values[0], currents.time.values[-1]
    out = {}
    for w in weights:
        sol = solve_mtr(currents, target, u_max_mps=u_max_mps, obstacles=obstacles,
                        hazard=hazard, hazard_weight=float(w))
        res = simulate(currents, np.asarray(starts[0]), np.asarray(starts[1]), t0,
                       duration=t1 - t0, dt=np.timedelta64(int(dt_s), "s"),
                       obstacles=obstacles, target=target, controller=SolutionController(sol),
                       save_every=save_every, progress=False)
        out[float(w)] = (sol, res)
    return out


def fly_weights_on_forecasts(source, truth: xr.Dataset, target, starts, weights, *, box,
                             hazard, obstacles, u_max_mps: float, save_every: int = 6,
                             dt_s: float = 600.0) -> dict:
    """Fly the starts in ``truth`` replanning on ``source``'s daily forecasts, per weight.

    As the benchmark does (`strandrisk.study.controllers.SolveCache`, `make_controller`):
    weight 0 is MTR, ``w`` > 0 is ``Hazard-MTR-w<w>``, each planning on the forecast
    issued last and switching to a new one at its issue time. Returns
    ``{weight: (None, simulate result)}``, the layout of `fly_weights`.
    """
    from ..sim.simulation import simulate
    from .controllers import SolveCache, distance_map, make_controller

    t0, t1 = truth.time.values[0], truth.time.values[-1]
    cache = SolveCache(source, tuple(box), tuple(target), obstacles, u_max_mps=u_max_mps,
                       hazard=hazard)
    dmap = distance_map(obstacles)
    out = {}
    for w in weights:
        name = "MTR" if float(w) == 0.0 else f"Hazard-MTR-w{float(w):g}"
        res = simulate(truth, np.asarray(starts[0]), np.asarray(starts[1]), t0,
                       duration=t1 - t0, dt=np.timedelta64(int(dt_s), "s"),
                       obstacles=obstacles, target=target,
                       controller=make_controller(name, cache, dmap),
                       save_every=save_every, progress=False)
        out[float(w)] = (None, res)
    return out


def route_table(flown: dict, hazard: xr.Dataset) -> pd.DataFrame:
    """Per weight: success %, mean travel time of the successes, hours and km in each layer."""
    rows = []
    for w, (_, res) in flown.items():
        t = res["traj_time"].values
        ex = hazards.run_exposure(res, hazard)
        ok = res["outcome"].values == 1
        travel = (res["end_time"].values - t[0]) / np.timedelta64(1, "h")
        row = {"hazard_weight": w, "runs": int(ok.size), "success_pct": 100 * ok.mean(),
               "travel_h_mean": float(travel[ok].mean()) if ok.any() else np.nan}
        for k, v in ex.items():
            row[f"{k}_mean"] = float(np.mean(v))
        rows.append(row)
    return pd.DataFrame(rows).set_index("hazard_weight")


def ship_track_zone(currents: xr.Dataset, start, end, *, radius_km: float,
                    step_h: float = 0.5) -> xr.DataArray:
    """A ship's exclusion zone moving straight from ``start`` to ``end`` over the horizon.

    ``start``, ``end``: (lon, lat). SYNTHETIC (a demonstration of a moving hazard).
    """
    t0, t1 = currents.time.values[0], currents.time.values[-1]
    times = np.arange(t0, t1 + np.timedelta64(1, "s"),
                      np.timedelta64(int(step_h * 3600), "s"))
    if times[-1] < t1:
        times = np.append(times, t1)
    f = (times - t0) / (t1 - t0)
    track_lon = start[0] + f * (end[0] - start[0])
    track_lat = start[1] + f * (end[1] - start[1])
    return hazards.moving_disc(currents.lat.values, currents.lon.values, times, track_lon,
                               track_lat, radius_km=radius_km)


def hazard_mission_set(settings, source, obstacles: xr.Dataset, layers: xr.Dataset, n: int,
                       *, max_draws: int, progress: bool = False) -> xr.Dataset:
    """Missions whose direct route meets a hazard, drawn by the paper's generator.

    Missions ``0, 1, 2, ...`` of `strandrisk.study.missions.draw_mission` (seeded by
    ``settings.seed``) are kept when the great circle from start to target meets a lane
    band or the patch's half-maximum area (`hazards.route_meets_hazard`), until ``n`` are
    kept or ``max_draws`` were drawn. ``attrs`` record the draws and the kept share.
    """
    from tqdm.auto import tqdm

    from .missions import clip_period, draw_mission, missions_dataset

    settings = clip_period(settings, source)
    kept, draws = [], 0
    bar = tqdm(total=n, desc="hazard missions", disable=not progress)
    while len(kept) < n and draws < max_draws:
        row = draw_mission(draws, settings, source, obstacles)
        draws += 1
        meets = hazards.route_meets_hazard(layers, row["start_lon"], row["start_lat"],
                                           row["target_lon"], row["target_lat"])
        if meets["hazard"][0]:
            kept.append(row)
            bar.update()
    bar.close()
    if not kept:
        raise ValueError(f"hazard_mission_set: none of {draws} drawn missions meets a hazard")
    ds = missions_dataset(kept, settings)
    ds.attrs.update(hazard_draws=draws, hazard_kept=len(kept),
                    hazard_rule="direct route (great circle start -> target) meets a lane "
                                "band or the patch's half-maximum area")
    return ds


def hazard_table(results: pd.DataFrame, *, confidence: float = 0.95) -> pd.DataFrame:
    """Table I with hazard exposure: success / stranding (Wilson) and hours in each layer.

    Hours and km are means over the runs with a normal-approximation interval
    (``mean +- z s / sqrt(n)``); the patch columns are APPROXIMATE.
    """
    from scipy.stats import norm

    from .stats import outcome_table

    baseline = "MTR-no-Obs" if "MTR-no-Obs" in set(results.controller) else "MTR"
    table = outcome_table(results, baseline=baseline, confidence=confidence)
    z = norm.ppf(0.5 + confidence / 2)
    cols = [c for c in results.columns if c.endswith(("_h", "_km"))
            and c not in ("time_near_obstacle_h", "min_distance_km")]
    g = results.groupby("controller")[cols]
    mean, sem = g.mean(), g.std(ddof=1) / np.sqrt(g.count())
    for c in cols:
        label = c.replace("patch_", "patch_approx_")
        table[f"{label}_mean"] = mean[c]
        table[f"{label}_ci"] = z * sem[c]
    return table
