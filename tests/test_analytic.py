"""Analytic fields: the canonical contract, the formulas, and the closed-form paths.

The closed forms are checked against an independent fine integration on the sphere
(``dlon/dt = u / (M cos lat)``, ``dlat/dt = v / M``) of (a) the analytic velocity and
(b) the gridded Dataset, interpolated linearly in time and space.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import RegularGridInterpolator

from strandrisk.fields.grid import M_PER_DEG, haversine_km
from strandrisk.fields.schema import DIMS, check_currents, to_seconds
from strandrisk.ocean import analytic

DAY_S = 86400.0


def sphere_path(velocity, lon0, lat0, t0_s, t1_s, rtol=1e-10):
    """Integrate one particle on the sphere; ``velocity(lon, lat, t_s) -> (u, v)``."""

    def rhs(t, y):
        u, v = velocity(y[0], y[1], t)
        return [float(u) / (M_PER_DEG * np.cos(np.deg2rad(y[1]))), float(v) / M_PER_DEG]

    sol = solve_ivp(rhs, (t0_s, t1_s), [lon0, lat0], method="DOP853", rtol=rtol,
                    atol=1e-12, max_step=600.0)
    assert sol.success
    return sol.y[0, -1], sol.y[1, -1]


def formula_velocity(ds):
    return lambda lon, lat, t: analytic.analytic_velocity(ds, lon, lat, t)


def gridded_velocity(ds):
    t_s = to_seconds(ds.time.values, ds.time.values[0])
    axes = (t_s, ds.lat.values, ds.lon.values)
    iu = RegularGridInterpolator(axes, ds.u.values.astype(np.float64))
    iv = RegularGridInterpolator(axes, ds.v.values.astype(np.float64))
    return lambda lon, lat, t: (iu([t, lat, lon])[0], iv([t, lat, lon])[0])


def error_m(ds, lon0, lat0, t1_s, velocity, t0_s=0.0):
    lon_n, lat_n = sphere_path(velocity, lon0, lat0, t0_s, t1_s)
    lon_c, lat_c = analytic.closed_form_position(ds, lon0, lat0, t1_s, t0_s)
    return 1e3 * float(haversine_km(lon_n, lat_n, lon_c, lat_c))


CLOSED = ["uniform", "highway", "stationary_eddy", "moving_eddy", "decaying_eddy",
          "solid_body_rotation"]


@pytest.mark.parametrize("flow", sorted(analytic.FACTORIES))
def test_factory_meets_canonical_contract(flow):
    ds = analytic.FACTORIES[flow]()
    check_currents(ds, flow)
    assert ds.u.dims == DIMS and ds.u.dtype == np.float32 and ds.v.dtype == np.float32
    assert ds.attrs["flow"] == flow and "synthetic" in ds.attrs["title"]
    assert np.datetime64(ds.attrs["time_origin"], "ns") == ds.time.values[0]
    assert analytic.has_closed_form(ds) == (flow in CLOSED)
    assert float(np.hypot(ds.u, ds.v).max()) > 0.1  # not a silent zero field


def test_time_axis_tuple_and_array():
    t = analytic.time_axis((np.datetime64("2022-03-01"), np.datetime64("2022-03-02"),
                            np.timedelta64(6, "h")))
    assert t.size == 5 and t[-1] == np.datetime64("2022-03-02", "ns")
    ds = analytic.uniform_current(times=t)
    assert ds.sizes["time"] == 5
    with pytest.raises(ValueError, match="unsorted"):
        analytic.time_axis(t[::-1])


def test_grid_values_match_formulas_restated():
    """Each factory's grid equals its formula written out here from the attrs."""
    ds = analytic.uniform_current(0.3, -0.2)
    assert np.all(ds.u.values == np.float32(0.3)) and np.all(ds.v.values == np.float32(-0.2))

    for make in (analytic.stationary_eddy, analytic.moving_eddy, analytic.decaying_eddy):
        ds = make()
        a = ds.attrs
        t = to_seconds(ds.time.values, ds.time.values[0])
        du = a["u0_mps"] - a["ug_mps"]
        u = (a["ug_mps"] * np.exp(-a["gamma_g_s"] * t)
             + du * np.exp(-a["gamma_s"] * t) * np.cos(a["coriolis_f_s"] * t))
        v = -du * np.exp(-a["gamma_s"] * t) * np.sin(a["coriolis_f_s"] * t)
        np.testing.assert_allclose(ds.u.values, np.broadcast_to(u[:, None, None], ds.u.shape),
                                   atol=1e-7)
        np.testing.assert_allclose(ds.v.values, np.broadcast_to(v[:, None, None], ds.v.shape),
                                   atol=1e-7)
    # OceanParcels parameters.
    assert a["coriolis_f_s"] == 1e-4 and a["u0_mps"] == 0.3 and a["ug_mps"] == 0.04
    assert np.isclose(1.0 / a["gamma_s"], 2.89 * DAY_S)
    assert np.isclose(1.0 / a["gamma_g_s"], 28.9 * DAY_S)

    ds = analytic.solid_body_rotation(1e-5, region=(-0.5, 0.5, -0.5, 0.5))
    lon, lat = np.meshgrid(ds.lon.values, ds.lat.values)
    x = np.deg2rad(lon) * 6371008.8  # cos(0) = 1 at the reference latitude 0
    y = np.deg2rad(lat) * 6371008.8
    np.testing.assert_allclose(ds.u.values[0], -1e-5 * y, atol=1e-6)
    np.testing.assert_allclose(ds.v.values[0], 1e-5 * x, atol=1e-6)


