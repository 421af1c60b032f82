"""solve_mtr with a soft hazard (running cost 1 + w h): closed forms and invariants."""

import numpy as np
import pytest
import xarray as xr
from scipy import ndimage
from scipy.optimize import minimize_scalar

from strandrisk.fields import hazards
from strandrisk.fields.grid import M_PER_DEG
from strandrisk.ocean import analytic
from strandrisk.reach import hazard_cost
from strandrisk.reach.reachability import SolutionController, _mtr_kernel, solve_mtr

U = 1.0  # m/s: no current here, so the speed only scales time
RES = 0.025
BOX = (-1.0, 1.0, -1.0, 1.0)
T0 = np.datetime64("2022-01-01T00", "ns")
TIMES = (T0, T0 + np.timedelta64(3, "D"), np.timedelta64(6, "h"))
TARGET = (0.4, 0.5, 0.1)
CROSS_H = RES * M_PER_DEG / U / 3600.0  # hours to cross a cell


@pytest.fixture(scope="module")
def still():
    return analytic.uniform_current(0.0, 0.0, region=BOX, resolution_deg=RES, times=TIMES)


def south_half(ds, value=1.0):
    lat, lon = ds.lat.values, ds.lon.values
    return xr.DataArray(((lat[:, None] < 0) * np.ones(lon.size) * value).astype(np.float32),
                        dims=("lat", "lon"), coords={"lat": lat, "lon": lon}, name="hazard")


def snell(x0, y0, w, target=TARGET):
    """min_x [(1 + w) |(x - x0, a)| + dist((x, 0), disc)] / u in hours, and the argmin x."""
    tx, ty, r = target
    a = -y0 * M_PER_DEG

    def cost(x):
        inside = (1 + w) * np.hypot((x - x0) * M_PER_DEG, a)
        outside = max(np.hypot((tx - x) * M_PER_DEG, ty * M_PER_DEG) - r * M_PER_DEG, 0.0)
        return (inside + outside) / U / 3600.0

    res = minimize_scalar(cost, bounds=(-1, 1), method="bounded", options={"xatol": 1e-9})
    return res.fun, res.x, np.hypot((res.x - x0) * M_PER_DEG, a) / U / 3600.0


STARTS = [(-0.6, -0.6), (-0.3, -0.4), (0.0, -0.7), (0.5, -0.3), (-0.7, -0.2)]


def test_zero_weight_is_the_plain_solve_bit_for_bit(still):
    plain = solve_mtr(still, TARGET, u_max_mps=U)
    zero = solve_mtr(still, TARGET, u_max_mps=U, hazard=south_half(still), hazard_weight=0.0)
    for name in ("ttr_h", "value", "dvalue_dx", "dvalue_dy"):
        np.testing.assert_array_equal(zero[name].values, plain[name].values)
    np.testing.assert_array_equal(zero.cost_h.values, plain.ttr_h.values)
    # hours in hazard of the time-optimal route (a straight line): the closed form
    for x0, y0 in STARTS:
        _, _, _ = snell(x0, y0, 0.0)
        h = float(zero.hazard_h.sel(lon=x0, lat=y0, method="nearest").isel(time=0))
        _, _, inside_h = snell(x0, y0, 0.0)
        assert abs(h - inside_h) < CROSS_H, (x0, y0, h, inside_h)


@pytest.mark.parametrize("w", [0.5, 1.0, 2.0, 5.0])
def test_refraction_cost_matches_snells_law(still, w):
    sol = solve_mtr(still, TARGET, u_max_mps=U, hazard=south_half(still), hazard_weight=w)
    for x0, y0 in STARTS:
        exact, x_star, inside_h = snell(x0, y0, w)
        s = sol.sel(lon=x0, lat=y0, method="nearest").isel(time=0)
        err = float(s.cost_h) - exact
        # the grid target is conservative by up to ~a cell (as for the plain TTR)
        assert -0.25 * CROSS_H < err < CROSS_H, (w, x0, y0, err)
        assert abs(float(s.hazard_h) - inside_h) < 0.25 * CROSS_H, (w, x0, y0)
        np.testing.assert_allclose(float(s.ttr_h), float(s.cost_h) - w * float(s.hazard_h),
                                   atol=1e-3)


