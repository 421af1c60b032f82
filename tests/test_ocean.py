"""The synthetic ocean: determinism, lazy windows and boxes, land, tides, forecast error."""

import numpy as np
import pytest
import xarray as xr

from strandrisk.fields.schema import check_currents
from strandrisk.ocean import OceanSettings, SyntheticOcean
from strandrisk.ocean import calibration as oc
from strandrisk.ocean import forecast_error as fe
from strandrisk.ocean import synthetic as ocean_mod
from strandrisk.ocean.tides import OMEGA_K1, OMEGA_M2

BOX = (-124.0, -122.0, 32.0, 34.0)  # open ocean off southern California, some islands
T0, T1 = np.datetime64("2022-03-01T00"), np.datetime64("2022-03-02T00")


@pytest.fixture(scope="module")
def ocean():
    return SyntheticOcean(seed=0)


def test_contract_and_attrs(ocean):
    h = ocean.hindcast(T0, T1, BOX)
    check_currents(h, "hindcast")
    assert h["u"].dtype == np.float32 and h.sizes["time"] == 25
    assert np.all(np.diff(h.time.values) == np.timedelta64(1, "h"))
    # Cells are aligned to multiples of 1/12 degree and cover the box.
    assert np.allclose(h.lon.values * 12, np.round(h.lon.values * 12), atol=1e-6)
    assert h.lon.values[0] <= BOX[0] and h.lon.values[-1] >= BOX[1]
    assert "SYNTHETIC" in h.attrs["synthetic"]
    assert h.attrs["ocean_wind_rms_mps"] == OceanSettings().wind_rms_mps
    f = ocean.forecast(T0, BOX)
    check_currents(f, "forecast")
    assert f.sizes["time"] == 121 and f.time.values[0] == T0
    assert f.time.values[-1] == T0 + np.timedelta64(120, "h")


def test_deterministic_in_seed(ocean):
    other = SyntheticOcean(seed=0)
    a, b = ocean.hindcast(T0, T1, BOX), other.hindcast(T0, T1, BOX)
    np.testing.assert_array_equal(a.u.values, b.u.values)
    np.testing.assert_array_equal(ocean.forecast(T0, BOX).v.values,
                                  other.forecast(T0, BOX).v.values)
    c = SyntheticOcean(seed=1).hindcast(T0, T1, BOX)
    assert float(np.abs(c.u - a.u).mean()) > 0.02


def test_time_windows_concatenate(ocean):
    a = ocean.hindcast(T0, T0 + np.timedelta64(40, "h"), BOX)
    b1 = ocean.hindcast(T0, T0 + np.timedelta64(17, "h"), BOX)
    b2 = ocean.hindcast(T0 + np.timedelta64(17, "h"), T0 + np.timedelta64(40, "h"), BOX)
    joined = xr.concat([b1, b2.isel(time=slice(1, None))], dim="time", data_vars="minimal")
    np.testing.assert_array_equal(joined.time.values, a.time.values)
    np.testing.assert_allclose(joined.u.values, a.u.values, atol=2e-6)
    np.testing.assert_allclose(joined.v.values, a.v.values, atol=2e-6)


@pytest.mark.parametrize("kind", ["hindcast", "forecast"])
def test_sub_box_is_crop(ocean, kind):
    big, small = (-126.0, -120.0, 30.0, 35.0), (-124.5, -122.25, 31.5, 33.0)
    if kind == "hindcast":
        a, b = (ocean.hindcast(T0, T0 + np.timedelta64(6, "h"), r) for r in (big, small))
    else:
        a, b = (ocean.forecast(T0, r).isel(time=slice(0, 121, 30)) for r in (big, small))
    crop = a.sel(lat=b.lat, lon=b.lon, method="nearest", tolerance=1e-6)
    np.testing.assert_allclose(crop.u.values, b.u.values, atol=2e-6)
    np.testing.assert_allclose(crop.v.values, b.v.values, atol=2e-6)


def test_zero_on_land_but_no_wall(ocean):
    box = (-118.0, -116.0, 31.0, 34.0)  # the coast of southern California / Baja
    h = ocean.hindcast(T0, T1, box)
    land = h.land.values
    assert 0.1 < land.mean() < 0.9
    assert float(np.abs(h.u.values[:, land]).max()) == 0.0
    assert float(np.abs(h.v.values[:, land]).max()) == 0.0
    # Ocean cells next to land keep flow (no no-normal-flow wall): onshore components too.
    coast = ~land & (np.roll(land, 1, 1) | np.roll(land, -1, 1))
    assert coast.sum() > 10
    assert float(np.abs(h.u.values[:, coast]).mean()) > 0.01


