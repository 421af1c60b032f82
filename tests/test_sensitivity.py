"""The sensitivity study's pieces (issue 22): scaled forecast error, finer planning grids,
the truth without tides, feasible starts, the paired and unpaired tests, and the study
flown on a small analytic world.

The world: a double gyre of 0.3 m/s (three times the thrust) with an island; its
forecast another double gyre (twice the oscillation) at 70 % speed plus a uniform
drift, so that the error is no linear map of the truth (the vector correlation, blind
to those, sees it).
"""

import numpy as np
import pandas as pd
import pytest
import xarray as xr
from scipy.stats import binom
from test_benchmark import REGION, TIMES
from test_benchmark import world as benchmark_world

from strandrisk.fields.forecast_variants import RefinedForecast, ScaledForecastError, truth_at
from strandrisk.fields.sources import DatasetSource, PersistenceSource
from strandrisk.ocean import analytic
from strandrisk.ocean import forecast_error as fe
from strandrisk.reach.reachability import solve_mtr
from strandrisk.study import sensitivity as sens
from strandrisk.study.benchmark import load_results
from strandrisk.study.missions import MissionSettings, generate_missions

DRIFT_MPS = (0.05, -0.03)
MISSIONS = MissionSettings(n_missions=3, seed=1, region=REGION, period_start="2022-01-01",
                           period_end="2022-01-04", horizon_h=48.0, ttr_min_h=20.0,
                           ttr_max_h=40.0, box_half_deg=1.25, obstacle_max_deg=1.5,
                           boundary_margin_deg=0.3)


def world():
    truth = analytic.double_gyre(0.3, region=REGION, resolution_deg=1 / 12, times=TIMES)
    forecast = analytic.double_gyre(0.3, epsilon=0.5, region=REGION, resolution_deg=1 / 12,
                                    times=TIMES)
    for name, drift in zip(("u", "v"), DRIFT_MPS, strict=True):
        forecast[name] = forecast[name] * np.float32(0.7) + np.float32(drift)
    obstacles = benchmark_world()[1]  # test_benchmark's island, on the same region
    return DatasetSource(truth, forecast, horizon=np.timedelta64(48, "h")), obstacles


@pytest.fixture(scope="module")
def small_world():
    return world()


ISSUED = np.datetime64("2022-01-02T00")
BOX = (-117.0, -115.0, 31.0, 33.0)


@pytest.mark.parametrize("scale", [0.0, 0.5, 1.0, 2.0, 3.7])
def test_the_scaled_forecast_carries_exactly_s_times_the_error(small_world, scale):
    source, _ = small_world
    own = source.forecast(ISSUED, BOX)
    fc = ScaledForecastError(source, scale).forecast(ISSUED, BOX)
    truth = truth_at(own, source)
    for name in ("u", "v"):
        err = fc[name].values.astype(float) - truth[name].values
        own_err = own[name].values.astype(float) - truth[name].values
        np.testing.assert_allclose(err, scale * own_err, atol=2e-7 * max(scale, 1.0) + 1e-7)
    if scale == 1.0:  # the source's own forecast, untouched
        xr.testing.assert_identical(fc, own)
    # the RMSE against the truth is s times the source's, at every lead
    r = [fe.rmse(fc.u[k], fc.v[k], truth.u[k], truth.v[k]) for k in range(fc.sizes["time"])]
    r1 = [fe.rmse(own.u[k], own.v[k], truth.u[k], truth.v[k]) for k in range(own.sizes["time"])]
    np.testing.assert_allclose(r, scale * np.asarray(r1), rtol=1e-5, atol=1e-7)


def test_a_negative_or_nan_scale_is_refused(small_world):
    source, _ = small_world
    for bad in (-0.5, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="forecast error scale must be a finite number >= 0"):
            ScaledForecastError(source, bad)


