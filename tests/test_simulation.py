import re

import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr

from strandrisk.fields import grid
from strandrisk.fields.schema import OUTCOME_FLAGS, currents_dataset
from strandrisk.ocean import analytic as an
from strandrisk.sim.simulation import Floating, simulate

DAY = np.timedelta64(1, "D")
T0 = an.DEFAULT_START
LON0 = np.array([-0.3, 0.0, 0.2, 0.35])
LAT0 = np.array([-0.2, 0.0, 0.1, 0.3])


def daily(days):
    return (T0, T0 + days * DAY, DAY)


def err_m(ds, r, t_s):
    lon, lat = an.closed_form_position(ds, r.start_lon.values, r.start_lat.values, t_s)
    return grid.haversine_km(lon, lat, r.end_lon.values, r.end_lat.values) * 1e3


def obstacles_ds(mask, lon, lat, distance_km=None):
    ds = xr.Dataset({"obstacle": (("lat", "lon"), np.asarray(mask, bool))},
                    coords={"lat": lat, "lon": lon})
    if distance_km is not None:
        ds["distance_km"] = (("lat", "lon"), np.asarray(distance_km, np.float32))
    return ds


# Closed forms near the equator, 1 day (eddies) or 2 days, dt = 600 s: max position error
# in metres per integrator. Displacements are 5.5-7 km (eddies) and up to 60 km (solid
# body), so RK4 is within 2e-5 of the displacement (the solid body's 1.5 m is the
# closed form's tangent-plane metric, not the integrator). Measured: Euler 124-166 m,
# RK4 0.006-0.02 m (eddies), 1.54 m (solid body), 3e-4 m (uniform).
TOLERANCE_M = {
    "stationary_eddy": {"euler": 250.0, "rk4": 0.1},
    "moving_eddy": {"euler": 250.0, "rk4": 0.1},
    "decaying_eddy": {"euler": 250.0, "rk4": 0.1},
    "solid_body_rotation": {"euler": 250.0, "rk4": 3.0},
    "uniform": {"euler": 0.01, "rk4": 0.01},
}
FLOWS = {
    "stationary_eddy": (lambda: an.stationary_eddy(), 1),
    "moving_eddy": (lambda: an.moving_eddy(), 1),
    "decaying_eddy": (lambda: an.decaying_eddy(), 1),
    "solid_body_rotation": (lambda: an.solid_body_rotation(times=daily(2)), 2),
    "uniform": (lambda: an.uniform_current(0.5, 0.2, times=daily(2)), 1),
}


@pytest.mark.parametrize("engine", ["numba", "jax"])
@pytest.mark.parametrize("method", ["euler", "rk4"])
@pytest.mark.parametrize("flow", list(FLOWS))
def test_closed_forms(flow, method, engine):
    make, days = FLOWS[flow]
    ds = make()
    r = simulate(ds, LON0, LAT0, T0, duration=days * DAY, method=method, engine=engine,
                 progress=False)
    assert (r.outcome.values == OUTCOME_FLAGS["timeout"]).all()
    e = err_m(ds, r, days * 86400.0)
    assert e.max() < TOLERANCE_M[flow][method]
    if method == "euler" and flow != "uniform":  # Euler is really worse: the table is tight
        assert e.max() > 20 * TOLERANCE_M[flow]["rk4"]


@pytest.mark.parametrize("method, order", [("rk4", 4.0), ("euler", 1.0)])
def test_convergence_order(method, order):
    # Solid-body rotation is linear in space and steady, so bilinear interpolation is
    # exact and the only error is the integrator's; the reference is the same gridded
    # field at a 16x smaller step.
    ds = an.solid_body_rotation(omega_rad_s=2 * np.pi / 86400.0, times=daily(1))
    dur = np.timedelta64(12, "h")

    def end(dt_s):
        r = simulate(ds, LON0, LAT0, T0, duration=dur, dt=np.timedelta64(dt_s, "s"),
                     method=method, progress=False)
        return r.end_lon.values, r.end_lat.values

    ref = end(225)
    errs = [grid.haversine_km(*end(dt), *ref).max() for dt in (3600, 1800)]
    measured = np.log2(errs[0] / errs[1])
    assert abs(measured - order) < 0.35, measured