def test_highway_band_sharp_and_smooth():
    sharp = analytic.highway(0.8, centre_lat=0.2, half_width_km=15.0,
                             region=(-1, 1, -1, 1), resolution_deg=0.02)
    dist_km = np.abs(sharp.lat.values - 0.2) * M_PER_DEG / 1e3
    u = sharp.u.values[0, :, 0]
    np.testing.assert_array_equal(u, np.where(dist_km <= 15.0, np.float32(0.8), 0.0))
    assert np.all(sharp.v.values == 0)
    assert np.all(sharp.u.values == sharp.u.values[:, :, :1])  # zonally uniform

    smooth = analytic.highway(0.8, centre_lat=0.0, half_width_km=30.0, edge_km=5.0)
    p = smooth.attrs
    # The tanh profile is half speed exactly at the band edge, ~full in the middle.
    edge_lat = 30e3 / M_PER_DEG
    u_edge, _ = analytic.analytic_velocity(p, 0.0, edge_lat, 0.0)
    u_mid, _ = analytic.analytic_velocity(p, 0.0, 0.0, 0.0)
    u_out, _ = analytic.analytic_velocity(p, 0.0, edge_lat + 0.5, 0.0)
    assert abs(u_edge - 0.4) < 1e-3 and abs(u_mid - 0.8) < 1e-4 and abs(u_out) < 1e-6


def test_double_gyre_divergence_free_periodic_and_no_normal_flow():
    ds = analytic.double_gyre(times=(np.datetime64("2022-01-01"), np.datetime64("2022-01-11"),
                                     np.timedelta64(12, "h")), resolution_deg=0.02)
    a = ds.attrs
    r = a["region"]
    # Divergence in the tangent plane by centred differences (2nd order): compare with
    # the size of either term, on interior cells at every time.
    dx = 0.02 * M_PER_DEG * np.cos(np.deg2rad(a["ref_lat"]))
    dy = 0.02 * M_PER_DEG
    u = ds.u.values.astype(np.float64)
    v = ds.v.values.astype(np.float64)
    dudx = (u[:, 1:-1, 2:] - u[:, 1:-1, :-2]) / (2 * dx)
    dvdy = (v[:, 2:, 1:-1] - v[:, :-2, 1:-1]) / (2 * dy)
    assert np.max(np.abs(dudx + dvdy)) < 2e-3 * np.max(np.abs(dudx))
    # Periodic in time with period 2 pi / omega (10 days by default).
    period = 2 * np.pi / a["omega_rad_s"]
    lon = np.linspace(r[0], r[1], 7)[:, None]
    lat = np.linspace(r[2], r[3], 5)[None, :]
    u0, v0 = analytic.analytic_velocity(ds, lon, lat, 3600.0)
    u1, v1 = analytic.analytic_velocity(ds, lon, lat, 3600.0 + period)
    np.testing.assert_allclose(u1, u0, atol=1e-12)
    np.testing.assert_allclose(v1, v0, atol=1e-12)
    # Closed basin: no normal flow through the box's walls at any phase.
    for t in (0.0, 0.25 * period, 0.6 * period):
        lat_w = np.linspace(r[2], r[3], 11)
        u_w, _ = analytic.analytic_velocity(ds, np.array([r[0], r[1]])[:, None], lat_w, t)
        lon_w = np.linspace(r[0], r[1], 11)
        _, v_w = analytic.analytic_velocity(ds, lon_w, np.array([r[2], r[3]])[:, None], t)
        assert np.max(np.abs(u_w)) < 1e-12 and np.max(np.abs(v_w)) < 1e-12
    assert has_no_closed_form(ds)


