"""Forecast error against the truth, as a function of lead time.

- RMSE of the vector difference, sqrt(<|w_f - w_t|^2>) with w = (u, v);
- the vector correlation of Crosby, Breaker & Gemmill (1993, J. Atmos. Oceanic
  Technol. 10, 355-367), rho_v^2 = Tr(S11^-1 S12 S22^-1 S21) of the 2x2 (cross-)
  covariances of the two vector series: 0 for independent, 2 for perfectly (linearly)
  related fields, invariant to rotating or scaling either field;
- the separation of drifters advected from the same start in forecast and truth
  (`strandrisk.sim.simulation.simulate`);
- the share of variance at the M2/K1 tidal periods (harmonic fit).

Samples are all ocean cells at a given lead, pooled over forecasts through sufficient
statistics (`lead_moments`), so any number of whole-region forecasts fits in memory.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import xarray as xr

from ..fields import grid as _grid
from ..fields.schema import LAT, LON, TIME, check_currents
from .tides import OMEGA_K1, OMEGA_M2

LEAD = "lead_h"
DT_DRIFTER = np.timedelta64(600, "s")  #: the paper's 10-minute step
_VARS = ("u_f", "v_f", "u_t", "v_t")


def _stack(u1, v1, u2, v2) -> np.ndarray:
    x = np.stack([np.ravel(np.asarray(a, dtype=np.float64)) for a in (u1, v1, u2, v2)])
    if not np.all(np.isfinite(x)):
        raise ValueError("forecast_error: the velocity samples contain NaN or inf")
    return x


def _moments(x: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    return x.shape[1], x.sum(axis=1), x @ x.T


def _from_moments(n, s, m):
    """(rmse, vector correlation) from count, sums (4,) and second moments (4, 4)."""
    mean = s / n
    cov = m / n - np.outer(mean, mean)
    # <|w_f - w_t|^2> = <u_f^2> + <u_t^2> - 2 <u_f u_t> + the same for v.
    e2 = m[0, 0] + m[2, 2] - 2 * m[0, 2] + m[1, 1] + m[3, 3] - 2 * m[1, 3]
    rmse = np.sqrt(max(e2 / n, 0.0))
    s11, s22, s12 = cov[:2, :2], cov[2:, 2:], cov[:2, 2:]
    with np.errstate(all="ignore"):
        try:
            rho2 = np.trace(np.linalg.solve(s11, s12) @ np.linalg.solve(s22, s12.T))
        except np.linalg.LinAlgError:
            rho2 = np.nan
    return float(rmse), float(rho2)


def rmse(u1, v1, u2, v2) -> float:
    """RMSE (m/s) of the vector difference of two velocity samples of equal shape."""
    return _from_moments(*_moments(_stack(u1, v1, u2, v2)))[0]


def vector_correlation(u1, v1, u2, v2) -> float:
    """Crosby et al. (1993) vector correlation rho_v^2 in [0, 2] of two samples."""
    return _from_moments(*_moments(_stack(u1, v1, u2, v2)))[1]


def issue_time(forecast: xr.Dataset) -> np.datetime64:
    """The issue time of a forecast: ``attrs['forecast_issued']`` or its first time."""
    t = forecast.attrs.get("forecast_issued")
    if t is None:
        t = forecast[TIME].values[0]
    return np.datetime64(t, "ns")


def _truth_for(forecast: xr.Dataset, truth) -> xr.Dataset:
    """The truth on the forecast's times and cells (a Dataset, or a source's hindcast)."""
    t = forecast[TIME].values
    if hasattr(truth, "hindcast"):
        lon, lat = forecast[LON].values, forecast[LAT].values
        truth = truth.hindcast(t[0], t[-1], (lon[0], lon[-1], lat[0], lat[-1]))
    try:
        return truth.sel({TIME: t}).sel({LAT: forecast[LAT].values, LON: forecast[LON].values},
                                        method="nearest", tolerance=1e-6)
    except KeyError as err:
        raise ValueError(f"truth does not cover the forecast issued {issue_time(forecast)}: "
                         f"its times or cells are missing ({err})") from err


def lead_moments(forecast: xr.Dataset, truth, *, mask=None) -> xr.Dataset:
    """Sufficient statistics of (forecast, truth) per lead time over the masked cells.

    Parameters
    ----------
    forecast : xr.Dataset
        A canonical currents Dataset of one forecast (lead = time - issue time).
    truth : xr.Dataset or current source
        Covers the forecast's times and cells (a source is asked for its hindcast).
    mask : array_like or xr.DataArray of bool (lat, lon), optional
        Cells to use; default the ocean cells (not ``forecast['land']``).

    Returns
    -------
    xr.Dataset
        ``n`` (lead_h), ``sum`` (lead_h, var) and ``moment`` (lead_h, var, var2); add
        them over forecasts and pass to `skill_from_moments`.
    """
    check_currents(forecast, "forecast")
    tr = _truth_for(forecast, truth)
    if mask is None:
        mask = ~forecast["land"].values if "land" in forecast else np.ones(
            (forecast.sizes[LAT], forecast.sizes[LON]), bool)
    mask = np.asarray(getattr(mask, "values", mask), dtype=bool)
    if not mask.any():
        raise ValueError("lead_moments: the mask selects no cell")
    lead = (forecast[TIME].values - issue_time(forecast)) / np.timedelta64(1, "h")
    n = np.zeros(lead.size)
    s = np.zeros((lead.size, 4))
    m = np.zeros((lead.size, 4, 4))
    arrays = [forecast["u"].values, forecast["v"].values, tr["u"].values, tr["v"].values]
    for k in range(lead.size):
        n[k], s[k], m[k] = _moments(_stack(*(a[k][mask] for a in arrays)))
    return xr.Dataset(
        {"n": (LEAD, n), "sum": ((LEAD, "var"), s), "moment": ((LEAD, "var", "var2"), m)},
        coords={LEAD: lead, "var": list(_VARS), "var2": list(_VARS)},
    )


def skill_from_moments(moments: xr.Dataset) -> xr.Dataset:
    """``rmse_mps`` and ``vector_correlation`` per lead from (summed) `lead_moments`."""
    r, c = zip(*(_from_moments(float(moments["n"][k]), moments["sum"].values[k],
                               moments["moment"].values[k])
                 for k in range(moments.sizes[LEAD])), strict=True)
    return xr.Dataset(
        {"rmse_mps": (LEAD, np.array(r), {"units": "m s-1",
                                          "long_name": "RMSE of the vector difference"}),
         "vector_correlation": (LEAD, np.array(c), {"long_name": "Crosby et al. (1993) "
                                                    "rho_v^2, 0..2 (2 = perfect)"}),
         "n": moments["n"]},
        coords={LEAD: moments[LEAD].values},
    )


def skill_by_lead(forecasts, truth, *, mask=None) -> xr.Dataset:
    """RMSE and vector correlation per lead, pooled over one or many forecasts.

    ``forecasts``: a forecast Dataset or an iterable of them (e.g. a generator, so only
    one is held at a time); ``truth``: a Dataset or a source with ``hindcast``.
    """
    if isinstance(forecasts, xr.Dataset):
        forecasts = [forecasts]
    total = None
    for fc in forecasts:
        mo = lead_moments(fc, truth, mask=mask)
        total = mo if total is None else add_moments(total, mo)
    if total is None:
        raise ValueError("skill_by_lead: no forecast given")
    return skill_from_moments(total)


def add_moments(a: xr.Dataset, b: xr.Dataset) -> xr.Dataset:
    """The sum of two forecasts' `lead_moments` (pooling them)."""
    if a.sizes[LEAD] != b.sizes[LEAD] or not np.allclose(a[LEAD], b[LEAD]):
        raise ValueError("skill_by_lead: forecasts have different lead times")
    return a + b


