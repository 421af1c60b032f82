"""How close the synthetic ocean is to the paper's numbers: the calibration table.

Measures, on a current source with ``hindcast``/``forecast`` (`strandrisk.ocean.synthetic`):
the forecast RMSE (region mean over leads) and the vector correlation at 71 h lead
(`strandrisk.ocean.forecast_error`), where the error lives in space (the vector correlation
inside mission-sized boxes, the error's decorrelation length and its variance share
above 4 degrees, each against the truth's; issue 12), the maximum current speed over a
period, and the share
of velocity variance at the M2/K1 periods over the shelf in truth and forecasts, and
puts them beside the paper's values and the target bands of issues 4 and 12.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from ..fields.grid import PAPER_REGION, as_region
from . import forecast_error as fe

HOUR, TEN_DAYS = np.timedelta64(1, "h"), np.timedelta64(10, "D")
#: Open-ocean box of the scale diagnostics (issue 12: u, 150W-125W, 18N-35N)
SCALE_REGION = (-150.0, -125.0, 18.0, 35.0)
#: Box-filter widths (deg) of the variance-by-scale curve
SCALE_WIDTHS_DEG = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0)

#: quantity -> (paper / system value, target band low, high, unit, note)
TARGETS = {
    "forecast_rmse_mean_over_leads": (0.18, 0.15, 0.21, "m s-1",
                                      "paper 0.18 m/s (HYCOM validation 0.19)"),
    "vector_correlation_71h": (0.63, 0.55, 0.70, "1",
                               "paper 0.63 (HYCOM 0.64, Copernicus 0.62); Crosby 0..2"),
    "box_vector_correlation_71h": (0.63, 0.55, 0.70, "1",
                                   "within 6x6 deg mission boxes (issue 12); same band"),
    "error_length_over_truth": (np.nan, 0.0, 1.5, "1",
                                "decorrelation length of forecast - truth / of the truth"),
    "error_share_above_4deg_minus_truth": (np.nan, -1.0, 0.0, "1",
                                           "variance share kept by a 4 deg box filter: "
                                           "error's minus truth's (error at most truth's)"),
    "max_speed": (1.4, 1.1, 1.8, "m s-1", "paper: currents up to ~1.4 m/s"),
    "tidal_share_shelf_truth": (np.nan, 1e-3, 1.0, "1", "present in Copernicus: > 0"),
    "tidal_share_shelf_forecast": (0.0, 0.0, 0.02, "1", "absent in HYCOM: ~ 0"),
}


def forecast_issues(ocean, n: int, *, seed: int = 0, year: int = 2022) -> np.ndarray:
    """``n`` issue times spread evenly over ``year`` (deterministic; ``seed`` jitters)."""
    issues = ocean.issue_times
    issues = issues[issues.astype("datetime64[Y]").astype(int) + 1970 == year]
    idx = np.linspace(0, issues.size - 1, n + 2)[1:-1]
    jitter = np.random.default_rng(seed).integers(-3, 4, n)
    return issues[np.clip(np.round(idx).astype(int) + jitter, 0, issues.size - 1)]


def max_speed(ocean, start, end, region=None, *, step=HOUR, window=TEN_DAYS,
              progress: bool = True) -> dict:
    """Maximum current speed (m/s) of the truth over [start, end], window by window.

    Returns ``{"max_speed": value, "time": ..., "lon": ..., "lat": ..., "p99": ...}``
    (p99: the mean over windows of the 99th percentile over ocean cells).
    """
    start, end = np.datetime64(start, "ns"), np.datetime64(end, "ns")
    window = np.timedelta64(window, "ns")
    edges = np.arange(start, end, window)
    best = {"max_speed": -1.0}
    p99 = []
    for a in tqdm(edges, desc="max speed", disable=not progress, leave=False):
        b = min(a + window - np.timedelta64(1, "ns"), end)
        h = ocean.hindcast(a, b, region, step=step, progress=False)
        sp = np.hypot(h["u"].values, h["v"].values)
        k = int(np.argmax(sp))
        ti, yi, xi = np.unravel_index(k, sp.shape)
        p99.append(float(np.percentile(sp[:, ~h["land"].values], 99)))
        if sp.flat[k] > best["max_speed"]:
            best = {"max_speed": float(sp.flat[k]), "time": h.time.values[ti],
                    "lon": float(h.lon[xi]), "lat": float(h.lat[yi])}
    best["p99"] = float(np.mean(p99))
    return best


def shelf_tidal_share(ocean, issues, region=None, *, max_depth_m: float = 200.0) -> dict:
    """Mean tidal variance share over shelf cells (depth < ``max_depth_m``), truth and forecast.

    For each issue time, the truth over the forecast's 5 days and the forecast itself
    are fitted with M2/K1 harmonics (`strandrisk.ocean.forecast_error.tidal_variance_share`).
    """
    depth = ocean.depth_m(region).values
    shelf = (depth > 0) & (depth < max_depth_m)
    if not shelf.any():
        raise ValueError(f"shelf_tidal_share: no cell shallower than {max_depth_m} m in {region}")
    truth, fcst = [], []
    for t in issues:
        fc = ocean.forecast(t, region)
        tr = ocean.hindcast(fc.time.values[0], fc.time.values[-1], region)
        truth.append(float(np.nanmean(fe.tidal_variance_share(tr).values[shelf])))
        fcst.append(float(np.nanmean(fe.tidal_variance_share(fc).values[shelf])))
    return {"truth": float(np.mean(truth)), "forecast": float(np.mean(fcst)),
            "n_cells": int(shelf.sum())}


def calibration_table(measured: dict) -> pd.DataFrame:
    """Measured values beside the paper's and the target bands (one row per quantity)."""
    rows = []
    for name, (paper, lo, hi, unit, note) in TARGETS.items():
        value = float(measured[name])
        rows.append({"quantity": name, "measured": value, "paper": paper, "target_low": lo,
                     "target_high": hi, "within_target": bool(lo <= value <= hi),
                     "unit": unit, "note": note})
    return pd.DataFrame(rows)