def test_scaled_persistence_is_the_truth_at_zero_and_persistence_at_one():
    truth = analytic.double_gyre(0.3, region=REGION, resolution_deg=1 / 8,
                                 times=np.arange(np.datetime64("2022-01-01"),
                                                 np.datetime64("2022-01-12"),
                                                 np.timedelta64(1, "D")))
    source = PersistenceSource(truth)
    issued = np.datetime64("2022-01-03T00", "s")
    zero = ScaledForecastError(source, 0.0).forecast(issued, BOX)
    want = truth.sel(time=zero.time).sel(lon=zero.lon, lat=zero.lat)
    np.testing.assert_allclose(zero.u.values, want.u.values, atol=1e-7)
    held = ScaledForecastError(source, 1.0).forecast(issued, BOX)
    assert (held.u.values == held.u.values[:1]).all()  # the analysis held
    # past the truth's end the error is unknown: refused in one line
    late = source.issue_times[-2]
    with pytest.raises(ValueError, match="past the truth's end"):
        ScaledForecastError(source, 2.0).forecast(late, BOX)


def test_the_truth_on_another_grid_is_interpolated_linearly():
    """A forecast on its own grid (HYCOM over a Copernicus truth): a linear field comes
    back exactly."""
    lon = np.arange(-118.0, -113.99, 0.1)
    lat = np.arange(30.0, 34.01, 0.1)
    t = TIMES[:25]
    T, Y, X = np.meshgrid((t - t[0]) / np.timedelta64(1, "h"), lat, lon, indexing="ij")
    field = (0.01 * X + 0.02 * Y + 0.001 * T).astype("float32")
    from strandrisk.fields.schema import currents_dataset

    truth = currents_dataset(field, -field, t, lat, lon)
    src = DatasetSource(truth)
    flon, flat = np.arange(-117.03, -115.0, 0.07), np.arange(31.02, 33.0, 0.09)
    fc = currents_dataset(np.zeros((7, flat.size, flon.size), "float32"),
                          np.zeros((7, flat.size, flon.size), "float32"),
                          t[2:23:3] + np.timedelta64(30, "m"), flat, flon)
    tr = truth_at(fc, src)
    T2, Y2, X2 = np.meshgrid((fc.time.values - t[0]) / np.timedelta64(1, "h"), flat, flon,
                             indexing="ij")
    np.testing.assert_allclose(tr.u.values, 0.01 * X2 + 0.02 * Y2 + 0.001 * T2, atol=2e-5)


def test_the_refined_forecast_is_the_same_field_on_a_finer_grid(small_world):
    source, _ = small_world
    coarse = source.forecast(ISSUED, BOX)
    fine = RefinedForecast(source, 3).forecast(ISSUED, BOX)
    assert fine.sizes["lon"] == 3 * (coarse.sizes["lon"] - 1) + 1
    assert fine.sizes["lat"] == 3 * (coarse.sizes["lat"] - 1) + 1
    # on the coarse nodes it is the coarse field, between them its linear interpolation
    np.testing.assert_allclose(fine.u.values[:, ::3, ::3], coarse.u.values, atol=1e-6)
    mid = 0.5 * (coarse.u.values[:, :, :-1] + coarse.u.values[:, :, 1:])
    np.testing.assert_allclose(0.5 * (fine.u.values[:, ::3, 1:-1:3] + fine.u.values[:, ::3, 2::3]),
                               mid, atol=1e-6)
    assert ("land" in fine) == ("land" in coarse) and fine.attrs["grid_refinement"] == 3
    with pytest.raises(ValueError, match="whole number >= 1"):
        RefinedForecast(source, 0)


