"""The real-currents case study (preset med2005): persistence forecasts, the preset's
one-line refusals, per-duration floater groups, and the products' own folder."""

import numpy as np
import pytest

from strandrisk.fields import embedded
from strandrisk.fields.currents import geostrophic_currents
from strandrisk.fields.sources import PersistenceSource
from strandrisk.ocean import forecast_error
from strandrisk.repro import pipeline, presets, scenario
from strandrisk.study import stranding


@pytest.fixture(scope="module")
def med_source():
    return PersistenceSource(geostrophic_currents(embedded.load_med_ssh()))


def test_persistence_holds_the_issue_day_for_five_days(med_source):
    issued = np.datetime64("2005-05-10")
    box = (10.0, 14.0, 36.0, 39.0)
    fc = med_source.forecast(issued, box)
    t = fc["time"].values
    assert t[0] == issued and t[-1] == issued + np.timedelta64(5, "D") and t.size == 6
    truth = med_source.hindcast(issued, issued, box).sel(time=issued)
    for k in range(t.size):
        np.testing.assert_array_equal(fc["u"].values[k], truth["u"].values)
        np.testing.assert_array_equal(fc["v"].values[k], truth["v"].values)
    assert "persistence" in fc.attrs["forecast_kind"]
    # the same box cut the same way: the box lies inside the cut's extent
    assert fc["lon"].values[0] <= box[0] and fc["lon"].values[-1] >= box[1]
    # persistence needs no future data: the last issue still has its 5 days
    last = med_source.forecast(med_source.issue_times[-1], box)
    assert last.sizes["time"] == 6
    with pytest.raises(ValueError, match="not an issue time"):
        med_source.forecast(issued + np.timedelta64(3, "h"), box)


def test_persistence_skill_grows_with_lead(med_source):
    issues = forecast_error.covered_issues(med_source, 6)
    assert issues.size == 6 and issues[-1] + np.timedelta64(5, "D") <= med_source.end
    table = forecast_error.skill_table(med_source, issues, (0.0, 20.0, 33.0, 42.0),
                                       progress=False)
    assert table.rmse_mps.iloc[0] == 0.0 and table.vector_correlation.iloc[0] == pytest.approx(2.0)
    assert np.all(np.diff(table.rmse_mps) > 0)  # error grows with lead
    assert np.all(np.diff(table.vector_correlation) < 0)
    assert (table.paper_hycom_rmse_mps_71h == 0.19).all()


def test_preset_mixing_regions_is_a_one_line_error():
    med = presets.load_preset("med2005")
    presets.check_preset(med, "med2005")  # as shipped: fine
    for key, value, match in (
        ("ocean_seed", 0, "key 'ocean_seed' belongs to the synthetic ocean"),
        ("ocean_region", [-160.0, -105.0, 15.0, 40.0], "key 'ocean_region' belongs"),
        ("region", [-160.0, -105.0, 15.0, 40.0], "key 'region' .* is outside"),
        ("period_start", "2022-01-01", "key 'period_start' 2022-01-01T00:00:00 is outside"),
        ("study_end", "2005-08-01", "key 'study_end' .* is outside"),
        ("hindcast_paths", "data/*.nc", "key 'hindcast_paths' sets another current source"),
    ):
        with pytest.raises(ValueError, match=match) as err:
            presets.check_preset({**med, key: value}, "med2005")
        assert "\n" not in str(err.value)
    # the other way round: the Mediterranean region on the synthetic ocean
    default = presets.load_preset("default")
    with pytest.raises(ValueError, match="key 'region' .* outside the synthetic ocean"):
        presets.check_preset({**default, "region": med["region"]}, "default")
    with pytest.raises(ValueError, match="key 'region' .* is outside"):
        scenario.Scenario(ssh_paths=med["ssh_paths"], region=(-20.0, 0.0, 30.0, 40.0))


def test_pipeline_refuses_a_mixed_preset_before_running(tmp_path):
    text = (presets.presets_dir() / "med2005.yaml").read_text() + "ocean_seed: 1\n"
    bad = tmp_path / "mixed.yaml"
    bad.write_text(text)
    with pytest.raises(ValueError, match="key 'ocean_seed' belongs to the synthetic ocean"):
        pipeline.run_pipeline(str(bad), figures_dir=tmp_path / "figs", progress=False)
    assert not (tmp_path / "figs").exists()  # nothing half-written


