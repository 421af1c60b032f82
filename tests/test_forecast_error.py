"""Forecast-error metrics on cases with known answers."""

import numpy as np
import pytest

from strandrisk.fields.schema import currents_dataset
from strandrisk.ocean import forecast_error as fe
from strandrisk.ocean.tides import OMEGA_K1, OMEGA_M2

RNG = np.random.default_rng(42)
N = 200_000


def _pair(rng, n=N):
    return rng.normal(0.1, 0.2, n), rng.normal(-0.05, 0.15, n)


def test_identical_fields():
    u, v = _pair(RNG)
    assert fe.rmse(u, v, u, v) == pytest.approx(0.0, abs=1e-12)
    assert fe.vector_correlation(u, v, u, v) == pytest.approx(2.0, abs=1e-9)


@pytest.mark.parametrize("alpha_deg", [30.0, 90.0, 160.0])
def test_rigidly_rotated_field(alpha_deg):
    """rho_v^2 is rotation invariant (= 2); |w - R w| = 2 sin(alpha/2) |w|."""
    u, v = _pair(RNG)
    a = np.deg2rad(alpha_deg)
    ur, vr = np.cos(a) * u - np.sin(a) * v, np.sin(a) * u + np.cos(a) * v
    assert fe.vector_correlation(u, v, ur, vr) == pytest.approx(2.0, abs=1e-9)
    expect = 2 * np.sin(a / 2) * np.sqrt(np.mean(u**2 + v**2))
    assert fe.rmse(u, v, ur, vr) == pytest.approx(expect, rel=1e-9)


def test_independent_fields_near_zero():
    u1, v1 = _pair(RNG)
    u2, v2 = _pair(np.random.default_rng(7))
    # E[rho_v^2] ~ 4 / n for independent samples.
    assert 0.0 <= fe.vector_correlation(u1, v1, u2, v2) < 40.0 / N


def test_offset_and_scaled_field():
    u, v = _pair(RNG)
    c = (0.3, -0.4)  # |c| = 0.5
    assert fe.rmse(u + c[0], v + c[1], u, v) == pytest.approx(0.5, rel=1e-9)
    # Crosby's rho_v^2 = tr(S11^-1 S12 S22^-1 S21) is invariant under any nonsingular
    # linear map of one vector, an anisotropic scaling included: exactly 2, not below it
    # (asserting "< 2" passed or failed on the last bit, by CPU: 2 + 4e-15 on one).
    assert fe.vector_correlation(u + c[0], 3 * v + c[1], u, v) == pytest.approx(2.0, rel=1e-9)
    assert fe.vector_correlation(u + 0.5 * v, 3 * v - u, u, v) == pytest.approx(2.0, rel=1e-9)
    assert fe.vector_correlation(2.5 * u + c[0], 2.5 * v + c[1], u, v) == pytest.approx(2.0)


def test_partial_correlation_closed_form():
    """Isotropic w2 = w1 + noise: per-component r = s1 / sqrt(s1^2 + sn^2), rho_v^2 = 2 r^2."""
    rng = np.random.default_rng(3)
    s1, sn = 0.2, 0.15
    u1, v1 = rng.normal(0, s1, N), rng.normal(0, s1, N)
    u2, v2 = u1 + rng.normal(0, sn, N), v1 + rng.normal(0, sn, N)
    r2 = s1**2 / (s1**2 + sn**2)
    assert fe.vector_correlation(u1, v1, u2, v2) == pytest.approx(2 * r2, abs=0.01)
    assert fe.rmse(u1, v1, u2, v2) == pytest.approx(np.sqrt(2) * sn, rel=0.01)


def _field(u, v, t0="2022-01-05"):
    nt, ny, nx = u.shape
    time = np.datetime64(t0, "ns") + np.arange(nt) * np.timedelta64(1, "h")
    return currents_dataset(u, v, time, 20 + np.arange(ny) / 12, -130 + np.arange(nx) / 12)


