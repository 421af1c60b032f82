"""The whole study in a region of a user's own, from files in the real layouts (issue 25).

The files are written (by `test_currents`' writers; the GEBCO one here) in the exact
layouts of ``../shared/DATA.md`` for a region outside both embedded extracts (the Gulf
of Mexico, 90W-84W, 25N-30.5N): a Copernicus hindcast (`utotal`/`vtotal`, `time, depth,
latitude, longitude`, lon -180..180, NaN on land, hourly), HYCOM FMRC forecast runs
(`water_u`/`water_v` int16, lon 0..360, one file per run with its `time_run`) and a
GEBCO 2022 elevation file (`elevation` int16 m on `lat, lon`). The geography and the
currents are made up (a coast in the north, a shelf, an island, a loop-current-like
gyre); what is tested is that a preset naming these files runs notebooks 01, 02, 04, 05
and 06 and `strandrisk benchmark` to the end, and that a region or period outside the
files is one line naming the key.
"""

import json
import subprocess
import sys

import netCDF4
import numpy as np
import pytest
from test_currents import _hours, write_copernicus, write_hycom

from strandrisk.repro import pipeline
from strandrisk.repro.preset_keys import PresetError
from strandrisk.repro.presets import load_preset

T0 = np.datetime64("2022-06-01T00", "ns")
HOUR = np.timedelta64(1, "h")
LON = np.round(np.arange(-90.0, -84.0 + 1e-9, 0.1), 6)
LAT = np.round(np.arange(25.0, 30.5 + 1e-9, 0.1), 6)
DAYS = 9


def _land(lon, lat):
    """The made-up coast (north of ~29.4 N, wavy), an island near 87 W, 27 N, and a
    patch at 85.5 W, 26 N where the archive has no velocity over deep water (GEBCO's
    depth there is 3 km: only the archive's NaN make it an obstacle)."""
    lo, la = np.meshgrid(lon, lat)
    coast = la > 29.4 + 0.3 * np.sin(np.deg2rad(60 * (lo + 90)))
    island = np.hypot(lo + 87.0, la - 27.0) < 0.25
    patch = np.hypot(lo + 85.5, la - 26.0) < 0.2
    return coast | island | patch


def _currents(lon, lat, t_h):
    """A gyre of ~0.4 m/s centred at 86.5 W, 26.5 N, breathing over the days."""
    lo, la = np.meshgrid(lon, lat)
    x, y = (lo + 86.5) * np.cos(np.deg2rad(26.5)), la - 26.5
    r2 = (x * x + y * y) / 1.5**2
    amp = 0.4 * (1.0 + 0.3 * np.sin(2 * np.pi * np.asarray(t_h)[:, None, None] / 96.0))
    u = -amp * y * np.exp(-r2) + 0.05
    v = amp * x * np.exp(-r2)
    return u, v


def write_copernicus_day(path, times):
    """The truth in the Copernicus layout (`test_currents.write_copernicus`)."""
    write_copernicus(path, lon=LON, lat=LAT, times=times, land=_land(LON, LAT),
                     uv=_currents(LON, LAT, _hours(times, T0)))


def write_hycom_run(path, run):
    """One forecast run in the HYCOM FMRC layout (`test_currents.write_hycom`): 5 days,
    3-hourly, weaker and offset against the truth (a forecast, not the truth)."""
    times = run + np.arange(0, 121, 3) * HOUR
    u, v = _currents(LON, LAT, _hours(times, T0))
    write_hycom(path, lon=LON % 360.0, lat=LAT, times=times, depth=(0.0,),
                land=_land(LON, LAT), run_time=run, uv=(0.8 * u + 0.03, 0.8 * v - 0.02))