def test_a_finer_planning_grid_brings_the_time_to_reach_closer_to_the_closed_form():
    """Still water: the time to reach is (distance - radius) / thrust; the solve on the
    finer grid is no further from it (grid convergence of what the check relies on)."""
    truth = analytic.uniform_current(0.0, 0.0, region=(-117.0, -116.0, 31.0, 32.0),
                                     resolution_deg=1 / 12, times=TIMES[:49])
    src = DatasetSource(truth, horizon=np.timedelta64(48, "h"))
    target = (-116.5, 31.5, 0.1)
    errs = []
    for k in (1, 2):
        fc = RefinedForecast(src, k).forecast(TIMES[0])
        sol = solve_mtr(fc, target, u_max_mps=0.1, policy=False)
        ttr = sol.ttr_h.isel(time=0)
        X, Y = np.meshgrid(ttr.lon, ttr.lat)
        d_km = np.hypot((X - target[0]) * np.cos(np.radians(Y)), Y - target[1]) * 111.19
        exact = np.maximum(d_km - 0.1 * 111.19, 0.0) * 1000.0 / 0.1 / 3600.0
        ok = np.isfinite(ttr.values) & (exact > 5.0) & (exact < 30.0)
        errs.append(float(np.median(np.abs(ttr.values[ok] - exact[ok]))))
    assert errs[1] <= errs[0] + 1e-3, errs


def test_the_truth_without_tides_is_the_synthetic_ocean_without_its_tides():
    from strandrisk.ocean.synthetic import SyntheticOcean
    from strandrisk.ocean.tides import WithoutTides

    ocean = SyntheticOcean(seed=0)
    box = (-121.0, -120.0, 34.0, 35.0)  # a shelf: tides of several cm/s
    t0, t1 = np.datetime64("2022-03-01T00"), np.datetime64("2022-03-01T12")
    off = WithoutTides(ocean)
    xr.testing.assert_identical(off.hindcast(t0, t1, box), ocean.hindcast(t0, t1, box, tides=False))
    assert float(abs(ocean.hindcast(t0, t1, box).u - off.hindcast(t0, t1, box).u).max()) > 0.01
    xr.testing.assert_identical(off.forecast(t0, box), ocean.forecast(t0, box))
    # scaled on top of it: the error is against the tide-free truth
    zero = ScaledForecastError(off, 0.0).forecast(t0, box)
    np.testing.assert_allclose(zero.u.values,
                               ocean.hindcast(t0, zero.time.values[-1], box, tides=False).u.values,
                               atol=1e-6)


def test_tides_cannot_be_switched_off_in_real_currents(small_world):
    source, _ = small_world
    from strandrisk.ocean.tides import WithoutTides

    with pytest.raises(TypeError, match="no tides to switch off"):
        WithoutTides(source)
    with pytest.raises(ValueError, match="key 'sens_factors' asks for 'tides'"):
        sens.level_source(source, sens.Level("tides", "off", tides=False))


def test_feasible_starts_have_a_safe_route_and_obstacles_only_lengthen_trips(small_world):
    source, obstacles = small_world
    import dataclasses

    settings = dataclasses.replace(MISSIONS, feasible_with_obstacles=True, n_missions=2)
    missions = generate_missions(settings, source, obstacles, progress=False)
    for m in missions["mission"].values:
        row = missions.sel(mission=m)
        t0, tf = row.t_start.values, row.t_final.values
        box = (float(row.box_lon_min), float(row.box_lon_max), float(row.box_lat_min),
               float(row.box_lat_max))
        truth = source.hindcast(t0, tf, box)
        target = (float(row.target_lon), float(row.target_lat), 0.1)
        at = dict(lon=float(row.start_lon), lat=float(row.start_lat), method="nearest")
        with_obs = solve_mtr(truth, target, obstacles=obstacles, t_start=t0, t_end=tf,
                             policy=False).ttr_h.isel(time=0).sel(**at)
        free = solve_mtr(truth, target, t_start=t0, t_end=tf,
                         policy=False).ttr_h.isel(time=0).sel(**at)
        assert np.isfinite(with_obs) and settings.ttr_min_h <= with_obs <= settings.ttr_max_h
        assert float(with_obs) == pytest.approx(float(row.ttr_true_h))
        assert float(with_obs) >= float(free) - 1.0  # less a cell's crossing at most