def brute_force_rk4(ds, lon0, lat0, t0_s, dur_s, dt_s):
    """Reference RK4 written out particle by particle in NumPy (float64 field)."""
    u, v = ds["u"].values.astype(np.float64), ds["v"].values.astype(np.float64)
    lon, lat = ds.lon.values, ds.lat.values
    ts = (ds.time.values - ds.time.values[0]) / np.timedelta64(1, "s")

    def vel(x, y, t):
        k = min(max(np.searchsorted(ts, t, side="right") - 1, 0), ts.size - 2)
        w = (t - ts[k]) / (ts[k + 1] - ts[k])
        i = int(np.floor((x - lon[0]) / (lon[1] - lon[0])))
        j = int(np.floor((y - lat[0]) / (lat[1] - lat[0])))
        a = (x - lon[i]) / (lon[1] - lon[0])
        b = (y - lat[j]) / (lat[1] - lat[0])
        out = []
        for f in (u, v):
            fk = (1 - w) * f[k] + w * f[k + 1]
            out.append((1 - a) * (1 - b) * fk[j, i] + a * (1 - b) * fk[j, i + 1]
                       + (1 - a) * b * fk[j + 1, i] + a * b * fk[j + 1, i + 1])
        c = grid.M_PER_DEG * np.cos(np.deg2rad(y))
        return np.array([out[0] / c, out[1] / grid.M_PER_DEG])

    res = []
    for x0, y0, s0 in zip(lon0, lat0, t0_s, strict=True):
        p = np.array([x0, y0])
        for n in range(int(dur_s // dt_s)):
            t = s0 + n * dt_s
            k1 = vel(*p, t)
            k2 = vel(*(p + 0.5 * dt_s * k1), t + 0.5 * dt_s)
            k3 = vel(*(p + 0.5 * dt_s * k2), t + 0.5 * dt_s)
            k4 = vel(*(p + dt_s * k3), t + dt_s)
            p = p + dt_s / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        res.append(p)
    return np.array(res)


def test_vectorised_equals_brute_force_with_start_times():
    # A time-dependent double gyre on a coarse grid: space and time interpolation both
    # matter; particles start at different times (per-particle t0).
    ds = an.double_gyre(epsilon=0.25, resolution_deg=0.1, times=(T0, T0 + 2 * DAY,
                                                                 np.timedelta64(3, "h")))
    lon0 = np.array([-1.5, -0.7, 0.3, 1.2, 0.05])
    lat0 = np.array([-0.4, 0.5, -0.6, 0.2, 0.05])
    offs = np.array([0, 1, 5, 12, 30]) * np.timedelta64(600, "s")
    dur = np.timedelta64(18, "h")
    r = simulate(ds, lon0, lat0, T0 + offs, duration=dur, progress=False)
    ref = brute_force_rk4(ds, lon0, lat0, offs / np.timedelta64(1, "s"), 18 * 3600.0, 600.0)
    assert (r.outcome.values == 0).all()
    np.testing.assert_allclose(r.end_lon.values, ref[:, 0], atol=1e-9)
    np.testing.assert_allclose(r.end_lat.values, ref[:, 1], atol=1e-9)
    assert (r.end_time.values == T0 + offs + dur).all()
    assert (np.abs(r.end_lon.values - lon0) > 0.01).all()  # they did move


def ring_world():
    """Solid-body rotation (period 2 days) around the box centre, 0.02 degree cells."""
    ds = an.solid_body_rotation(omega_rad_s=2 * np.pi / (2 * 86400.0), resolution_deg=0.02,
                                times=daily(3))
    lon, lat = ds.lon.values, ds.lat.values
    lo, la = np.meshgrid(lon, lat)
    return ds, lon, lat, np.hypot(lo, la)


def test_island_in_circular_flow_strands_nobody_and_peninsula_strands_the_outer_ring():
    ds, lon, lat, rad = ring_world()
    island = rad < 0.2  # the exact streamlines are circles: radius 0.3-0.8 never touch it
    ang = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    radii = np.repeat([0.3, 0.45, 0.6, 0.8], 3)
    lon0, lat0 = radii * np.cos(ang), radii * np.sin(ang)
    r = simulate(ds, lon0, lat0, T0, duration=2 * DAY, obstacles=obstacles_ds(island, lon, lat),
                 progress=False)
    assert (r.outcome.values == OUTCOME_FLAGS["timeout"]).all()
    # The same flow with a peninsula from the east edge to radius 0.5 along the equator:
    # every circle of radius > 0.5 crosses it within one period, none inside does.
    lo, la = np.meshgrid(lon, lat)
    peninsula = island | ((lo > 0.52) & (np.abs(la) < 0.05))
    r = simulate(ds, lon0, lat0, T0, duration=2 * DAY,
                 obstacles=obstacles_ds(peninsula, lon, lat), progress=False)
    stranded = r.outcome.values == OUTCOME_FLAGS["stranded"]
    np.testing.assert_array_equal(stranded, radii > 0.5)
    end = r.end_time.values[stranded] - T0
    assert (end > np.timedelta64(0, "s")).all() and (end <= 2 * DAY).all()


def test_counts_conserved_and_each_outcome_true_at_its_end_point():
    ds = an.double_gyre(epsilon=0.25, resolution_deg=0.05, times=(T0, T0 + 6 * DAY,
                                                                  np.timedelta64(6, "h")))
    lon, lat = ds.lon.values, ds.lat.values
    lo, la = np.meshgrid(lon, lat)
    mask = np.hypot(lo - 0.9, la + 0.3) < 0.15
    obst = obstacles_ds(mask, lon, lat)
    rng = np.random.default_rng(1)
    n = 400
    lon0, lat0 = rng.uniform(-1.9, 1.9, n), rng.uniform(-0.9, 0.9, n)
    free = ~mask[np.round((lat0 - lat[0]) / 0.05).astype(int),
                 np.round((lon0 - lon[0]) / 0.05).astype(int)]
    lon0, lat0 = lon0[free], lat0[free]
    region = (-1.8, 1.8, -0.8, 0.8)
    keep = grid.Region(*region).contains(lon0, lat0)
    lon0, lat0 = lon0[keep], lat0[keep]
    t0 = T0 + rng.integers(0, 100, lon0.size) * np.timedelta64(600, "s")
    target = (-0.9, 0.3, 0.12)
    dur = 4 * DAY
    r = simulate(ds, lon0, lat0, t0, duration=dur, obstacles=obst, region=region,
                 target=target, progress=False)
    out = r.outcome.values
    counts = {k: int((out == v).sum()) for k, v in OUTCOME_FLAGS.items()}
    assert sum(counts.values()) == lon0.size  # every particle exactly one outcome
    assert all(c > 0 for c in counts.values()), counts  # the test exercises all four
    assert r.outcome.attrs["flag_meanings"] == "timeout success stranded left_region"
    assert (r.end_time.values >= t0).all() and (r.end_time.values <= t0 + dur).all()
    tmo = out == OUTCOME_FLAGS["timeout"]
    assert (r.end_time.values[tmo] == t0[tmo] + dur).all()
    el, ea = r.end_lon.values, r.end_lat.values
    i = np.round((el - lon[0]) / 0.05).astype(int).clip(0, lon.size - 1)
    j = np.round((ea - lat[0]) / 0.05).astype(int).clip(0, lat.size - 1)
    on_obs = mask[j, i]
    in_tgt = np.hypot(el - target[0], ea - target[1]) <= target[2]
    outside = ~grid.Region(*region).contains(el, ea)
    np.testing.assert_array_equal(on_obs, out == OUTCOME_FLAGS["stranded"])
    np.testing.assert_array_equal(in_tgt & ~on_obs, out == OUTCOME_FLAGS["success"])
    np.testing.assert_array_equal(outside & ~in_tgt & ~on_obs,
                                  out == OUTCOME_FLAGS["left_region"])


def test_start_on_obstacle_raises_or_is_reported_at_t0():
    ds, lon, lat, rad = ring_world()
    obst = obstacles_ds(rad < 0.2, lon, lat)
    lon0, lat0 = np.array([0.5, 0.0, 0.1]), np.array([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"on an obstacle cell for 2 particle\(s\) \(index 1, 2\)"):
        simulate(ds, lon0, lat0, T0, duration=DAY, obstacles=obst, progress=False)
    r = simulate(ds, lon0, lat0, T0, duration=DAY, obstacles=obst, on_obstacle="report",
                 progress=False)
    np.testing.assert_array_equal(r.outcome.values, [0, 2, 2])
    assert (r.end_time.values[1:] == T0).all()
    np.testing.assert_array_equal(r.end_lon.values[1:], lon0[1:])


class WindowedSource:
    """A current source over a Dataset that records what it was asked for."""

    def __init__(self, ds):
        self.ds = ds
        self.asked = []
        self.region = (float(ds.lon[0]), float(ds.lon[-1]), float(ds.lat[0]), float(ds.lat[-1]))

    def hindcast(self, start, end, region):
        self.asked.append((start, end))
        return self.ds.sel(time=slice(start, end))


def test_streaming_from_a_source_equals_the_one_dataset_run():
    ds = an.double_gyre(epsilon=0.25, resolution_deg=0.05,
                        times=(T0, T0 + 6 * DAY, np.timedelta64(1, "h")))
    rng = np.random.default_rng(3)
    lon0, lat0 = rng.uniform(-1.5, 1.5, 50), rng.uniform(-0.7, 0.7, 50)
    t0 = T0 + rng.integers(0, 200, 50) * np.timedelta64(600, "s")
    kw = dict(duration=4 * DAY, progress=False, save_every=6)
    whole = simulate(ds, lon0, lat0, t0, window=10 * DAY, **kw)
    src = WindowedSource(ds)
    streamed = simulate(src, lon0, lat0, t0, window=np.timedelta64(12, "h"), **kw)
    for name in ("end_lon", "end_lat", "traj_lon", "traj_lat"):
        np.testing.assert_allclose(streamed[name].values, whole[name].values, atol=1e-12,
                                   equal_nan=True)
    np.testing.assert_array_equal(streamed.outcome.values, whole.outcome.values)
    np.testing.assert_array_equal(streamed.end_time.values, whole.end_time.values)
    # Never more than a window (plus one field step either side, asked for when the
    # window's ends are not field times) was asked for at once.
    assert len(src.asked) >= 9
    assert max(e - s for s, e in src.asked) <= np.timedelta64(14, "h")


def test_saved_trajectories_match_shorter_runs_and_are_nan_before_start():
    ds = an.double_gyre(epsilon=0.25, times=(T0, T0 + 2 * DAY, np.timedelta64(3, "h")))
    lon0, lat0 = np.array([-1.0, 0.5]), np.array([0.2, -0.3])
    t0 = np.array([T0, T0 + np.timedelta64(3, "h")])
    r = simulate(ds, lon0, lat0, t0, duration=DAY, save_every=9, progress=False)
    assert r.traj_time.values[1] - r.traj_time.values[0] == np.timedelta64(90, "m")
    assert np.isnan(r.traj_lon.values[1, :2]).all() and np.isfinite(r.traj_lon.values[1, 2])
    short = simulate(ds, lon0, lat0, t0, duration=np.timedelta64(15, "h"), progress=False)
    row = {0: 10, 1: 12}  # 15 h after each start: steps 90 and 108, rows 10 and 12
    for p, m in row.items():
        assert r.traj_lon.values[p, m] == pytest.approx(short.end_lon.values[p], abs=1e-12)
        assert r.traj_lat.values[p, m] == pytest.approx(short.end_lat.values[p], abs=1e-12)


def test_floating_is_the_zero_controller():
    ds = an.double_gyre(epsilon=0.25, times=(T0, T0 + 2 * DAY, np.timedelta64(3, "h")))
    a = simulate(ds, LON0, LAT0, T0, duration=DAY, progress=False)
    b = simulate(ds, LON0, LAT0, T0, duration=DAY, controller=Floating(), progress=False)
    np.testing.assert_array_equal(a.end_lon.values, b.end_lon.values)
    assert (b.thrust_integral_m.values == 0).all()


class ConstantHeading:
    """Thrust ``speed`` toward ``heading_deg`` (0 = east, 90 = north), capped by simulate."""

    replan_interval = None

    def __init__(self, u_max_mps, speed_mps, heading_deg):
        self.u_max_mps = u_max_mps
        self.speed, self.heading = speed_mps, heading_deg

    def plan(self, t, t_ref):
        h = np.deg2rad(self.heading)
        return jnp.array([self.speed * np.cos(h), self.speed * np.sin(h)])

    @staticmethod
    def thrust(params, lon, lat, t_s):
        return jnp.full_like(lon, params[0]), jnp.full_like(lon, params[1])


def zero_current(days):
    lon = np.arange(-2, 2.001, 0.1)
    t = T0 + np.arange(days + 1) * DAY
    z = np.zeros((t.size, lon.size, lon.size))
    return currents_dataset(z, z, t, lon, lon)


def test_constant_heading_in_zero_current_moves_at_u_max_and_is_capped():
    ds = zero_current(2)
    lat0 = np.array([0.0, 1.0])
    # Asks for 0.5 m/s, gets u_max = 0.1 m/s: due east along a parallel, exactly.
    r = simulate(ds, np.zeros(2), lat0, T0, duration=DAY,
                 controller=ConstantHeading(0.1, 0.5, 0.0), progress=False)
    expect = 0.1 * 86400 / (grid.M_PER_DEG * np.cos(np.deg2rad(lat0)))
    np.testing.assert_allclose(r.end_lon.values, expect, rtol=1e-12)
    np.testing.assert_allclose(r.end_lat.values, lat0, atol=1e-12)
    np.testing.assert_allclose(r.thrust_integral_m.values, 0.1 * 86400, rtol=1e-9)
    np.testing.assert_allclose(r.path_length_km.values, 8.64, rtol=1e-6)


class SharedHeading(ConstantHeading):
    """`ConstantHeading` that lets `simulate` pad its vessels (no per-vessel params)."""

    params_shared_by_vessels = True


class PerVesselHeading:
    """One heading per vessel: ``params`` with a leading particle axis (not padded)."""

    replan_interval = None
    u_max_mps = 0.1

    def __init__(self, headings_deg):
        self.h = np.deg2rad(np.asarray(headings_deg, float))

    def plan(self, t, t_ref):
        return jnp.stack([0.1 * np.cos(self.h), 0.1 * np.sin(self.h)])

    @staticmethod
    def thrust(params, lon, lat, t_s):
        return params[0], params[1]


def test_vessel_counts_share_a_compiled_window_and_the_padding_changes_nothing():
    # Vessels of a controller without per-vessel params are padded to a power of two
    # (inactive copies), so 5 and 7 vessels run one compiled window (1.7 s of XLA
    # each before); the first five of seven end bit for bit where the five alone end
    # (a double gyre, thrust at 30 deg).
    from strandrisk.sim.simulation import _run_window

    ds = an.double_gyre(epsilon=0.25, resolution_deg=0.1, times=daily(2))
    rng = np.random.default_rng(3)
    lon0, lat0 = rng.uniform(-1.5, 1.5, 7), rng.uniform(-0.8, 0.8, 7)
    runs = {}
    for n in (5, 7):
        before = _run_window._cache_size()
        runs[n] = simulate(ds, lon0[:n], lat0[:n], T0, duration=DAY,
                           controller=SharedHeading(0.1, 0.08, 30.0), progress=False)
        compiled = _run_window._cache_size() - before
        assert compiled <= (1 if n == 5 else 0), (n, compiled)
    for var in runs[5].data_vars:
        np.testing.assert_array_equal(runs[7][var].values[:5], runs[5][var].values, var)


def test_params_with_one_entry_per_vessel_line_up_with_the_vessels():
    # A plan with a leading particle axis (the module's contract): 5 vessels, 5
    # headings, in zero current each moves 8.64 km a day along its own heading (to
    # 1e-6 deg: the 45-degree one sees cos(lat) change on the way).
    ds = zero_current(2)
    heads = np.array([0.0, 90.0, 180.0, 270.0, 45.0])
    r = simulate(ds, np.zeros(5), np.zeros(5), T0, duration=DAY,
                 controller=PerVesselHeading(heads), progress=False)
    d = 0.1 * 86400 / grid.M_PER_DEG
    np.testing.assert_allclose(r.end_lon.values, d * np.cos(np.deg2rad(heads)), atol=1e-6)
    np.testing.assert_allclose(r.end_lat.values, d * np.sin(np.deg2rad(heads)), atol=1e-6)


class DailyTurn:
    """Heads east, then north, then west...: a quarter turn at every daily replan."""

    u_max_mps = 0.1
    replan_interval = np.timedelta64(1, "D")

    def __init__(self):
        self.calls = []

    def plan(self, t, t_ref):
        self.calls.append((t, t_ref))
        a = np.pi / 2 * (len(self.calls) - 1)
        return {"u": jnp.asarray(0.1 * np.cos(a)), "v": jnp.asarray(0.1 * np.sin(a))}

    @staticmethod
    def thrust(params, lon, lat, t_s):
        return jnp.full_like(lon, params["u"]), jnp.full_like(lon, params["v"])


def test_replanning_controller_is_replanned_daily():
    ds = zero_current(3)
    ctrl = DailyTurn()
    r = simulate(ds, [0.0], [0.0], T0, duration=3 * DAY, controller=ctrl, save_every=144,
                 progress=False)
    assert [c[0] for c in ctrl.calls] == [T0, T0 + DAY, T0 + 2 * DAY]
    assert all(c[1] == T0 for c in ctrl.calls)
    leg = 0.1 * 86400 / grid.M_PER_DEG  # degrees per day at the equator
    # east, north, west: back over the start longitude, one leg north
    np.testing.assert_allclose(r.traj_lon.values[0], [0, leg, leg, 0], atol=1e-7)
    np.testing.assert_allclose(r.traj_lat.values[0], [0, 0, leg, leg], atol=1e-12)


def test_distance_metrics_in_a_jet_toward_a_wall():
    # 1 m/s eastward, a wall of obstacle cells from lon 0.5; distance_km = distance to it.
    lon = np.arange(-1, 1.0001, 0.01)
    lat = np.arange(-0.2, 0.2001, 0.01)
    t = T0 + np.arange(2) * DAY
    u = np.ones((2, lat.size, lon.size))
    ds = currents_dataset(u, 0 * u, t, lat, lon)
    lo = np.broadcast_to(lon, (lat.size, lon.size))
    wall = lo >= 0.5 - 1e-9
    dist = np.clip(0.5 - lo, 0, None) * grid.M_PER_DEG / 1e3
    r = simulate(ds, [-0.5, -0.9], [0.0, 0.1], T0, duration=np.timedelta64(12, "h"),
                 obstacles=obstacles_ds(wall, lon, lat, dist), progress=False)
    # 12 h at 1 m/s is 43.2 km: neither reaches the wall, nor comes within 20 km.
    assert (r.outcome.values == 0).all()
    x_end = -0.5 + 43.2e3 / grid.M_PER_DEG
    assert r.min_distance_km.values[0] == pytest.approx((0.5 - x_end) * grid.M_PER_DEG / 1e3,
                                                        abs=1.2)
    assert (r.time_near_obstacle_h.values == 0).all()
    r = simulate(ds, [0.0], [0.0], T0, duration=np.timedelta64(24, "h"),
                 obstacles=obstacles_ds(wall, lon, lat, dist), progress=False)
    assert r.outcome.values[0] == OUTCOME_FLAGS["stranded"]
    assert r.min_distance_km.values[0] == 0.0
    # The nearest cell is a wall cell from lon 0.495 (55.0 km at 1 m/s: 15.3 h); the
    # last 20 km before it (5.6 h) are within 20 km of the wall.
    end_h = (r.end_time.values[0] - T0) / np.timedelta64(1, "h")
    assert end_h == pytest.approx(0.495 * grid.M_PER_DEG / 3600.0, abs=0.2)
    assert r.time_near_obstacle_h.values[0] == pytest.approx(20.0 / 3.6, abs=0.4)


def bad(match, *args, **kw):
    with pytest.raises(ValueError, match=match):
        simulate(*args, progress=False, **kw)


def test_bad_input_names_how_many_particles_and_which():
    ds = an.uniform_current(0.1, 0.0, times=daily(2))
    lon0 = np.array([0.0, 5.0, 0.1, -3.0])
    lat0 = np.zeros(4)
    bad(r"outside the currents' extent .* for 2 particle\(s\) \(index 1, 3\)",
        ds, lon0, lat0, T0, duration=DAY)
    bad(r"NaN or infinite start position for 1 particle\(s\) \(index 2\)",
        ds, [0.0, 0.1, np.nan], [0.0, 0.0, 0.0], T0, duration=DAY)
    bad(r"time coverage .* for 1 particle\(s\) \(index 1\)",
        ds, [0.0, 0.1], [0.0, 0.0], [T0, T0 + np.timedelta64(36, "h")], duration=DAY)
    bad(re.escape("dt = 700 s does not divide duration = 86400 s (all 2 particles)"),
        ds, [0.0, 0.1], [0.0, 0.0], T0, duration=DAY, dt=np.timedelta64(700, "s"))
    bad(r"not a whole number of dt .* for 1 particle\(s\) \(index 1\)",
        ds, [0.0, 0.1], [0.0, 0.0], [T0, T0 + np.timedelta64(7, "m")], duration=DAY)
    bad(r"outside the region .* for 1 particle\(s\) \(index 0\)",
        ds, [0.0, 0.5], [0.0, 0.0], T0, duration=DAY, region=(0.2, 0.9, -0.5, 0.5))
    bad("method must be one of", ds, [0.0], [0.0], T0, duration=DAY, method="rk45")
    src = WindowedSource(ds.isel(time=slice(0, 2)))
    bad(r"the currents cover .* but 1 particle\(s\) \(index 0\) need",
        src, [0.0], [0.0], T0, duration=2 * DAY, window=DAY)


def test_long_lists_of_bad_particles_are_shortened():
    ds = an.uniform_current(0.1, 0.0, times=daily(2))
    with pytest.raises(ValueError, match=r"for 30 particle\(s\) \(index 0, 1, .*9, \.\.\. "
                                         r"\(20 more\)\)"):
        simulate(ds, np.full(30, 7.0), np.zeros(30), T0, duration=DAY, progress=False)


def test_compacted_two_thread_floater_batches_equal_the_plain_loop():
    # Free floaters are integrated per window only while running, padded to a power of
    # two and, with threads=2, split in two halves on two threads (>= 2048); a zero-thrust
    # controller that is not `Floating` goes through the plain loop over all of them.
    ds = an.double_gyre(epsilon=0.25, resolution_deg=0.05,
                        times=(T0, T0 + 4 * DAY, np.timedelta64(6, "h")))
    rng = np.random.default_rng(5)
    n = 2500
    lon0, lat0 = rng.uniform(-1.9, 1.9, n), rng.uniform(-0.9, 0.9, n)
    t0 = T0 + rng.integers(0, 300, n) * np.timedelta64(600, "s")
    kw = dict(duration=DAY, region=(-1.95, 1.95, -0.95, 0.95), window=np.timedelta64(12, "h"),
              progress=False)
    a = simulate(ds, lon0, lat0, t0, threads=2, engine="jax", **kw)
    b = simulate(ds, lon0, lat0, t0, controller=ConstantHeading(0.1, 0.0, 0.0), **kw)
    assert (a.outcome.values == OUTCOME_FLAGS["left_region"]).sum() > 10
    for name in ("outcome", "end_time", "end_lon", "end_lat", "path_length_km"):
        np.testing.assert_array_equal(a[name].values, b[name].values)


def test_source_sampled_every_few_hours_from_its_first_time():
    """A window starting off the source's 3-hour grid, right after its first time."""
    from strandrisk.ocean import analytic

    region = (-1.0, 1.0, -1.0, 1.0)
    times = np.arange(np.datetime64("2022-01-01T00"), np.datetime64("2022-01-03T01"),
                      np.timedelta64(3, "h"))
    truth = analytic.uniform_current(0.2, 0.1, region=region, resolution_deg=0.1, times=times)

    class ThreeHourly:
        start, end = times[0], times[-1]

        def hindcast(self, start, end, region=None):
            t = truth.time.values
            if np.datetime64(start, "ns") < t[0] or np.datetime64(end, "ns") > t[-1]:
                raise ValueError(f"outside the covered period: {start}..{end}")
            keep = (t >= np.datetime64(start, "ns")) & (t <= np.datetime64(end, "ns"))
            return truth.isel(time=np.nonzero(keep)[0])

    t0 = np.datetime64("2022-01-01T02:40", "ns")
    kw = dict(duration=np.timedelta64(1, "D"), region=region, progress=False)
    streamed = simulate(ThreeHourly(), [0.0], [0.0], t0, **kw)
    direct = simulate(truth, [0.0], [0.0], t0, **kw)
    assert float(streamed.end_lon[0]) == pytest.approx(float(direct.end_lon[0]), abs=1e-9)
    assert float(streamed.end_lat[0]) == pytest.approx(float(direct.end_lat[0]), abs=1e-9)


def test_numba_engine_equals_the_jax_engine_on_every_output():
    # Free floaters through strandrisk.sim.drift against the JAX loop: per-particle starts,
    # an island with a distance map, a target per particle, leaving the region, saved
    # trajectories, windows, two threads. Same events at the same steps; positions to
    # rounding (fast-math reorders it), after days in a time-varying gyre.
    ds = an.double_gyre(epsilon=0.25, resolution_deg=0.05,
                        times=(T0, T0 + 4 * DAY, np.timedelta64(6, "h")))
    lon, lat = ds.lon.values, ds.lat.values
    lo, la = np.meshgrid(lon, lat)
    island = np.hypot(lo - 0.6, la + 0.2) < 0.25
    dist_km = np.maximum(np.hypot(lo - 0.6, la + 0.2) - 0.25, 0.0) * grid.M_PER_DEG / 1e3
    obs = obstacles_ds(island, lon, lat, dist_km)
    rng = np.random.default_rng(11)
    n = 3000
    lon0, lat0 = rng.uniform(-1.9, 1.9, n), rng.uniform(-0.9, 0.9, n)
    keep = np.hypot(lon0 - 0.6, lat0 + 0.2) > 0.3
    lon0, lat0 = lon0[keep], lat0[keep]
    n = lon0.size
    t0 = T0 + rng.integers(0, 150, n) * np.timedelta64(600, "s")
    target = (np.full(n, -1.0), np.full(n, 0.5), np.full(n, 0.15))
    kw = dict(duration=2 * DAY, obstacles=obs, target=target, save_every=9,
              region=(-1.95, 1.95, -0.95, 0.95), window=np.timedelta64(12, "h"),
              progress=False)
    a = simulate(ds, lon0, lat0, t0, engine="numba", threads=2, **kw)
    b = simulate(ds, lon0, lat0, t0, engine="jax", **kw)
    counts = {k: int((a.outcome.values == v).sum()) for k, v in OUTCOME_FLAGS.items()}
    assert min(counts.values()) > 20, counts  # every outcome is exercised
    for name in ("outcome", "end_time", "start_time"):
        np.testing.assert_array_equal(a[name].values, b[name].values)
    for name in ("end_lon", "end_lat", "traj_lon", "traj_lat"):
        np.testing.assert_allclose(a[name].values, b[name].values, rtol=0, atol=1e-8)
    for name in ("path_length_km", "min_distance_km", "time_near_obstacle_h"):
        np.testing.assert_allclose(a[name].values, b[name].values, rtol=1e-7, atol=1e-9)
    assert np.isnan(a.traj_lon.values).any() == np.isnan(b.traj_lon.values).any()


def test_engine_choice_is_checked():
    ds = an.uniform_current(0.1, 0.0, times=daily(2))
    with pytest.raises(ValueError, match="engine must be one of"):
        simulate(ds, LON0, LAT0, T0, duration=DAY, engine="fortran", progress=False)
    with pytest.raises(ValueError, match="free floaters in float64 only"):
        simulate(ds, LON0, LAT0, T0, duration=DAY, engine="numba",
                 controller=ConstantHeading(0.1, 0.0, 0.0), progress=False)
    with pytest.raises(ValueError, match="free floaters in float64 only"):
        simulate(ds, LON0, LAT0, T0, duration=DAY, engine="numba", precision="float32",
                 progress=False)
    # auto: numba for free floaters in float64, the JAX loop otherwise; same answer
    a = simulate(ds, LON0, LAT0, T0, duration=DAY, progress=False)
    b = simulate(ds, LON0, LAT0, T0, duration=DAY, engine="jax", progress=False)
    np.testing.assert_allclose(a.end_lon.values, b.end_lon.values, atol=1e-12)


def test_compiled_packing_equals_pack_corners():
    from strandrisk.fields.interpolation import pack_corners
    from strandrisk.sim import drift

    rng = np.random.default_rng(2)
    u, v = (rng.standard_normal((3, 7, 5)).astype(np.float32) for _ in range(2))
    np.testing.assert_array_equal(drift.pack_window(u, v), pack_corners(u, v))
