"""Missions, controllers and the resumable benchmark on a small analytic world.

The world: a uniform eastward current of 0.3 m/s (three times the thrust) with an
island downstream, over a 4 x 4 degree box; the forecast is the truth at 70 % speed.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from strandrisk.fields.bathymetry import load_obstacles
from strandrisk.fields.sources import DatasetSource
from strandrisk.ocean import analytic
from strandrisk.study import benchmark as bm
from strandrisk.study import controllers as ctl
from strandrisk.study.missions import MissionSettings, generate_missions, mission_box

REGION = (-118.0, -114.0, 30.0, 34.0)
TIMES = np.arange(np.datetime64("2022-01-01T00"), np.datetime64("2022-01-06T01"),
                  np.timedelta64(1, "h"))
SETTINGS = MissionSettings(n_missions=3, seed=1, region=REGION, period_start="2022-01-01",
                           period_end="2022-01-04", horizon_h=48.0, ttr_min_h=20.0,
                           ttr_max_h=40.0, box_half_deg=1.25, obstacle_max_deg=1.5,
                           boundary_margin_deg=0.3)
BENCH = bm.BenchmarkSettings(forecast_hours=48.0)


def world():
    truth = analytic.uniform_current(0.3, 0.0, region=REGION, resolution_deg=1 / 12,
                                     times=TIMES)
    forecast = truth.copy(deep=True)
    forecast["u"] = forecast["u"] * np.float32(0.7)
    lon = np.arange(REGION[0] - 0.5, REGION[1] + 0.5, 0.02)
    lat = np.arange(REGION[2] - 0.5, REGION[3] + 0.5, 0.02)
    r2 = (lon[None, :] + 115.8) ** 2 + (lat[:, None] - 32.0) ** 2
    z = -3000.0 + 3500.0 * np.exp(-r2 / 0.3 ** 2)  # island of radius ~0.14 deg
    elevation = xr.DataArray(z.astype("float32"), coords={"lat": lat, "lon": lon},
                             dims=("lat", "lon"), name="z", attrs={"units": "m"})
    obstacles = load_obstacles(REGION, elevation=elevation, cache=False)
    return DatasetSource(truth, forecast, horizon=np.timedelta64(48, "h")), obstacles


@pytest.fixture(scope="module")
def small_world():
    source, obstacles = world()
    missions = generate_missions(SETTINGS, source, obstacles, progress=False)
    return source, obstacles, missions


def test_missions_obey_the_generator_rules(small_world):
    source, obstacles, missions = small_world
    assert missions.sizes["mission"] == SETTINGS.n_missions
    assert (missions.ttr_true_h >= SETTINGS.ttr_min_h).all()
    assert (missions.ttr_true_h <= SETTINGS.ttr_max_h).all()
    d = missions.target_obstacle_distance_deg
    assert ((d >= SETTINGS.obstacle_min_deg) & (d <= SETTINGS.obstacle_max_deg)).all()
    assert ((missions.t_final - missions.t_start) == np.timedelta64(48, "h")).all()
    # Starts are upstream (west) of their targets in an eastward current.
    assert (missions.start_lon < missions.target_lon).all()
    # Same seed, same missions; boxes are fixed-size and inside the region.
    again = generate_missions(SETTINGS, source, obstacles, progress=False)
    xr.testing.assert_identical(missions, again)
    side = missions.box_lon_max - missions.box_lon_min
    assert np.allclose(side, 2 * SETTINGS.box_half_deg)
    assert (missions.box_lon_min >= REGION[0]).all() and (missions.box_lat_max <= REGION[3]).all()


def test_mission_box_is_shifted_not_clipped():
    b = mission_box(-117.9, 33.9, 1.0, REGION)
    assert (b.lon_min, b.lat_max) == (-118.0, 34.0)
    assert b.lon_max - b.lon_min == 2.0 and b.lat_max - b.lat_min == 2.0
    with pytest.raises(ValueError, match="does not fit"):
        mission_box(-116, 32, 3.0, REGION)


def test_unknown_controller_lists_valid_names():
    with pytest.raises(ValueError, match="unknown controller 'MTR2'; valid: MTR, Switch-MTR"):
        bm.BenchmarkSettings(controllers=("MTR2",))


def test_safety_switch_thrusts_away_from_obstacle(small_world):
    _, obstacles, _ = small_world
    dm = ctl.distance_map(obstacles)
    import jax.numpy as jnp

    # 0.2 deg west of the island centre (within 20 km of its edge): thrust points west.
    lon, lat = jnp.array([-116.0]), jnp.array([32.0])
    d_km = float(obstacles.distance_km.sel(lon=-116.0, lat=32.0, method="nearest"))
    assert 0 < d_km < 20
    ux, uy = ctl.switch_thrust(dm, 20.0, 0.1, lon, lat, jnp.array([0.1]), jnp.array([0.0]))
    assert float(ux[0]) < -0.09 and abs(float(uy[0])) < 0.03
    assert float(jnp.hypot(ux, uy)[0]) == pytest.approx(0.1, rel=1e-5)
    # Far away the planned thrust is kept; a negative threshold disables the switch.
    ux, uy = ctl.switch_thrust(dm, 20.0, 0.1, jnp.array([-117.5]), jnp.array([30.5]),
                               jnp.array([0.0]), jnp.array([0.1]))
    assert (float(ux[0]), float(uy[0])) == (0.0, pytest.approx(0.1))
    ux, _ = ctl.switch_thrust(dm, -1.0, 0.1, lon, lat, jnp.array([0.1]), jnp.array([0.0]))
    assert float(ux[0]) == pytest.approx(0.1)


def test_benchmark_records_and_shared_solves(small_world, tmp_path):
    source, obstacles, missions = small_world
    df = bm.run_benchmark(missions, source, obstacles, tmp_path / "store", preset="test",
                          settings=BENCH, progress=False)
    assert len(df) == SETTINGS.n_missions * len(ctl.CONTROLLERS)
    assert set(df.outcome) <= {"success", "stranded", "timeout", "left_region"}
    assert not df.duplicated(["mission", "controller"]).any()
    floating = df[df.controller == "Floating"]
    assert (floating.thrust_integral_m == 0).all()
    # Replanning at each daily issue while a vessel is under way: 1-3 solves per mission
    # over 48 h for each distinct (obstacles, disturbance), none once it has arrived; a
    # switch variant reuses its base controller's solves (charged to whichever of the
    # pair flies first: Switch-MTR-no-Obs before MTR-no-Obs).
    per = df.groupby("controller").n_solves.sum()
    assert per["Switch-MTR"] == 0 and per["MTR-no-Obs"] == 0 and per["Floating"] == 0
    n = SETTINGS.n_missions
    for name in ("MTR", "SmallDist-MTR", "Switch-MTR-no-Obs"):
        assert n <= per[name] <= 3 * n
    hours = (df.end_time - missions.t_start.to_series().reindex(df.mission).values)
    flown_days = hours.dt.total_seconds().to_numpy() / 86400.0
    mtr = (df.controller == "MTR").to_numpy()
    # at most one solve per issue time (00 UTC) passed while flying, plus the first
    assert (df.n_solves.to_numpy()[mtr] <= np.ceil(flown_days[mtr]) + 1).all()
    # Planned with obstacles, on a forecast that underestimates the current, MTR
    # strands no more often than MTR-no-Obs here.
    strand = df.groupby("controller").outcome.apply(lambda s: (s == "stranded").sum())
    assert strand["MTR"] <= strand["MTR-no-Obs"]


def test_store_refuses_other_preset(small_world, tmp_path):
    source, obstacles, missions = small_world
    one = bm.BenchmarkSettings(controllers=("Floating",), forecast_hours=48.0)
    bm.run_benchmark(missions, source, obstacles, tmp_path / "s", preset="a", settings=one,
                     progress=False)
    with pytest.raises(ValueError, match="different preset.*refusing to mix.*Start fresh"):
        bm.run_benchmark(missions, source, obstacles, tmp_path / "s", preset="b",
                         settings=one, progress=False)
    with pytest.raises(ValueError, match="not a results store"):
        bm.load_results(tmp_path)


KILL_SCRIPT = """
import sys
sys.path.insert(0, {tests!r})
import xarray as xr
import test_benchmark as t
from strandrisk.study import benchmark as bm
source, obstacles = t.world()
missions = xr.load_dataset({missions!r})
bm.run_benchmark(missions, source, obstacles, {store!r}, preset="kill", settings=t.BENCH,
                 progress=False)