def test_a_mission_set_left_empty_is_refused_naming_its_key(small_world, tmp_path):
    source, obstacles = small_world
    base = MissionSettings(**{**MISSIONS.__dict__, "obstacle_max_deg": 3.0, "max_tries": 5})
    # no target of this region lies 2.9 deg from the island
    settings = sens.SensitivitySettings(factors=("shore_distance",), n_missions=2,
                                        controllers=("MTR",), shore_min_deg=2.9)
    with pytest.raises(ValueError, match=r"mission set 'far_from_shore' is empty \(key "
                                         r"'sens_shore_min_deg'\)"):
        sens.draw_mission_sets(base, settings, source, obstacles, tmp_path, progress=False)
    assert not list(tmp_path.rglob("missions_far_from_shore*"))  # nothing half-written


@pytest.mark.parametrize("kwargs, key", [
    ({"scales": (0.0, -1.0)}, "sens_scales"),
    ({"factors": ("forecast_error", "weather")}, "sens_factors"),
    ({"factors": ()}, "sens_factors"),
    ({"n_missions": 0}, "sens_n_missions"),
    ({"short_ttr_min_h": 130.0}, "sens_short_ttr_h"),
])
def test_bad_settings_are_refused_naming_the_key(kwargs, key):
    with pytest.raises(ValueError, match=f"key '{key}'"):
        sens.SensitivitySettings(**kwargs)


def test_levels_share_the_papers_setting_and_put_the_scales_in_order():
    settings = sens.SensitivitySettings(scales=(2.0, 0.0))
    lv = sens.levels(MISSIONS, settings)
    assert settings.scales == (0.0, 1.0, 2.0)  # 1 is always flown
    assert [x.level for x in lv if x.factor == "forecast_error"] == ["0", "1", "2"]
    paper = {x.factor: x.level for x in lv if x.is_paper}
    assert paper == {"forecast_error": "1", "tides": "on",
                     "mission_length": "20-40 h in 48 h", "feasibility": "without obstacles",
                     "shore_distance": "0.025-1.5 deg"}
    assert {x.run for x in lv if x.is_paper} == {"paper_setting"}
    assert len({x.run for x in lv}) == 1 + 2 + 4  # two other scales, one per other factor


@pytest.mark.parametrize("b, c", [(0, 0), (3, 0), (5, 2), (1, 9), (12, 12)])
def test_mcnemar_is_the_exact_binomial_test_on_the_discordant_pairs(b, c):
    rng = np.random.default_rng(b * 100 + c)
    before = np.r_[np.ones(b, bool), np.zeros(c, bool), np.ones(7, bool), np.zeros(11, bool)]
    after = np.r_[np.zeros(b, bool), np.ones(c, bool), np.ones(7, bool), np.zeros(11, bool)]
    order = rng.permutation(before.size)
    p = sens.mcnemar_p(before[order], after[order])
    want = 1.0 if b + c == 0 else min(1.0, 2.0 * binom.cdf(min(b, c), b + c, 0.5))
    assert p == pytest.approx(want, rel=1e-9)


def test_the_two_proportion_test_is_the_pooled_z_test():
    from scipy.stats import norm

    k1, n1, k2, n2 = 12, 80, 4, 90
    pool = (k1 + k2) / (n1 + n2)
    z = (k1 / n1 - k2 / n2) / np.sqrt(pool * (1 - pool) * (1 / n1 + 1 / n2))
    assert sens.two_proportion_p(k1, n1, k2, n2) == pytest.approx(2 * norm.sf(abs(z)))
    assert sens.two_proportion_p(0, 50, 0, 60) == 1.0
    assert sens.two_proportion_p(50, 50, 60, 60) == 1.0


def _records(outcomes: dict) -> pd.DataFrame:
    """Records of levels {(factor, level, run, scale): {controller: [outcome per mission]}}."""
    rows = []
    for (f, lv, run, s), by in outcomes.items():
        for c, outs in by.items():
            rows += [{"mission": i, "controller": c, "outcome": o, "factor": f, "level": lv,
                      "run": run, "scale": s} for i, o in enumerate(outs)]
    return pd.DataFrame(rows)