def test_lead0_close_to_truth_without_tides_and_error_grows(ocean):
    box = (-135.0, -129.0, 24.0, 30.0)
    issues = ocean.issue_times[[40, 47, 54, 61, 68, 75]]
    truth = lambda: None  # noqa: E731
    truth.hindcast = lambda a, b, r: ocean.hindcast(a, b, r, tides=False)
    sk = fe.skill_by_lead((ocean.forecast(t, box) for t in issues), truth)
    r, c = sk.rmse_mps.values, sk.vector_correlation.values
    scale = float(np.sqrt((ocean.hindcast(issues[0], issues[0], box).u ** 2).mean() * 2))
    # Lead 0: only the analysis errors (30 km misplaced mesoscale features, issue 12).
    assert r[0] < 0.6 * scale and c[0] > 1.2
    assert r[0] < r[12] < r[36] and c[0] > c[12] > c[36]  # errors grow with lead time ...
    assert r[72:].mean() > 1.6 * r[0] and c[72:].mean() < 0.5 * c[0]  # ... and stay large


def _shelf_cell(ocean, box):
    d = ocean.depth_m(box)
    i, j = np.argwhere((d.values > 40) & (d.values < 150))[0]
    return float(d.lon[j]), float(d.lat[i]), float(d.values[i, j])


def test_tides_in_truth_not_in_forecast(ocean):
    box = (-113.5, -112.0, 28.0, 29.5)  # the Gulf of California shelf
    lon, lat, _ = _shelf_cell(ocean, box)
    pt = dict(lon=[lon], lat=[lat], method="nearest")
    t0 = ocean.issue_times[60]
    truth = ocean.hindcast(t0, t0 + np.timedelta64(120, "h"), box).sel(**pt)
    fc = ocean.forecast(t0, box).sel(**pt)
    share_t = float(fe.tidal_variance_share(truth).squeeze())
    share_f = float(fe.tidal_variance_share(fc).squeeze())
    assert share_t > 0.2
    assert share_f < 0.05 * share_t


def test_tidal_amplitude_follows_depth(ocean):
    """M2 semi-major axis = eta sqrt(g / H) (shallow-water wave), deep and shallow."""
    s = ocean.settings
    t0, t1 = np.datetime64("2022-05-01"), np.datetime64("2022-05-16")
    for box in [(-140.0, -139.9, 25.0, 25.1), (-113.5, -112.0, 28.0, 29.5)]:
        if box[0] < -130:
            d = ocean.depth_m(box)
            lon, lat, depth = float(d.lon[0]), float(d.lat[0]), float(d.values[0, 0])
        else:
            lon, lat, depth = _shelf_cell(ocean, box)
        small = (lon - 0.01, lon + 0.01, lat - 0.01, lat + 0.01)
        sel = dict(lon=lon, lat=lat, method="nearest")
        with_t = ocean.hindcast(t0, t1, small).sel(**sel)[["u", "v"]]
        tide = with_t - ocean.hindcast(t0, t1, small, tides=False).sel(**sel)[["u", "v"]]
        t = (tide.time.values - ocean.start) / np.timedelta64(1, "s")
        a = np.stack([np.cos(OMEGA_M2 * t), np.sin(OMEGA_M2 * t),
                      np.cos(OMEGA_K1 * t), np.sin(OMEGA_K1 * t)], axis=1)
        (uc, us, *_), *_ = np.linalg.lstsq(a, tide.u.values.astype(float), rcond=None)
        (vc, vs, *_), *_ = np.linalg.lstsq(a, tide.v.values.astype(float), rcond=None)
        p, q = uc**2 + us**2 + vc**2 + vs**2, uc * vs - us * vc
        major = np.sqrt(0.5 * (p + np.sqrt(p**2 - 4 * q**2)))
        expect = s.tide_m2_elevation_m * np.sqrt(9.81 / max(depth, s.tide_min_depth_m))
        assert major == pytest.approx(min(expect, s.tide_max_mps), rel=0.02), (box, depth)


def test_eddy_drift_westward(ocean):
    tab = ocean.eddy_table
    assert tab.size > 500
    assert np.all(np.median(tab.cx_mps) < -0.02)
    r_km = tab.radius_m / 1e3
    assert 60 < np.median(r_km) < 110