def write_gebco(path):
    lon = np.round(np.arange(-91.0, -83.0 + 1e-9, 1 / 30), 6)
    lat = np.round(np.arange(24.0, 31.5 + 1e-9, 1 / 30), 6)
    lo, la = np.meshgrid(lon, lat)
    coast_lat = 29.4 + 0.3 * np.sin(np.deg2rad(60 * (lo + 90)))
    depth = np.clip(-120.0 - 900.0 * (coast_lat - la), -3500.0, None)  # a shelf, then deep
    z = np.where(la > coast_lat, 40.0, depth)
    z = np.where(np.hypot(lo + 87.0, la - 27.0) < 0.25, 15.0, z)
    with netCDF4.Dataset(path, "w") as nc:
        nc.createDimension("lat", len(lat))
        nc.createDimension("lon", len(lon))
        y = nc.createVariable("lat", "f8", ("lat",))
        y.setncatts({"standard_name": "latitude", "units": "degrees_north"})
        y[:] = lat
        x = nc.createVariable("lon", "f8", ("lon",))
        x.setncatts({"standard_name": "longitude", "units": "degrees_east"})
        x[:] = lon
        e = nc.createVariable("elevation", "i2", ("lat", "lon"))
        e.setncatts({"standard_name": "height_above_mean_sea_level", "units": "m"})
        e[:] = np.round(z).astype("i2")
        nc.setncatts({"title": "GEBCO 2022 Grid (layout of)", "Conventions": "CF-1.6"})


@pytest.fixture(scope="module")
def own_files(tmp_path_factory):
    root = tmp_path_factory.mktemp("gulf")
    (root / "copernicus").mkdir()
    (root / "hycom").mkdir()
    for day in range(DAYS):  # one file per day, as the Copernicus service delivers them
        times = T0 + (day * 24 + np.arange(24)) * HOUR
        write_copernicus_day(root / "copernicus" / f"cmems_uv_{day:02d}.nc", times)
        write_hycom_run(root / "hycom" / f"hycom_glby_{day:02d}.nc", T0 + day * 24 * HOUR)
    write_gebco(root / "gebco.nc")
    return root


PRESET = """\
# A region of a user's own: the Gulf of Mexico from their own files.
figures_subdir: gulf
notebooks: ["01", "02", "04", "05", "06"]
region: [-89.5, -84.5, 25.5, 30.0]
hindcast_paths: {root}/copernicus/*.nc
forecast_dir: {root}/hycom
elevation_path: {root}/gebco.nc
period_start: "2022-06-01"
period_end: "2022-06-09"
resolution_deg: 0.1
study_resolution_deg: 0.1
threshold_m: -150.0
switch_distance_km: 20.0
dpi: 60
mission_seed: 0
n_missions: 2
box_half_deg: 1.0
horizon_h: 48.0
ttr_min_h: 12.0
ttr_max_h: 40.0
skill_n_forecasts: 1
n_workers: 0
scheduler: ""
floater_seed: 0
n_floaters: 40
durations_days: [1, 2]
study_start: "2022-06-01T00:00"
study_end: "2022-06-08T00:00"
start_span_days: 4.0
field_step_h: 1.0
traj_step_h: 6.0
rate_bin_deg: 1.0
n_examples: 3
"""


def _preset(own_files, text=PRESET, name="gulf.yaml"):
    path = own_files / name
    path.write_text(text.format(root=own_files))
    return path


REGION = (-89.5, -84.5, 25.5, 30.0)


@pytest.fixture(scope="module")
def own_waters_run(own_files, tmp_path_factory):
    """The preset of one's own files through notebooks 01 02 04 05 06, once (its tests
    share one xdist worker): the folder of the run."""
    out = tmp_path_factory.mktemp("own_waters_run")
    pipeline.run_pipeline(str(_preset(own_files)), figures_dir=out, progress=False)
    return out


@pytest.mark.xdist_group("own_waters_run")
def test_a_preset_of_ones_own_files_runs_the_study_through_the_notebooks(own_waters_run):
    records = json.loads((own_waters_run / "manifest.json").read_text())
    made = {r["notebook"] for r in records.values()}
    assert made == {"01_stranding_study.ipynb", "02_obstacles.ipynb", "04_missions.ipynb",
                    "05_controller_benchmark.ipynb", "06_statistics.ipynb"}
    caption = (own_waters_run / "gulf" / "table1.md").read_text()
    assert "REAL hindcast" in caption and "copernicus" in caption and "hycom" in caption