def test_scenario_of_med2005():
    cfg = scenario.from_preset("med2005")
    assert cfg.study_region == (-5.75, 36.75, 30.25, 45.75)
    assert "REAL" in cfg.data_label and "no tides" in cfg.data_label
    ms = cfg.mission_settings()
    assert ms.region == cfg.study_region and ms.period_start == "2005-04-01"
    assert cfg.n_missions >= 300


def test_study_groups_fit_the_period():
    s = stranding.StudySettings(n_floaters=10, durations_days=(10, 90),
                                first_start="2005-04-01T00:00", start_span_days=90.0,
                                study_end="2005-06-30T00:00")
    assert stranding.group_spans(s) == {10: 80.0, 90: 0.0}
    with pytest.raises(ValueError, match="a 95-day drift does not fit"):
        stranding.group_spans(stranding.StudySettings(durations_days=(95,),
                                                      first_start="2005-04-01",
                                                      study_end="2005-06-30"))


def test_med_study_groups_on_real_currents(med_source):
    from strandrisk.fields.bathymetry import load_obstacles

    region = (10.0, 20.0, 33.0, 40.0)
    obstacles = load_obstacles(region, resolution_deg=0.125)
    s = stranding.StudySettings(n_floaters=20, durations_days=(2, 5), seed=3,
                                first_start="2005-06-20T00:00", start_span_days=30.0,
                                study_end="2005-06-30T00:00", traj_step_h=0)
    r = stranding.run_study(med_source, obstacles, s, region=region, progress=False)
    assert r.sizes["particle"] == 40
    g = r["duration_group"].values
    t0 = r["start_time"].values
    last = np.datetime64("2005-06-30")
    for d in (2, 5):
        assert (t0[g == d] + np.timedelta64(d, "D") <= last).all()
    table = stranding.summarize(r, (2, 5))
    assert (table.groupby("duration_days")["n"].first() == 20).all()
    assert (table.ci_low <= table.share).all() and (table.share <= table.ci_high).all()


def test_add_obstacles_majority_on_a_half_offset_grid():
    import xarray as xr

    from strandrisk.fields.bathymetry import add_obstacles, distance_map_km

    lat = lon = np.arange(0.0, 2.01, 0.125)  # obstacle grid: multiples of 1/8
    ob = np.zeros((lat.size, lon.size), bool)
    ob[:, 0] = True
    obstacle = xr.DataArray(ob, coords={"lat": lat, "lon": lon}, dims=("lat", "lon"))
    obstacles = xr.Dataset({"obstacle": obstacle, "distance_km": distance_map_km(obstacle)})
    # data cells offset by half a cell (centres at odd sixteenths), no data east of 1.5
    dlat = dlon = np.arange(-0.0625, 2.07, 0.125)
    nodata = xr.DataArray(np.broadcast_to(dlon > 1.5, (dlat.size, dlon.size)),
                          coords={"lat": dlat, "lon": dlon}, dims=("lat", "lon"))
    out = add_obstacles(obstacles, nodata, "no data")
    added = out["added_obstacle"].values
    # cell centre 1.5 sits between data cells 1.4375 (data) and 1.5625 (none): mean 0.5
    assert added[:, lon >= 1.5 - 1e-9].all() and not added[:, lon < 1.5 - 1e-9].any()
    assert out["obstacle"].values[:, 0].all()
    assert float(out["distance_km"].sel(lat=1.0, lon=1.25)) == pytest.approx(
        0.25 * 111.195, rel=1e-3)
    assert out.attrs["added_obstacle_cells"] == int(added.sum())


def test_med2005_obstacles_sit_on_the_data_cells():
    from strandrisk.reach.reachability import regrid_obstacles

    cfg = scenario.from_preset("med2005")
    ob = cfg.obstacles()
    truth = cfg.source().truth
    lon, lat = truth["lon"].values, truth["lat"].values
    assert np.isin(np.round(ob["lon"].values, 6), np.round(lon, 6)).all()
    assert np.isin(np.round(ob["lat"].values, 6), np.round(lat, 6)).all()
    # the solver sees exactly these cells: regridding changes nothing
    sub = truth.sel(lon=slice(20.0, 28.0), lat=slice(34.0, 41.0))
    mine = ob["obstacle"].sel(lon=sub["lon"], lat=sub["lat"], method="nearest").values
    np.testing.assert_array_equal(regrid_obstacles(ob, sub["lat"].values, sub["lon"].values),
                                  mine)
    # no velocity -> obstacle (the Black Sea lies outside the Mediterranean product)
    assert bool(ob["obstacle"].sel(lon=34.0, lat=43.0, method="nearest"))
    assert ob.attrs["added_obstacle_cells"] > 0
