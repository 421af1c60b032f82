"""The stranding study of free floaters (the paper's first contribution, notebook 01).

Floaters start uniformly in area outside obstacles, at start times uniform over a
span (the paper: the year 2022), and drift for the longest duration studied. A
particle stops at its first event, so one run of the longest duration answers every
shorter one: at duration D a floater is stranded (or left the region) if its event
came within D of its start, else it is adrift. Shares come with 95 % Wilson intervals.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass

import numpy as np
import pandas as pd
import xarray as xr

from ..fields import grid as _grid
from ..fields.bathymetry import sample_free_points
from ..fields.schema import OUTCOME_FLAGS
from ..sim.simulation import simulate
from .stats import wilson_interval

#: The paper's shares of 10,000 floaters (Sec. on stranding risk).
PAPER_SHARES = {
    10: {"stranded": 0.0167, "left_region": 0.0178},
    90: {"stranded": 0.0504, "left_region": 0.1875},
}
_OUTCOMES = ("stranded", "left_region", "adrift")


@dataclass(frozen=True)
class StudySettings:
    """What the study runs.

    ``start_span_days`` of start times from ``first_start`` (the paper: 365 days of
    2022); ``field_step_h`` samples a computed source's hindcast every so many hours
    (1 = the synthetic ocean's native hourly step; file archives are read at their own
    step); ``traj_step_h`` is the spacing of the saved
    trajectories (0 = none).
    """

    n_floaters: int = 10_000
    seed: int = 0
    durations_days: tuple[int, ...] = (10, 90)
    first_start: str = "2022-01-01T00:00"
    start_span_days: float = 365.0
    dt_s: int = 600
    field_step_h: float = 1.0
    traj_step_h: float = 12.0
    #: End of the data (e.g. 91 days of real currents): when set, each duration gets its
    #: own ``n_floaters`` floaters whose starts span at most ``study_end - duration``, so
    #: that 10-day drifts start over the whole period and the longest drift still fits.
    study_end: str | None = None


class _Resampled:
    """A current source whose hindcast is sampled every ``step`` (same protocol)."""

    def __init__(self, source, step):
        self.source, self.step = source, step
        self.region = getattr(source, "region", None)
        for name in ("start", "end"):
            if hasattr(source, name):
                setattr(self, name, getattr(source, name))

    def hindcast(self, start, end, region):
        return self.source.hindcast(start, end, region, step=self.step)


def sample_starts(obstacles: xr.Dataset, settings: StudySettings, region=None):
    """Start positions (uniform in area, outside obstacles) and times (on the dt grid).

    Positions lie in ``region`` (default the obstacles' extent).

    Returns
    -------
    lon, lat : np.ndarray (n,)
    t0 : np.ndarray (n,) datetime64[ns]
    """
    s = settings
    lon, lat = sample_free_points(obstacles, s.n_floaters, seed=s.seed, region=region)
    rng = np.random.default_rng([s.seed, 1])
    n_slots = max(int(s.start_span_days * 86400 // s.dt_s), 1)
    t0 = (np.datetime64(s.first_start, "ns")
          + rng.integers(0, n_slots, s.n_floaters) * np.timedelta64(s.dt_s, "s"))
    return lon, lat, t0.astype("datetime64[ns]")


def _check_coverage(currents, s: StudySettings) -> None:
    """Refuse, before anything runs, a study period outside a source's time coverage."""
    if isinstance(currents, xr.Dataset):
        t = currents["time"].values
        first, last = (t[0], t[-1]) if t.size > 1 else (None, None)
    else:
        first, last = getattr(currents, "start", None), getattr(currents, "end", None)
    if first is None or last is None:
        return
    need0 = np.datetime64(s.first_start, "ns")
    need1 = need0 + np.timedelta64(int(round((s.start_span_days + max(s.durations_days))
                                             * 86400)), "s")
    if s.study_end:
        need1 = np.datetime64(s.study_end, "ns")
    if need0 < np.datetime64(first, "ns") or need1 > np.datetime64(last, "ns"):
        raise ValueError(
            f"stranding study: starts from {need0} over {s.start_span_days:g} days plus "
            f"{max(s.durations_days)} days of drift need currents over {need0} .. {need1}, "
            f"but {getattr(currents, 'hindcast_files', [type(currents).__name__])[0]} "
            f"covers {np.datetime64(first, 's')} .. {np.datetime64(last, 's')}; set the "
            "study start and span inside it")


def group_spans(s: StudySettings) -> dict:
    """Start span (days) of each duration's floaters when ``s.study_end`` is set."""
    total = (np.datetime64(s.study_end, "s") - np.datetime64(s.first_start, "s")) \
        / np.timedelta64(1, "D")
    spans = {}
    for d in s.durations_days:
        if d > total + 1e-9:
            raise ValueError(f"stranding study: a {d}-day drift does not fit in "
                             f"{s.first_start} .. {s.study_end} ({total:g} days)")
        spans[d] = float(min(s.start_span_days, total - d))
    return spans


def run_study(currents, obstacles: xr.Dataset, settings: StudySettings | None = None,
              *, region=None, progress: bool = True) -> xr.Dataset:
    """Drift the study's floaters for its longest duration; `simulate`'s result.

    ``currents`` is a currents Dataset or a current source (e.g. `SyntheticOcean`);
    ``region`` defaults to the obstacles' extent. With ``settings.study_end`` every
    duration has its own group of floaters (`group_spans`), marked by
    ``duration_group`` (days) per particle.
    """
    s = StudySettings() if settings is None else settings
    if region is None:
        ob = obstacles["obstacle"]
        region = (float(ob.lon[0]), float(ob.lon[-1]), float(ob.lat[0]), float(ob.lat[-1]))
    _check_coverage(currents, s)
    if s.study_end:
        import dataclasses

        parts = []
        for d, span in group_spans(s).items():
            one = dataclasses.replace(s, durations_days=(d,), start_span_days=span,
                                      study_end=None)
            r = run_study(currents, obstacles, one, region=region, progress=progress)
            parts.append(r.assign(duration_group=("particle", np.full(r.sizes["particle"], d))))
        # The groups' saved paths span their own windows (start span + duration), so
        # they may hold different numbers of points: padded with NaN to the longest.
        parts = [p.assign_coords(obs=np.arange(p.sizes["obs"])) if "obs" in p.dims else p
                 for p in parts]
        out = xr.concat(parts, dim="particle", combine_attrs="override", join="outer")
        out = out.assign_coords(particle=np.arange(out.sizes["particle"]))
        if "obs" in out.coords:
            out = out.drop_vars("obs")
        out.attrs.update(study_end=s.study_end,
                         study_group_spans_days=[group_spans(s)[d] for d in s.durations_days])
        return out
    lon0, lat0, t0 = sample_starts(obstacles, s, region)
    # Only a computed ocean is sampled coarser; files are read at their own time step.
    if (not isinstance(currents, xr.Dataset) and s.field_step_h != 1.0
            and "step" in inspect.signature(currents.hindcast).parameters):
        currents = _Resampled(currents, np.timedelta64(int(round(s.field_step_h * 3600)), "s"))
    k = int(round(s.traj_step_h * 3600 / s.dt_s)) if s.traj_step_h else None
    r = simulate(currents, lon0, lat0, t0, duration=np.timedelta64(max(s.durations_days), "D"),
                 dt=np.timedelta64(s.dt_s, "s"), obstacles=obstacles, region=region,
                 save_every=k, progress=progress)
    r.attrs.update(study_seed=s.seed, study_first_start=s.first_start,
                   study_start_span_days=s.start_span_days, study_field_step_h=s.field_step_h)
    return r


def outcome_after(result: xr.Dataset, days: float) -> np.ndarray:
    """Per floater ``"stranded"``, ``"left_region"`` or ``"adrift"`` at ``days`` after its start."""
    elapsed = (result.end_time.values - result.start_time.values) / np.timedelta64(1, "D")
    out = result.outcome.values
    label = np.full(out.shape, "adrift", dtype=object)
    within = elapsed <= days + 1e-9
    label[within & (out == OUTCOME_FLAGS["stranded"])] = "stranded"
    label[within & (out == OUTCOME_FLAGS["left_region"])] = "left_region"
    return label


def floaters_for(result: xr.Dataset, days: float) -> xr.Dataset:
    """The floaters that answer ``days``: its own group when the study has groups."""
    if "duration_group" not in result:
        return result
    keep = np.isclose(result["duration_group"].values, days)
    if not keep.any():
        raise ValueError(f"stranding study: no floater group of {days:g} days (groups: "
                         f"{sorted(set(result['duration_group'].values.tolist()))})")
    return result.isel(particle=np.flatnonzero(keep))


def summarize(result: xr.Dataset, durations_days=(10, 90), *, alpha: float = 0.05
              ) -> pd.DataFrame:
    """Shares of stranded / left-region / adrift floaters with Wilson intervals.

    One row per (duration, outcome): count, n, share, ci_low, ci_high, paper_share
    (NaN where the paper gives none).
    """
    rows = []
    for d in durations_days:
        one = floaters_for(result, d)
        n = one.sizes["particle"]
        lab = outcome_after(one, d)
        for o in _OUTCOMES:
            k = int((lab == o).sum())
            lo, hi = (float(x) for x in wilson_interval(k, n, alpha=alpha))
            rows.append({"duration_days": d, "outcome": o, "count": k, "n": n,
                         "share": k / n, "ci_low": lo, "ci_high": hi,
                         "paper_share": PAPER_SHARES.get(d, {}).get(o, np.nan)})
    return pd.DataFrame(rows)


def rate_map(result: xr.Dataset, days: float, *, bin_deg: float = 2.5, region=None
             ) -> xr.Dataset:
    """Stranding rate by start location in ``bin_deg`` boxes: ``rate``, ``count``, ``n``."""
    reg = _grid.as_region(region if region is not None else result.attrs.get("region"))
    result = floaters_for(result, days)
    lon_e = np.arange(reg.lon_min, reg.lon_max + bin_deg * 0.999, bin_deg)
    lat_e = np.arange(reg.lat_min, reg.lat_max + bin_deg * 0.999, bin_deg)
    x, y = result.start_lon.values, result.start_lat.values
    hit = outcome_after(result, days) == "stranded"
    n, _, _ = np.histogram2d(y, x, bins=(lat_e, lon_e))
    k, _, _ = np.histogram2d(y[hit], x[hit], bins=(lat_e, lon_e))
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.where(n > 0, k / n, np.nan)
    coords = {"lat": 0.5 * (lat_e[1:] + lat_e[:-1]), "lon": 0.5 * (lon_e[1:] + lon_e[:-1])}
    return xr.Dataset({"rate": (("lat", "lon"), rate), "count": (("lat", "lon"), k),
                       "n": (("lat", "lon"), n)}, coords=coords,
                      attrs={"days": days, "bin_deg": bin_deg})


def drift_before_stranding(result: xr.Dataset, days: float | None = None) -> pd.DataFrame:
    """For each floater stranded (within ``days``, default any): how far and how long.

    Columns: particle, start_lon, start_lat, days_to_strand, distance_km (great circle
    start -> stranding point), path_km (along the path).
    """
    lab = outcome_after(result, np.inf if days is None else days)
    idx = np.flatnonzero(lab == "stranded")
    el = (result.end_time.values[idx] - result.start_time.values[idx]) / np.timedelta64(1, "D")
    return pd.DataFrame({
        "particle": idx,
        "start_lon": result.start_lon.values[idx],
        "start_lat": result.start_lat.values[idx],
        "days_to_strand": el,
        "distance_km": _grid.haversine_km(result.start_lon.values[idx],
                                          result.start_lat.values[idx],
                                          result.end_lon.values[idx],
                                          result.end_lat.values[idx]),
        "path_km": result.path_length_km.values[idx],
    })