@pytest.mark.xdist_group("own_waters_run")
def test_the_missions_and_obstacles_are_the_users_own(own_waters_run):
    # the missions lie in the user's region, and the obstacles are the user's GEBCO's
    # plus the archive's land (island cells have no velocity)
    import xarray as xr

    out = own_waters_run / "gulf"
    with xr.open_dataset(out / "missions.nc") as ms:
        assert ((ms.start_lon >= REGION[0]) & (ms.start_lon <= REGION[1])).all()
        assert ((ms.start_lat >= REGION[2]) & (ms.start_lat <= REGION[3])).all()
    with xr.open_dataset(out / "data" / "obstacles_gulf.nc") as ob:  # notebook 02's
        assert ob.attrs["elevation_source"].endswith("gebco.nc")
        assert bool(ob.obstacle.sel(lon=-87.0, lat=27.0, method="nearest"))  # the island
        assert not bool(ob.obstacle.sel(lon=-86.5, lat=26.0, method="nearest"))  # open sea


@pytest.mark.xdist_group("own_waters_run")
def test_every_figure_of_ones_own_waters_shows_them_and_reads_cleanly(own_waters_run):
    # issue 24's render checks, on the user's region
    from strandrisk.plotting.figure_file import read_record

    pngs = sorted((own_waters_run / "gulf").glob("*.png"))
    assert {"fig_missions_map.png", "stranding_rate_map.png", "fig_obstacles.png"} <= {
        p.name for p in pngs}
    for p in pngs:
        rec = read_record(p)
        assert rec is not None and rec["overlaps"] == [], (p.name, rec and rec["overlaps"])
        for m in rec["maps"]:
            e = m["extent"]
            assert (e[0] >= REGION[0] - 1e-6 and e[1] <= REGION[1] + 1e-6
                    and e[2] >= REGION[2] - 1e-6 and e[3] <= REGION[3] + 1e-6), (p.name, e)


def test_cells_without_a_velocity_in_the_archive_are_obstacles(own_files):
    from strandrisk.repro.scenario import from_preset

    ob = from_preset(str(_preset(own_files)))
    obstacles = ob.obstacles()
    at = dict(method="nearest")
    assert bool(obstacles.obstacle.sel(lon=-85.5, lat=26.0, **at))  # the archive's NaN patch
    assert float(obstacles.elevation_m.sel(lon=-85.5, lat=26.0, **at)) < -2000  # deep water
    assert not bool(obstacles.obstacle.sel(lon=-86.5, lat=26.0, **at))
    assert "no velocity in the hindcast" in str(obstacles.attrs)