def separation_by_lead(forecast: xr.Dataset, truth, lon0, lat0, *,
                       dt=DT_DRIFTER, save_every: int = 6) -> xr.DataArray:
    """Distance (km) between drifters advected in the forecast and in the truth.

    Both start at ``(lon0, lat0)`` at the forecast's issue time and float freely for
    the forecast's horizon (`strandrisk.sim.simulation.simulate`, RK4); the result is on
    (lead_h, particle), NaN once either drifter has left the forecast's box.
    """
    from ..sim.simulation import simulate

    t = forecast[TIME].values
    tr = _truth_for(forecast, truth)
    lon0 = np.atleast_1d(np.asarray(lon0, dtype=np.float64))
    lat0 = np.atleast_1d(np.asarray(lat0, dtype=np.float64))
    duration = (t[-1] - t[0]).astype("timedelta64[s]")
    runs = [simulate(ds, lon0, lat0, t[0], duration=duration, dt=dt, save_every=save_every,
                     progress=False) for ds in (forecast, tr)]
    d = _grid.haversine_km(runs[0]["traj_lon"].values, runs[0]["traj_lat"].values,
                           runs[1]["traj_lon"].values, runs[1]["traj_lat"].values)
    # Once a drifter stops (left the box) its position is held; mask from then on.
    stopped = np.zeros_like(d, dtype=bool)
    for r in runs:
        end = r["end_time"].values[:, None]
        tt = r["traj_time"].values[None, :]
        stopped |= (r["outcome"].values[:, None] != 0) & (tt > end)
    d = np.where(stopped, np.nan, d)
    lead = (runs[0]["traj_time"].values - t[0]) / np.timedelta64(1, "h")
    return xr.DataArray(d.T, dims=(LEAD, "particle"), coords={LEAD: lead},
                        name="separation_km", attrs={"units": "km"})