def test_skill_by_lead_on_datasets_pooled_equals_brute_force():
    rng = np.random.default_rng(5)
    shape = (7, 6, 8)
    truth = [rng.normal(0, 0.2, shape).astype(np.float32) for _ in range(4)]
    lead = np.arange(7)[:, None, None]
    # Forecast = truth + a uniform offset growing with lead: RMSE(lead) = 0.01 * lead * |c|.
    c = np.array([0.6, 0.8])
    f1 = _field(truth[0] + 0.01 * lead * c[0], truth[1] + 0.01 * lead * c[1])
    t1 = _field(truth[0], truth[1])
    sk = fe.skill_by_lead(f1, t1)
    np.testing.assert_allclose(sk.rmse_mps.values, 0.01 * np.arange(7), atol=1e-6)
    np.testing.assert_allclose(sk.vector_correlation.values, 2.0, atol=1e-5)
    # Two forecasts pooled = one computation on the concatenated samples, per lead.
    f2 = _field(truth[2], truth[3], "2022-01-09")
    t2 = _field(rng.normal(0, 0.2, shape), rng.normal(0, 0.2, shape), "2022-01-09")
    pooled = fe.skill_by_lead([f1, f2], xr_concat(t1, t2))
    for k in (0, 3, 6):
        uf = np.concatenate([f1.u.values[k].ravel(), f2.u.values[k].ravel()])
        vf = np.concatenate([f1.v.values[k].ravel(), f2.v.values[k].ravel()])
        ut = np.concatenate([t1.u.values[k].ravel(), t2.u.values[k].ravel()])
        vt = np.concatenate([t1.v.values[k].ravel(), t2.v.values[k].ravel()])
        assert pooled.rmse_mps.values[k] == pytest.approx(fe.rmse(uf, vf, ut, vt), rel=1e-9)
        assert pooled.vector_correlation.values[k] == pytest.approx(
            fe.vector_correlation(uf, vf, ut, vt), rel=1e-9)


def xr_concat(a, b):
    import xarray as xr
    return xr.concat([a, b], dim="time", data_vars="minimal")


def test_truth_not_covering_forecast_raises():
    rng = np.random.default_rng(1)
    f = _field(rng.normal(size=(5, 3, 3)), rng.normal(size=(5, 3, 3)))
    t = _field(rng.normal(size=(5, 3, 3)), rng.normal(size=(5, 3, 3)), "2022-02-01")
    with pytest.raises(ValueError, match="truth does not cover"):
        fe.skill_by_lead(f, t)


def test_tidal_variance_share_closed_form():
    t = np.arange(24 * 15) * 3600.0
    rng = np.random.default_rng(2)
    m2 = 0.3 * np.cos(OMEGA_M2 * t - 0.4)  # variance 0.045
    k1 = 0.2 * np.sin(OMEGA_K1 * t)  # variance 0.02
    noise = rng.normal(0, 0.1, t.size)  # variance 0.01
    u = np.stack([m2 + k1, noise, m2 + noise], axis=1)[:, None, :]
    ds = _field(u, np.zeros_like(u))
    share = fe.tidal_variance_share(ds).values[0]
    assert share[0] == pytest.approx(1.0, abs=1e-6)
    assert share[1] < 0.03
    assert share[2] == pytest.approx(0.045 / 0.055, abs=0.03)


def test_separation_of_uniform_drift():
    """Forecast = truth + uniform c: drifters separate at |c| t (flat-Earth, 1 %)."""
    nt, ny, nx = 25, 30, 30
    u = np.full((nt, ny, nx), 0.1, np.float32)
    v = np.zeros_like(u)
    truth = _field(u, v)
    fc = _field(u, v + 0.05)
    lon0, lat0 = np.array([-128.5, -128.0]), np.array([21.0, 21.2])
    sep = fe.separation_by_lead(fc, truth, lon0, lat0, dt=np.timedelta64(1800, "s"),
                                save_every=2)
    same = fe.separation_by_lead(truth, truth, lon0, lat0, dt=np.timedelta64(1800, "s"),
                                 save_every=2)
    lead_s = sep.lead_h.values * 3600.0
    np.testing.assert_allclose(sep.values[:, 0], 0.05 * lead_s / 1e3, rtol=0.01, atol=1e-6)
    np.testing.assert_allclose(same.values, 0.0, atol=1e-9)


# --- the error's spatial structure (issue 12) -----------------------------------------
LAT = 20.0 + np.arange(240) / 12.0
LON = -150.0 + np.arange(360) / 12.0


def _gaussian_noise(rng, sigma_km):
    """White noise smoothed by a km-isotropic Gaussian of ``sigma_km``: covariance
    exp(-r^2 / (4 sigma^2)), which falls to 1/e at r = 2 sigma."""
    from scipy import ndimage

    dx, dy = fe._km_steps(LON, LAT)
    f = ndimage.gaussian_filter(rng.standard_normal((LAT.size, LON.size)),
                                (sigma_km / dy, sigma_km / dx), mode="wrap")
    return f / f.std()


