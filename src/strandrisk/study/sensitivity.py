"""What drives stranding and success: the paired sensitivity study (notebook 08).

One mission set, flown again with one factor changed at a time, every other factor at
the paper's setting (issue 22):

``forecast_error``  every forecast becomes truth + s (forecast - truth) at every lead
                    (`strandrisk.fields.forecast_variants.ScaledForecastError`); s = 1
                    is the paper's setting, s = 0 a perfect forecast
``tides``           the synthetic truth with its tides (the paper's) or without
                    (`strandrisk.ocean.tides.WithoutTides`)
``mission_length``  the paper's time-to-reach window in T_max against Wiggert et al.'s
                    (CDC 2022): 20-120 h in 150 h
``feasibility``     starts from the tube solved without obstacles (the paper's) or with
                    them (`strandrisk.study.missions.MissionSettings.feasible_with_obstacles`)
``shore_distance``  targets 0.025-3 deg from the nearest obstacle (the paper's) or at
                    least ``shore_min_deg`` away

The first two keep the missions, truth and seeds, so each mission is flown at every
level and a change is tested by McNemar's exact test on the pairs; the other three
draw another mission set (the same seed), tested by the two-sided two-proportion z
test. Each level is a resumable benchmark store (`strandrisk.study.benchmark`): a kill
loses no finished mission. Nothing here is tuned to the paper; these are measurements.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from ..fields.forecast_variants import ScaledForecastError, scaled_error, truth_at
from .benchmark import BenchmarkSettings, run_benchmark
from .missions import MISSION, MissionSettings, generate_missions, load_missions, save_missions

FACTORS = ("forecast_error", "tides", "mission_length", "feasibility", "shore_distance")
#: Factors that keep the missions (McNemar on the pairs); the rest draw new ones.
PAIRED = ("forecast_error", "tides")
#: The paper's point on the skill axis: HYCOM's vector correlation at 71 h, and MTR's
#: success and stranding in its Table I.
PAPER_POINT = {"vc_71h": 0.63, "success_pct": 37.3, "stranded_pct": 0.96}
OUTCOMES = ("success", "stranded", "timeout")
#: Controllers that plan around obstacles: a stranding of theirs on a perfect forecast
#: is what the guarantee forbids (Floating and the no-Obs controllers may strand).
OBSTACLE_AWARE = ("MTR", "Switch-MTR", "SmallDist-MTR", "Hazard-MTR")


@dataclass(frozen=True)
class SensitivitySettings:
    """What the study varies and how much (defaults: issue 22's design).

    Parameters
    ----------
    factors : tuple of str
        Which of `FACTORS` to vary (preset key ``sens_factors``).
    scales : tuple of float
        Forecast error scales s >= 0 (``sens_scales``); 1 (the paper's) is always flown.
    n_missions : int
        Missions drawn per mission set (``sens_n_missions``).
    controllers : tuple of str
        Controllers flown at every level (``sens_controllers``).
    short_horizon_h, short_ttr_min_h, short_ttr_max_h : float
        The other mission length (Wiggert et al. 2022: 20-120 h in 150 h).
    shore_min_deg : float
        The other target distance to the nearest obstacle, at least this (1 deg).
    """

    factors: tuple = FACTORS
    scales: tuple = (0.0, 0.5, 1.0, 1.5, 2.0)
    n_missions: int = 80
    controllers: tuple = ("MTR", "Switch-MTR", "MTR-no-Obs", "Floating")
    short_horizon_h: float = 150.0
    short_ttr_min_h: float = 20.0
    short_ttr_max_h: float = 120.0
    shore_min_deg: float = 1.0

    def __post_init__(self):
        unknown = [f for f in self.factors if f not in FACTORS]
        if unknown or not self.factors:
            raise ValueError(f"sensitivity: key 'sens_factors' names no factor: {unknown or '[]'}"
                             f"; valid: {', '.join(FACTORS)}")
        bad = [s for s in self.scales if not (math.isfinite(float(s)) and float(s) >= 0)]
        if bad:
            raise ValueError(f"sensitivity: key 'sens_scales' must hold scales >= 0, got {bad}")
        if self.n_missions < 1:
            raise ValueError(f"sensitivity: key 'sens_n_missions' must be >= 1, got "
                             f"{self.n_missions}")
        if not 0 <= self.short_ttr_min_h < self.short_ttr_max_h <= self.short_horizon_h:
            raise ValueError("sensitivity: key 'sens_short_ttr_h' must satisfy 0 <= min < max "
                             f"<= sens_short_horizon_h ({self.short_horizon_h:g} h), got "
                             f"[{self.short_ttr_min_h:g}, {self.short_ttr_max_h:g}]")
        BenchmarkSettings(controllers=tuple(self.controllers))  # names checked
        object.__setattr__(self, "scales", tuple(sorted({float(s) for s in self.scales}
                                                        | {1.0})))


@dataclass(frozen=True)
class Level:
    """One level of one factor: how its forecasts, truth and missions differ."""

    factor: str
    level: str
    scale: float = 1.0
    tides: bool = True
    missions: str = "paper"  # which mission set (`mission_sets`)

    @property
    def is_paper(self) -> bool:
        """Whether this level is the paper's setting (shared by every factor)."""
        return self.scale == 1.0 and self.tides and self.missions == "paper"

    @property
    def run(self) -> str:
        """The name of its benchmark store: the paper's setting is flown once."""
        if self.is_paper:
            return "paper_setting"
        return f"{self.factor}={self.level}".replace(" ", "_").replace("/", "-")


def _window(m: MissionSettings) -> str:
    return f"{m.ttr_min_h:g}-{m.ttr_max_h:g} h in {m.horizon_h:g} h"


def mission_sets(base: MissionSettings, settings: SensitivitySettings) -> dict:
    """The mission sets the factors need: name -> `MissionSettings` (same seed)."""
    paper = dataclasses.replace(base, n_missions=settings.n_missions)
    sets = {"paper": paper}
    if "mission_length" in settings.factors:
        sets["short"] = dataclasses.replace(paper, horizon_h=settings.short_horizon_h,
                                            ttr_min_h=settings.short_ttr_min_h,
                                            ttr_max_h=settings.short_ttr_max_h)
    if "feasibility" in settings.factors:
        sets["with_obstacles"] = dataclasses.replace(paper, feasible_with_obstacles=True)
    if "shore_distance" in settings.factors:
        if not paper.obstacle_min_deg < settings.shore_min_deg < paper.obstacle_max_deg:
            raise ValueError(f"sensitivity: key 'sens_shore_min_deg' must lie between the "
                             f"paper's {paper.obstacle_min_deg:g} and {paper.obstacle_max_deg:g}"
                             f" deg, got {settings.shore_min_deg:g}")
        sets["far_from_shore"] = dataclasses.replace(paper,
                                                     obstacle_min_deg=settings.shore_min_deg)
    return sets


#: The preset key that shapes each mission set (for the error of an empty one).
_SET_KEYS = {"paper": "sens_n_missions", "short": "sens_short_ttr_h",
             "with_obstacles": "sens_factors", "far_from_shore": "sens_shore_min_deg"}


def levels(base: MissionSettings, settings: SensitivitySettings) -> list[Level]:
    """Every (factor, level) of the study: the paper's setting first in each factor but
    the forecast error, whose levels run by scale.
    """
    sets = mission_sets(base, settings)
    out = []
    for f in settings.factors:
        if f == "forecast_error":  # in the order of the scales (1: the paper's setting)
            out += [Level(f, f"{s:g}", scale=s) for s in settings.scales]
        elif f == "tides":
            out += [Level(f, "on"), Level(f, "off", tides=False)]
        elif f == "mission_length":
            out += [Level(f, _window(sets["paper"])),
                    Level(f, _window(sets["short"]), missions="short")]
        elif f == "feasibility":
            out += [Level(f, "without obstacles"),
                    Level(f, "with obstacles", missions="with_obstacles")]
        else:
            p, far = sets["paper"], sets["far_from_shore"]
            out += [Level(f, f"{p.obstacle_min_deg:g}-{p.obstacle_max_deg:g} deg"),
                    Level(f, f"{far.obstacle_min_deg:g}-{far.obstacle_max_deg:g} deg",
                          missions="far_from_shore")]
    return out


def level_source(source, level: Level):
    """The current source a level flies on: the truth without tides, the error scaled."""
    if not level.tides:
        from ..ocean.tides import WithoutTides

        try:
            source = WithoutTides(source)
        except TypeError as err:
            raise ValueError(f"sensitivity: key 'sens_factors' asks for 'tides', but {err}"
                             ) from None
    return source if level.scale == 1.0 else ScaledForecastError(source, level.scale)


def study_folder(root, base: MissionSettings, settings: SensitivitySettings) -> Path:
    """The folder of one study under ``root``: named by a hash of its settings, so that
    a rerun resumes it and changed settings (more missions, other scales) start afresh
    beside it instead of meeting another study's missions.
    """
    key = json.dumps([dataclasses.asdict(base), dataclasses.asdict(settings)], sort_keys=True,
                     default=str)
    return Path(root) / f"study_{hashlib.sha256(key.encode()).hexdigest()[:12]}"


def draw_mission_sets(base: MissionSettings, settings: SensitivitySettings, source,
                      obstacles: xr.Dataset, root, *, client=None,
                      progress: bool = True) -> dict:
    """Each mission set of the study, drawn once into its `study_folder` under ``root``
    (read back when there).

    A mission index without an admissible mission is left out (`generate_missions`'s
    ``skip_failures``); a set left empty is refused in one line naming its key.
    """
    root = study_folder(root, base, settings)
    root.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, ms in mission_sets(base, settings).items():
        path = root / f"missions_{name}.nc"
        if path.is_file():
            out[name] = load_missions(path)
            continue
        try:
            out[name] = generate_missions(ms, source, obstacles, client=client,
                                          progress=progress, skip_failures=True)
        except ValueError as err:
            raise ValueError(f"sensitivity: mission set '{name}' is empty (key "
                             f"'{_SET_KEYS[name]}'): {err}") from None
        save_missions(out[name], path)
    return out


def run_study(base: MissionSettings, settings: SensitivitySettings, source,
              obstacles: xr.Dataset, root, *, preset: str = "custom", client=None,
              progress: bool = True) -> pd.DataFrame:
    """Fly every level of the study into benchmark stores under ``root``, resuming.

    Parameters
    ----------
    base : MissionSettings
        The preset's missions (the paper's setting; its ``n_missions`` is replaced by
        ``settings.n_missions``).
    source
        The current source of the preset (truth and forecasts at the paper's setting).
    root : path
        Where the study goes: its `study_folder` holds ``missions_<set>.nc`` and one
        store per level.

    Returns
    -------
    pandas.DataFrame
        The benchmark records (`strandrisk.study.benchmark.load_results`) of every
        level, with ``factor``, ``level`` and ``scale``; the paper's setting's records
        appear once under each factor.
    """
    sets = draw_mission_sets(base, settings, source, obstacles, root, client=client,
                             progress=progress)
    root = study_folder(root, base, settings)
    bench = BenchmarkSettings(controllers=tuple(settings.controllers))
    flown, frames = {}, []
    for lv in levels(base, settings):
        if lv.run not in flown:
            if progress:
                print(f"sensitivity: {lv.factor} = {lv.level} ({lv.run})", flush=True)
            flown[lv.run] = run_benchmark(sets[lv.missions], level_source(source, lv),
                                          obstacles, root / lv.run, preset=f"{preset}:{lv.run}",
                                          settings=bench, client=client, progress=progress)
        frames.append(flown[lv.run].assign(factor=lv.factor, level=lv.level,
                                           scale=lv.scale, run=lv.run))
    return pd.concat(frames, ignore_index=True)


def _pct(k, n):
    return 100.0 * np.asarray(k, float) / np.asarray(n, float)


def rates(records: pd.DataFrame, confidence: float = 0.95) -> pd.DataFrame:
    """Success, stranding and timeout per (factor, level, controller), Wilson bounds.

    Columns: factor, level, controller, n_missions, then for each outcome ``<o>_pct``,
    ``<o>_pct_lo``, ``<o>_pct_hi`` (percent), in the study's order.
    """
    from .stats import wilson_interval

    rows = []
    for (f, lv, c), g in records.groupby(["factor", "level", "controller"], sort=False):
        n = len(g)
        row = {"factor": f, "level": lv, "controller": c, "n_missions": n}
        for o in OUTCOMES:
            k = int((g["outcome"] == o).sum())
            lo, hi = wilson_interval(k, n, confidence)
            row |= {f"{o}_pct": _pct(k, n).item(), f"{o}_pct_lo": 100.0 * float(lo),
                    f"{o}_pct_hi": 100.0 * float(hi)}
        rows.append(row)
    return pd.DataFrame(rows)


def mcnemar_p(before: np.ndarray, after: np.ndarray) -> float:
    """McNemar's exact test (two-sided) of paired booleans (did the rate change)."""
    from statsmodels.stats.contingency_tables import mcnemar

    before, after = np.asarray(before, bool), np.asarray(after, bool)
    table = [[int((before & after).sum()), int((before & ~after).sum())],
             [int((~before & after).sum()), int((~before & ~after).sum())]]
    return float(mcnemar(table, exact=True).pvalue)


def two_proportion_p(k1: int, n1: int, k2: int, n2: int) -> float:
    """Two-sided pooled two-proportion z test; 1 where both rates are 0 or both 1."""
    from statsmodels.stats.proportion import proportions_ztest

    if k1 + k2 in (0, n1 + n2):
        return 1.0
    return float(proportions_ztest([k1, k2], [n1, n2], alternative="two-sided")[1])


def effects(records: pd.DataFrame) -> pd.DataFrame:
    """Each level's change in success and stranding against the paper's setting.

    Paired factors (`PAIRED`) compare the same missions (McNemar's exact test on the
    missions both flew); the others compare two mission sets (two-proportion z test).

    Columns: factor, level, controller, test, n_paper, n_level, and for success and
    stranded: ``<o>_paper_pct``, ``<o>_pct``, ``d_<o>_pts`` (level - paper, points)
    and ``p_<o>``.
    """
    rows = []
    for f, gf in records.groupby("factor", sort=False):
        paper_level = gf.loc[gf["run"] == "paper_setting", "level"].iloc[0]
        for (lv, c), g in gf.groupby(["level", "controller"], sort=False):
            if lv == paper_level:
                continue
            base = gf[(gf["level"] == paper_level) & (gf["controller"] == c)]
            row = {"factor": f, "level": lv, "controller": c}
            if f in PAIRED:
                pair = base[[MISSION, "outcome"]].merge(g[[MISSION, "outcome"]], on=MISSION,
                                                        suffixes=("_paper", "_level"))
                row |= {"test": "McNemar exact", "n_paper": len(pair), "n_level": len(pair)}
                for o in ("success", "stranded"):
                    b, a = pair["outcome_paper"] == o, pair["outcome_level"] == o
                    row |= {f"{o}_paper_pct": _pct(b.sum(), len(pair)).item(),
                            f"{o}_pct": _pct(a.sum(), len(pair)).item(),
                            f"p_{o}": mcnemar_p(b.values, a.values)}
            else:
                row |= {"test": "two-proportion z", "n_paper": len(base), "n_level": len(g)}
                for o in ("success", "stranded"):
                    kb, kl = int((base["outcome"] == o).sum()), int((g["outcome"] == o).sum())
                    row |= {f"{o}_paper_pct": _pct(kb, len(base)).item(),
                            f"{o}_pct": _pct(kl, len(g)).item(),
                            f"p_{o}": two_proportion_p(kl, len(g), kb, len(base))}
            for o in ("success", "stranded"):
                row[f"d_{o}_pts"] = row[f"{o}_pct"] - row[f"{o}_paper_pct"]
            rows.append(row)
    cols = ["factor", "level", "controller", "test", "n_paper", "n_level"]
    for o in ("success", "stranded"):
        cols += [f"{o}_paper_pct", f"{o}_pct", f"d_{o}_pts", f"p_{o}"]
    return pd.DataFrame(rows, columns=cols)


def _at_lead(source, issued, lead_h: float, region):
    """One forecast at one lead only: `forecast_at` where the source has it (the
    synthetic ocean generates just that hour), else the nearest time of its forecast.
    """
    if hasattr(source, "forecast_at"):
        return source.forecast_at(issued, [int(round(lead_h))], region)
    fc = source.forecast(issued, region)
    want = np.datetime64(issued, "ns") + np.timedelta64(int(round(lead_h * 3600)), "s")
    k = int(np.abs(fc["time"].values - want).argmin())
    return fc.isel(time=[k])


def _issue_moments(item, source, one: bool, lead_h: float, region, scales) -> dict:
    """``{scale: lead_moments}`` of the forecast issued at ``item[1]`` (one lead with
    ``one``), every scale's made from the one forecast and its truth.
    """
    from ..ocean.forecast_error import lead_moments

    issued = item[1]
    fc = _at_lead(source, issued, lead_h, region) if one else source.forecast(issued, region)
    tr = truth_at(fc, source)
    return {float(s): lead_moments(scaled_error(fc, tr, s), tr) for s in scales}


def _pooled(per_issue, scales) -> dict:
    """Every scale's `lead_moments` summed over the issues, in the issues' order (the
    same sums whatever order a cluster's tasks finish in; bit for bit in one process,
    to ~1e-15 across processes, whose BLAS threads differ).
    """
    from ..ocean.forecast_error import add_moments

    totals: dict = {float(s): None for s in scales}
    for moments in per_issue:
        for s in totals:
            totals[s] = moments[s] if totals[s] is None else add_moments(totals[s], moments[s])
    return totals


def skill_by_scale(source, scales, issues, region=None, *, issues_lead=None,
                   lead_h: float = 71.0, client=None, progress: bool = True) -> pd.DataFrame:
    """The forecast skill at every error scale, in the paper's units.

    Each forecast and its truth are generated once; every scale's forecast is made
    from them (`strandrisk.fields.forecast_variants.scaled_error`), exactly what
    `ScaledForecastError` hands the planner.

    Parameters
    ----------
    issues
        Issue times of the whole forecasts pooled for the RMSE over leads.
    issues_lead
        Issue times pooled for the correlation at ``lead_h`` (default ``issues``): the
        correlation varies much more from forecast to forecast than the RMSE, so it is
        pooled over many, at that lead only (cheap where the source has ``forecast_at``).
    client : dask.distributed.Client, optional
        One task per forecast on the cluster (in one process the whole-region
        forecasts took 74 s of the default preset's notebook 08).

    Returns
    -------
    pandas.DataFrame
        ``scale``, ``rmse_mps`` (the RMSE of the vector difference, mean over leads),
        ``vc_71h`` (Crosby's vector correlation at ``lead_h``, 0..2), ``n_forecasts``,
        ``n_forecasts_71h``.
    """
    from tqdm.auto import tqdm

    from ..ocean.forecast_error import skill_from_moments
    from .cluster import map_unordered

    issues = list(issues)
    lead_issues = issues if issues_lead is None else list(issues_lead)
    scales = tuple(float(s) for s in scales)

    def per_issue(times, one):
        done = dict(tqdm(map_unordered(_issue_moments, list(enumerate(times)),
                                       (source, one, lead_h, region, scales), client=client),
                         total=len(times), desc="skill by scale", disable=not progress,
                         leave=False))
        return [done[(i, t)] for i, t in enumerate(times)]

    whole = _pooled(per_issue(issues, False), scales)
    at_lead = _pooled(per_issue(lead_issues, True), scales)
    rows = []
    for s in whole:
        rmse = skill_from_moments(whole[s])["rmse_mps"]
        vc = skill_from_moments(at_lead[s])["vector_correlation"]
        rows.append({"scale": s, "rmse_mps": float(rmse.mean()), "vc_71h": float(vc[0]),
                     "n_forecasts": len(issues), "n_forecasts_71h": len(lead_issues)})
    return pd.DataFrame(rows)