def test_refracted_route_crosses_the_edge_at_the_snell_point(still):
    from strandrisk.sim.simulation import simulate

    w = 2.0
    sol = solve_mtr(still, TARGET, u_max_mps=U, hazard=south_half(still), hazard_weight=w)
    lon0 = np.array([x for x, _ in STARTS])
    lat0 = np.array([y for _, y in STARTS])
    out = simulate(still, lon0, lat0, T0, duration=np.timedelta64(60, "h"), target=TARGET,
                   controller=SolutionController(sol), save_every=1, progress=False)
    assert (out.outcome.values == 1).all()
    for k, (x0, y0) in enumerate(STARTS):
        lon, lat = out.traj_lon.values[k], out.traj_lat.values[k]
        i = int(np.argmax(lat >= 0))  # first saved step north of the edge
        f = -lat[i - 1] / (lat[i] - lat[i - 1])
        x_cross = lon[i - 1] + f * (lon[i] - lon[i - 1])
        _, x_star, _ = snell(x0, y0, w)
        _, x_straight, _ = snell(x0, y0, 0.0)
        # within two cells of Snell's point, and clearly off the straight line's
        assert abs(x_cross - x_star) < 2 * RES, (x0, y0, x_cross, x_star)
        if abs(x_star - x_straight) > 6 * RES:
            assert abs(x_cross - x_star) < 0.3 * abs(x_star - x_straight)


#: One hazard time axis (every 15 min) for the time-varying tests: one compile for all.
HT_H = np.arange(0.0, 72.01, 0.25)


def timed_hazard(ds, h_t):
    """A (time, lat, lon) hazard on `HT_H` from an array of shape (len(HT_H), ny, nx)."""
    return xr.DataArray(np.broadcast_to(h_t, (HT_H.size, ds.sizes["lat"], ds.sizes["lon"]))
                        .astype(np.float32), dims=("time", "lat", "lon"),
                        coords={"time": T0 + (HT_H * 3600).astype("timedelta64[s]"),
                                "lat": ds.lat.values, "lon": ds.lon.values}, name="hazard")


def test_uniform_hazard_in_a_time_window_adds_w_times_the_overlap(still):
    plain = solve_mtr(still, TARGET, u_max_mps=U)
    # On [t1, t2] with t1, t2 midway between samples: the linear ramps are symmetric
    # about them, so the hazard's integral over a trip is the overlap (to < 0.03 h).
    t1, t2, w = 10.125, 30.125, 1.5
    on = ((HT_H >= t1) & (HT_H <= t2)).astype(np.float32)[:, None, None]
    sol = solve_mtr(still, TARGET, u_max_mps=U, hazard=timed_hazard(still, on),
                    hazard_weight=w)
    t_h = (sol.time.values - T0) / np.timedelta64(1, "h")
    ttr0 = plain.ttr_h.values
    ok = np.isfinite(ttr0) & (ttr0 > 0)
    # Away from the edges of the reachable set (2 cells, and arrivals 8 h before t_end:
    # the value jumps by the budget there, see strandrisk.reach.hazard_cost).
    core = np.stack([ndimage.binary_erosion(m, np.ones((5, 5), bool)) for m in ok])
    core &= t_h[:, None, None] + ttr0 <= t_h[-1] - 8.0
    overlap = np.clip(np.minimum(t2, t_h[:, None, None] + ttr0)
                      - np.maximum(t1, t_h[:, None, None]), 0.0, None)
    assert core.sum() > 100_000 and (overlap[core] > 0).mean() > 0.5
    # routes unchanged: the headings of the policy. Beyond 5 cells of the disc's edge
    # (measured max 4.5 deg); within them the signed-distance target's curved level sets
    # over a 4-cell disc turn headings by up to 6.3 deg, less than a cell of the route.
    ang = np.angle(np.exp(1j * (np.arctan2(sol.dvalue_dy.values, sol.dvalue_dx.values)
                                - np.arctan2(plain.dvalue_dy.values, plain.dvalue_dx.values))))
    edge = np.hypot(still.lon.values[None, :] - TARGET[0],
                    still.lat.values[:, None] - TARGET[1]) - TARGET[2]
    assert np.rad2deg(np.abs(ang[core & (edge[None] > 5 * RES)])).max() < 5.0
    # cost = ttr + w x overlap (measured with the signed-distance target: mean -0.015 h,
    # p99 0.63 h, max 1.17 h = 1.52 cells' crossing time)
    err = sol.cost_h.values[core] - (ttr0[core] + w * overlap[core])
    assert abs(err.mean()) < 0.05 and np.percentile(np.abs(err), 99) < CROSS_H
    assert np.abs(err).max() < 1.6 * CROSS_H
    # hours in hazard = the overlap, transported at first order (p99 0.77 h, max 1.3 h)
    e_h = sol.hazard_h.values[core] - overlap[core]
    assert abs(e_h.mean()) < 0.1 and np.percentile(np.abs(e_h), 99) < 1.1 * CROSS_H
    assert np.abs(e_h).max() < 2 * CROSS_H
    e_t = sol.ttr_h.values[core] - ttr0[core]
    assert abs(e_t.mean()) < 0.1 and np.percentile(np.abs(e_t), 99) < 1.5 * CROSS_H