def measure(ocean, *, n_forecasts: int = 16, n_forecasts_71h: int = 120, region=None,
            max_speed_start="2022-01-01", max_speed_end="2023-01-01",
            max_speed_step_h: float = 1.0, shelf_region=(-115.0, -109.0, 23.0, 31.5),
            n_shelf_forecasts: int = 4, seed: int = 0, n_boxes: int = 100,
            progress: bool = True) -> tuple[dict, "xr.Dataset", "xr.Dataset"]:  # noqa: F821
    """Measure every calibration quantity.

    The RMSE over leads pools ``n_forecasts`` whole (hourly) forecasts. Everything at
    71 h (the pooled and boxed vector correlations, the error's scales) pools
    ``n_forecasts_71h`` forecasts at that lead alone, which costs a 120th of a whole
    forecast each: one forecast's correlation at 71 h ranges from ~0.3 to ~1.4 over
    2022, so 16 forecasts pin the pooled value only to about +-0.1 (the band is 0.15
    wide); 120 pin it to about +-0.02 (the spread is returned).

    Returns (values, skill-by-lead Dataset, variance-by-scale Dataset of
    `error_structure` at 71 h).
    """
    region = as_region(region) if region is not None else PAPER_REGION
    issues = forecast_issues(ocean, n_forecasts, seed=seed)
    skill = fe.pooled_skill(ocean, issues, region, progress=progress)
    ms = max_speed(ocean, max_speed_start, max_speed_end, region,
                   step=np.timedelta64(int(round(max_speed_step_h * 3600)), "s"),
                   progress=progress)
    structure, curve = error_structure(ocean, forecast_issues(ocean, n_forecasts_71h, seed=seed),
                                       lead_h=71, region=region, n_boxes=n_boxes, seed=seed,
                                       progress=progress)
    tid = shelf_tidal_share(ocean, forecast_issues(ocean, n_shelf_forecasts, seed=seed + 1),
                            shelf_region)
    values = {
        "forecast_rmse_mean_over_leads": float(skill["rmse_mps"].mean()),
        "vector_correlation_71h": structure["vector_correlation_at_lead"],
        "max_speed": ms["max_speed"],
        "tidal_share_shelf_truth": tid["truth"],
        "tidal_share_shelf_forecast": tid["forecast"],
        "max_speed_time": str(ms["time"])[:16], "max_speed_lon": ms["lon"],
        "max_speed_lat": ms["lat"], "speed_p99": ms["p99"],
        "n_forecasts": int(n_forecasts), "n_forecasts_71h": int(n_forecasts_71h),
        "n_shelf_cells": tid["n_cells"],
        **{k: v for k, v in structure.items() if k != "vector_correlation_at_lead"},
    }
    return values, skill, curve