def tidal_variance_share(ds: xr.Dataset) -> xr.DataArray:
    """Share of each cell's velocity variance explained by M2 and K1 harmonics.

    Least-squares fit of a mean, a linear trend and cos/sin at the M2 and K1
    frequencies to u and v of every cell; returns var(tidal fit) / var(series),
    (lat, lon), summed over both components (NaN where the series is constant).
    Needs a few days of hourly data (K1 and M2 are separated after ~2 days).
    """
    t = (ds[TIME].values - ds[TIME].values[0]) / np.timedelta64(1, "s")
    if t.size < 25:
        raise ValueError(f"tidal_variance_share: need >= 25 time steps, have {t.size}")
    a = np.stack([np.ones_like(t), t / t[-1], np.cos(OMEGA_M2 * t), np.sin(OMEGA_M2 * t),
                  np.cos(OMEGA_K1 * t), np.sin(OMEGA_K1 * t)], axis=1)
    ny, nx = ds.sizes[LAT], ds.sizes[LON]
    tidal = np.zeros(ny * nx)
    total = np.zeros(ny * nx)
    for name in ("u", "v"):
        y = ds[name].values.reshape(t.size, -1).astype(np.float64)
        coef, *_ = np.linalg.lstsq(a, y, rcond=None)
        fit = a[:, 2:] @ coef[2:]
        tidal += fit.var(axis=0)
        total += y.var(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(total > 0, tidal / total, np.nan)
    return xr.DataArray(share.reshape(ny, nx), dims=(LAT, LON),
                        coords={LAT: ds[LAT], LON: ds[LON]}, name="tidal_variance_share")


def pooled_skill(ocean, issues: Iterable, region=None, *, mask=None,
                 progress: bool = True) -> xr.Dataset:
    """`skill_by_lead` of a current source's forecasts at ``issues`` against its truth."""
    from tqdm.auto import tqdm

    issues = list(issues)
    fcs = (ocean.forecast(t, region) for t in tqdm(issues, desc="forecasts",
                                                  disable=not progress, leave=False))
    return skill_by_lead(fcs, ocean, mask=mask)


#: The paper's HYCOM forecasts against the Copernicus hindcast at 71 h lead.
PAPER_HYCOM_71H = {"rmse_mps": 0.19, "vector_correlation": 0.64}


def covered_issues(source, n: int | None = None) -> np.ndarray:
    """Issue times of ``source`` whose whole horizon the truth covers, ``n`` spread evenly
    (all when ``n`` is None or larger than what there is).
    """
    horizon = np.timedelta64(getattr(source, "horizon", np.timedelta64(5, "D")), "ns")
    issues = np.asarray(source.issue_times, dtype="datetime64[ns]")
    issues = issues[(issues >= np.datetime64(source.start, "ns"))
                    & (issues + horizon <= np.datetime64(source.end, "ns"))]
    if issues.size == 0:
        raise ValueError(f"{type(source).__name__}: no forecast whose {horizon} horizon "
                         "the truth covers")
    if n is None or n >= issues.size:
        return issues
    return issues[np.round(np.linspace(0, issues.size - 1, n)).astype(int)]


def skill_table(source, issues, region=None, *, progress: bool = True):
    """`pooled_skill` by lead as a table, beside the paper's HYCOM figures at 71 h.

    Columns: lead_h, rmse_mps, vector_correlation, n (cell-times pooled),
    n_forecasts, paper_hycom_rmse_mps_71h, paper_hycom_vector_correlation_71h.
    """
    issues = list(issues)
    sk = pooled_skill(source, issues, region, progress=progress)
    df = sk.to_dataframe().reset_index()
    df["n_forecasts"] = len(issues)
    df["paper_hycom_rmse_mps_71h"] = PAPER_HYCOM_71H["rmse_mps"]
    df["paper_hycom_vector_correlation_71h"] = PAPER_HYCOM_71H["vector_correlation"]
    return df


# --- the error's spatial structure (issue 12) ------------------------------------------
# A forecast can match the pooled statistics above while being wrong at the wrong
# scale (a box-wide offset is invisible inside a mission box). These measure where
# in space the error lives: inside mission-sized boxes, by correlation length, and
# by the share of its variance a box filter of a few degrees keeps.


def random_boxes(region, box_deg: float, n: int, rng: np.random.Generator) -> list[tuple]:
    """``n`` boxes of ``box_deg`` x ``box_deg`` degrees placed uniformly inside ``region``.

    Returns ``(lon_min, lon_max, lat_min, lat_max)`` tuples.
    """
    r = _grid.as_region(region)
    if r.lon_max - r.lon_min < box_deg or r.lat_max - r.lat_min < box_deg:
        raise ValueError(f"random_boxes: a {box_deg} deg box does not fit in {tuple(r)}")
    lon0 = rng.uniform(r.lon_min, r.lon_max - box_deg, n)
    lat0 = rng.uniform(r.lat_min, r.lat_max - box_deg, n)
    return [(float(a), float(a + box_deg), float(b), float(b + box_deg))
            for a, b in zip(lon0, lat0, strict=True)]


def box_vector_correlations(u_f, v_f, u_t, v_t, lon, lat, boxes, *, mask=None,
                            min_ocean_share: float = 0.5) -> np.ndarray:
    """Crosby vector correlation over the cells of each box, one value per box.

    ``u_f`` ... ``v_t`` are (lat, lon) arrays of one time (forecast and truth); the
    samples of a box are its masked cells, so the box's own mean (a box-wide offset of
    the forecast) drops out, as it does for a vessel inside the box. Boxes whose
    masked share is below ``min_ocean_share`` give NaN.
    """
    lon, lat = np.asarray(lon), np.asarray(lat)
    arrays = [np.asarray(a, dtype=np.float64) for a in (u_f, v_f, u_t, v_t)]
    if mask is None:
        mask = np.ones(arrays[0].shape, bool)
    mask = np.asarray(getattr(mask, "values", mask), dtype=bool)
    out = np.full(len(boxes), np.nan)
    for k, (x0, x1, y0, y1) in enumerate(boxes):
        jj = (lon >= x0) & (lon <= x1)
        ii = (lat >= y0) & (lat <= y1)
        m = mask[np.ix_(ii, jj)]
        if m.size == 0 or m.mean() < min_ocean_share:
            continue
        out[k] = vector_correlation(*(a[np.ix_(ii, jj)][m] for a in arrays))
    return out


def _km_steps(lon, lat) -> tuple[float, float]:
    """Grid steps (dx, dy) in km at the box's mid-latitude."""
    dy = abs(float(lat[1] - lat[0])) * _grid.M_PER_DEG / 1e3
    dx = abs(float(lon[1] - lon[0])) * _grid.m_per_deg_lon(float(np.mean(lat))) / 1e3
    return dx, dy


def _anomalies(fields, mask):
    """Each field minus its mean over the masked cells, zero outside the mask."""
    return [np.where(mask, f - f[mask].mean(), 0.0) for f in fields]


def spatial_autocorrelation(fields, lon, lat, *, mask=None, max_km: float = 1500.0,
                            bin_km: float | None = None) -> xr.DataArray:
    """Isotropic (radially averaged) spatial autocorrelation of one or more 2-D fields.

    ``fields``: a (lat, lon) array or a list of them (e.g. [u, v], or the same
    quantity at several times) whose autocovariances are summed. Each is taken as the
    anomaly about its masked mean; lags are counted only over pairs of masked cells
    (FFT with zero padding, normalised by the number of pairs). Returns C(r) on
    ``distance_km``, C(0) = 1.
    """
    fields = [np.asarray(f, dtype=np.float64) for f in
              (fields if isinstance(fields, list | tuple) else [fields])]
    ny, nx = fields[0].shape
    if mask is None:
        mask = np.ones((ny, nx), bool)
    mask = np.asarray(getattr(mask, "values", mask), dtype=bool)
    if mask.sum() < 4:
        raise ValueError("spatial_autocorrelation: the mask selects fewer than 4 cells")
    shape = (2 * ny, 2 * nx)
    fm = np.fft.rfft2(mask.astype(np.float64), shape)
    pairs = np.fft.irfft2(fm * np.conj(fm), shape)
    cov = np.zeros(shape)
    for a in _anomalies(fields, mask):
        fa = np.fft.rfft2(a, shape)
        cov += np.fft.irfft2(fa * np.conj(fa), shape)
    dx, dy = _km_steps(lon, lat)
    iy = np.fft.fftfreq(shape[0]) * shape[0]
    ix = np.fft.fftfreq(shape[1]) * shape[1]
    r = np.hypot(iy[:, None] * dy, ix[None, :] * dx)
    bin_km = bin_km or max(dx, dy)
    edges = np.arange(0.0, max_km + bin_km, bin_km)
    ok = pairs >= 0.05 * mask.sum()  # lags with enough pairs (5 % of the cells)
    k = np.digitize(r[ok], edges) - 1
    inside = k < edges.size - 1
    num = np.bincount(k[inside], (cov[ok] / pairs[ok])[inside], edges.size - 1)
    cnt = np.bincount(k[inside], None, edges.size - 1)
    c0 = cov[0, 0] / pairs[0, 0]
    with np.errstate(invalid="ignore"):
        c = num / cnt / c0
    # The first bin holds only lag 0: its centre is 0.
    centre = np.concatenate([[0.0], 0.5 * (edges[1:-1] + edges[2:])])
    return xr.DataArray(c, dims="distance_km", coords={"distance_km": centre},
                        name="autocorrelation")


def correlation_length_km(fields, lon, lat, *, mask=None, max_km: float = 1500.0) -> float:
    """Distance (km) at which the isotropic autocorrelation first falls to 1/e.

    For a field with Gaussian covariance exp(-r^2 / (2 l^2)) this is sqrt(2) l;
    linear interpolation between distance bins (`spatial_autocorrelation`).
    """
    c = spatial_autocorrelation(fields, lon, lat, mask=mask, max_km=max_km)
    r, y = c["distance_km"].values, c.values
    good = np.isfinite(y)
    r, y = r[good], y[good]
    below = np.flatnonzero(y < np.exp(-1.0))
    if below.size == 0:
        return float("inf")
    k = below[0]
    return float(r[k - 1] + (y[k - 1] - np.exp(-1.0)) / (y[k - 1] - y[k]) * (r[k] - r[k - 1]))


def box_filter(field, mask, width_cells: tuple[int, int]) -> np.ndarray:
    """Mean of ``field`` over the masked cells of a ``width_cells`` (lat, lon) box."""
    from scipy import ndimage

    m = np.asarray(mask, dtype=np.float64)
    num = ndimage.uniform_filter(np.where(mask, field, 0.0), width_cells, mode="constant")
    den = ndimage.uniform_filter(m, width_cells, mode="constant")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 1e-9, num / den, 0.0)