def test_more_weight_never_adds_hazard_hours_or_reachable_starts(still):
    weights = (0.0, 0.5, 2.0, 8.0)
    sols = [solve_mtr(still, TARGET, u_max_mps=U, hazard=south_half(still), hazard_weight=w)
            for w in weights]
    for lo, hi in zip(sols[:-1], sols[1:], strict=True):
        a, b = lo.hazard_h.values, hi.hazard_h.values
        both = np.isfinite(a) & np.isfinite(b)
        # transported on the grid: within a quarter of a cell's crossing time
        assert (b[both] <= a[both] + 0.25 * CROSS_H).all()
        assert (b[both] < a[both] - CROSS_H).sum() > 100  # and it really does drop
        ra, rb = np.isfinite(lo.ttr_h.values), np.isfinite(hi.ttr_h.values)
        # The reachable set does not depend on the weight (exact problem); on the grid
        # the value jumps by the budget at its edge, smeared over a cell: any start that
        # only the heavier weight reaches lies next to the lighter weight's set.
        near = np.stack([ndimage.binary_dilation(m, np.ones((3, 3), bool)) for m in ra])
        assert not (rb & ~near).any()
        assert (ra & ~rb).sum() <= 0.05 * ra.sum()


def test_ship_zone_crossing_is_timed_like_the_brute_force_departure_delay(still):
    """A ship's zone passes the route's crossing of its lane: 1-D in y (uniform in x).

    A zone moving along the lane (x) blocks the crossing for the time it covers it:
    the band |y| <= r is hazardous during [ts - half, ts + half]. Waiting outside the band
    and crossing at full speed are then the candidate strategies: the brute force over
    departure delays (on the same gridded hazard: nearest cell in y, linear in time).
    """
    ds = still
    r, ts, half, w = 0.2, 20.0, 6.0, 4.0  # deg, h, h, weight
    ht, lat = HT_H, ds.lat.values
    h = ((np.abs(lat[None, :]) <= r) & (np.abs(ht[:, None] - ts) <= half)).astype(np.float32)
    hz = timed_hazard(ds, h[:, :, None])
    target = (0.0, 0.6, 0.1)
    plain = solve_mtr(ds, target, u_max_mps=U)
    sol = solve_mtr(ds, target, u_max_mps=U, hazard=hz, hazard_weight=w)
    deg_h = U * 3600.0 / M_PER_DEG

    def h_at(y, t):
        j = np.clip(np.rint((y - lat[0]) / RES).astype(int), 0, lat.size - 1)
        k = np.clip(np.searchsorted(ht, t, side="right") - 1, 0, ht.size - 2)
        a = np.clip((t - ht[k]) / (ht[k + 1] - ht[k]), 0, 1)
        return (1 - a) * h[k, j] + a * h[k + 1, j]

    for y0, timed in ((-0.8, True), (-0.7, True), (-0.6, True), (-0.5, True), (-0.4, False)):
        t_go = (target[1] - target[2] - y0) / deg_h  # the straight full-speed trip, h
        s = np.linspace(0.0, t_go, 2001)[None, :]
        delays = np.arange(0.0, 40.0, 0.02)[:, None]
        costs = delays[:, 0] + t_go + w * h_at(y0 + deg_h * s, delays + s).mean(axis=1) * t_go
        delays = delays[:, 0]
        k = int(np.argmin(costs))
        got = sol.sel(lon=0.0, lat=y0, method="nearest").isel(time=0)
        ttr0 = float(plain.ttr_h.sel(lon=0.0, lat=y0, method="nearest").isel(time=0))
        premium = float(got.cost_h) - ttr0  # the grid target's bias cancels
        # a departure delay is an admissible strategy: the optimum is never worse
        assert premium < costs[k] - t_go + 0.25, (y0, premium, costs[k] - t_go)
        if timed:  # here waiting pays, and waiting is the optimum: the route times it
            assert delays[k] > 5.0 and costs[0] - costs[k] > 10.0
            assert abs(premium - (costs[k] - t_go)) < 0.25, (y0, premium, costs[k] - t_go)
            assert abs(float(got.ttr_h) - ttr0 - delays[k]) < 1.5, (y0, float(got.ttr_h))
            assert float(got.hazard_h) < 0.5