def test_the_benchmark_command_takes_the_same_preset(own_files, tmp_path):
    preset = _preset(own_files)
    r = subprocess.run([sys.executable, "-m", "strandrisk.cli", "benchmark", "--preset",
                        str(preset), "--results", str(tmp_path / "store"), "--scheduler",
                        "serial", "--controllers", "MTR", "Floating"],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "4 records" in r.stdout


@pytest.mark.parametrize("change, key", [
    ("region: [-95.0, -84.5, 25.5, 30.0]", "region"),
    ("period_start: \"2022-05-01\"", "period_start"),
    ("study_end: \"2022-07-01T00:00\"", "study_end"),
])
def test_a_region_or_period_outside_the_files_is_one_line(own_files, change, key):
    key0 = change.split(":")[0]
    text = "\n".join(change if line.startswith(key0 + ":") else line
                     for line in PRESET.splitlines())
    path = _preset(own_files, text, f"bad_{key}.yaml")
    with pytest.raises(PresetError) as err:
        load_preset(str(path))
    assert f"key '{key}'" in str(err.value) and "\n" not in str(err.value)
    assert "is outside" in str(err.value)


def test_a_region_outside_the_embedded_extracts_needs_an_elevation_file(own_files):
    text = "\n".join(line for line in PRESET.splitlines()
                     if not line.startswith("elevation_path"))
    path = _preset(own_files, text, "no_elevation.yaml")
    with pytest.raises(PresetError, match="key 'region' .* outside the embedded elevation "
                       "extracts .* set elevation_path"):
        load_preset(str(path))


def test_without_forecasts_the_plans_use_persistence_of_the_hindcast(own_files):
    from strandrisk.fields.currents import FileCurrentSource
    from strandrisk.repro.scenario import Scenario

    src = FileCurrentSource(str(own_files / "copernicus" / "*.nc"), persistence=True)
    issued = T0 + 30 * HOUR
    box = (-88.0, -86.0, 26.0, 27.5)
    fc = src.forecast(issued, box)
    assert fc.attrs["forecast_kind"] == "persistence of the hindcast"
    assert np.datetime64(fc.attrs["forecast_issued"]) == T0 + 24 * HOUR  # the day's run
    u = fc.u.values
    assert (u == u[:1]).all() and fc.sizes["time"] == 121  # held over 5 days, hourly
    truth = src.hindcast(T0 + 24 * HOUR, T0 + 24 * HOUR, box).u.sel(time=T0 + 24 * HOUR)
    np.testing.assert_array_equal(u[0], truth.values)
    later = src.hindcast(T0 + 48 * HOUR, T0 + 48 * HOUR, box).u.sel(time=T0 + 48 * HOUR)
    assert not np.allclose(later.values, truth.values)  # the truth moves on; the plan not
    label = Scenario(name="x", region=(-89.5, -84.5, 25.5, 30.0),
                     hindcast_paths=str(own_files / "copernicus" / "*.nc"),
                     elevation_path=str(own_files / "gebco.nc")).data_label
    assert "persistence forecasts" in label and "REAL hindcast" in label


_TWO_THREADS = """
import sys, threading, time
import numpy as np
from strandrisk.fields.currents import FileCurrentSource
root, seconds = sys.argv[1], float(sys.argv[2])
src = FileCurrentSource(root + "/copernicus/*.nc", root + "/hycom")
t0, hour = src.start, np.timedelta64(1, "h")
region = (-88.0, -86.0, 26.0, 28.0)
go, n, errors = threading.Barrier(2), [0, 0], []
def truth():  # the simulator's prefetch thread: the next window of the truth
    go.wait()
    stop, k = time.time() + seconds, 0
    while time.time() < stop:
        ds = src.hindcast(t0 + (k % 150) * hour, t0 + (k % 150 + 24) * hour, region)
        ds["u"].values, ds["v"].values
        # and a run opening its archive (a second source: another notebook's kernel)
        FileCurrentSource(root + "/copernicus/*.nc", root + "/hycom").start
        n[0], k = n[0] + 1, k + 7
def plan():  # the controller in the main thread: the day's forecast run
    go.wait()
    stop, k = time.time() + seconds, 0
    while time.time() < stop:
        src.forecast(t0 + (k % 8) * 24 * hour + 3 * hour, region).load()
        n[1], k = n[1] + 1, k + 1
def guarded(f):
    def run():
        try:
            f()
        except BaseException as err:  # an HDF error raised in a thread, not a crash
            errors.append(repr(err))
    return run
threads = [threading.Thread(target=guarded(f)) for f in (truth, plan)]
[t.start() for t in threads]
[t.join() for t in threads]
print(n)
sys.exit(1 if errors else 0)
"""


def test_two_threads_read_the_truth_and_open_forecast_runs_without_a_crash(own_files):
    # The simulator reads the next truth window in a thread while the controller opens
    # the day's forecast run: netCDF-C / HDF5 are not thread-safe and xarray's locks
    # leave open_dataset partly unguarded (pydata/xarray#9779). Before the package's
    # one NetCDF lock (`strandrisk.fields.file_lock`) this killed a notebook kernel in
    # libhdf5 (a fresh clone's make test, 2026-12-25); two threads as here segfaulted
    # within seconds, 4 runs of 4. In a subprocess, so a crash is a failure, not a
    # dead test worker; an error raised in a thread exits 1.
    run = subprocess.run([sys.executable, "-c", _TWO_THREADS, str(own_files), "5"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, (run.returncode, run.stderr[-2000:])
    windows, forecasts = json.loads(run.stdout.strip().splitlines()[-1])
    assert windows >= 5 and forecasts >= 5, (windows, forecasts)  # both ran