"""

DETERMINISTIC = ["mission", "controller", "outcome", "end_time", "end_lon", "end_lat",
                 "min_distance_km", "time_near_obstacle_h", "thrust_integral_m", "n_solves"]


def test_killed_run_resumes_without_loss_or_duplicates(small_world, tmp_path):
    source, obstacles, missions = small_world
    path = tmp_path / "missions.nc"
    missions.to_netcdf(path)
    store = tmp_path / "killed"
    script = KILL_SCRIPT.format(tests=str(Path(__file__).parent), missions=str(path),
                                store=str(store))
    proc = subprocess.Popen([sys.executable, "-c", script], start_new_session=True)
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if list((store / "records").glob("m*.json")):
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done_after_kill = len(list((store / "records").glob("m*.json")))
    assert 1 <= done_after_kill < SETTINGS.n_missions
    assert not list((store / "records").glob("*.tmp"))  # nothing half-written is visible
    resumed = bm.run_benchmark(missions, source, obstacles, store, preset="kill",
                               settings=BENCH, progress=False)
    fresh = bm.run_benchmark(missions, source, obstacles, tmp_path / "fresh", preset="kill",
                             settings=BENCH, progress=False)
    assert len(resumed) == len(fresh) == SETTINGS.n_missions * len(ctl.CONTROLLERS)
    assert resumed[DETERMINISTIC].equals(fresh[DETERMINISTIC])
    # The record files themselves are bit-identical (timings live apart).
    for p in sorted((tmp_path / "fresh" / "records").glob("m*.json")):
        assert (store / "records" / p.name).read_bytes() == p.read_bytes()
    assert resumed[["planning_s", "simulate_s"]].notna().all().all()
    meta = json.loads((store / "store.json").read_text())
    assert meta["preset"] == "kill" and meta["code_version"] == bm.code_version()


def test_bad_missions_refused_before_running(small_world, tmp_path):
    source, obstacles, missions = small_world
    on_island = missions.copy(deep=True)
    on_island["start_lon"][1] = -115.8
    on_island["start_lat"][1] = 32.0
    with pytest.raises(ValueError, match=r"missions \[1\] start on an obstacle cell"):
        bm.run_benchmark(on_island, source, obstacles, tmp_path / "a", progress=False)
    late = missions.copy(deep=True)
    late["t_final"][0] = np.datetime64("2022-02-01T00", "ns")
    with pytest.raises(ValueError, match=r"missions \[0\] run outside the current source"):
        bm.run_benchmark(late, source, obstacles, tmp_path / "b", progress=False)
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_mission_settings_round_trip_through_attrs(small_world):
    _, _, missions = small_world
    assert MissionSettings.from_attrs(missions.attrs) == SETTINGS


def test_missions_and_records_equal_on_a_local_dask_cluster(small_world, tmp_path):
    import os

    import dask

    from strandrisk.study.cluster import local_client, trimming_workers

    source, obstacles, missions = small_world
    one = bm.BenchmarkSettings(controllers=("MTR", "Floating"), forecast_hours=48.0)
    client = local_client(1)
    try:
        # Dask's own default trims glibc's heap at 64 KiB in each worker, which flew the
        # benchmark 2.8x slower than in process; our workers keep glibc's default (and
        # the rest of Dask's worker environment, such as one OpenMP thread).
        assert dask.config.get("distributed.nanny.pre-spawn-environ")[
            "MALLOC_TRIM_THRESHOLD_"] == 65536
        (env,) = client.run(lambda: {k: os.environ.get(k) for k in
                                     ("MALLOC_TRIM_THRESHOLD_", "OMP_NUM_THREADS")}).values()
        assert env == {"MALLOC_TRIM_THRESHOLD_": os.environ.get("MALLOC_TRIM_THRESHOLD_"),
                       "OMP_NUM_THREADS": "1"}
        assert trimming_workers(client) == []
        on_dask = generate_missions(SETTINGS, source, obstacles, client=client,
                                    progress=False)
        df_dask = bm.run_benchmark(missions, source, obstacles, tmp_path / "d", settings=one,
                                   client=client, progress=False)
    finally:
        client.close()
    xr.testing.assert_identical(on_dask, missions)
    df = bm.run_benchmark(missions, source, obstacles, tmp_path / "s", settings=one,
                          progress=False)
    assert df_dask[DETERMINISTIC].equals(df[DETERMINISTIC])


def test_a_cluster_whose_workers_trim_the_heap_is_named_in_a_warning():
    # A user's scheduler with Dask's stock workers: connecting says which are slow, why
    # and where the docs say how to unset it.
    from dask.distributed import LocalCluster

    from strandrisk.study.cluster import dask_client

    with LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as stock:
        with pytest.warns(RuntimeWarning, match=r"1 worker\(s\) of tcp://127\.0\.0\.1:\d+ "
                                                r"trim glibc's heap .*docs/cluster-and"):
            client = dask_client(stock.scheduler_address)
        client.close()


def test_mission_period_is_cut_to_the_source_coverage(small_world):
    from strandrisk.study.missions import clip_period

    source, _, _ = small_world
    # The world's truth covers 2022-01-01 .. 2022-01-06 with 48 h forecasts.
    assert clip_period(SETTINGS, source) == SETTINGS  # already inside: unchanged
    wide = MissionSettings(**{**SETTINGS.__dict__, "period_start": "2021-12-01",
                              "period_end": "2022-02-01"})
    cut = clip_period(wide, source)
    assert (cut.period_start, cut.period_end) == ("2022-01-01T00", "2022-01-04T00")
    long = MissionSettings(**{**SETTINGS.__dict__, "horizon_h": 96.0})
    with pytest.raises(ValueError, match="too short for missions of 96 h"):
        clip_period(long, source)


def test_hj_controller_switches_to_the_new_forecast_at_its_issue_time(small_world):
    # A day-long planning window from 06 UTC holds the next day's 00 UTC issue: its plan
    # takes over at exactly that time inside the window, as an hourly replan would.
    import jax.numpy as jnp

    from strandrisk.reach.reachability import policy_thrust

    source, obstacles, missions = small_world
    m = bm.mission_rows(missions)[0]
    box = (m["box_lon_min"], m["box_lon_max"], m["box_lat_min"], m["box_lat_max"])
    target = (m["target_lon"], m["target_lat"], m["target_radius_deg"])
    cache = ctl.SolveCache(source, box, target, obstacles, u_max_mps=0.1)
    ctrl = ctl.HJController(ctl.controller_spec("MTR"), cache, ctl.distance_map(obstacles))
    assert ctrl.replan_interval == np.timedelta64(24, "h")  # the source issues daily
    t_ref = np.datetime64("2022-01-02T06", "s")
    p = ctrl.plan(t_ref, t_ref)
    assert float(p.switch_s) == 18 * 3600.0  # 2022-01-03T00
    lon = jnp.array([m["start_lon"]] * 2)
    lat = jnp.array([m["start_lat"]] * 2)
    t_s = jnp.array([18 * 3600.0 - 600.0, 18 * 3600.0])
    ux, uy = ctl.HJController.thrust(p, lon, lat, t_s)
    for k, plan in enumerate((p.plan, p.next_plan)):
        ex, ey = policy_thrust(plan, lon[k:k + 1], lat[k:k + 1], t_s[k:k + 1])
        assert (float(ux[k]), float(uy[k])) == (float(ex[0]), float(ey[0]))
    assert float(jnp.hypot(ux[0] - ux[1], uy[0] - uy[1])) > 0  # two different forecasts
    # A window that holds no new issue keeps one plan.
    q = ctrl.plan(np.datetime64("2022-01-03T00", "s"), t_ref)
    assert np.isinf(float(q.switch_s))


def test_hazard_mtr_and_exposure_records(small_world, tmp_path):
    from strandrisk.fields import hazards

    source, obstacles, missions = small_world
    missions = missions.isel(mission=slice(0, 1))
    lat, lon = obstacles.lat.values, obstacles.lon.values
    band = xr.DataArray(((np.abs(lat - 32.3) < 0.3)[:, None] * np.ones(lon.size))
                        .astype(np.float32), dims=("lat", "lon"),
                        coords={"lat": lat, "lon": lon}, name="hazard")
    hz = hazards.hazard_dataset(hazards.hazard_from_raster(band, name="band"))
    settings = bm.BenchmarkSettings(controllers=("MTR", "Hazard-MTR-w5", "Hazard-MTR"),
                                    forecast_hours=48.0, hazard_weight=0.0)
    df = bm.run_benchmark(missions, source, obstacles, tmp_path / "hz", preset="test",
                          settings=settings, progress=False, hazard=hz)
    for col in ("band_h", "band_km", "hazard_h", "hazard_km"):
        assert col in df and df[col].notna().all() and (df[col] >= 0).all()
    flown_h = (df.end_time - missions.t_start.to_series().reindex(df.mission).values
               ).dt.total_seconds().to_numpy() / 3600.0
    assert (df.band_h.to_numpy() <= flown_h + 1e-9).all()
    # km inside <= the most a vessel can sail in those hours (thrust + 0.3 m/s current)
    assert (df.band_km <= df.band_h * 3600 * 0.45 / 1000 + 1e-6).all()
    # weight 0 ("Hazard-MTR" with hazard_weight=0) flies exactly MTR (shared solves)
    mtr, h0 = df[df.controller == "MTR"], df[df.controller == "Hazard-MTR"]
    np.testing.assert_array_equal(mtr.end_lon.to_numpy(), h0.end_lon.to_numpy())
    np.testing.assert_array_equal(mtr.band_h.to_numpy(), h0.band_h.to_numpy())
    assert (h0.n_solves == 0).all()
    with pytest.raises(ValueError, match="unknown controller"):
        bm.BenchmarkSettings(controllers=("Hazard-MTR-w-1",))
    meets = hazards.route_meets_hazard(hz, missions.start_lon.values, missions.start_lat.values,
                                       missions.target_lon.values, missions.target_lat.values)
    assert meets["band"].dtype == bool and meets["band"].shape == (missions.sizes["mission"],)