def test_rates_and_effects_count_what_the_records_say():
    paper = ["success"] * 6 + ["stranded"] * 2 + ["timeout"] * 2
    perfect = ["success"] * 9 + ["timeout"]
    far = ["success"] * 3 + ["timeout"] * 2
    rec = _records({
        ("forecast_error", "0", "forecast_error=0", 0.0): {"MTR": perfect},
        ("forecast_error", "1", "paper_setting", 1.0): {"MTR": paper},
        ("shore_distance", "0.025-3 deg", "paper_setting", 1.0): {"MTR": paper},
        ("shore_distance", "1-3 deg", "shore_distance=1-3_deg", 1.0): {"MTR": far},
    })
    r = sens.rates(rec).set_index(["factor", "level"])
    assert r.loc[("forecast_error", "1"), "success_pct"] == 60.0
    assert r.loc[("forecast_error", "1"), "stranded_pct"] == 20.0
    assert r.loc[("shore_distance", "1-3 deg"), "n_missions"] == 5
    for o in sens.OUTCOMES:
        assert (r[f"{o}_pct_lo"] <= r[f"{o}_pct"]).all()
        assert (r[f"{o}_pct"] <= r[f"{o}_pct_hi"]).all()
    e = sens.effects(rec).set_index(["factor", "level"])
    assert len(e) == 2  # the paper's setting is the reference, not a row
    fc = e.loc[("forecast_error", "0")]
    assert fc["test"] == "McNemar exact" and fc["n_paper"] == 10
    assert fc["d_success_pts"] == pytest.approx(30.0)
    # discordant success pairs: missions 6-8 succeed only at s = 0 -> p = 2 * 0.5^3
    assert fc["p_success"] == pytest.approx(0.25)
    sh = e.loc[("shore_distance", "1-3 deg")]
    assert sh["test"] == "two-proportion z" and (sh["n_paper"], sh["n_level"]) == (10, 5)
    assert sh["p_success"] == pytest.approx(sens.two_proportion_p(3, 5, 6, 10))


def test_skill_by_scale_equals_the_skill_of_each_scaled_source(small_world):
    source, _ = small_world
    issues = source.issue_times[:2]
    table = sens.skill_by_scale(source, (0.0, 1.0, 2.0), issues, BOX, progress=False)
    for s in (1.0, 2.0):
        brute = fe.skill_table(ScaledForecastError(source, s), issues, BOX, progress=False)
        row = table[table.scale == s].iloc[0]
        assert row.rmse_mps == pytest.approx(brute.rmse_mps.mean(), rel=1e-6)
        near = brute.iloc[int((brute.lead_h - 71.0).abs().argmin())]  # 48-h forecasts here
        assert row.vc_71h == pytest.approx(near.vector_correlation, rel=1e-6)
    zero, one, two = (table[table.scale == s].iloc[0] for s in (0.0, 1.0, 2.0))
    assert zero.rmse_mps == pytest.approx(0.0, abs=1e-7) and zero.vc_71h == pytest.approx(2.0)
    assert two.rmse_mps == pytest.approx(2 * one.rmse_mps, rel=1e-5)
    assert two.vc_71h < one.vc_71h < zero.vc_71h


def test_skill_by_scale_on_a_cluster_is_the_serial_skill_bit_for_bit(small_world):
    # notebook 08 pools its forecasts on the Dask cluster: the sums run in the issues'
    # order whatever order the tasks finish in (bit for bit in one process; Dask's
    # worker processes run one BLAS thread, which moves the 15th digit)
    from dask.distributed import Client

    source, _ = small_world
    issues = source.issue_times[:3]
    args = (source, (0.0, 0.5, 2.0), issues, BOX)
    serial = sens.skill_by_scale(*args, progress=False)
    with Client(processes=False, n_workers=1, threads_per_worker=3,
                dashboard_address=None) as client:
        pooled = sens.skill_by_scale(*args, client=client, progress=False)
    pd.testing.assert_frame_equal(serial, pooled, check_exact=True)