def variance_share_above(fields, lon, lat, width_deg, *, mask=None) -> np.ndarray:
    """Share of the variance of ``fields`` that a ``width_deg`` box filter keeps.

    The variance at scales above ``width_deg``: sum over fields and masked cells of
    (box-filtered anomaly)^2 over that of the anomaly (each field's anomaly about its
    masked mean). A uniform field keeps 1; a sinusoid of wavenumber k along one axis
    keeps about sinc(k W / 2)^2. ``width_deg`` may be a sequence (one share each).
    """
    fields = [np.asarray(f, dtype=np.float64) for f in
              (fields if isinstance(fields, list | tuple) else [fields])]
    if mask is None:
        mask = np.ones(fields[0].shape, bool)
    mask = np.asarray(getattr(mask, "values", mask), dtype=bool)
    widths = np.atleast_1d(np.asarray(width_deg, dtype=np.float64))
    res_y, res_x = abs(float(lat[1] - lat[0])), abs(float(lon[1] - lon[0]))
    anomalies = _anomalies(fields, mask)
    total = sum(float((a[mask] ** 2).sum()) for a in anomalies)
    if total <= 0:
        raise ValueError("variance_share_above: the fields are constant over the mask")
    shares = []
    for w in widths:
        cells = (max(1, int(round(w / res_y))), max(1, int(round(w / res_x))))
        kept = sum(float((box_filter(a, mask, cells)[mask] ** 2).sum()) for a in anomalies)
        shares.append(kept / total)
    return np.array(shares) if np.ndim(width_deg) else float(shares[0])
