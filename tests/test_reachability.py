"""HJ-MTR: closed forms, convergence order, obstacle shadows, closed loop, invariants."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr
from scipy import ndimage

from strandrisk.fields.grid import M_PER_DEG
from strandrisk.ocean import analytic
from strandrisk.reach import schemes
from strandrisk.reach.reachability import (
    SolutionController,
    SolverSettings,
    _mtr_kernel,
    backward_reachable_tube,
    plan_from_solution,
    policy_thrust,
    regrid_obstacles,
    solve_mtr,
)
from strandrisk.reach.zermelo import zermelo_time_s

U_MAX = 0.1
RES = 0.025
BOX = (-1.0, 1.0, -1.0, 1.0)
T0 = np.datetime64("2022-01-01T00", "ns")
# One time axis for every solve, so that solves of one grid size share a compile.
TIMES = (T0, T0 + np.timedelta64(3, "D"), np.timedelta64(6, "h"))


def crossing_h(res_deg, speed=U_MAX):
    """Hours to cross one cell at ``speed``."""
    return res_deg * M_PER_DEG / speed / 3600.0


def uniform(c=(0.05, 0.02), res=RES, region=BOX):
    return analytic.uniform_current(*c, region=region, resolution_deg=res, times=TIMES)


def obstacle_ds(ds, lon_range, lat_range):
    lon, lat = ds.lon.values, ds.lat.values
    LON, LAT = np.meshgrid(lon, lat)
    eps = 1e-9
    m = ((LON >= lon_range[0] - eps) & (LON <= lon_range[1] + eps)
         & (LAT >= lat_range[0] - eps) & (LAT <= lat_range[1] + eps))
    return xr.Dataset({"obstacle": (("lat", "lon"), m)}, coords={"lat": lat, "lon": lon})


def closed_form_h(lon, lat, target, c, u=U_MAX):
    """Zermelo minimum time (h) on the local tangent plane of the target."""
    tl, tb, r = target
    px = (lon - tl) * M_PER_DEG * np.cos(np.deg2rad(tb))
    py = (lat - tb) * M_PER_DEG
    return zermelo_time_s(px, py, c[0], c[1], u, r * M_PER_DEG) / 3600.0


# ------------------------------------------------------------------------- schemes
# WENO3 with Jiang-Shu weights is third order only away from extrema of phi'; in the
# max norm it is second order (Jiang & Peng 2000), which is what this field measures.
@pytest.mark.parametrize("scheme, order", [("first", 1), ("weno3", 2), ("weno5", 5)])
def test_upwind_differences_order_on_smooth_field(scheme, order):
    diff = jax.jit(schemes.upwind_differences, static_argnames=("axis", "scheme"))
    errs = []
    for n in (20, 40, 80):
        x = np.linspace(0.0, 1.0, n)
        h = x[1] - x[0]
        phi = np.sin(2 * np.pi * x) + 0.5 * x
        exact = 2 * np.pi * np.cos(2 * np.pi * x) + 0.5
        dm, dp = diff(jnp.asarray(np.tile(phi, (3, 1)), jnp.float32), jnp.zeros((3, n), bool),
                      axis=1, scheme=scheme)
        k = schemes.HALF_WIDTH[scheme] + 2  # away from the extrapolated ghosts
        e = max(np.abs(np.asarray(dm)[1, k:-k] / h - exact[k:-k]).max(),
                np.abs(np.asarray(dp)[1, k:-k] / h - exact[k:-k]).max())
        errs.append(e)
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # float32 limits WENO5 at the finest grid; the first refinement shows the order.
    assert rates[0] > order - 0.6, (scheme, errs, rates)


def test_blocked_cells_never_enter_a_stencil():
    rng = np.random.default_rng(0)
    phi = rng.normal(size=(5, 30)).astype(np.float32)
    blocked = np.zeros((5, 30), bool)
    blocked[:, 15] = True
    phi_big = phi.copy()
    phi_big[:, 15] = 1e6
    diff = jax.jit(schemes.upwind_differences, static_argnames=("axis", "scheme"))
    for scheme in ("weno3", "weno5"):
        a = diff(jnp.asarray(phi), jnp.asarray(blocked), axis=1, scheme=scheme)
        b = diff(jnp.asarray(phi_big), jnp.asarray(blocked), axis=1, scheme=scheme)
        assert np.isfinite(np.asarray(a)).all()
        free = np.ones(30, bool)
        free[14:17] = False  # the blocked cell and its one-sided first-order neighbours
        for x, y in zip(a, b, strict=True):
            np.testing.assert_allclose(np.asarray(x)[:, free], np.asarray(y)[:, free], rtol=1e-6)


# --------------------------------------------------------------- Zermelo accuracy
def test_zermelo_ttr_matches_closed_form_and_converges_linearly():
    c, target = (0.05, 0.02), (0.2113, 0.1071, 0.25)  # off the grid's symmetry
    probe = np.arange(-0.8, 0.81, 0.1)
    PLON, PLAT = np.meshgrid(probe, probe)
    exact = closed_form_h(PLON, PLAT, target, c)
    use = (exact > 0) & (exact < 60.0)
    # None: the signed-distance target (default); 0: the staircase (the old default).
    errs = {None: [], 0.0: []}
    for res in (0.05, 0.025, 0.0125):
        ds = uniform(c, res)
        for margin in errs:
            sol = solve_mtr(ds, target, u_max_mps=U_MAX,
                            settings=SolverSettings(target_margin_cells=margin))
            ttr = sol.ttr_h.isel(time=0).sel(lon=probe, lat=probe, method="nearest").values
            assert np.isfinite(ttr[use]).all()
            e = (ttr - exact)[use]
            if margin == 0.0:
                # The staircase (centres in the disc) is late by up to a cell at the
                # ground speed (which is half the thrust against the current).
                assert e.min() > -0.25 * crossing_h(res), (res, e.min())
                assert np.abs(e).max() < 2.0 * crossing_h(res), (res, np.abs(e).max())
                assert np.abs(e).mean() < 0.6 * crossing_h(res), (res, np.abs(e).mean())
            else:
                # Signed distance: unbiased, a twentieth of a cell's crossing time on
                # average (measured 0.01-0.04), 0.3 at most (measured 0.13-0.25).
                assert abs(e.mean()) < 0.05 * crossing_h(res), (res, e.mean())
                assert np.abs(e).mean() < 0.05 * crossing_h(res), (res, np.abs(e).mean())
                assert np.abs(e).max() < 0.3 * crossing_h(res), (res, np.abs(e).max())
            errs[margin].append(np.abs(e).mean())
    for margin, (e1, e2, e3) in errs.items():
        order = np.log2(e1 / e2), np.log2(e2 / e3)
        # measured: staircase 0.85-1.02; signed distance 1.8-2.1
        assert min(order) >= 0.8, (margin, (e1, e2, e3), order)
    assert all(a < 0.25 * b for a, b in zip(errs[None], errs[0.0], strict=True))


#: Zermelo problems for the error statistics: currents weaker and stronger than the
#: thrust (0.1 m/s), a 0.1-degree disc, starts uniform in the box with a closed-form
#: time below 48 h (benchmarks/bench_hj.py prints the same statistics beside
#: hj_reachability's).
ZERMELO_CURRENTS = ((0.03, 0.01), (-0.05, 0.04), (0.0, -0.08), (0.12, 0.05), (-0.1, -0.15),
                    (0.2, 0.0))


def zermelo_errors_h(res, settings, half=0.6, n=250, seed=0):
    """Signed TTR errors (h) at random starts, bilinear in the map, over ZERMELO_CURRENTS.

    NaN where the map calls a start unreachable (a corner of its cell is).
    """
    rng = np.random.default_rng(seed)
    target = (0.0113, 0.0071, 0.1)
    region = (-half, half, -half, half)
    out = []
    for c in ZERMELO_CURRENTS:
        ds = analytic.uniform_current(*c, region=region, resolution_deg=res, times=TIMES)
        sol = solve_mtr(ds, target, u_max_mps=U_MAX, settings=settings, policy=False)
        lon, lat = rng.uniform(-half + 0.05, half - 0.05, (2, 8 * n))
        exact = closed_form_h(lon, lat, target, c)
        use = np.where((exact > 0) & (exact < 48.0))[0][:n]
        pred = sol.ttr_h.isel(time=0).interp(lon=xr.DataArray(lon[use]),
                                             lat=xr.DataArray(lat[use])).values
        out.append(pred - exact[use])
    return np.concatenate(out)


def test_zermelo_error_statistics_at_1p39_km_and_their_order():
    # The acceptance: at 0.0125 deg (1.39 km) median |error| <= 1 h, p90 <= 2.5 h
    # (the staircase: median 1.3 h, p90 4.3 h, mean +2.1 h; hj_reachability, whose
    # target is the same staircase, in benchmarks/bench_hj.py).
    e = zermelo_errors_h(0.0125, SolverSettings())
    old = zermelo_errors_h(0.0125, SolverSettings(target_margin_cells=0.0))
    assert np.isfinite(e).all() and np.isfinite(old).all()
    med, p90 = np.median(np.abs(e)), np.percentile(np.abs(e), 90)
    assert med <= 1.0 and p90 <= 2.5, (med, p90)  # measured 0.03 h, 1.13 h
    assert p90 < 0.5 * np.percentile(np.abs(old), 90) and abs(e.mean()) < 0.5 * old.mean()
    # The error falls at least linearly with the spacing (the mean |error|, which the
    # cells near the strong currents' cone edges dominate).
    m = [np.nanmean(np.abs(zermelo_errors_h(r, SolverSettings()))) for r in (0.05, 0.025)]
    m.append(np.abs(e).mean())
    order = np.log2(np.array(m[:-1]) / np.array(m[1:]))
    assert order.min() >= 0.9, (m, order)  # measured 1.3-1.6


def test_strong_current_unreachable_set_matches_closed_form():
    # |c| = 2 u: only a cone upstream of the target can reach it.
    c, target = (0.2, 0.0), (0.3, 0.0, 0.1)
    sol = solve_mtr(uniform(c), target, u_max_mps=U_MAX)
    ttr = sol.ttr_h.isel(time=0).values
    LON, LAT = np.meshgrid(sol.lon.values, sol.lat.values)
    exact = closed_form_h(LON, LAT, target, c)
    horizon = 72.0
    slack = 2 * crossing_h(RES)
    # The set boundaries are resolved to about a cell: judge cells whose 5 x 5
    # neighbourhood is all in (or all out), and the reach time with a time slack.
    surely_in = ndimage.maximum_filter(exact, size=5, mode="nearest") < horizon - slack
    surely_out = ndimage.minimum_filter(exact, size=5, mode="nearest") > horizon + slack
    assert np.isinf(exact).sum() > 1000  # the test covers the no-root case
    assert np.isfinite(ttr[surely_in]).all()
    assert np.isnan(ttr[surely_out]).all()
    both = surely_in & (exact > 0)
    assert np.abs(ttr - exact)[both].max() < crossing_h(RES, U_MAX)


def test_metric_uses_cos_lat():
    # At 60N a degree of longitude is half as long: the zonal crossing time halves.
    region = (-1.0, 1.0, 59.0, 61.0)
    c, target = (0.0, 0.0), (0.0, 60.0, 0.1)
    sol = solve_mtr(uniform(c, RES, region), target, u_max_mps=U_MAX,
                    settings=SolverSettings(target_margin_cells=0.5))  # unbiased target
    ttr = sol.ttr_h.isel(time=0)
    east = ttr.sel(lat=60.0, lon=0.4, method="nearest").item()
    north = ttr.sel(lat=60.25, lon=0.0, method="nearest").item()
    exp_east = (0.4 - 0.1) * M_PER_DEG * np.cos(np.deg2rad(60.0)) / U_MAX / 3600
    exp_north = (0.25 - 0.1) * M_PER_DEG / U_MAX / 3600
    assert abs(exp_east - exp_north) < 1e-6  # 0.3 deg east at 60N is 0.15 deg north
    assert abs(east - exp_east) < crossing_h(RES) * 0.5
    assert abs(north - exp_north) < crossing_h(RES) * 0.5


# ------------------------------------------------------------------ obstacles
def highway_case():
    ds = analytic.highway(0.5, half_width_km=10.0, region=BOX, resolution_deg=RES, times=TIMES)
    return ds, obstacle_ds(ds, (0.3, 0.5), (-0.15, 0.15))


def test_obstacle_and_inescapable_shadow():
    ds, obs = highway_case()
    target = (-0.5, 0.5, 0.1)
    sol = solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obs)
    free_sol = solve_mtr(ds, target, u_max_mps=U_MAX)
    ob = sol.obstacle.values
    assert (ob == obs.obstacle.values).all()
    assert np.isnan(sol.ttr_h.values[:, ob]).all()
    assert np.isinf(sol.value.values[:, ob]).all()
    value = sol.value.isel(time=0).values
    lat, lon = sol.lat.values, sol.lon.values
    band = np.abs(lat) * M_PER_DEG < 10e3
    # Shadow: within the jet, west of the obstacle, a vessel escapes sideways at best
    # with a drift of sqrt(c^2 - u^2)/u per unit of lateral distance (heading
    # cos(theta) = u/c upstream), so it strands if nearer than that to the obstacle.
    half_width_m = (band.sum() / 2) * RES * M_PER_DEG  # the band as the grid resolves it
    for j in np.where(band)[0]:
        shadow = np.isinf(value[j]) & (lon < 0.3)
        assert np.isnan(sol.ttr_h.values[0, j, shadow]).all()
        length_km = shadow.sum() * RES * M_PER_DEG / 1000
        y = abs(lat[j]) * M_PER_DEG
        expected_km = (half_width_m - y) * np.sqrt(0.5**2 - U_MAX**2) / U_MAX / 1000
        assert abs(length_km - expected_km) <= 2.5 * RES * M_PER_DEG / 1000, (lat[j], length_km,
                                                                             expected_km)
    # Nothing unsafe outside the jet or downstream, and nothing at all without obstacles.
    unsafe = np.isinf(value) & ~ob
    assert not unsafe[~band].any()
    assert not unsafe[:, lon > 0.5].any()
    assert np.isfinite(free_sol.value.values).all()


def test_closed_loop_policy_never_strands_and_keeps_its_promise():
    from strandrisk.sim.simulation import simulate

    ds = analytic.highway(0.5, half_width_km=10.0, region=BOX, resolution_deg=RES, times=TIMES)
    obs = obstacle_ds(ds, (0.3, 0.4), (-0.15, 0.0))  # blocks the southern half of the jet
    target = (0.8, 0.05, 0.05)
    sol = solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obs)
    sol_no = solve_mtr(ds, target, u_max_mps=U_MAX)
    rng = np.random.default_rng(1)
    lon0, lat0 = rng.uniform(-1.0, 0.25, 3000), rng.uniform(-0.12, 0.12, 3000)
    pts = dict(lon=xr.DataArray(lon0), lat=xr.DataArray(lat0))
    pred = sol.ttr_h.isel(time=0).interp(**pts).values
    pred_no = sol_no.ttr_h.isel(time=0).interp(**pts).values
    # Within a cell of the unsafe set the map is resolution-limited (conservative):
    # promise-keeping is judged on starts whose interpolation corners are a cell clear.
    core = ndimage.binary_erosion(np.isfinite(sol.ttr_h.values[0]), np.ones((3, 3), bool))
    i = np.clip(np.searchsorted(sol.lon.values, lon0) - 1, 0, sol.sizes["lon"] - 2)
    j = np.clip(np.searchsorted(sol.lat.values, lat0) - 1, 0, sol.sizes["lat"] - 2)
    clear = core[j, i] & core[j + 1, i] & core[j, i + 1] & core[j + 1, i + 1]
    safe = np.where(clear & (pred < 60.0))[0][:60]
    unsafe = np.where(np.isfinite(pred_no) & (pred_no < 60.0) & np.isnan(pred))[0][:60]
    assert safe.size == 60 and unsafe.size == 60
    t0 = ds.time.values[0]
    out = simulate(ds, lon0[safe], lat0[safe], t0, duration=np.timedelta64(72, "h"),
                   target=target, obstacles=obs, controller=SolutionController(sol), progress=False)
    assert (out.outcome.values == 1).all()  # all succeed, none strands
    arrive_h = (out.end_time.values - t0) / np.timedelta64(1, "h")
    rel = (arrive_h - pred[safe]) / pred[safe]
    # Never late; early by up to a tenth near the obstacle's shadow (resolution-limited),
    # 3.1 % on average (the staircase target, ~h/2 at the ground speed late: 5.7 %).
    assert rel.max() < 0.03 and rel.min() > -0.15 and np.abs(rel).mean() < 0.045, rel
    # Starts in the cells that touch the obstacle or its shadow (the resolution-limited
    # edge): the policy slides along, it never stalls or strands there.
    finite = np.isfinite(sol.ttr_h.values[0])
    edge = finite & ndimage.binary_dilation(np.isinf(sol.value.values[0]), np.ones((3, 3), bool))
    jj, ii = np.nonzero(edge & (sol.ttr_h.values[0] < 60.0))
    assert jj.size >= 10
    out_edge = simulate(ds, sol.lon.values[ii], sol.lat.values[jj], t0,
                        duration=np.timedelta64(72, "h"), target=target, obstacles=obs,
                        controller=SolutionController(sol), progress=False)
    assert (out_edge.outcome.values == 1).all()
    # MTR-no-Obs from the starts MTR calls unsafe: it strands (the paper's point).
    out_no = simulate(ds, lon0[unsafe], lat0[unsafe], t0, duration=np.timedelta64(72, "h"),
                      target=target, obstacles=obs, controller=SolutionController(sol_no),
                      progress=False)
    assert (out_no.outcome.values == 2).mean() > 0.5


def test_closed_loop_default_plan_arrives_inside_the_true_disc():
    # The default (signed-distance) plan, flown on the true field by the simulator:
    # every start that can reach the disc does, inside the true disc, in the closed
    # form's minimum time within one 10-minute step (events are checked at step ends)
    # plus 3 %. Currents weaker than, equal to and stronger than the thrust; starts one
    # cell outside the disc all round (including where the current is tangent to it)
    # and uniform in the box.
    from strandrisk.sim.simulation import simulate

    target = (0.2113, 0.1071, 0.1)
    rng = np.random.default_rng(4)
    ring = target[2] + RES
    arrived = flown = within_pred = 0
    for c in [(0.03, 0.01), (-0.06, 0.05), (0.0, -0.09), (0.12, 0.05), (0.0, 0.15)]:
        ds = uniform(c, RES)
        sol = solve_mtr(ds, target, u_max_mps=U_MAX)
        ang = np.r_[np.linspace(0, 2 * np.pi, 24, endpoint=False),
                    np.arctan2(c[1], c[0]) + np.array([0.5, -0.5]) * np.pi]  # tangent
        lon0 = np.r_[target[0] + ring * np.cos(ang), rng.uniform(-0.9, 0.9, 400)]
        lat0 = np.r_[target[1] + ring * np.sin(ang), rng.uniform(-0.9, 0.9, 400)]
        pred = sol.ttr_h.isel(time=0).interp(lon=xr.DataArray(lon0), lat=xr.DataArray(lat0)).values
        exact = closed_form_h(lon0, lat0, target, c)
        fly = np.isfinite(pred) & (pred > 0) & (exact < 60.0)
        assert (np.isfinite(pred) | ~(exact < 48.0)).all(), c  # the map misses no start
        t0 = ds.time.values[0]
        out = simulate(ds, lon0[fly], lat0[fly], t0, duration=np.timedelta64(72, "h"),
                       target=target, controller=SolutionController(sol), progress=False)
        assert (out.outcome.values == 1).all(), (c, out.outcome.values)
        d_deg = np.hypot(out.end_lon.values - target[0], out.end_lat.values - target[1])
        assert (d_deg <= target[2]).all()
        arrive_h = (out.end_time.values - t0) / np.timedelta64(1, "h")
        late = arrive_h - exact[fly]
        bad = late > 600 / 3600 + 0.03 * exact[fly]
        assert late.min() > -1e-3 and not bad.any(), (c, late[bad], exact[fly][bad], pred[fly][bad])
        miss = np.abs(arrive_h - pred[fly])
        within_pred += int((miss <= np.maximum(600 / 3600, 0.03 * pred[fly])).sum())
        arrived += int(fly.sum())
        flown += int(np.isfinite(pred).sum())
    assert arrived >= 250, arrived
    # The map's own prediction: within max(one step, 3 %) for most starts; the rest are
    # starts within a few cells of where the current leaves the disc, where TTR rises
    # by hours per cell and the map (and its bilinear interpolation) errs late.
    assert within_pred >= 0.6 * arrived, (within_pred, arrived)


def test_map_prediction_misses_shrink_linearly_with_the_spacing():
    # Where the map misses max(one step, 3 %) of the arrival time, it misses because
    # TTR there rises by hours per cell (beside where the current leaves the disc: the
    # slope is 1 / sigma, up to ~40 h per 1.39 km cell at sigma = 0.01 m/s), not by a
    # bias: refining the grid (`SolverSettings.refine`) halves the misses each time,
    # first order like the scheme at a kink. Fixed starts (the closed-loop test's: one
    # 2.78 km cell outside the disc all round, and uniform in the box), flown on the
    # true field with each plan; the arrival is compared with that plan's own map.
    from strandrisk.sim.simulation import simulate

    target = (0.2113, 0.1071, 0.1)
    currents = [(-0.06, 0.05), (0.0, -0.09), (0.12, 0.05)]  # 0.8, 0.9, 1.3x the thrust
    ring = target[2] + RES
    misses, flown = [], []
    for refine in (1, 2, 4):
        rng = np.random.default_rng(4)
        miss = n = 0
        for c in currents:
            ds = uniform(c, RES)
            sol = solve_mtr(ds, target, u_max_mps=U_MAX, settings=SolverSettings(refine=refine))
            ang = np.r_[np.linspace(0, 2 * np.pi, 24, endpoint=False),
                        np.arctan2(c[1], c[0]) + np.array([0.5, -0.5]) * np.pi]
            lon0 = np.r_[target[0] + ring * np.cos(ang), rng.uniform(-0.9, 0.9, 400)]
            lat0 = np.r_[target[1] + ring * np.sin(ang), rng.uniform(-0.9, 0.9, 400)]
            pred = sol.ttr_h.isel(time=0).interp(lon=xr.DataArray(lon0),
                                                 lat=xr.DataArray(lat0)).values
            fly = np.isfinite(pred) & (pred > 0) & (closed_form_h(lon0, lat0, target, c) < 60.0)
            t0 = ds.time.values[0]
            out = simulate(ds, lon0[fly], lat0[fly], t0, duration=np.timedelta64(72, "h"),
                           target=target, controller=SolutionController(sol), progress=False)
            assert (out.outcome.values == 1).all(), (refine, c)
            arrive_h = (out.end_time.values - t0) / np.timedelta64(1, "h")
            miss += int((np.abs(arrive_h - pred[fly])
                         > np.maximum(600 / 3600, 0.03 * pred[fly])).sum())
            n += int(fly.sum())
        misses.append(miss / n)
        flown.append(n)
    assert min(flown) >= 150, flown
    order = np.log2(misses[0] / misses[-1]) / 2.0
    assert order >= 0.8 and misses[-1] <= 0.15, (misses, order)


def test_disturbance_shrinks_the_reachable_set_monotonically():
    ds = uniform((0.05, 0.0))
    target = (0.3, 0.0, 0.1)
    brts, ttrs = [], []
    for d in (0.0, 0.02, 0.05):
        sol = solve_mtr(ds, target, u_max_mps=U_MAX, disturbance_mps=d)
        brts.append(backward_reachable_tube(sol).values)
        ttrs.append(sol.ttr_h.values)
    for a, b, ta, tb in zip(brts, brts[1:], ttrs, ttrs[1:], strict=False):
        assert (b <= a).all()  # nested
        assert b.sum() < a.sum()  # strictly smaller
        both = a & b
        # (0.01 h: cells on the circle, D* = 0, hold up to 0.005 h of rounding)
        assert (tb[both] >= ta[both] - 1e-2).all()


def test_value_invariants_in_a_stationary_field():
    ds = uniform((0.05, 0.02))
    target = (0.2, 0.1, 0.2)
    sol = solve_mtr(ds, target, u_max_mps=U_MAX)
    ttr = sol.ttr_h.values
    assert np.nanmin(ttr) >= 0
    tlon, tlat, r = target
    LON, LAT = np.meshgrid(sol.lon.values, sol.lat.values)
    assert (ttr[:, np.hypot(LON - tlon, LAT - tlat) < r - 1e-9] == 0).all()
    brt = backward_reachable_tube(sol).values
    assert (brt[1:] <= brt[:-1]).all()  # later starts reach a subset
    # Stationary field: the time to reach does not depend on the start time.
    # (Judged a day clear of the front ttr = t_end - t, which the scheme smears.)
    k = 24
    both = brt[k] & brt[0] & (ttr[k] < 72.0 - k - 24.0)
    assert both.sum() > 300
    np.testing.assert_allclose(ttr[k][both], ttr[0][both], atol=0.25 * crossing_h(RES))
    # J* = arrival - t_end is non-decreasing in t where reachable.
    val = sol.value.values
    assert (np.diff(np.where(brt, val, np.nan), axis=0)[brt[1:] & brt[:-1]] >= -1e-4).all()


# ------------------------------------------------------------ compile, bad input
def test_new_forecast_of_same_shape_does_not_recompile():
    target = (0.2, 0.1, 0.2)
    solve_mtr(uniform((0.05, 0.02)), target, u_max_mps=U_MAX)
    n = _mtr_kernel._cache_size()
    other = uniform((-0.03, 0.07))
    other["u"] = other["u"] + np.float32(0.01) * np.random.default_rng(0).normal(
        size=other["u"].shape).astype(np.float32)
    other = other.assign_coords(time=other.time + np.timedelta64(17, "D"))
    sol = solve_mtr(other, (0.1, -0.2, 0.15), u_max_mps=0.2, disturbance_mps=0.01,
                    obstacles=obstacle_ds(other, (-0.5, -0.4), (0.0, 0.1)))
    assert _mtr_kernel._cache_size() == n
    assert np.isfinite(sol.ttr_h.values).any()


@pytest.mark.parametrize("case, match", [
    ("target_in_obstacle", "inside an obstacle"),
    ("target_outside", "outside the box"),
    ("horizon", "longer than the currents"),
    ("u_max", "u_max_mps must be > 0"),
    ("nan", "contains NaN"),
    ("disturbance", "disturbance_mps"),
])
def test_bad_input_fails_before_compiling(case, match):
    ds = uniform((0.05, 0.0), res=0.1)  # a grid size no other test compiles
    kw = dict(u_max_mps=U_MAX)
    target = (0.0, 0.0, 0.2)
    if case == "target_in_obstacle":
        kw["obstacles"] = obstacle_ds(ds, (-0.2, 0.2), (-0.2, 0.2))
    elif case == "target_outside":
        target = (1.5, 0.0, 0.2)
    elif case == "horizon":
        kw["t_end"] = ds.time.values[-1] + np.timedelta64(1, "h")
    elif case == "u_max":
        kw["u_max_mps"] = 0.0
    elif case == "nan":
        ds["u"][0, 3, 3] = np.nan
    elif case == "disturbance":
        kw["disturbance_mps"] = U_MAX
    n = _mtr_kernel._cache_size()
    with pytest.raises(ValueError, match=match):
        solve_mtr(ds, target, **kw)
    assert _mtr_kernel._cache_size() == n


# --------------------------------------------------------------------- policy
def test_policy_matches_brute_force_interpolation_and_fallbacks():
    ds = uniform((0.05, 0.02))
    target = (0.2, 0.1, 0.2)
    obs = obstacle_ds(ds, (-0.5, -0.3), (-0.5, -0.3))
    sol = solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obs)
    t_ref = T0 - np.timedelta64(1, "h")
    plan = plan_from_solution(sol, t_ref)
    rng = np.random.default_rng(3)
    n = 200
    lon, lat = rng.uniform(-0.95, 0.95, n), rng.uniform(-0.95, 0.95, n)
    t_s = rng.uniform(3600.0, 3600.0 + 70 * 3600.0, n)
    ux, uy = (np.asarray(a) for a in jax.jit(policy_thrust)(plan, lon, lat, t_s))
    np.testing.assert_allclose(np.hypot(ux, uy), U_MAX, rtol=1e-5)
    # Brute force: trilinear interpolation of the saved slopes over free corners.
    gx, gy = sol.dvalue_dx.values, sol.dvalue_dy.values
    free = np.isfinite(sol.value.values)
    tt = (sol.time.values - t_ref) / np.timedelta64(1, "s")
    glon, glat = sol.lon.values, sol.lat.values
    for p in range(n):
        k = np.searchsorted(tt, t_s[p], side="right") - 1
        i = np.searchsorted(glon, lon[p], side="right") - 1
        j = np.searchsorted(glat, lat[p], side="right") - 1
        wt = (t_s[p] - tt[k]) / (tt[k + 1] - tt[k])
        wx = (lon[p] - glon[i]) / (glon[i + 1] - glon[i])
        wy = (lat[p] - glat[j]) / (glat[j + 1] - glat[j])
        sx = sy = sw = 0.0
        for dk, a in ((0, 1 - wt), (1, wt)):
            for dj, b in ((0, 1 - wy), (1, wy)):
                for di, cc in ((0, 1 - wx), (1, wx)):
                    w = a * b * cc * free[k + dk, j + dj, i + di]
                    sx += w * gx[k + dk, j + dj, i + di]
                    sy += w * gy[k + dk, j + dj, i + di]
                    sw += w
        g = np.hypot(sx, sy)
        if sw > 0 and g / sw > 1e-6:
            np.testing.assert_allclose([ux[p], uy[p]], [-U_MAX * sx / g, -U_MAX * sy / g],
                                       atol=2e-4)
    # Fallbacks: outside the box and past the horizon, straight for the target.
    far = np.array([5.0, 0.2]), np.array([0.1, 3.0])
    bx, by = (np.asarray(a) for a in policy_thrust(plan, *far, 10 * 3600.0))
    late = policy_thrust(plan, np.array([-0.6]), np.array([0.1]), 1e7)
    assert bx[0] < 0 and abs(by[0]) < 0.2 * U_MAX  # from the east: heads west
    assert by[1] < 0 and abs(bx[1]) < 0.2 * U_MAX  # from the north: heads south
    assert np.asarray(late[0])[0] > 0.99 * U_MAX  # due east to the target


def test_regrid_obstacles_any_overlap_matches_brute_force():
    rng = np.random.default_rng(5)
    src_lat = np.arange(-1.0, 1.0 + 1e-9, 1 / 12)
    src_lon = np.arange(-1.0, 1.0 + 1e-9, 1 / 12)
    mask = rng.uniform(size=(src_lat.size, src_lon.size)) < 0.08
    obs = xr.Dataset({"obstacle": (("lat", "lon"), mask)},
                     coords={"lat": src_lat, "lon": src_lon})
    lat = np.arange(-0.9, 0.9 + 1e-9, 0.05)
    lon = np.arange(-0.9, 0.9 + 1e-9, 0.05)
    got = regrid_obstacles(obs, lat, lon)
    hs, hd = 1 / 24, 0.025
    want = np.zeros((lat.size, lon.size), bool)
    for j, la in enumerate(lat):
        for i, lo in enumerate(lon):
            near = ((np.abs(src_lat[:, None] - la) < hs + hd - 1e-9)
                    & (np.abs(src_lon[None, :] - lo) < hs + hd - 1e-9))
            want[j, i] = bool((mask & near).any())
    assert (got == want).all()
    assert got.sum() > mask.sum() * 0.5


def test_settings_presets_and_refine():
    s = SolverSettings.with_accuracy("very_high")
    assert (s.scheme, s.rk_order) == ("weno5", 3)
    with pytest.raises(ValueError, match="accuracy"):
        SolverSettings.with_accuracy("ultra")
    ds = uniform((0.05, 0.02), res=0.05)
    sol = solve_mtr(ds, (0.2, 0.1, 0.2), u_max_mps=U_MAX, settings=SolverSettings(refine=2))
    assert sol.sizes["lat"] == 2 * ds.sizes["lat"] - 1
    assert sol.attrs["solver_refine"] == 2


# ------------------------------------------------------- fast paths vs reference
def test_near_blocked_matches_brute_force():
    rng = np.random.default_rng(7)
    blocked = rng.uniform(size=(17, 23)) < 0.07
    for axis in (0, 1):
        for k in (1, 2, 3):
            got = np.asarray(schemes.near_blocked(jnp.asarray(blocked), axis, k))
            want = np.zeros_like(blocked)
            for j in range(blocked.shape[0]):
                for i in range(blocked.shape[1]):
                    if axis == 0:
                        want[j, i] = blocked[max(j - k, 0):j + k + 1, i].any()
                    else:
                        want[j, i] = blocked[j, max(i - k, 0):i + k + 1].any()
            assert (got == want).all(), (axis, k)


@pytest.mark.parametrize("order", [1, 2, 3])
def test_tvd_rk_stage_table_matches_the_unrolled_step(order):
    # The kernel's stage form a_s phi_0 + b_s E(phi_{s-1}, tau + c_s dtau) against
    # Shu-Osher's unrolled steps, on dphi/dtau = -phi tau (exact: exp(-tau^2/2)).
    def rate(p, t):
        return -p * t, jnp.zeros(p.shape, bool)

    def post(p, m):
        return p

    phi, tau, dtau = jnp.asarray([1.0, 2.0], jnp.float32), 0.3, 0.1
    want = schemes.tvd_rk_step(rate, post, phi, tau, dtau, order)
    a, b, c = schemes.TVD_RK[order]
    p = phi
    for s in range(order):
        p = a[s] * phi + b[s] * (p + dtau * rate(p, tau + c[s] * dtau)[0])
    np.testing.assert_allclose(np.asarray(p), np.asarray(want), rtol=1e-6)
    exact = np.asarray(phi) * np.exp(-((tau + dtau) ** 2 - tau**2) / 2)
    assert np.abs(np.asarray(p) - exact).max() < 10 * dtau ** (order + 1)


def test_wall_free_branch_equals_walled_solve_away_from_the_obstacle():
    # No obstacle: the kernel takes its wall-free branch. With a far obstacle it takes
    # the walled one; beyond what the obstacle can influence in 72 h (characteristics at
    # <= |c| + u = 0.154 m/s, ~0.36 deg) the two must agree.
    ds = uniform((0.05, 0.02))
    target = (0.2, 0.1, 0.2)
    free = solve_mtr(ds, target, u_max_mps=U_MAX)
    walled = solve_mtr(ds, target, u_max_mps=U_MAX,
                       obstacles=obstacle_ds(ds, (-1.0, -0.9), (-1.0, -0.9)))
    LON, LAT = np.meshgrid(ds.lon.values, ds.lat.values)
    far = np.hypot(np.maximum(LON + 0.9, 0.0), np.maximum(LAT + 0.9, 0.0)) > 0.6
    a, b = free.ttr_h.values[:, far], walled.ttr_h.values[:, far]
    assert (np.isnan(a) == np.isnan(b)).all()
    assert np.isfinite(a).sum() > 1000
    np.testing.assert_allclose(a, b, atol=1e-3, equal_nan=True)
    np.testing.assert_allclose(free.dvalue_dx.values[:, far], walled.dvalue_dx.values[:, far],
                               atol=1e-4, rtol=1e-4)
    assert np.isinf(walled.value.values[:, ~far]).any() and np.isfinite(free.value.values).all()


@pytest.mark.parametrize("case", ["small_obstacle", "highway_shadow"])
def test_windowed_walled_scheme_equals_the_whole_grid_one(case, monkeypatch):
    # Where the unsafe cells fit in the static window the walled scheme runs there only
    # (wall-free elsewhere); the solve must be the whole-grid walled one. The highway's
    # shadow outgrows the window during the solve, so both branches run there.
    from strandrisk.reach import reachability

    if case == "small_obstacle":
        ds, target = uniform((0.05, 0.02)), (0.2, 0.1, 0.2)
        obs = obstacle_ds(ds, (-0.5, -0.4), (-0.3, -0.2))
    else:
        (ds, obs), target = highway_case(), (-0.5, 0.5, 0.1)
    shape = (ds.sizes["lat"], ds.sizes["lon"])
    assert reachability._window_shape(shape) is not None  # the window is in use here
    windowed = solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obs)
    monkeypatch.setattr(reachability, "_window_shape", lambda shape: None)
    jax.clear_caches()
    try:
        whole = solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obs)
    finally:
        monkeypatch.undo()
        jax.clear_caches()
    for name in ("value", "ttr_h"):
        a, b = windowed[name].values, whole[name].values
        assert (np.isfinite(a) == np.isfinite(b)).all(), name
        # (float32 rounding: 1e-3 h, or 1.4e-5 relative at 80 h after the walled band
        # grew to the cells above the plain terminal's maximum, issue 20)
        np.testing.assert_allclose(a, b, atol=1e-3, rtol=2e-5, equal_nan=True)
    for name in ("dvalue_dx", "dvalue_dy"):
        # (s/m, up to ~7 here; J agrees to float32 rounding, ~1e-4 relative after 72 h).
        # On a symmetric ridge both sides are equally steep and float32 rounding picks
        # the side (`_descent_slope`): the same slope, either sign (12 of 4.8e5 values).
        a, b = windowed[name].values, whole[name].values
        close = np.isclose(a, b, atol=1e-4, rtol=1e-3) | (np.isnan(a) & np.isnan(b))
        tie = np.isclose(a, -b, atol=1e-4, rtol=1e-3)
        assert (close | tie).all(), name
        assert (~close).mean() < 1e-4, name
    if case == "small_obstacle":  # no shadow (u_max > |c|): the window always fits
        inf = ~np.isfinite(windowed.value.values)
        assert (inf == windowed.obstacle.values[None]).all()


@pytest.mark.parametrize("scheme", ["first", "weno3", "weno5"])
def test_prepadded_differences_equal_the_per_axis_ones(scheme):
    # The solver pads both axes once (`schemes.pad_linear_2d`) and reads both axes'
    # stencils from it; that must be the per-axis linear-ghost differences exactly.
    rng = np.random.default_rng(3)
    phi = jnp.asarray(rng.normal(size=(17, 23)).cumsum(axis=0).cumsum(axis=1), jnp.float32)
    padded = schemes.pad_linear_2d(phi, schemes.HALF_WIDTH[scheme])
    for axis in (0, 1):
        want = schemes.one_sided_differences(phi, axis, scheme)
        got = schemes.one_sided_differences(padded, axis, scheme, padded=True)
        for g, w in zip(got, want, strict=True):
            assert g.shape == phi.shape
            np.testing.assert_allclose(np.asarray(g), np.asarray(w), rtol=1e-6, atol=1e-5)


def test_value_only_solve_equals_the_full_one_and_refuses_to_plan():
    # policy=False skips the slopes (what a TTR map needs, and what hj_reachability
    # computes): the value function and TTR are the very same numbers.
    from strandrisk.reach.reachability import plan_from_solution

    ds = analytic.double_gyre(0.5, epsilon=0.2, region=(-1.0, 1.0, -1.0, 1.0),
                              resolution_deg=0.04, times=(T0, T0 + np.timedelta64(2, "D"),
                                                          np.timedelta64(6, "h")))
    lo, la = np.meshgrid(ds.lon.values, ds.lat.values)
    obs = xr.Dataset({"obstacle": (("lat", "lon"), (np.abs(lo - 0.3) < 0.15)
                                   & (np.abs(la + 0.2) < 0.1))},
                     coords={"lat": ds.lat.values, "lon": ds.lon.values})
    full = solve_mtr(ds, (-0.4, 0.3, 0.1), obstacles=obs)
    lean = solve_mtr(ds, (-0.4, 0.3, 0.1), obstacles=obs, policy=False)
    assert "dvalue_dx" in full and "dvalue_dx" not in lean
    np.testing.assert_array_equal(lean.value.values, full.value.values)
    np.testing.assert_array_equal(lean.ttr_h.values, full.ttr_h.values)
    with pytest.raises(ValueError, match="policy=False"):
        plan_from_solution(lean, T0)


def test_target_next_to_a_coast_on_a_coarser_grid_is_solved_from_its_free_cells():
    # Currents on 0.08 x 0.04 deg (HYCOM-like), obstacles on 0.02 deg from lon 0 on, the
    # target centre at lon -0.03: its solver cell [-0.08, 0] touches the obstacle cell
    # [-0.01, 0.01] (blocked by the conservative regrid), but the target is in free water.
    ds = uniform((0.0, 0.0), res=0.04).isel(lon=slice(None, None, 2))
    lon = np.arange(-1.0, 1.0 + 1e-9, 0.02)
    lat = np.arange(-1.0, 1.0 + 1e-9, 0.02)
    lo, la = np.meshgrid(lon, lat)
    obs = xr.Dataset({"obstacle": (("lat", "lon"), (lo >= -0.005) & (np.abs(la) <= 0.5))},
                     coords={"lat": lat, "lon": lon})
    target = (-0.03, 0.0, 0.2)
    sol = solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obs)
    j = int(np.argmin(np.abs(sol.lat.values)))
    i = int(np.argmin(np.abs(sol.lon.values + 0.03)))
    assert sol.obstacle.values[j, i]  # the centre's solver cell is blocked ...
    west = (sol.lon.values < -0.1) & (sol.lon.values > -0.2)
    assert np.isfinite(sol.ttr_h.isel(time=0).values[j, west]).all()  # ... the rest reachable
    with pytest.raises(ValueError, match="inside an obstacle"):  # a centre on land still fails
        solve_mtr(ds, (0.3, 0.0, 0.2), u_max_mps=U_MAX, obstacles=obs)