def error_structure(ocean, issues, *, lead_h: int = 71, region=None, box_deg: float = 6.0,
                    n_boxes: int = 100, scale_region=SCALE_REGION,
                    widths_deg=SCALE_WIDTHS_DEG, seed: int = 0,
                    progress: bool = True) -> tuple[dict, "xr.Dataset"]:  # noqa: F821
    """Where the forecast error lives in space, at one lead (issue 12).

    For each issue time: the forecast at ``lead_h`` (`SyntheticOcean.forecast_at`) and
    the truth at that time over ``region``; the Crosby vector correlation inside
    ``n_boxes`` random ``box_deg`` boxes (mission-sized; boxes under half ocean are
    skipped), averaged over boxes and forecasts, beside the pooled one; and over the
    open-ocean ``scale_region`` (the whole ``region`` where it does not contain it),
    the decorrelation length (km, 1/e) and the variance
    share kept by box filters of ``widths_deg`` of the truth and of forecast - truth
    (u and v, all forecasts pooled).

    Also the spread of one forecast's own vector correlation over the issue dates
    (``vector_correlation_sd_per_forecast``) and the standard error it puts on their
    mean (``vector_correlation_se``): how far the pooled value can be trusted.

    Returns (values, a Dataset ``share_kept`` (field, width_deg) for the figure).
    """
    import xarray as xr

    region = as_region(region) if region is not None else PAPER_REGION
    boxes = fe.random_boxes(region, box_deg, n_boxes, np.random.default_rng([seed, 12]))
    sr = as_region(scale_region)
    if not (region.contains(sr.lon_min, sr.lat_min) and region.contains(sr.lon_max, sr.lat_max)):
        sr = region  # a small calibration region (e.g. the smoke preset's): use it whole
    box_corr, each, fields = [], [], {"truth": [], "error": []}
    moments = None
    for t in tqdm(list(issues), desc="error structure", disable=not progress, leave=False):
        fc = ocean.forecast_at(t, lead_h, region)
        when = fc.time.values[0]
        tr = ocean.hindcast(when, when, region)
        mo = fe.lead_moments(fc, tr)
        moments = mo if moments is None else moments + mo
        each.append(float(fe.skill_from_moments(mo)["vector_correlation"].values[0]))
        ocean_cells = ~fc["land"].values
        box_corr.append(fe.box_vector_correlations(
            fc.u.values[0], fc.v.values[0], tr.u.values[0], tr.v.values[0], fc.lon.values,
            fc.lat.values, boxes, mask=ocean_cells))
        sub = dict(lon=slice(sr.lon_min, sr.lon_max), lat=slice(sr.lat_min, sr.lat_max))
        f, h = fc.isel(time=0).sel(**sub), tr.isel(time=0).sel(**sub)
        for c in ("u", "v"):
            fields["truth"].append(h[c].values)
            fields["error"].append(f[c].values - h[c].values)
    sub_mask = ~f["land"].values
    lon, lat = f.lon.values, f.lat.values
    length = {k: fe.correlation_length_km(v, lon, lat, mask=sub_mask) for k, v in fields.items()}
    shares = {k: fe.variance_share_above(v, lon, lat, list(widths_deg), mask=sub_mask)
              for k, v in fields.items()}
    share4 = {k: fe.variance_share_above(v, lon, lat, 4.0, mask=sub_mask)
              for k, v in fields.items()}
    box_corr = np.concatenate(box_corr)
    pooled = float(fe.skill_from_moments(moments)["vector_correlation"].values[0])
    sd_each = float(np.std(each, ddof=1)) if len(each) > 1 else float("nan")
    values = {
        "vector_correlation_at_lead": pooled,
        # one forecast's own correlation: its spread over the issue dates, and the
        # standard error that spread puts on a mean over this many forecasts
        "vector_correlation_sd_per_forecast": sd_each,
        "vector_correlation_se": sd_each / np.sqrt(len(each)),
        "box_vector_correlation_71h": float(np.nanmean(box_corr)),
        "box_vector_correlation_median": float(np.nanmedian(box_corr)),
        "n_boxes_used": int(np.isfinite(box_corr).sum()),
        "truth_length_km": length["truth"], "error_length_km": length["error"],
        "error_length_over_truth": length["error"] / length["truth"],
        "truth_share_above_4deg": share4["truth"], "error_share_above_4deg": share4["error"],
        "error_share_above_4deg_minus_truth": share4["error"] - share4["truth"],
    }
    curve = xr.Dataset(
        {"share_kept": (("field", "width_deg"), np.stack([shares["truth"], shares["error"]]),
                        {"long_name": "variance share kept by a box filter"})},
        coords={"field": ["truth", "error"], "width_deg": list(widths_deg)},
        attrs={"lead_h": lead_h, "scale_region": list(sr), "n_forecasts": len(issues)})
    return values, curve