def test_the_study_flies_every_level_pairs_its_missions_and_resumes(small_world, tmp_path):
    source, obstacles = small_world
    settings = sens.SensitivitySettings(factors=("forecast_error", "feasibility"),
                                        scales=(0.0, 1.0), n_missions=3,
                                        controllers=("MTR", "MTR-no-Obs"))
    rec = sens.run_study(MISSIONS, settings, source, obstacles, tmp_path, preset="t",
                         progress=False)
    folder = sens.study_folder(tmp_path, MISSIONS, settings)
    runs = sorted(p.name for p in folder.iterdir() if p.is_dir())
    assert runs == ["feasibility=with_obstacles", "forecast_error=0", "paper_setting"]
    fc = rec[rec.factor == "forecast_error"]
    # paired: the same missions at both scales
    assert set(fc[fc.level == "0"].mission) == set(fc[fc.level == "1"].mission)
    paper = rec[(rec.run == "paper_setting")]
    assert len(paper) == 2 * 2 * 3  # under each of the two factors
    # nobody arrives faster than thrust plus the fastest current (the kinematic bound)
    missions = xr.load_dataset(folder / "missions_paper.nc")
    speed = float(np.hypot(source.truth.u, source.truth.v).max()) + 0.1
    won = rec[rec.outcome == "success"].merge(missions.to_dataframe().reset_index(),
                                              on="mission")
    won = won[won.run != "feasibility=with_obstacles"]
    d_m = np.hypot((won.start_lon - won.target_lon) * np.cos(np.radians(won.target_lat)),
                   won.start_lat - won.target_lat) * 111_195.0 - 0.1 * 111_195.0
    hours = (pd.to_datetime(won.end_time) - pd.to_datetime(won.t_start)).dt.total_seconds() / 3600
    assert (hours >= d_m / speed / 3600.0 - 0.2).all()
    # resumed: a second call flies nothing new and returns the same records
    again = sens.run_study(MISSIONS, settings, source, obstacles, tmp_path, preset="t",
                           progress=False)
    cols = ["mission", "controller", "outcome", "end_time", "factor", "level"]
    pd.testing.assert_frame_equal(rec[cols], again[cols])
    assert len(load_results(folder / "paper_setting")) == 2 * 3
    # other settings start afresh beside it, never meeting these missions
    more = sens.SensitivitySettings(**{**settings.__dict__, "n_missions": 4})
    assert sens.study_folder(tmp_path, MISSIONS, more) != folder


# --- notebook 08 through the pipeline (conftest's shared smoke runs) ---------------------

RATE_COLUMNS = ["factor", "level", "controller", "n_missions"] + [
    f"{o}_pct{b}" for o in ("success", "stranded", "timeout") for b in ("", "_lo", "_hi")]


@pytest.mark.parametrize("fixture, subdir, factors", [
    ("smoke_run", "", sens.FACTORS),
    ("med2005_smoke_run", "med2005_smoke", ("forecast_error", "feasibility")),
])
def test_notebook_08_writes_its_products_under_their_fixed_names(request, fixture, subdir,
                                                                 factors):
    out, _ = request.getfixturevalue(fixture)
    folder = out / subdir
    table = pd.read_csv(folder / "sensitivity.csv")
    assert list(table.columns[:len(RATE_COLUMNS)]) == RATE_COLUMNS
    assert tuple(dict.fromkeys(table.factor)) == factors
    for o in ("success", "stranded", "timeout"):
        assert ((table[f"{o}_pct_lo"] <= table[f"{o}_pct"] + 1e-9)
                & (table[f"{o}_pct"] <= table[f"{o}_pct_hi"] + 1e-9)).all()
    assert (table[["success_pct", "stranded_pct", "timeout_pct"]].sum(axis=1) <= 100 + 1e-9).all()
    skill = pd.read_csv(folder / "sensitivity_skill.csv")
    assert list(skill.columns[:3]) == ["scale", "rmse_mps", "vc_71h"]
    zero, one = skill.set_index("scale").loc[0.0], skill.set_index("scale").loc[1.0]
    assert zero.rmse_mps == pytest.approx(0.0, abs=1e-6) and zero.vc_71h == pytest.approx(2.0)
    assert 0.0 < one.rmse_mps and one.vc_71h < 2.0
    effects = pd.read_csv(folder / "sensitivity_effects.csv")
    paired = effects.factor.isin(sens.PAIRED)
    assert (effects.test[paired] == "McNemar exact").all()
    assert (effects.test[~paired] == "two-proportion z").all()
    assert ((effects.p_success >= 0) & (effects.p_success <= 1)).all()
    perfect = pd.read_csv(folder / "sensitivity_perfect_forecast.csv")
    assert set(perfect.controller) == set(table.controller)
    assert (folder / "sensitivity_perfect_strandings.csv").is_file()
    for fig in ("fig_sensitivity_skill.png", "fig_sensitivity_factors.png"):
        assert (folder / fig).is_file()