@pytest.mark.parametrize("sigma_km", [30.0, 60.0])
def test_correlation_length_of_gaussian_field(sigma_km):
    rng = np.random.default_rng(5)
    fields = [_gaussian_noise(rng, sigma_km) for _ in range(4)]
    length = fe.correlation_length_km(fields, LON, LAT)
    assert length == pytest.approx(2 * sigma_km, rel=0.1)
    # Land cells are left out of the pairs, not counted as zeros.
    mask = np.ones(fields[0].shape, bool)
    mask[:, 200:] = False
    masked = [np.where(mask, f, 99.0) for f in fields]
    assert fe.correlation_length_km(masked, LON, LAT, mask=mask) == pytest.approx(
        2 * sigma_km, rel=0.12)


def test_variance_share_above_closed_forms():
    """A box filter of width W keeps sinc(k W / 2)^2 of a sinusoid of wavenumber k."""
    wide_lon = -170.0 + np.arange(1200) / 12.0  # 100 deg: the edges (W/2) matter little
    lon2 = np.broadcast_to(wide_lon, (LAT.size, wide_lon.size))
    for wavelength_deg, width_deg in [(10.0, 4.0), (3.0, 1.0), (20.0, 2.0)]:
        k = 2 * np.pi / wavelength_deg
        f = 0.3 + np.sin(k * lon2)  # the offset drops out (anomaly about the mean)
        expect = np.sinc(k * width_deg / 2 / np.pi) ** 2  # numpy's sinc is sin(pi x)/(pi x)
        got = fe.variance_share_above([f], wide_lon, LAT, width_deg)
        assert got == pytest.approx(expect, abs=0.03)
    lon2 = np.broadcast_to(LON, (LAT.size, LON.size))
    # Small-scale noise keeps little above 4 deg, a large-scale field nearly all.
    rng = np.random.default_rng(1)
    assert fe.variance_share_above(_gaussian_noise(rng, 20.0), LON, LAT, 4.0) < 0.05
    wide = np.sin(2 * np.pi * lon2 / 60.0)
    assert fe.variance_share_above(wide, LON, LAT, 4.0) > 0.9
    shares = fe.variance_share_above(_gaussian_noise(rng, 60.0), LON, LAT, [1.0, 2.0, 4.0])
    assert np.all(np.diff(shares) < 0)


def test_box_correlation_sees_through_box_wide_offsets():
    """Error = a different offset in each box: pooled correlation drops, boxed stays 2;
    error = independent noise of the truth's variance: both are 1 (closed form)."""
    rng = np.random.default_rng(2)
    ut, vt = (_gaussian_noise(rng, 30.0) for _ in range(2))
    boxes = [(x, x + 6.0, y, y + 6.0) for x in np.arange(-150.0, -121.0, 6.0)
             for y in np.arange(20.0, 39.0, 6.0)]
    off_u, off_v = np.zeros_like(ut), np.zeros_like(vt)
    for x0, x1, y0, y1 in boxes:
        cell = np.ix_((LAT >= y0) & (LAT <= y1), (LON >= x0) & (LON <= x1))
        off_u[cell], off_v[cell] = rng.normal(0, 1.0, 2)
    uf, vf = ut + off_u, vt + off_v
    inside = fe.box_vector_correlations(uf, vf, ut, vt, LON, LAT,
                                        [(x0 + 0.2, x1 - 0.2, y0 + 0.2, y1 - 0.2)
                                         for x0, x1, y0, y1 in boxes])
    np.testing.assert_allclose(inside, 2.0, atol=1e-9)
    assert fe.vector_correlation(uf, vf, ut, vt) < 1.4
    un, vn = ut + _gaussian_noise(rng, 30.0), vt + _gaussian_noise(rng, 30.0)
    both = fe.box_vector_correlations(un, vn, ut, vt, LON, LAT, boxes)
    assert float(np.mean(both)) == pytest.approx(1.0, abs=0.15)
    assert fe.vector_correlation(un, vn, ut, vt) == pytest.approx(1.0, abs=0.1)
    # Boxes mostly on land are skipped.
    land = np.ones_like(ut, bool)
    land[:, :30] = False
    skipped = fe.box_vector_correlations(un, vn, ut, vt, LON, LAT, boxes[-1:], mask=~land)
    assert np.isnan(skipped).all()


def test_random_boxes_inside_region():
    boxes = fe.random_boxes((-160.0, -105.0, 15.0, 40.0), 6.0, 200, np.random.default_rng(0))
    b = np.array(boxes)
    assert b.shape == (200, 4)
    assert np.all(b[:, 0] >= -160) and np.all(b[:, 1] <= -105)
    assert np.all(b[:, 2] >= 15) and np.all(b[:, 3] <= 40)
    np.testing.assert_allclose(b[:, 1] - b[:, 0], 6.0)
    with pytest.raises(ValueError, match="does not fit"):
        fe.random_boxes((-10.0, -6.0, 0.0, 10.0), 6.0, 3, np.random.default_rng(0))