def test_new_hazard_field_or_weight_does_not_recompile(still):
    solve_mtr(still, TARGET, u_max_mps=U, hazard=south_half(still), hazard_weight=1.0)
    n = _mtr_kernel._cache_size()
    n_h = hazard_cost._hazard_hours_kernel._cache_size()
    rng = np.random.default_rng(0)
    other = south_half(still).copy(data=rng.uniform(0, 1, south_half(still).shape)
                                   .astype(np.float32))
    sol = solve_mtr(still, (-0.3, 0.2, 0.15), u_max_mps=0.7, hazard=other, hazard_weight=3.0)
    assert _mtr_kernel._cache_size() == n
    assert hazard_cost._hazard_hours_kernel._cache_size() == n_h
    assert np.isfinite(sol.cost_h.values).any()


@pytest.mark.parametrize("case, match", [
    ("negative_weight", "hazard_weight must be >= 0"),
    ("nan_weight", "hazard_weight must be >= 0"),
    ("no_hazard", "needs a hazard"),
    ("above_one", r"in \[0, 1\]"),
    ("nan", "contains NaN"),
    ("other_grid", "does not cover the solver grid"),
    ("short_time", "do not cover the horizon"),
])
def test_bad_hazard_input_fails_before_compiling(case, match):
    ds = analytic.uniform_current(0.0, 0.0, region=(-0.5, 0.5, -0.5, 0.5), resolution_deg=0.1,
                                  times=TIMES)  # a grid no other test compiles
    hz = south_half(ds, 0.5)
    kw = dict(hazard=hz, hazard_weight=1.0)
    if case == "negative_weight":
        kw["hazard_weight"] = -0.5
    elif case == "nan_weight":
        kw["hazard_weight"] = float("nan")
    elif case == "no_hazard":
        kw["hazard"] = None
    elif case == "above_one":
        kw["hazard"] = hz + 0.7
    elif case == "nan":
        kw["hazard"] = hz.where(hz.lat < 0.3)
    elif case == "other_grid":
        kw["hazard"] = hz.assign_coords(lon=hz.lon + 0.3)
    elif case == "short_time":
        kw["hazard"] = hz.expand_dims(time=ds.time.values[:2])
    n = _mtr_kernel._cache_size()
    with pytest.raises(ValueError, match=match) as err:
        solve_mtr(ds, (0.0, 0.2, 0.15), u_max_mps=U, **kw)
    assert "\n" not in str(err.value)
    assert _mtr_kernel._cache_size() == n


def test_hazard_dataset_with_components_is_accepted(still):
    lat, lon = still.lat.values, still.lon.values
    comp = hazards.hazard_from_raster(south_half(still), name="south")
    ds = hazards.hazard_dataset(comp, hazards.garbage_patch(lat, lon, hazards.GarbagePatch(
        centre_lon=0.0, centre_lat=0.0, area_km2=2e4)))
    sol = solve_mtr(still, TARGET, u_max_mps=U, hazard=ds, hazard_weight=1.0)
    assert sol.attrs["hazard_components"] == "hazard_south hazard_patch"
    assert np.nanmax(sol.cost_h.values) > np.nanmax(sol.ttr_h.values)