def has_no_closed_form(ds):
    with pytest.raises(ValueError, match="no closed-form"):
        analytic.closed_form_position(ds, 0.0, 0.0, 1.0)
    return True


def test_steady_double_gyre_conserves_streamfunction():
    ds = analytic.double_gyre(epsilon=0.0, region=(-2, 2, -1, 1), times=(
        np.datetime64("2022-01-01"), np.datetime64("2022-01-02"), np.timedelta64(1, "D")))
    for lon0, lat0 in [(-1.3, 0.2), (0.7, -0.5)]:
        lon1, lat1 = sphere_path(formula_velocity(ds), lon0, lat0, 0.0, 2 * DAY_S)
        psi0 = analytic.double_gyre_streamfunction(ds, lon0, lat0, 0.0)
        psi1 = analytic.double_gyre_streamfunction(ds, lon1, lat1, 2 * DAY_S)
        moved_km = haversine_km(lon0, lat0, lon1, lat1)
        assert moved_km > 50.0
        # The sphere's metric differs from the plane's by cos(lat)/cos(0) >= 0.99985
        # within 1 degree of the equator, hence a small, not rounding-level, drift.
        assert abs(psi1 - psi0) < 1e-3 * abs(psi0)


@pytest.mark.parametrize("flow, lat0, days, tol_m", [
    ("stationary_eddy", 0.0, 2.0, 0.05),
    ("moving_eddy", 0.0, 2.0, 0.05),
    ("decaying_eddy", 0.0, 3.0, 0.05),
    # Away from the equator the start-latitude metric errs by ~ tan(lat) dlat times
    # the zonal path: 3 km circles at 30 N give a few metres over days.
    ("moving_eddy", 30.0, 2.0, 10.0),
    ("solid_body_rotation", 0.0, 10.0, 15.0),  # a 0.5 deg circle, full period
    ("highway", 0.1, 1.0, 1e-3),
    ("uniform", 0.0, 3.0, 1e-3),
])
def test_closed_form_matches_fine_integration_of_formula(flow, lat0, days, tol_m):
    region = (-2.0, 2.0, lat0 - 1.0, lat0 + 1.0)
    ds = analytic.FACTORIES[flow](region=region, resolution_deg=0.5, times=(
        np.datetime64("2022-01-01"), np.datetime64("2022-01-01T01"), np.timedelta64(1, "h")))
    lon0, lat0p = -0.2, lat0 + 0.5 if flow == "solid_body_rotation" else lat0 + 0.05
    err = error_m(ds, lon0, lat0p, days * DAY_S, formula_velocity(ds))
    assert err < tol_m, f"{flow}: closed form off by {err:.3g} m"


def test_uniform_rhumb_line_exact_at_high_latitude():
    ds = analytic.uniform_current(0.7, 0.4, region=(-10, 10, 50, 70), resolution_deg=1.0)
    err = error_m(ds, 3.0, 55.0, 10 * DAY_S, formula_velocity(ds), t0_s=DAY_S)
    assert err < 0.01  # metres, after ~600 km of travel


