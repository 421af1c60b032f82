import numpy as np
import xarray as xr

from strandrisk.ocean import analytic as an
from strandrisk.sim.simulation import simulate
from strandrisk.study import stranding

T0 = an.DEFAULT_START
DAY = np.timedelta64(1, "D")


def world():
    ds = an.double_gyre(epsilon=0.25, resolution_deg=0.05,
                        times=(T0, T0 + 8 * DAY, np.timedelta64(6, "h")))
    lo, la = np.meshgrid(ds.lon.values, ds.lat.values)
    mask = (np.hypot(lo - 0.9, la + 0.3) < 0.2) | (np.hypot(lo + 1.0, la - 0.4) < 0.15)
    obst = xr.Dataset({"obstacle": (("lat", "lon"), mask)},
                      coords={"lat": ds.lat.values, "lon": ds.lon.values})
    return ds, obst


def test_one_long_run_answers_the_shorter_duration():
    ds, obst = world()
    s = stranding.StudySettings(n_floaters=300, seed=2, durations_days=(1, 4),
                                first_start="2022-01-01T00:00", start_span_days=2,
                                traj_step_h=0)
    r = stranding.run_study(ds, obst, s, region=(-1.9, 1.9, -0.9, 0.9), progress=False)
    lon0, lat0, t0 = stranding.sample_starts(obst, s, (-1.9, 1.9, -0.9, 0.9))
    np.testing.assert_array_equal(r.start_lon.values, lon0)
    short = simulate(ds, lon0, lat0, t0, duration=DAY, obstacles=obst,
                     region=(-1.9, 1.9, -0.9, 0.9), progress=False)
    lab = stranding.outcome_after(r, 1)
    np.testing.assert_array_equal(lab == "stranded", short.outcome.values == 2)
    np.testing.assert_array_equal(lab == "left_region", short.outcome.values == 3)
    assert (lab == "stranded").sum() > 0 and (lab == "left_region").sum() > 0

    tab = stranding.summarize(r, (1, 4))
    for _, g in tab.groupby("duration_days"):
        assert g["count"].sum() == 300  # every floater in exactly one class
    assert ((tab.ci_low <= tab.share) & (tab.share <= tab.ci_high)).all()
    # stopping is final: shares of stranded and left grow with the duration
    s1, s4 = (tab[(tab.outcome == "stranded") & (tab.duration_days == d)].share.item()
              for d in (1, 4))
    assert s4 >= s1
    rates = stranding.rate_map(r, 4, bin_deg=0.5, region=(-1.9, 1.9, -0.9, 0.9))
    assert int(rates["n"].sum()) == 300
    assert int(rates["count"].sum()) == int((stranding.outcome_after(r, 4) == "stranded").sum())
    d = stranding.drift_before_stranding(r)
    assert (d.path_km >= d.distance_km - 1e-6).all()  # a path is never shorter than its chord
    assert (d.days_to_strand <= 4).all()


def test_paper_shares_are_the_papers():
    assert stranding.PAPER_SHARES[10] == {"stranded": 0.0167, "left_region": 0.0178}
    assert stranding.PAPER_SHARES[90] == {"stranded": 0.0504, "left_region": 0.1875}


def test_study_on_a_real_layout_archive_and_its_period(tmp_path):
    # A Copernicus-layout hindcast (written as CMEMS does) through FileCurrentSource,
    # as notebook 01 runs it with ``hindcast_paths``; a study period outside the
    # archive is refused before anything runs, naming the file and its coverage.
    import re

    import pytest
    from tests.test_currents import write_copernicus

    from strandrisk.fields.currents import FileCurrentSource

    lon = np.float32(-10.0) + np.arange(49, dtype=np.float32) / np.float32(12.0)
    lat = np.float32(30.0) + np.arange(25, dtype=np.float32) / np.float32(12.0)
    times = np.datetime64("2022-01-01T00", "ns") + np.arange(0, 4 * 24 + 1, 3) * np.timedelta64(
        1, "h")
    path = write_copernicus(tmp_path / "cmems_hindcast.nc", lon=lon, lat=lat, times=times)
    src = FileCurrentSource(str(path))
    lo, la = np.meshgrid(lon.astype(float), lat.astype(float))
    obst = xr.Dataset({"obstacle": (("lat", "lon"), np.hypot(lo + 8.0, la - 31.0) < 0.3)},
                      coords={"lat": lat.astype(float), "lon": lon.astype(float)})
    s = stranding.StudySettings(n_floaters=60, seed=1, durations_days=(1, 2),
                                first_start="2022-01-01T00:00", start_span_days=1,
                                field_step_h=3.0, traj_step_h=0)
    r = stranding.run_study(src, obst, s, progress=False)
    assert r.sizes["particle"] == 60
    assert np.isin(r.outcome.values, [0, 2, 3]).all()
    moved = np.hypot(r.end_lon - r.start_lon, r.end_lat - r.start_lat)
    assert float(moved.max()) > 0.05  # the file's currents carried them
    late = stranding.StudySettings(n_floaters=60, seed=1, durations_days=(1, 2),
                                   first_start="2022-01-03T00:00", start_span_days=1)
    with pytest.raises(ValueError, match=re.escape("cmems_hindcast.nc covers 2022-01-01T00:00")):
        stranding.run_study(src, obst, late, progress=False)
