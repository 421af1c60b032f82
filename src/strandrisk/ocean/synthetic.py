"""The synthetic ocean: a calibrated truth (hindcast) and daily 5-day forecasts.

SYNTHETIC. No time series of real surface currents for the paper's region can be
downloaded here, so `SyntheticOcean` builds one over 15N-40N, 160W-105W at 1/12
degree, hourly, for 2022 and the 90 days after it (plus the 5 days the last forecast
needs). Its ingredients are real where they can be:

- **mean flow**: the real CMEMS DUACS geostrophic snapshot of 2019-02-23
  (`strandrisk.fields.embedded.load_cmems_snapshot`), bilinear to 1/12 degree; its land NaNs
  are filled with the nearest ocean value before the land mask (real ETOPO1,
  `strandrisk.fields.embedded.load_etopo`) zeroes land, so coastal cells keep onshore flow
  (no artificial no-normal-flow wall). Only its large-scale part (a Gaussian low-pass)
  is steady; its mesoscale part drifts westward, fades and is replaced by displaced
  copies (`strandrisk.ocean.mean_flow`), so nothing in the truth stays frozen for a year;
- **mesoscale eddies** (`strandrisk.ocean.eddies`): a seeded population table with the radii,
  amplitudes, lifetimes and westward drift of the observed eddy field;
- **wind-driven drift** (`strandrisk.ocean.wind`): divergent, synoptic (days, 1000-4000 km);
- **tides** (`strandrisk.ocean.tides`): M2 and K1, growing over shallow water (real depth).

A forecast issued at 00 UTC of day n is hourly for 5 days (121 steps): the same
large-scale mean flow, the snapshot's mesoscale part and the eddies with position and
amplitude errors that grow with lead time (some eddies missed, some invented), so its
error is mesoscale like a real eddy-resolving forecast's (issue 12), the predictable
part of the wind drift with a phase error growing with lead time plus an independent
realisation of its unpredictable part, and
no tides (HYCOM has none). Everything is analytic in (lon, lat, t) given small
parameter tables drawn from the seed, so any window and box is generated alone, in
time chunks, and agrees exactly with any other (never the whole year on a grid).
Every tuned number is a field of `OceanSettings` with the target it was tuned to.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from functools import cached_property

import numpy as np
import xarray as xr
from scipy import ndimage
from tqdm.auto import tqdm

from ..fields import grid as _grid
from ..fields.schema import LAT, LON, TIME, currents_dataset
from . import eddies as _eddies
from . import mean_flow as _mean_flow
from . import tides as _tides
from . import wind as _wind

HOUR = np.timedelta64(1, "h")
DAY = np.timedelta64(1, "D")

SYNTHETIC_NOTE = (
    "SYNTHETIC ocean currents (strandrisk.ocean.synthetic.SyntheticOcean), not observations or a "
    "model run: real CMEMS DUACS geostrophic snapshot 2019-02-23 as mean flow (its "
    "mesoscale part drifting and fading) + synthetic mesoscale eddies, wind drift and "
    "M2/K1 tides over real ETOPO1 depth; "
    "calibrated to the paper's forecast RMSE 0.18 m/s, vector correlation 0.63 at 71 h "
    "and maximum speed 1.4 m/s"
)

# Independent random streams derived from the seed (numpy SeedSequence entropy).
_STREAM_EDDIES, _STREAM_WIND, _STREAM_FORECAST, _STREAM_MESO = 11, 12, 13, 14


@dataclass(frozen=True)
class OceanSettings:
    """Every parameter of the synthetic ocean; tuned ones say what they were tuned to.

    Eddy numbers follow Chelton, Schlax & Samelson (2011, Prog. Oceanogr. 91, 167-216,
    "C11": global eddy census from altimetry), read for the North-East Pacific
    (15-40N, east of 160W). Tuned with seed 0 (notebook 00, `strandrisk.ocean.calibration`):
    forecast RMSE (mean over leads) 0.18 m/s and vector correlation 0.63 at 71 h
    (whole region; paper preset: 0.174 over 52 whole forecasts of 2022, 0.676 +- 0.015
    over 360 at 71 h), the same correlation inside 6 x 6 deg mission boxes (0.599), an
    error decorrelation length at most 1.5x the truth's (73 vs 191 km) and an error
    variance share above 4 deg at most the truth's (0.20 vs 0.42; issue 12), maximum
    speed in 2022 1.4 m/s (hourly: 1.42 m/s);
    the free-floater stranding rate 1.67 % in 10 days is measured, not tuned
    (notebook 01).
    """

    # --- domain and period -------------------------------------------------------
    resolution_deg: float = _grid.PAPER_RESOLUTION_DEG  #: HYCOM 1/12 degree (paper)
    start: str = "2022-01-01T00"  #: the paper's year
    end: str = "2023-04-06T00"  #: 2022 + 90 days + the 5 days of the last forecast
    last_issue: str = "2023-04-01T00"  #: last daily forecast (2022 + 90 days)
    horizon_h: int = 120  #: forecast length, HYCOM's 5 days
    chunk_h: int = 24  #: time steps generated at once (memory per chunk)
    lazy_above_cells: float = 2.5e8  #: hindcasts larger than this (per variable) are dask

    # --- mean flow: the snapshot's large-scale part (known) and mesoscale part (moving) ---
    #: Gaussian low-pass that splits the snapshot (half power at ~7 deg wavelength):
    #: what it keeps is the steady, known mean; the rest moves (`strandrisk.ocean.mean_flow`)
    mean_lowpass_sigma_deg: float = 1.0
    #: lifetime of a generation of the snapshot's mesoscale field; C11 mean eddy life
    #: (28 d + 60 d, as the eddies below)
    meso_life_d: float = 88.0
    meso_offset_lon_deg: float = 6.0  #: each new generation samples the field this far off
    meso_offset_lat_deg: float = 3.0  #: ... and this far north/south (uniform +-)
    meso_taper_deg: float = 1.0  #: the field fades to 0 this close to the domain's edges

    # --- eddies (C11 unless said) ---------------------------------------------------
    #: ~1 eddy per (300 km)^2 alive at a time (C11 eddy census, subtropical Pacific)
    eddy_density_per_1e5_km2: float = 1.0
    #: median SSH amplitude; C11: NE Pacific amplitudes mostly 3-10 cm. Tuned -> RMSE 0.18
    eddy_amp_median_m: float = 0.065
    #: lognormal spread: C11's long right tail (rare eddies of 20-30 cm). Tuned -> max speed
    eddy_amp_log_sigma: float = 0.6
    #: Gaussian L = speed-based radius Ls; C11: Ls ~ 90-100 km in the subtropics ...
    eddy_radius_km_15n: float = 95.0
    #: ... decreasing poleward, ~70 km at 40N
    eddy_radius_km_40n: float = 70.0
    eddy_radius_log_sigma: float = 0.25  #: spread of Ls at one latitude (C11)
    eddy_life_min_d: float = 28.0  #: C11 count eddies living >= 4 weeks
    #: lifetimes beyond that ~ exponential (C11: numbers fall steadily with lifetime)
    eddy_life_extra_mean_d: float = 60.0
    eddy_life_max_d: float = 365.0  #: C11: few live over a year
    #: westward drift ~ long baroclinic Rossby-wave speed (C11): ~5.5 cm/s at 15N ...
    eddy_drift_mps_15n: float = 0.055
    eddy_drift_mps_40n: float = 0.018  #: ... ~1.8 cm/s at 40N
    #: cyclones poleward, anticyclones equatorward (Morrow et al. 2004, GRL 31; C11)
    eddy_meridional_ratio: float = 0.15
    eddy_drift_noise_mps: float = 0.01  #: eddy-to-eddy spread about the mean drift
    eddy_cutoff_sigma: float = 4.0  #: Gaussian cut at 4 L (exp(-8): below 1e-3 of the peak)

    # --- wind-driven drift ----------------------------------------------------------
    #: predictable (synoptic) part, rms per component. Tuned -> RMSE 0.18, correlation 0.63
    wind_rms_mps: float = 0.09
    wind_decorrelation_d: float = 3.0  #: synoptic weather, 2-4 days
    #: unpredictable part, rms per component. Tuned -> error variance share above 4 deg
    #: at most the truth's (issue 12; 0.07 made the error large-scale, 77 % above 4 deg)
    wind_local_rms_mps: float = 0.035
    wind_local_decorrelation_d: float = 1.5  #: its faster time scale
    wind_wavelength_km: tuple = (1000.0, 4000.0)  #: synoptic (periods >= 2 d, clear of K1)
    wind_eastward_mps: float = 6.0  #: weather systems move east at 5-10 m/s
    wind_n_modes: int = 48  #: plane waves per part (Gaussian to a few %)

    # --- tides ------------------------------------------------------------------------
    tide_m2_elevation_m: float = 0.5  #: M2 elevation amplitude, ~0.5 m on this coast
    tide_k1_elevation_m: float = 0.35  #: K1 elevation amplitude, ~0.35 m
    tide_min_depth_m: float = 10.0  #: depth floor of eta sqrt(g/H)
    tide_max_mps: float = 1.0  #: cap of one constituent's current. Tuned -> max speed 1.4
    tide_minor_ratio: float = 0.3  #: ellipse minor/major axis

    # --- forecast error ---------------------------------------------------------------
    #: eddy position error at lead 0 (analysis error). Tuned -> RMSE 0.18 with the
    #: correlation held (issue 12: a larger analysis error, a slower growth; was 15 km)
    fc_eddy_pos_err_km: float = 30.0
    #: its growth per day of lead. Tuned (with the mesoscale mean's) -> vector
    #: correlation at 71 h 0.63, pooled and in 6 deg boxes, over 360 forecasts of 2022:
    #: 0.676 and 0.599 (issue 12; was 24 km/d, then 11 km/d, tuned on 16 forecasts
    #: that gave 0.66 where all of 2022 gives 0.83)
    fc_eddy_pos_err_km_per_d: float = 17.0
    fc_eddy_amp_err: float = 0.1  #: log-amplitude error at lead 0
    fc_eddy_amp_err_per_d: float = 0.1  #: its growth per day of lead
    fc_eddy_p_missed: float = 0.1  #: eddies the forecast misses
    fc_eddy_p_invented: float = 0.1  #: spurious eddies, as a fraction of the live ones
    #: phase error of the predictable wind, rad per day of lead. Tuned -> error variance
    #: share above 4 deg at most the truth's (issue 12; 0.45 carried most of the error)
    fc_wind_phase_err_per_d: float = 0.15
    fc_wind_local_memory_h: float = 12.0  #: e-folding lead at which the local wind is lost
    #: position error of the snapshot's mesoscale at lead 0. Tuned as the eddies'
    fc_meso_pos_err_km: float = 30.0
    #: its growth per day of lead. Tuned -> vector correlation at 71 h 0.63, pooled and
    #: in 6 deg boxes (as the eddies', with them)
    fc_meso_pos_err_km_per_d: float = 17.0
    fc_meso_amp_err: float = 0.1  #: log-amplitude error at lead 0
    fc_meso_amp_err_per_d: float = 0.1  #: its growth per day of lead

    def attrs(self) -> dict:
        """The settings as flat netCDF attributes (``ocean_<name>``)."""
        out = {}
        for k, v in asdict(self).items():
            out[f"ocean_{k}"] = list(v) if isinstance(v, tuple) else v
        return out


def _as_time(t, what: str) -> np.datetime64:
    try:
        return np.datetime64(t, "ns")
    except (ValueError, TypeError) as err:
        raise ValueError(f"{what} {t!r} is not a time (datetime64 or ISO string)") from err


@dataclass
class _Static:
    """Time-independent fields on the whole domain grid."""

    lon: np.ndarray
    lat: np.ndarray
    ocean: np.ndarray  # bool (lat, lon)
    depth_m: np.ndarray  # positive down, 0 on land
    u_mean: np.ndarray  # float32, the snapshot's large-scale part (known to forecasts)
    v_mean: np.ndarray
    meso: np.ndarray  # complex64 (lat, 2 lon): its mesoscale part u + i v, zonally doubled
    tide_coef: np.ndarray  # (2, 4, lat, lon)


@dataclass
class SyntheticOcean:
    """Synthetic truth and forecasts over the paper's region (see module docstring).

    Parameters
    ----------
    seed : int
        Every random number derives from it (numpy ``SeedSequence``).
    settings : OceanSettings
    elevation : xr.DataArray, optional
        Elevation (m, negative = depth) on ``("lat", "lon")``; default the embedded
        ETOPO1 extract.
    snapshot : xr.Dataset, optional
        ``ugos``, ``vgos`` (m/s, NaN on land) on ``("lat", "lon")``; default the embedded
        CMEMS snapshot.
    """

    seed: int = 0
    settings: OceanSettings = field(default_factory=OceanSettings)
    elevation: xr.DataArray | None = field(default=None, repr=False)
    snapshot: xr.Dataset | None = field(default=None, repr=False)

    region = _grid.PAPER_REGION  #: the domain (what `simulate` uses as default region)

    # --- period -----------------------------------------------------------------------
    @property
    def start(self) -> np.datetime64:
        """First hour of the truth."""
        return np.datetime64(self.settings.start, "ns")

    @property
    def end(self) -> np.datetime64:
        """Last hour of the truth."""
        return np.datetime64(self.settings.end, "ns")

    @property
    def issue_times(self) -> np.ndarray:
        """All forecast issue times (daily at 00 UTC), datetime64[ns]."""
        first = self.start.astype("datetime64[D]")
        last = np.datetime64(self.settings.last_issue, "D")
        return np.arange(first, last + DAY, DAY).astype("datetime64[ns]")

    def latest_issue(self, t) -> np.datetime64:
        """The last forecast issue time at or before ``t``."""
        t = _as_time(t, "time")
        day = t.astype("datetime64[D]").astype("datetime64[ns]")
        issues = self.issue_times
        if day < issues[0] or day > issues[-1]:
            raise ValueError(f"no forecast issued at or before {t}: issues run "
                             f"{issues[0]} .. {issues[-1]} daily at 00 UTC")
        return day

    def _seconds(self, t) -> np.ndarray:
        return (np.asarray(t).astype("datetime64[ns]") - self.start).astype(np.int64) / 1e9

    # --- static fields ------------------------------------------------------------
    @cached_property
    def _static(self) -> _Static:
        s = self.settings
        lon, lat = _grid.region_axes(self.region, s.resolution_deg)
        elev = self.elevation
        if elev is None:
            from ..fields.embedded import load_etopo
            elev = load_etopo()
        snap = self.snapshot
        if snap is None:
            from ..fields.embedded import load_cmems_snapshot
            snap = load_cmems_snapshot()
        z = _interp_to(elev, lon, lat, "elevation")
        ocean = z < 0.0
        depth = np.where(ocean, -z, 0.0)
        u_mean = _interp_to(_fill_nearest(snap["ugos"]), lon, lat, "ugos")
        v_mean = _interp_to(_fill_nearest(snap["vgos"]), lon, lat, "vgos")
        u_large, v_large, u_meso, v_meso = _mean_flow.split(
            u_mean, v_mean, ocean, lat, sigma_deg=s.mean_lowpass_sigma_deg,
            resolution_deg=s.resolution_deg)
        taper = _mean_flow.edge_taper(ocean.shape, int(round(s.meso_taper_deg
                                                            / s.resolution_deg)))
        meso = _mean_flow.periodic_field(u_meso * taper, v_meso * taper)
        coef = _tides.tidal_coefficients(depth, lon, lat, s)
        return _Static(lon, lat, ocean, depth, u_large.astype(np.float32),
                       v_large.astype(np.float32), meso, coef)

    @cached_property
    def meso_generations(self) -> _mean_flow.Generations:
        """The truth's generations of the snapshot's mesoscale field (`.mean_flow`)."""
        s = self.settings
        rng = np.random.default_rng([self.seed, _STREAM_MESO])
        return _mean_flow.draw_generations(
            rng, t_end_s=float(self._seconds(self.end)), life_d=s.meso_life_d,
            offset_lon_deg=s.meso_offset_lon_deg, offset_lat_deg=s.meso_offset_lat_deg)

    def _meso_velocity(self, t_s, si, sj, error=None):
        """(u, v) float32 (T, lat, lon) of the mesoscale generations at ``t_s``.

        ``error(t_s) -> (ex_km, ey_km, gain)``, each (T, G): a forecast's displacement
        and amplitude factor of every generation (None: the truth).
        """
        s = self.settings
        st = self._static
        gen = self.meso_generations
        t_s = np.asarray(t_s, dtype=np.float64)
        w = gen.weight(t_s)
        lat = st.lat[si]
        rows = np.arange(si.start, si.stop, dtype=np.float64)
        c_deg = _mean_flow.westward_deg_per_s(lat, s.eddy_drift_mps_15n, s.eddy_drift_mps_40n)
        cos_lat = np.cos(np.deg2rad(lat))
        if error is not None:
            ex, ey, gain = error(t_s)
            w = w * gain
        total = np.zeros((t_s.size, lat.size, sj.stop - sj.start), np.complex64)
        res = s.resolution_deg
        for g in np.flatnonzero(np.any(w != 0.0, axis=0)):
            row_off = np.full(t_s.size, gen.dlat_deg[g] / res)
            col_off = (gen.dlon_deg[g] + np.outer(t_s - gen.t_mid_s[g], c_deg)) / res
            if error is not None:
                row_off = row_off + ey[:, g] * 1e3 / _grid.M_PER_DEG / res
                col_off = col_off + np.outer(ex[:, g], 1e3 / (_grid.M_PER_DEG * cos_lat)) / res
            f = _mean_flow.shifted(st.meso, rows, sj.start, sj.stop - sj.start, row_off,
                                   col_off)
            total += w[:, g].astype(np.float32)[:, None, None] * f
        return total.real, total.imag

    @cached_property
    def eddy_table(self) -> _eddies.EddyTable:
        """The truth's eddy population (one row per eddy, births before 2022 included)."""
        s = self.settings
        rng = np.random.default_rng([self.seed, _STREAM_EDDIES])
        r = self.region
        margin = s.eddy_cutoff_sigma * s.eddy_radius_km_15n * 1.6 / 111.0  # deg
        lon_range = (r.lon_min - margin, r.lon_max + 1.0)
        lat_range = (r.lat_min - margin, r.lat_max + margin)
        t_range = (-s.eddy_life_max_d * 86400.0, float(self._seconds(self.end)))
        area_km2 = ((lon_range[1] - lon_range[0]) * 111.2 * np.cos(np.deg2rad(27.5))
                    * (lat_range[1] - lat_range[0]) * 111.2)
        mean_life_d = s.eddy_life_min_d + s.eddy_life_extra_mean_d
        n_alive = s.eddy_density_per_1e5_km2 * area_km2 / 1e5
        n = rng.poisson(n_alive / mean_life_d * (t_range[1] - t_range[0]) / 86400.0)
        table = _eddies.draw_eddies(rng, n, s, lon_range=lon_range, lat_range=lat_range,
                                    t_range_s=t_range)
        return table.take(~self._on_land(table.lon0, table.lat0))

    def _on_land(self, lon, lat) -> np.ndarray:
        st = self._static
        i = np.clip(np.round((np.asarray(lat) - st.lat[0]) / self.settings.resolution_deg),
                    0, st.lat.size - 1).astype(int)
        j = np.clip(np.round((np.asarray(lon) - st.lon[0]) / self.settings.resolution_deg),
                    0, st.lon.size - 1).astype(int)
        return ~st.ocean[i, j]

    @cached_property
    def wind_modes(self) -> tuple[_wind.WindModes, _wind.WindModes]:
        """(predictable, unpredictable) plane-wave sets of the truth's wind drift."""
        s = self.settings
        rng = np.random.default_rng([self.seed, _STREAM_WIND])
        return (self._draw_wind(rng, s.wind_rms_mps, s.wind_decorrelation_d),
                self._draw_wind(rng, s.wind_local_rms_mps, s.wind_local_decorrelation_d))

    def _draw_wind(self, rng, rms, decor_d):
        s = self.settings
        return _wind.draw_modes(rng, s.wind_n_modes, rms, wavelength_km=s.wind_wavelength_km,
                                eastward_mps=s.wind_eastward_mps, decorrelation_d=decor_d)

    # --- boxes ----------------------------------------------------------------------
    def _box(self, region) -> tuple[slice, slice]:
        r = _grid.as_region(region)
        d = self.region
        tol = 1e-6
        if (r.lon_min < d.lon_min - tol or r.lon_max > d.lon_max + tol
                or r.lat_min < d.lat_min - tol or r.lat_max > d.lat_max + tol):
            raise ValueError(f"region {tuple(r)} is outside the synthetic ocean's domain "
                             f"{tuple(d)} (lon_min, lon_max, lat_min, lat_max)")
        lon, lat = _grid.region_axes(r, self.settings.resolution_deg)
        st = self._static
        res = self.settings.resolution_deg
        j0 = int(round((lon[0] - st.lon[0]) / res))
        i0 = int(round((lat[0] - st.lat[0]) / res))
        return slice(i0, i0 + lat.size), slice(j0, j0 + lon.size)

    def depth_m(self, region=None) -> xr.DataArray:
        """Depth (m, positive down, 0 on land) on the ocean's grid over ``region``."""
        st = self._static
        si, sj = self._box(region)
        return xr.DataArray(st.depth_m[si, sj], dims=(LAT, LON),
                            coords={LAT: st.lat[si], LON: st.lon[sj]}, name="depth_m",
                            attrs={"units": "m", "source": "ETOPO1 (embedded), bilinear"})

    # --- the two calls --------------------------------------------------------------
    def hindcast(self, start, end, region=None, *, step=HOUR, progress: bool | None = None,
                 tides: bool = True, lazy: bool | None = None) -> xr.Dataset:
        """The truth, hourly (or every ``step``) from ``start`` to ``end`` (inclusive).

        Times are the whole multiples of ``step`` since the ocean's start that lie in
        [start, end]. ``tides=False`` leaves the tides out (for diagnostics).
        ``lazy``: return dask arrays computed chunk by chunk on access (default: when
        the result would exceed ``settings.lazy_above_cells`` values per variable, so
        that e.g. a 90-day whole-region call stays far below 4 GB).
        """
        t0, t1 = _as_time(start, "hindcast start"), _as_time(end, "hindcast end")
        if t0 < self.start or t1 > self.end or t1 < t0:
            raise ValueError(f"hindcast [{t0}, {t1}] is outside the covered period "
                             f"[{self.start}, {self.end}] (or end < start)")
        step = np.timedelta64(step, "ns")
        if step <= np.timedelta64(0, "ns"):
            raise ValueError(f"hindcast step {step} must be positive")
        k0 = -((self.start - t0) // step)  # ceil
        k1 = (t1 - self.start) // step
        times = self.start + np.arange(k0, k1 + 1) * step
        if times.size == 0:
            raise ValueError(f"hindcast [{t0}, {t1}] holds no multiple of {step}")
        si, sj = self._box(region)
        attrs = {"kind": "hindcast (truth)", "tides": int(tides)}
        n_cells = times.size * (si.stop - si.start) * (sj.stop - sj.start)
        if lazy or (lazy is None and n_cells > self.settings.lazy_above_cells):
            return self._lazy_dataset(times, si, sj, tides, attrs)
        u, v = self._evaluate(times, si, sj, forecast=None, tides=tides, progress=progress)
        return self._dataset(u, v, times, si, sj, attrs)

    def forecast(self, issued, region=None) -> xr.Dataset:
        """The 5-day forecast issued at ``issued`` (00 UTC of a day), hourly: 121 steps."""
        return self.forecast_at(issued, np.arange(self.settings.horizon_h + 1), region)

    def forecast_at(self, issued, lead_h, region=None) -> xr.Dataset:
        """The forecast issued at ``issued`` at the given lead time(s) only (h, whole).

        The forecast is analytic in time, so these are the matching steps of `forecast`
        (which asks for every lead), without generating the others: the same formulas,
        equal to float32 rounding (some CPUs differ in the last bit, ~2e-7 m/s).
        """
        t_i = _as_time(issued, "forecast issue time")
        issues = self.issue_times
        n = int((t_i - issues[0]) // DAY)
        if t_i != t_i.astype("datetime64[D]") or not 0 <= n < issues.size:
            raise ValueError(f"{t_i} is not a forecast issue time: forecasts are issued "
                             f"daily at 00 UTC from {issues[0]} to {issues[-1]}")
        lead = np.atleast_1d(np.asarray(lead_h))
        if np.any(lead < 0) or np.any(lead > self.settings.horizon_h) or np.any(lead % 1):
            raise ValueError(f"forecast_at: leads {lead} must be whole hours in "
                             f"0..{self.settings.horizon_h}")
        times = t_i + lead.astype(np.int64) * HOUR
        si, sj = self._box(region)
        u, v = self._evaluate(times, si, sj, forecast=n, tides=False, progress=False)
        attrs = {"kind": "forecast", "forecast_issued": str(t_i.astype("datetime64[s]")),
                 "tides": 0}
        return self._dataset(u, v, times, si, sj, attrs)

    def _dataset(self, u, v, times, si, sj, attrs) -> xr.Dataset:
        st = self._static
        ds = currents_dataset(u, v, times, st.lat[si], st.lon[sj], land=~st.ocean[si, sj],
                              attrs={"synthetic": SYNTHETIC_NOTE, "ocean_seed": self.seed,
                                     **attrs, **self.settings.attrs()})
        ds.attrs["ocean_settings_json"] = json.dumps(asdict(self.settings))
        return ds

    def _lazy_dataset(self, times, si, sj, tides, attrs) -> xr.Dataset:
        """The hindcast as dask arrays, one task per ``chunk_h`` time steps."""
        import dask
        import dask.array as dsa

        ny, nx = si.stop - si.start, sj.stop - sj.start
        parts = {"u": [], "v": []}
        for k in range(0, times.size, self.settings.chunk_h):
            tk = times[k:k + self.settings.chunk_h]
            uv = dask.delayed(self._evaluate, nout=2, pure=True)(
                tk, si, sj, forecast=None, tides=tides, progress=False)
            for name, part in zip(("u", "v"), uv, strict=True):
                parts[name].append(dsa.from_delayed(part, (tk.size, ny, nx), np.float32))
        template = self._dataset(np.zeros((1, ny, nx)), np.zeros((1, ny, nx)), times[:1],
                                 si, sj, attrs)
        ds = template.drop_vars(["u", "v"]).drop_dims(TIME).assign_coords({TIME: times})
        ds[TIME].attrs.update(template[TIME].attrs)
        for name in ("u", "v"):
            ds[name] = ((TIME, LAT, LON), dsa.concatenate(parts[name], axis=0),
                        template[name].attrs)
        return ds[["u", "v", "land"]].assign_attrs(template.attrs)

    # --- evaluation ---------------------------------------------------------------------
    def _evaluate(self, times, si, sj, *, forecast, tides, progress):
        s = self.settings
        st = self._static
        lon, lat = st.lon[sj], st.lat[si]
        ocean = st.ocean[si, sj]
        nt = times.size
        u = np.empty((nt, lat.size, lon.size), np.float32)
        v = np.empty_like(u)
        fc = None if forecast is None else self._forecast_parts(forecast)
        chunks = range(0, nt, s.chunk_h)
        if progress is None:
            progress = nt * lat.size * lon.size > 5e7
        for k in tqdm(chunks, desc="synthetic ocean", disable=not progress, leave=False):
            tk = self._seconds(times[k:k + s.chunk_h])
            if fc is None:
                state = _eddies.eddy_state(self.eddy_table, tk)
                modes = self.wind_modes[0].concat(self.wind_modes[1])
                mod = None
            else:
                state = fc["eddies"](tk)
                modes = fc["modes"]
                mod = fc["modulation"](tk)
            ue, ve = _eddies.eddy_velocity(state, lon, lat, s.eddy_cutoff_sigma)
            uw, vw = _wind.wind_velocity(modes, tk, lon, lat, modulation=mod)
            um, vm = self._meso_velocity(tk, si, sj, None if fc is None else fc["meso"])
            uk = ue + uw + um + st.u_mean[si, sj]
            vk = ve + vw + vm + st.v_mean[si, sj]
            if tides:
                ut, vt = _tides.tidal_velocity(st.tide_coef[:, :, si, sj], tk)
                uk += ut
                vk += vt
            u[k:k + s.chunk_h] = uk * ocean
            v[k:k + s.chunk_h] = vk * ocean
        return u, v

    def _forecast_parts(self, n: int) -> dict:
        """Eddies and wind of the forecast issued on day ``n`` (independent of the box)."""
        s = self.settings
        rng = np.random.default_rng([self.seed, _STREAM_FORECAST, n])
        t_issue = float(self._seconds(self.issue_times[n]))
        t_last = t_issue + s.horizon_h * 3600.0
        tab = self.eddy_table
        alive = (tab.t_birth_s < t_last) & (tab.t_birth_s + tab.life_s > t_issue)
        tab = tab.take(np.flatnonzero(alive))
        m = tab.size
        kept = rng.random(m) >= s.fc_eddy_p_missed
        xi0, xi1 = rng.standard_normal((2, 2, m))
        zeta0, zeta1 = rng.standard_normal((2, m))
        # Invented eddies: live ones of a fresh draw, alive through the whole forecast.
        r = self.region
        n_inv = rng.poisson(s.fc_eddy_p_invented * m)
        inv = _eddies.draw_eddies(rng, n_inv, s, lon_range=(r.lon_min, r.lon_max),
                                  lat_range=(r.lat_min, r.lat_max),
                                  t_range_s=(t_issue, t_issue))
        inv = inv._replace(t_birth_s=t_issue - rng.uniform(0.2, 0.5, n_inv) * inv.life_s)
        inv = inv._replace(life_s=np.maximum(inv.life_s, (t_last - inv.t_birth_s) * 1.25))
        inv = inv.take(~self._on_land(inv.lon0, inv.lat0))

        def eddy_fn(t_s):
            lead_d = (np.asarray(t_s) - t_issue)[:, None] / 86400.0
            st = _eddies.eddy_state(tab, t_s)
            ex = (s.fc_eddy_pos_err_km * xi0[0] + s.fc_eddy_pos_err_km_per_d * lead_d * xi1[0])
            ey = (s.fc_eddy_pos_err_km * xi0[1] + s.fc_eddy_pos_err_km_per_d * lead_d * xi1[1])
            lat = st.lat + ey * 1e3 / _grid.M_PER_DEG
            lon = st.lon + ex * 1e3 / (_grid.M_PER_DEG * np.cos(np.deg2rad(st.lat)))
            gain = np.exp(s.fc_eddy_amp_err * zeta0 + s.fc_eddy_amp_err_per_d * lead_d * zeta1)
            psi = st.psi_m2ps * gain * kept
            si = _eddies.eddy_state(inv, t_s)
            return _eddies.EddyState(np.concatenate([lon, si.lon], axis=1),
                                     np.concatenate([lat, si.lat], axis=1),
                                     np.concatenate([psi, si.psi_m2ps], axis=1),
                                     np.concatenate([st.radius_m, si.radius_m]))

        # Wind: the predictable part with a phase error growing with lead; the
        # unpredictable part fades from the truth's to an independent realisation.
        pred, local = self.wind_modes
        fresh = self._draw_wind(rng, s.wind_local_rms_mps, s.wind_local_decorrelation_d)
        delta = rng.standard_normal(pred.omega_rps.size) * s.fc_wind_phase_err_per_d
        k_loc = local.omega_rps.size

        def modulation_fn(t_s):
            lead_d = (np.asarray(t_s) - t_issue)[:, None] / 86400.0
            memory = np.exp(-lead_d * 24.0 / s.fc_wind_local_memory_h)
            return np.concatenate([np.exp(1j * delta[None, :] * lead_d),
                                   np.repeat(memory, k_loc, axis=1),
                                   np.repeat(np.sqrt(1.0 - memory**2), k_loc, axis=1)], axis=1)

        # The snapshot's mesoscale generations: those born before the issue time are
        # known with a displacement and an amplitude error growing with lead (like the
        # eddies'); those born later are missing.
        gen = self.meso_generations
        n_gen = gen.t_mid_s.size
        known = gen.t_birth_s < t_issue
        g_xi0, g_xi1 = rng.standard_normal((2, 2, n_gen))
        g_zeta0, g_zeta1 = rng.standard_normal((2, n_gen))

        def meso_error_fn(t_s):
            lead_d = (np.asarray(t_s) - t_issue)[:, None] / 86400.0
            ex = s.fc_meso_pos_err_km * g_xi0[0] + s.fc_meso_pos_err_km_per_d * lead_d * g_xi1[0]
            ey = s.fc_meso_pos_err_km * g_xi0[1] + s.fc_meso_pos_err_km_per_d * lead_d * g_xi1[1]
            gain = np.exp(s.fc_meso_amp_err * g_zeta0 + s.fc_meso_amp_err_per_d * lead_d
                          * g_zeta1) * known
            return ex, ey, gain

        return {"eddies": eddy_fn, "modes": pred.concat(local).concat(fresh),
                "modulation": modulation_fn, "meso": meso_error_fn}


def _lat_lon_names(da):
    lat = "lat" if "lat" in da.dims else "latitude"
    lon = "lon" if "lon" in da.dims else "longitude"
    if lat not in da.dims or lon not in da.dims:
        raise ValueError(f"{da.name}: need dims lat/lon (or latitude/longitude), got {da.dims}")
    return lat, lon


def _fill_nearest(da: xr.DataArray) -> xr.DataArray:
    """Fill NaN cells with the value of the nearest valid cell (index space)."""
    a = np.asarray(da.values, dtype=np.float64)
    bad = ~np.isfinite(a)
    if bad.all():
        raise ValueError(f"{da.name}: no finite values to fill land from")
    if bad.any():
        idx = ndimage.distance_transform_edt(bad, return_distances=False, return_indices=True)
        a = a[tuple(idx)]
    return da.copy(data=a)


def _interp_to(da: xr.DataArray, lon, lat, name: str) -> np.ndarray:
    """Bilinear interpolation of a (lat, lon) DataArray to the given axes (extrapolates)."""
    la, lo = _lat_lon_names(da)
    da = da.squeeze(drop=True)
    src_lon = _grid.wrap_lon(da[lo].values)
    da = da.assign_coords({lo: src_lon}).sortby(lo).sortby(la)
    if (lon[0] < da[lo].values[0] - 0.5 or lon[-1] > da[lo].values[-1] + 0.5
            or lat[0] < da[la].values[0] - 0.5 or lat[-1] > da[la].values[-1] + 0.5):
        raise ValueError(f"{name}: input covers lon {da[lo].values[[0, -1]]}, lat "
                         f"{da[la].values[[0, -1]]}; the ocean's domain is not inside it")
    out = da.interp({la: lat, lo: lon}, kwargs={"fill_value": None})
    return np.asarray(out.transpose(la, lo).values, dtype=np.float64)