def test_bad_input(ocean):
    with pytest.raises(ValueError, match="outside the covered period"):
        ocean.hindcast("2021-12-31", "2022-01-02", BOX)
    with pytest.raises(ValueError, match="outside the covered period"):
        ocean.hindcast("2023-04-01", "2023-05-01", BOX)
    with pytest.raises(ValueError, match="outside the synthetic ocean's domain"):
        ocean.hindcast(T0, T1, (-170.0, -165.0, 20.0, 25.0))
    with pytest.raises(ValueError, match="daily at 00 UTC from 2022-01-01"):
        ocean.forecast("2022-03-01T06", BOX)
    with pytest.raises(ValueError, match="not a forecast issue time"):
        ocean.forecast("2023-04-02", BOX)
    with pytest.raises(ValueError, match="not a time"):
        ocean.forecast("yesterday", BOX)


def test_lazy_hindcast_equals_eager(ocean):
    a = ocean.hindcast(T0, T1, BOX)
    b = ocean.hindcast(T0, T1, BOX, lazy=True)
    assert b["u"].chunks is not None  # dask-backed, computed chunk by chunk
    check_currents(b, "lazy hindcast")
    np.testing.assert_array_equal(a.u.values, b.u.values)
    np.testing.assert_array_equal(a.v.values, b.v.values)
    assert b.attrs["synthetic"] == a.attrs["synthetic"]


# --- the snapshot's mesoscale part and the error's structure (issue 12) ---------------
def test_mean_flow_split_adds_up_and_separates_scales(ocean):
    from strandrisk.fields.embedded import load_cmems_snapshot
    from strandrisk.ocean import mean_flow

    st = ocean._static
    s = ocean.settings
    u, v = (np.where(st.ocean, np.asarray(
        ocean_mod._interp_to(ocean_mod._fill_nearest(load_cmems_snapshot()[c]), st.lon,
                             st.lat, c)), 0.0) for c in ("ugos", "vgos"))
    ul, vl, um, vm = mean_flow.split(u, v, st.ocean, st.lat, sigma_deg=s.mean_lowpass_sigma_deg,
                                     resolution_deg=s.resolution_deg)
    np.testing.assert_allclose(ul + um, u, atol=1e-12)
    np.testing.assert_allclose(st.u_mean, ul, atol=1e-6)  # the known part is the low-pass
    sub = (slice(36, 240), slice(120, 420))  # open ocean, 150W-125W, 18N-35N
    lon, lat, m = st.lon[sub[1]], st.lat[sub[0]], st.ocean[sub]
    large = fe.variance_share_above([ul[sub], vl[sub]], lon, lat, 4.0, mask=m)
    meso = fe.variance_share_above([um[sub], vm[sub]], lon, lat, 4.0, mask=m)
    assert large > 0.4 and meso < 0.1 and large > 5 * meso
    # The mesoscale part is where the snapshot's energy is (up to ~0.7 m/s).
    assert 0.4 < np.abs(st.meso).max() < 1.0


def test_mesoscale_part_drifts_west_and_nothing_stays_frozen(ocean):
    s = ocean.settings
    st = ocean._static
    box = (-150.0, -130.0, 25.0, 30.0)
    si, sj = ocean._box(box)
    # At the ocean's start only generation 0 lives, at full weight: the snapshot's own
    # (tapered) mesoscale field in place.
    u0, v0 = ocean._meso_velocity(np.array([0.0]), si, sj)
    np.testing.assert_allclose(u0[0], st.meso[si, sj].real, atol=1e-6)
    # Ten days later, each row is the same field moved west by the Rossby-wave drift
    # (times the envelope of the two generations then alive).
    t = 10 * 86400.0
    w = ocean.meso_generations.weight(np.array([t]))[0]
    assert np.count_nonzero(w) == 2 and np.sum(w**2) == pytest.approx(1.0)
    g0 = int(np.flatnonzero(ocean.meso_generations.t_mid_s == 0.0)[0])
    u1, _ = ocean._meso_velocity(np.array([t]), si, sj)
    row = 30
    lat = st.lat[si][row]
    c_deg = s.eddy_drift_mps_15n + (lat - 15) / 25 * (s.eddy_drift_mps_40n - s.eddy_drift_mps_15n)
    shift = c_deg * t / (6371e3 * np.pi / 180 * np.cos(np.deg2rad(lat))) / s.resolution_deg
    src = np.arange(sj.start, sj.stop) + shift
    expect = np.interp(src, np.arange(st.lon.size), st.meso[si.start + row, :st.lon.size].real)
    other = u1[0, row] - w[g0] * expect  # the second generation only
    assert np.corrcoef(u1[0, row], expect)[0, 1] > 0.9
    assert np.abs(other).max() < 0.5 * np.abs(expect).max() + 0.05
    # Half a year on, the truth without tides has forgotten its start (mesoscale).
    a = ocean.hindcast(T0, T0, box, tides=False)
    b = ocean.hindcast(T0 + np.timedelta64(180, "D"), T0 + np.timedelta64(180, "D"), box,
                       tides=False)
    r = fe.vector_correlation(a.u.values - a.u.values.mean(), a.v.values - a.v.values.mean(),
                              b.u.values - b.u.values.mean(), b.v.values - b.v.values.mean())
    assert r < 0.5