def test_no_smoke_mission_of_any_level_arrives_faster_than_thrust_plus_the_fastest_current(
        smoke_run):
    """The kinematic bound on realistic inputs: the synthetic ocean, every level."""
    from strandrisk.ocean.synthetic import SyntheticOcean

    out, _ = smoke_run
    roots = list((out / "data").glob("sensitivity_smoke_*/study_*"))
    assert len(roots) == 1
    ocean = SyntheticOcean(seed=0)
    checked = 0
    for store in sorted(p for p in roots[0].iterdir() if (p / "store.json").is_file()):
        rec = load_results(store)
        missions = xr.load_dataset(store / "missions.nc").to_dataframe().reset_index()
        won = rec[rec.outcome == "success"].merge(missions, on="mission")
        for _, r in won.iterrows():
            box = (r.box_lon_min, r.box_lon_max, r.box_lat_min, r.box_lat_max)
            truth = ocean.hindcast(r.t_start, r.t_final, box,
                                   tides="tides=off" not in store.name)
            vmax = float(np.hypot(truth.u, truth.v).max()) + 0.1
            d_m = max(0.0, np.hypot((r.start_lon - r.target_lon) * np.cos(np.radians(r.target_lat)),
                                    r.start_lat - r.target_lat) * 111_195.0
                      - r.target_radius_deg * 111_195.0)
            hours = (pd.Timestamp(r.end_time) - pd.Timestamp(r.t_start)).total_seconds() / 3600
            assert hours >= d_m / vmax / 3600.0 - 10 / 60, (store.name, r.mission, r.controller)
            checked += 1
    assert checked > 0


def test_a_perfect_forecast_stranding_is_told_apart_and_flown_again(small_world):
    """The check of notebook 08: the safe-route solve for every stranding, the two
    flights (native and 2x finer planning grid) for the first ones, MTR's first."""
    from strandrisk.study import perfect_forecast as pf
    from strandrisk.study.benchmark import mission_rows

    source, obstacles = small_world
    missions = generate_missions(MISSIONS, source, obstacles, progress=False)
    rows = mission_rows(missions)
    stranded = pd.DataFrame({"mission": [rows[1]["mission"], rows[0]["mission"]],
                             "controller": ["Switch-MTR", "MTR"], "outcome": "stranded"})
    cases = pf.explain_strandings(stranded, {"paper": missions}, source, obstacles,
                                  limit=1, progress=False)
    assert [c["controller"] for c in cases] == ["MTR", "Switch-MTR"]  # MTR's first
    flown, checked = cases
    # drawn from the tube without obstacles, beside no shoal: both have a safe route
    for c in cases:
        m = rows[0] if c["mission"] == rows[0]["mission"] else rows[1]
        assert np.isfinite(c["start_ttr_h"])
        assert c["start_ttr_h"] >= m["ttr_true_h"] - 1.0  # obstacles only lengthen trips
    assert flown["native"] is not None and flown["refined"] is not None
    assert flown["native_outcome"] in ("success", "timeout", "stranded")
    assert flown["verdict"].split(":")[0] in ("numerics", "grazes obstacles")
    assert checked["native"] is None and checked["verdict"].startswith("a safe route exists")
    table = pf.strandings_table(cases)
    assert list(table.controller) == ["MTR", "Switch-MTR"]
    assert [c["mission"] for c in pf.shown_cases(cases)] == [flown["mission"]]
