"""An analytic stranding scenario for HJ-MTR: a jet that pushes into an obstacle.

The setting of the paper's Fig. 3 in closed form: an eastward jet (a current several
times faster than the thrust) whose southern half runs into an obstacle, and a target
downstream of it. A vessel in the jet's southern half must cross to the northern half
before it reaches the obstacle; close upstream of it no heading can do that in time
(the inescapable shadow). The truth's jet axis meanders slowly; the forecast issued at
``t_k`` starts from the truth's axis at ``t_k`` but drifts off it with lead time and
has a weaker jet -- so a plan on one old forecast goes stale, and daily replanning on
fresh forecasts (the paper's Fig. 1) keeps the plan close to the truth.

Everything is a canonical currents Dataset (`strandrisk.fields.schema.currents_dataset`) with
the parameters in ``attrs`` and is SYNTHETIC. A `JetScenario` is also a current source
for `strandrisk.study.controllers.SolveCache` (``forecast(issued, region)``), so notebook 03
replans with the benchmark's own `strandrisk.study.controllers.HJController`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
import xarray as xr

from ..fields.bathymetry import distance_map_km
from ..fields.grid import M_PER_DEG, region_axes
from ..fields.schema import OUTCOME_FLAGS, currents_dataset, to_seconds

_HOUR = np.timedelta64(1, "h")


@dataclass(frozen=True)
class JetScenario:
    """Parameters of the jet-and-obstacle scenario (units in the names)."""

    speed_mps: float = 0.5
    half_width_km: float = 10.0
    edge_km: float = 1.5
    region: tuple = (-1.0, 1.0, -1.0, 1.0)
    resolution_deg: float = 0.025
    start: str = "2022-01-01T00"
    truth_days: int = 6
    field_step_h: float = 3.0
    obstacle_lon: tuple = (0.3, 0.4)
    obstacle_lat: tuple = (-0.15, 0.0)
    target: tuple = (0.8, -0.04, 0.05)
    meander_km: float = 3.0
    meander_period_h: float = 40.0
    forecast_horizon_h: float = 72.0
    forecast_speed_error: float = -0.15
    forecast_drift_km_per_day: float = 8.0

    @property
    def t0(self) -> np.datetime64:
        """Start of the truth."""
        return np.datetime64(self.start, "ns")

    def truth_axis_km(self, t) -> np.ndarray:
        """North offset (km) of the true jet axis at datetime64 ``t``."""
        h = to_seconds(t, self.t0) / 3600.0
        return self.meander_km * np.sin(2 * np.pi * h / self.meander_period_h)

    def _jet(self, times, axis_km, speed_mps, kind, extra=None) -> xr.Dataset:
        lon, lat = region_axes(self.region, self.resolution_deg)
        y_km = (lat - 0.5 * (self.region[2] + self.region[3])) * M_PER_DEG / 1000.0
        d = y_km[None, :] - np.asarray(axis_km)[:, None]  # (time, lat)
        prof = 0.5 * (np.tanh((d + self.half_width_km) / self.edge_km)
                      - np.tanh((d - self.half_width_km) / self.edge_km))
        u = np.broadcast_to((speed_mps * prof)[:, :, None], (len(times), lat.size, lon.size))
        attrs = {"flow": f"jet_{kind}", "synthetic": 1,
                 **{k: str(v) for k, v in asdict(self).items()}, **(extra or {})}
        return currents_dataset(u, np.zeros_like(u), times, lat, lon, attrs=attrs)

    def truth(self) -> xr.Dataset:
        """The true currents over ``truth_days`` (the vessel lives in these)."""
        n = int(round(self.truth_days * 24 / self.field_step_h)) + 1
        times = self.t0 + np.arange(n) * np.timedelta64(int(self.field_step_h * 3600), "s")
        return self._jet(times, self.truth_axis_km(times), self.speed_mps, "truth")

    def forecast(self, issued, region=None) -> xr.Dataset:
        """The forecast issued at ``issued``: ``forecast_horizon_h`` long, over the whole
        scenario (``region`` is accepted for the current-source protocol of
        `strandrisk.study.controllers.SolveCache` and ignored).
        """
        issued = np.datetime64(issued, "ns")
        n = int(round(self.forecast_horizon_h / self.field_step_h)) + 1
        times = issued + np.arange(n) * np.timedelta64(int(self.field_step_h * 3600), "s")
        lead_d = to_seconds(times, issued) / 86400.0
        axis = self.truth_axis_km(issued) + self.forecast_drift_km_per_day * lead_d
        return self._jet(times, axis, self.speed_mps * (1 + self.forecast_speed_error),
                         "forecast", {"issued": str(issued)})

    def obstacles(self) -> xr.Dataset:
        """The obstacle box as `strandrisk.fields.bathymetry.load_obstacles` would give it."""
        lon, lat = region_axes(self.region, self.resolution_deg)
        LON, LAT = np.meshgrid(lon, lat)
        eps = 1e-9
        m = ((LON >= self.obstacle_lon[0] - eps) & (LON <= self.obstacle_lon[1] + eps)
             & (LAT >= self.obstacle_lat[0] - eps) & (LAT <= self.obstacle_lat[1] + eps))
        ds = xr.Dataset({"obstacle": (("lat", "lon"), m)}, coords={"lat": lat, "lon": lon},
                        attrs={"synthetic": 1})
        ds["distance_km"] = distance_map_km(ds["obstacle"])
        return ds


def sample_starts(solutions, n: int, *, seed: int, max_ttr_h: float, region=None,
                  at_time=None):
    """``n`` random start points where every solution's TTR is finite and < ``max_ttr_h``.

    Parameters
    ----------
    solutions : list of `solve_mtr` Datasets on one grid
    n : int
    seed : int
        Seed of the numpy generator (the same seed gives the same starts).
    max_ttr_h : float
    region : (lon_min, lon_max, lat_min, lat_max), optional
        Box to draw from (default: the grid's extent).
    at_time : datetime64, optional
        Start time (default: the first saved time).

    Returns
    -------
    lon, lat : (n,) arrays
    """
    rng = np.random.default_rng(seed)
    s0 = solutions[0]
    r = region or (s0.lon.values[0], s0.lon.values[-1], s0.lat.values[0], s0.lat.values[-1])
    lon_out, lat_out = [], []
    for _ in range(200):
        lon = rng.uniform(r[0], r[1], 20 * n)
        lat = rng.uniform(r[2], r[3], 20 * n)
        ok = np.ones(lon.size, bool)
        for s in solutions:
            m = s.ttr_h.sel(time=at_time, method="nearest") if at_time is not None \
                else s.ttr_h.isel(time=0)
            v = m.interp(lon=xr.DataArray(lon), lat=xr.DataArray(lat)).values
            ok &= np.isfinite(v) & (v < max_ttr_h)
        lon_out += list(lon[ok])
        lat_out += list(lat[ok])
        if len(lon_out) >= n:
            return np.asarray(lon_out[:n]), np.asarray(lat_out[:n])
    raise RuntimeError(f"sample_starts: found only {len(lon_out)} of {n} admissible starts")


def arrival_hours(result: xr.Dataset, t0) -> np.ndarray:
    """Hours from ``t0`` to each particle's end (success time where it succeeded)."""
    return (result["end_time"].values - np.datetime64(t0, "ns")) / _HOUR


def outcome_table(results: dict, t0) -> pd.DataFrame:
    """One row per controller: runs, the count of each outcome, mean success time (h)."""
    rows = []
    for name, r in results.items():
        out = r["outcome"].values
        row = {"controller": name, "runs": out.size}
        row |= {k: int((out == v).sum()) for k, v in OUTCOME_FLAGS.items()}
        ok = out == OUTCOME_FLAGS["success"]
        row["mean_success_time_h"] = float(arrival_hours(r, t0)[ok].mean()) if ok.any() \
            else float("nan")
        rows.append(row)
    return pd.DataFrame(rows)