@pytest.mark.parametrize("flow, tol_m", [
    # Linear interpolation in time (5 min steps) shrinks the 3 km circles by
    # (f dt)^2 / 8 ~ 1e-4, i.e. ~0.3 m; the rotation's bilinear grid error is similar.
    ("stationary_eddy", 1.0), ("moving_eddy", 1.0), ("decaying_eddy", 1.0),
    ("solid_body_rotation", 2.0),
])
def test_closed_form_matches_integration_of_gridded_dataset(flow, tol_m):
    """The Dataset itself (not only the formula) carries the flow."""
    ds = analytic.FACTORIES[flow]()
    t1 = to_seconds(ds.time.values[-1], ds.time.values[0])
    lat0 = 0.4 if flow == "solid_body_rotation" else 0.05
    err = error_m(ds, 0.1, lat0, t1, gridded_velocity(ds), t0_s=1800.0)
    assert err < tol_m, f"{flow}: gridded path off by {err:.3g} m"


def test_eddy_geometry_known_values():
    ds = analytic.stationary_eddy()
    period = 2 * np.pi / 1e-4
    lon, lat = analytic.closed_form_position(ds, 0.0, 0.0, np.array([period, 0.5 * period]))
    # Back to the start after one inertial period; 2 u0 / f = 6 km south at half of it.
    assert haversine_km(0.0, 0.0, lon[0], lat[0]) < 1e-9
    np.testing.assert_allclose(lat[1] * M_PER_DEG, -2 * 0.3 / 1e-4, rtol=1e-12)
    # Moving eddy: after n periods the particle has drifted ug * t east.
    ds = analytic.moving_eddy()
    lon, lat = analytic.closed_form_position(ds, 0.0, 0.0, 3 * period)
    np.testing.assert_allclose(lon * M_PER_DEG, 0.04 * 3 * period, rtol=1e-12)
    # Decaying eddy: the total zonal drift tends to ug / gamma_g + (u0-ug) gamma/(f^2+gamma^2).
    ds = analytic.decaying_eddy()
    a = ds.attrs
    lon, _ = analytic.closed_form_position(ds, 0.0, 0.0, 3000 * DAY_S)
    g = a["gamma_s"]
    limit_m = a["ug_mps"] / a["gamma_g_s"] + (a["u0_mps"] - a["ug_mps"]) * g / (1e-8 + g * g)
    np.testing.assert_allclose(lon * M_PER_DEG, limit_m, rtol=1e-9)


@pytest.mark.parametrize("flow", CLOSED)
def test_closed_form_composes_as_a_flow_map(flow):
    """Phi(t2, t0) = Phi(t2, t1) o Phi(t1, t0): the closed form is a flow, not a fit."""
    region = (-1.0, 1.0, -0.5, 1.5)
    ds = analytic.FACTORIES[flow](region=region, resolution_deg=0.5, times=(
        np.datetime64("2022-01-01"), np.datetime64("2022-01-01T01"), np.timedelta64(1, "h")))
    lon0 = np.array([-0.3, 0.0, 0.4])
    lat0 = np.array([0.1, 0.6, 0.2])
    lon1, lat1 = analytic.closed_form_position(ds, lon0, lat0, 0.7 * DAY_S, 0.2 * DAY_S)
    lon2, lat2 = analytic.closed_form_position(ds, lon1, lat1, 1.9 * DAY_S, 0.7 * DAY_S)
    lon3, lat3 = analytic.closed_form_position(ds, lon0, lat0, 1.9 * DAY_S, 0.2 * DAY_S)
    lon_same, lat_same = analytic.closed_form_position(ds, lon0, lat0, 0.2 * DAY_S, 0.2 * DAY_S)
    np.testing.assert_allclose(lon_same, lon0, atol=1e-12)
    np.testing.assert_allclose(lat_same, lat0, atol=1e-12)
    # Eddy closed forms use the start-latitude metric, so composition holds to the
    # metric's change over the first leg (sub-metre), the others to rounding.
    tol_km = 1e-3 if "eddy" in flow else 1e-9
    assert np.max(haversine_km(lon2, lat2, lon3, lat3)) < tol_km


def test_lon_wraps_across_the_date_line():
    ds = analytic.uniform_current(1.0, 0.0, region=(-179.5, 179.0, -1, 1), resolution_deg=0.5)
    check_currents(ds)
    lon, lat = analytic.closed_form_position(ds, 179.9, 0.0, DAY_S)
    assert -180.0 <= lon < -179.0 and lat == 0.0