def test_forecast_at_is_the_forecast_at_that_lead(ocean):
    full = ocean.forecast(T0, BOX)
    at = ocean.forecast_at(T0, [0, 71, 120], BOX)
    # The same evaluation path; float32 math over arrays of other lengths may differ in
    # the last bit by CPU (SIMD body vs tail): 2.4e-7 m/s on one machine, 0 on another.
    np.testing.assert_allclose(at.u.values, full.u.values[[0, 71, 120]], rtol=0, atol=1e-6)
    np.testing.assert_allclose(at.v.values, full.v.values[[0, 71, 120]], rtol=0, atol=1e-6)
    with pytest.raises(ValueError, match="whole hours in 0..120"):
        ocean.forecast_at(T0, 121, BOX)


def test_calibration_error_is_mesoscale(ocean):
    """Issue 12's bands at 71 h over 52 forecasts (whole region, 100 boxes each): only
    the lead-71 step is generated, so it is cheap. One forecast's correlation spreads
    by ~0.3 over the year, so the pool must be large for the band to mean anything:
    16 forecasts once passed an ocean whose correlation over all of 2022 was 0.83."""
    issues = oc.forecast_issues(ocean, 52, seed=0)
    vals, curve = oc.error_structure(ocean, issues, n_boxes=100, progress=False)
    assert vals["vector_correlation_se"] < 0.05, vals["vector_correlation_se"]
    band = oc.TARGETS
    for key in ("box_vector_correlation_71h", "error_length_over_truth",
                "error_share_above_4deg_minus_truth"):
        assert band[key][1] <= vals[key] <= band[key][2], (key, vals[key])
    assert band["vector_correlation_71h"][1] <= vals["vector_correlation_at_lead"] \
        <= band["vector_correlation_71h"][2]
    share = curve.share_kept.values
    assert np.all(np.diff(share, axis=1) < 0)  # wider filters keep less
    assert np.all(share[1] <= share[0] + 0.02)  # the error is no larger-scale than the truth


def test_calibration_rmse_over_leads(ocean):
    """RMSE (mean over leads) in its band: 8 forecasts over the whole region, every 24 h
    of lead (the notebook pools 16, hourly)."""
    leads = np.arange(0, 121, 24)
    total = None
    for t in oc.forecast_issues(ocean, 8, seed=0):
        f = ocean.forecast_at(t, leads)
        tr = ocean.hindcast(f.time.values[0], f.time.values[-1], step=np.timedelta64(24, "h"))
        mo = fe.lead_moments(f, tr)
        total = mo if total is None else total + mo
    rmse = float(fe.skill_from_moments(total)["rmse_mps"].mean())
    lo, hi = oc.TARGETS["forecast_rmse_mean_over_leads"][1:3]
    assert lo <= rmse <= hi


@pytest.mark.parametrize("steady", [True, False])
def test_shifted_field_equals_brute_force_bilinear(steady):
    """mean_flow.shifted (vectorised gathers) against a loop of periodic bilinear reads."""
    from strandrisk.ocean import mean_flow

    rng = np.random.default_rng(0)
    f = rng.standard_normal((30, 50)) + 1j * rng.standard_normal((30, 50))
    rows, col0, nlon = np.arange(5, 12, dtype=float), 7, 20
    row_off = np.full(3, 0.3) if steady else np.array([0.3, 1.7, -2.2])
    col_off = rng.uniform(-60, 60, (3, rows.size))
    out = mean_flow.shifted(mean_flow.periodic_field(f.real, f.imag), rows, col0, nlon,
                            row_off, col_off)
    ref = np.zeros(out.shape, complex)
    for t in range(3):
        for i, r in enumerate(rows):
            for j in range(nlon):
                y, x = r + row_off[t], col0 + j + col_off[t, i]
                y0, x0 = int(np.floor(y)), int(np.floor(x))
                fy, fx = y - y0, x - x0
                a = (1 - fx) * f[y0 % 30, x0 % 50] + fx * f[y0 % 30, (x0 + 1) % 50]
                b = (1 - fx) * f[(y0 + 1) % 30, x0 % 50] + fx * f[(y0 + 1) % 30, (x0 + 1) % 50]
                ref[t, i, j] = (1 - fy) * a + fy * b
    np.testing.assert_allclose(out, ref, atol=1e-5)
