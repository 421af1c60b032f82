"""Readers of real current files and the file-backed current source.

The tests write small files in the exact HYCOM (GOFS 3.1 / ESPC) and Copernicus
(global analysis/forecast merged-uv) layouts with netCDF4 and read them back.
"""

import os

import dask.array
import netCDF4
import numpy as np
import pytest

from strandrisk.fields.currents import FileCurrentSource, issue_time, open_currents, unit_scale
from strandrisk.fields.schema import DIMS, check_currents

T0 = np.datetime64("2022-01-01T00", "ns")
HOUR = np.timedelta64(1, "h")


def truth_u(lon, lat, t_h):
    """Surface eastward velocity (m/s) the files encode, in wrapped lon [-180, 180)."""
    lon = (np.asarray(lon) + 180.0) % 360.0 - 180.0
    return 0.5 * np.sin(np.deg2rad(3 * lon)) * np.cos(np.deg2rad(2 * lat)) + 0.01 * t_h


def truth_v(lon, lat, t_h):
    lon = (np.asarray(lon) + 180.0) % 360.0 - 180.0
    return 0.3 * np.cos(np.deg2rad(5 * lon)) - 0.002 * lat - 0.005 * t_h


def _hours(times, epoch):
    return (np.asarray(times, "datetime64[ns]") - np.datetime64(epoch, "ns")) / HOUR


def _fields(lon, lat, times, depth, land, nan_once, uv=None):
    """(time, depth, lat, lon) velocities: ``truth_u``/``truth_v``, or the surface
    fields ``uv`` (each (time, lat, lon)), deeper levels differing, NaN on ``land``."""
    t_h = _hours(times, T0)[:, None, None, None]
    k = np.arange(len(depth))[None, :, None, None]
    lo, la = np.meshgrid(lon, lat)
    if uv is None:
        uv = truth_u(lo, la, t_h[:, 0]), truth_v(lo, la, t_h[:, 0])
    u = np.asarray(uv[0])[:, None] + 0.2 * k  # deeper levels differ: surface must be chosen
    v = np.asarray(uv[1])[:, None] - 0.1 * k
    u = np.array(np.broadcast_to(u, (len(times), len(depth), len(lat), len(lon))))
    v = np.array(np.broadcast_to(v, u.shape))
    if land is not None:
        u[:, :, land] = np.nan
        v[:, :, land] = np.nan
    if nan_once is not None:  # a cell NaN at one time only: filled, but not land
        i, j = nan_once
        u[0, :, i, j] = np.nan
        v[0, :, i, j] = np.nan
    return u, v


def write_hycom(path, *, lon=None, lat=None, times=None, depth=(0.0, 2.0, 4.0), land=None,
                nan_once=None, units="m/s", run_time=None, global_attrs=None,
                scale=1.0, names=("water_u", "water_v"), u_override=None,
                standard_names=("eastward_sea_water_velocity", "northward_sea_water_velocity"),
                uv=None):
    """A HYCOM GOFS 3.1 style file: int16 water_u/water_v, lon 0..360, NaN land.

    ``uv``: the surface velocities (each (time, lat, lon)) instead of ``truth_u/v``.
    """
    lon = np.arange(200.0, 206.0 + 1e-9, 0.5) if lon is None else np.asarray(lon)
    lat = np.arange(20.0, 23.0 + 1e-9, 0.5) if lat is None else np.asarray(lat)
    times = T0 + np.arange(6) * 3 * HOUR if times is None else np.asarray(times, "datetime64[ns]")
    u, v = _fields(lon, lat, times, depth, land, nan_once, uv)
    if u_override is not None:
        u = u_override
    with netCDF4.Dataset(path, "w") as nc:
        nc.createDimension("time", None)
        nc.createDimension("depth", len(depth))
        nc.createDimension("lat", len(lat))
        nc.createDimension("lon", len(lon))
        t = nc.createVariable("time", "f8", ("time",))
        t.setncatts({"long_name": "Valid Time", "units": "hours since 2000-01-01 00:00:00",
                     "time_origin": "2000-01-01 00:00:00", "calendar": "gregorian",
                     "axis": "T"})
        t[:] = _hours(times, "2000-01-01")
        d = nc.createVariable("depth", "f8", ("depth",))
        d.setncatts({"long_name": "Depth", "standard_name": "depth", "units": "m",
                     "positive": "down", "axis": "Z"})
        d[:] = depth
        y = nc.createVariable("lat", "f8", ("lat",))
        y.setncatts({"long_name": "Latitude", "units": "degrees_north", "axis": "Y"})
        y[:] = lat
        x = nc.createVariable("lon", "f8", ("lon",))
        x.setncatts({"long_name": "Longitude", "units": "degrees_east", "axis": "X"})
        x[:] = lon
        for name, data, std in ((names[0], u, standard_names[0]),
                                (names[1], v, standard_names[1])):
            var = nc.createVariable(name, "i2", ("time", "depth", "lat", "lon"),
                                    fill_value=np.int16(-30000))
            var.setncatts({"long_name": f"{name} velocity", "standard_name": std,
                           "units": units, "scale_factor": np.float32(0.001),
                           "add_offset": np.float32(0.0), "NAVO_code": 17})
            var[:] = np.ma.array(np.nan_to_num(data / scale), mask=np.isnan(data))
        if run_time is not None:
            r = nc.createVariable("time_run", "f8", ())
            r.setncatts({"units": "hours since 2000-01-01 00:00:00",
                         "standard_name": "forecast_reference_time"})
            r.assignValue(_hours(np.datetime64(run_time, "ns"), "2000-01-01"))
        nc.setncatts({"Conventions": "CF-1.6 NAVO_netcdf_v1.1",
                      "institution": "Naval Oceanographic Office", **(global_attrs or {})})
    return path


def write_copernicus(path, *, lon=None, lat=None, times=None, names=("utotal", "vtotal"),
                     units="m s-1", scale=1.0, land=None, extra_uo=False, uv=None):
    """A CMEMS global merged-uv style file: float32 axes, lon -180..180, NaN land.

    ``uv``: the surface velocities (each (time, lat, lon)) instead of ``truth_u/v``.
    """
    lon = (np.float32(-10.0) + np.arange(25, dtype=np.float32) / np.float32(12.0)
           if lon is None else np.asarray(lon, np.float32))
    lat = (np.float32(30.0) + np.arange(13, dtype=np.float32) / np.float32(12.0)
           if lat is None else np.asarray(lat, np.float32))
    times = T0 + np.arange(5) * HOUR if times is None else np.asarray(times, "datetime64[ns]")
    depth = np.array([0.494025, 1.541375], np.float32)
    u, v = _fields(lon.astype(np.float64), lat.astype(np.float64), times, depth, land, None,
                   uv)
    with netCDF4.Dataset(path, "w") as nc:
        for dim, n in (("time", len(times)), ("depth", 2), ("latitude", len(lat)),
                       ("longitude", len(lon))):
            nc.createDimension(dim, n)
        t = nc.createVariable("time", "f8", ("time",))
        t.setncatts({"units": "hours since 1950-01-01", "standard_name": "time",
                     "calendar": "gregorian", "axis": "T"})
        t[:] = _hours(times, "1950-01-01")
        for name, vals, std, un in (("depth", depth, "depth", "m"),
                                    ("latitude", lat, "latitude", "degrees_north"),
                                    ("longitude", lon, "longitude", "degrees_east")):
            var = nc.createVariable(name, "f4", (name,))
            var.setncatts({"standard_name": std, "units": un})
            var[:] = vals
        pairs = [(names, scale, units)]
        if extra_uo:
            pairs.append((("uo", "vo"), 1.0, "m s-1"))
        for (un_, vn_), sc, unit in pairs:
            for name, data, std in ((un_, u, "eastward_sea_water_velocity"),
                                    (vn_, v, "northward_sea_water_velocity")):
                var = nc.createVariable(name, "f4", ("time", "depth", "latitude", "longitude"),
                                        fill_value=np.float32(np.nan))
                var.setncatts({"standard_name": std, "units": unit})
                # uo/vo deliberately differ from utotal/vtotal (no tides): +1 m/s.
                var[:] = (data / sc + (1.0 if un_ == "uo" and extra_uo else 0.0)).astype("f4")
    return path


def expected(ds):
    t_h = _hours(ds.time.values, T0)[:, None, None]
    lo, la = np.meshgrid(ds.lon.values, ds.lat.values)
    return truth_u(lo, la, t_h), truth_v(lo, la, t_h)


# ------------------------------------------------------------------------- readers
def test_hycom_layout_read_back(tmp_path):
    land = np.zeros((7, 13), bool)
    land[2:4, 5:9] = True
    path = write_hycom(tmp_path / "hycom_glby_2022010100.nc", land=land, nan_once=(5, 1))
    ds = open_currents(path)
    check_currents(ds, "hycom")  # with the NaN check: land was filled
    assert ds.u.dims == DIMS and ds.u.dtype == np.float32 and ds.v.dtype == np.float32
    assert ds.attrs["layout"] == "hycom" and ds.attrs["depth_m"] == 0.0
    assert ds.attrs["source_files"] == str(path)
    # lon 200..206 (0..360) -> -160..-154, ascending.
    np.testing.assert_allclose(ds.lon.values, np.arange(-160.0, -154.0 + 1e-9, 0.5))
    eu, ev = expected(ds)
    sea = ~land
    sea[5, 1] = False  # NaN at the first time only (checked below)
    # int16 with scale_factor 0.001: half a count of rounding.
    assert np.max(np.abs(ds.u.values - eu)[:, sea]) < 5.1e-4
    assert np.max(np.abs(ds.v.values - ev)[:, sea]) < 5.1e-4
    np.testing.assert_array_equal(ds.land.values, land)
    assert np.all(ds.u.values[:, land] == 0) and np.all(ds.v.values[:, land] == 0)
    assert ds.u.values[0, 5, 1] == 0 and abs(ds.u.values[1, 5, 1] - eu[1, 5, 1]) < 6e-4
    assert not ds.land.values[5, 1]


def test_result_is_lazy_dask(tmp_path):
    paths = [write_hycom(tmp_path / f"h{d}.nc", times=T0 + (np.arange(4) + 4 * d) * HOUR)
             for d in range(3)]
    ds = open_currents(paths, chunk_time=2)
    for name in ("u", "v", "land"):
        assert isinstance(ds[name].data, dask.array.Array), name
    assert ds.u.chunks[0] == (2,) * 6
    # Nothing computed yet: the values come only when asked, and are right.
    eu, _ = expected(ds)
    assert np.max(np.abs(ds.u.isel(time=slice(9, 11)).values - eu[9:11])) < 5.1e-4


@pytest.fixture
def velocity_reads(monkeypatch):
    """Record (file, variable, values read) of every velocity read from disk."""
    from xarray.backends import netCDF4_

    reads = []
    original = netCDF4_.NetCDF4ArrayWrapper._getitem

    def logged(self, key):
        out = original(self, key)
        if self.variable_name in ("water_u", "water_v"):
            reads.append((os.path.basename(self.datastore._filename), self.variable_name,
                          np.size(out)))
        return out

    monkeypatch.setattr(netCDF4_.NetCDF4ArrayWrapper, "_getitem", logged)
    return reads


def test_a_year_of_files_is_not_read_on_opening(tmp_path, velocity_reads):
    paths = [write_hycom(tmp_path / f"day{d:03d}.nc", times=T0 + (np.arange(4) + 4 * d) * HOUR)
             for d in range(12)]
    ds = open_currents(paths)
    # Opening reads one surface slice of the first file (the all-NaN check), no more.
    assert velocity_reads == [("day000.nc", "water_u", 7 * 13)]
    velocity_reads.clear()
    src = FileCurrentSource(paths)
    assert src.end == T0 + 47 * HOUR
    velocity_reads.clear()
    win = src.hindcast(T0 + 21 * HOUR, T0 + 22 * HOUR, (-159.0, -158.0, 21.0, 22.0)).load()
    # A window reads only its own cells and steps, of the one file holding them.
    assert {r[0] for r in velocity_reads} == {"day005.nc"}
    assert max(r[2] for r in velocity_reads) <= win.sizes["time"] * 3 * 3
    assert ds.sizes["time"] == 48


def test_files_joined_in_time_order_not_argument_order(tmp_path):
    a = write_hycom(tmp_path / "b_second.nc", times=T0 + (np.arange(3) + 3) * HOUR)
    b = write_hycom(tmp_path / "a_first.nc", times=T0 + np.arange(3) * HOUR)
    ds = open_currents([a, b])
    np.testing.assert_array_equal(ds.time.values, T0 + np.arange(6) * HOUR)
    assert ds.attrs["source_files"].split("\n") == [str(b), str(a)]
    assert ds.attrs["n_source_files"] == 2
    eu, _ = expected(ds)
    assert np.max(np.abs(ds.u.values - eu)) < 5.1e-4
    # A directory and a glob name the same files.
    assert open_currents(tmp_path).sizes["time"] == 6
    assert open_currents(str(tmp_path / "*_*.nc")).sizes["time"] == 6


def test_global_0_360_grid_rotates_and_dateline_region(tmp_path):
    lon = np.arange(0.0, 360.0, 10.0)  # global: wraps to a rotation, still regular
    ds = open_currents(write_hycom(tmp_path / "global.nc", lon=lon, lat=[0.0, 10.0]))
    np.testing.assert_allclose(ds.lon.values, np.arange(-180.0, 180.0, 10.0))
    eu, _ = expected(ds)
    assert np.max(np.abs(ds.u.values - eu)) < 5.1e-4
    # Inclusive 0..360 (the seam column twice) keeps one copy.
    ds = open_currents(write_hycom(tmp_path / "seam.nc", lon=np.arange(0.0, 360.1, 10.0),
                                   lat=[0.0, 10.0]))
    assert ds.sizes["lon"] == 36
    # A regional box across the date line cannot be one ascending [-180, 180) axis...
    cross = write_hycom(tmp_path / "cross.nc", lon=np.arange(170.0, 190.1, 1.0),
                        lat=[0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match=r"cross\.nc.*'lon'.*date line"):
        open_currents(cross)
    # ...but a region on one side of it can be read.
    west = open_currents(cross, region=(-175.0, -171.0, 0.0, 2.0))
    np.testing.assert_allclose(west.lon.values, np.arange(-175.0, -171.0 + 1e-9, 1.0))
    east = open_currents(cross, region=(171.5, 178.5, 0.5, 1.5))
    np.testing.assert_allclose(east.lon.values, np.arange(171.0, 179.0 + 1e-9, 1.0))
    eu, _ = expected(east)
    assert np.max(np.abs(east.u.values - eu)) < 5.1e-4


def test_copernicus_utotal_preferred_float32_axes(tmp_path):
    land = np.zeros((13, 25), bool)
    land[:3, :4] = True
    path = write_copernicus(tmp_path / "cmems_mod_glo_phy_anfc_merged-uv_PT1H-i.nc",
                            land=land, extra_uo=True)
    ds = open_currents(path)
    check_currents(ds)
    assert ds.attrs["layout"] == "copernicus"
    assert ds.attrs["velocity_variables"] == "utotal,vtotal"
    assert np.isclose(ds.attrs["depth_m"], 0.494025, atol=1e-6)
    # float32 axes rebuilt exactly: multiples of 1/12.
    np.testing.assert_allclose(ds.lon.values, -10.0 + np.arange(25) / 12.0, atol=1e-12)
    np.testing.assert_allclose(ds.lat.values, 30.0 + np.arange(13) / 12.0, atol=1e-12)
    eu, ev = expected(ds)
    assert np.max(np.abs(ds.u.values - eu)[:, ~land]) < 1e-5  # not uo (+1 m/s)
    assert np.max(np.abs(ds.v.values - ev)[:, ~land]) < 1e-5
    np.testing.assert_array_equal(ds.land.values, land)


@pytest.mark.parametrize("lon0, n", [(170.0, 120), (-180.0, 7), (179.0, 15)])
def test_float32_axes_near_the_antimeridian_rebuilt_exactly(tmp_path, lon0, n):
    lon = (lon0 + np.arange(n) / 12.0).astype(np.float32)
    lon = np.where(lon >= 180.0, lon - 360.0, lon).astype(np.float32)  # Copernicus -180..180
    path = write_copernicus(tmp_path / "edge.nc", lon=lon)
    if lon0 == 179.0:  # 179..179.92 then -180..-179.83: across the date line
        with pytest.raises(ValueError, match="date line"):
            open_currents(path)
        return
    ds = open_currents(path)
    k0 = round(lon0 * 12)
    np.testing.assert_allclose(ds.lon.values * 12, k0 + np.arange(n), atol=1e-9)
    check_currents(ds)


def test_copernicus_uo_vo_in_cm_per_s(tmp_path):
    path = write_copernicus(tmp_path / "uovo.nc", names=("uo", "vo"), units="cm/s", scale=0.01)
    ds = open_currents(path)
    assert ds.attrs["velocity_variables"] == "uo,vo" and ds.attrs["source_units"] == "cm/s"
    eu, ev = expected(ds)
    assert np.max(np.abs(ds.u.values - eu)) < 1e-5
    assert np.max(np.abs(ds.v.values - ev)) < 1e-5
    assert ds.u.attrs["units"] == "m s-1"


def test_cf_layout_by_standard_name_descending_lat(tmp_path):
    path = tmp_path / "cf.nc"
    lat = np.arange(40.0, 29.9, -1.0)  # descending: flipped
    lon = np.arange(-20.0, -10.0 + 1e-9, 1.0)
    times = T0 + np.arange(3) * 6 * HOUR
    lo, la = np.meshgrid(lon, lat)
    th = _hours(times, T0)[:, None, None]
    with netCDF4.Dataset(path, "w") as nc:
        for d, n in (("time", 3), ("y", lat.size), ("x", lon.size)):
            nc.createDimension(d, n)
        t = nc.createVariable("time", "f8", ("time",))
        t.units = "seconds since 2022-01-01"
        t[:] = _hours(times, T0) * 3600
        for name, vals, std, un in (("y", lat, "latitude", "degrees_north"),
                                    ("x", lon, "longitude", "degrees_east")):
            var = nc.createVariable(name, "f8", (name,))
            var.standard_name, var.units = std, un
            var[:] = vals
        for name, fn, std in (("east", truth_u, "eastward_sea_water_velocity"),
                              ("north", truth_v, "northward_sea_water_velocity")):
            var = nc.createVariable(name, "f4", ("time", "y", "x"))
            var.standard_name, var.units = std, "meter second-1"
            var[:] = fn(lo, la, th)
    ds = open_currents(path)
    assert ds.attrs["layout"] == "cf" and ds.attrs["velocity_variables"] == "east,north"
    assert np.all(np.diff(ds.lat.values) > 0)
    eu, ev = expected(ds)
    assert np.max(np.abs(ds.u.values - eu)) < 1e-6 and np.max(np.abs(ds.v.values - ev)) < 1e-6


def test_embedded_cmems_snapshot_reads_as_cf():
    """The real DUACS map (ugos/vgos, scalar time) in data/ reads as a one-step field."""
    import xarray as xr

    from strandrisk.fields.paths import DATA_DIR

    path = DATA_DIR / "cmems_geostrophic_20190223.nc"
    if not path.exists():
        pytest.skip("embedded CMEMS snapshot not built (data/build.py)")
    ds = open_currents(path)
    check_currents(ds)
    raw = xr.open_dataset(path)
    assert ds.attrs["layout"] == "cf" and ds.attrs["velocity_variables"] == "ugos,vgos"
    assert ds.sizes["time"] == 1 and ds.time.values[0] == raw.time.values
    np.testing.assert_array_equal(ds.land.values, np.isnan(raw.ugos.values))
    np.testing.assert_array_equal(ds.u.values[0], np.nan_to_num(raw.ugos.values))
    assert 0.05 < float(ds.land.mean()) < 0.3  # land share of the paper's box


@pytest.mark.parametrize("units, scale", [
    ("m/s", 1.0), ("m s-1", 1.0), ("m.s-1", 1.0), ("m s**-1", 1.0), ("meter second-1", 1.0),
    ("meters/second", 1.0), ("metres per second", 1.0), ("M/S", 1.0),
    ("cm/s", 0.01), ("cm s-1", 0.01), ("centimeters/second", 0.01),
])
def test_unit_spellings(units, scale):
    assert unit_scale(units, "f.nc", "water_u") == scale


# ----------------------------------------------------------------------- bad input
def one_line_error(fn, *words):
    with pytest.raises(ValueError) as info:
        fn()
    msg = str(info.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, f"{w!r} not in {msg!r}"
    return msg


@pytest.fixture
def untouched(tmp_path):
    """Assert that the failing call wrote nothing beside its inputs (the readers hold no
    cache; the shared cache folder is not watched, other test runs may write there)."""

    def listing():
        return {p: os.path.getmtime(p) for p in tmp_path.rglob("*")}

    before = {}
    yield lambda: before.update(listing())
    assert before, "snapshot() was not called"
    assert listing() == before, "a failing call wrote or changed files"


def test_bad_no_velocity_variables(tmp_path, untouched):
    path = write_hycom(tmp_path / "salt.nc", names=("salinity", "water_temp"),
                       standard_names=("sea_water_salinity", "sea_water_temperature"))
    untouched()
    msg = one_line_error(lambda: open_currents(path), "salt.nc", "no velocity variables")
    assert "salinity" in msg


@pytest.mark.parametrize("units", ["knots", "m", None])
def test_bad_units(tmp_path, untouched, units):
    path = write_hycom(tmp_path / "knots.nc")
    with netCDF4.Dataset(path, "a") as nc:
        if units is None:
            nc["water_u"].delncattr("units")
        else:
            nc["water_u"].units = units
    untouched()
    one_line_error(lambda: open_currents(path), "knots.nc", "'water_u'", "units")


@pytest.mark.parametrize("which, values, words", [
    ("lat", [20.0, 21.0, 20.5, 22.0], ("'lat'", "not monotonic")),
    ("lat", [20.0, 20.5, 21.0, 22.0], ("'lat'", "irregular")),
    ("lon", [200.0, 200.5, 201.5, 202.0], ("'lon'", "irregular")),
])
def test_bad_axes(tmp_path, untouched, which, values, words):
    path = write_hycom(tmp_path / "axes.nc", **{which: values})
    untouched()
    one_line_error(lambda: open_currents(path), "axes.nc", *words)


@pytest.mark.parametrize("offsets", [[0, 1, 1, 2], [0, 2, 1, 3]])
def test_bad_duplicate_or_unsorted_times(tmp_path, untouched, offsets):
    path = write_hycom(tmp_path / "times.nc", times=T0 + np.array(offsets) * HOUR)
    untouched()
    one_line_error(lambda: open_currents(path), "times.nc", "'time'", "duplicate or unsorted")


def test_bad_overlapping_files(tmp_path, untouched):
    a = write_hycom(tmp_path / "day1.nc", times=T0 + np.arange(4) * HOUR)
    b = write_hycom(tmp_path / "day1_again.nc", times=T0 + (np.arange(4) + 3) * HOUR)
    untouched()
    one_line_error(lambda: open_currents([a, b]), "day1_again.nc", "'time'", "overlaps")


def test_bad_all_nan_field(tmp_path, untouched):
    shape = (6, 3, 7, 13)
    path = write_hycom(tmp_path / "empty.nc", u_override=np.full(shape, np.nan))
    untouched()
    one_line_error(lambda: open_currents(path), "empty.nc", "'water_u'", "all-NaN")


def test_bad_all_nan_step_inside_a_hindcast_window(tmp_path, untouched):
    u = _fields(np.arange(200.0, 206.1, 0.5), np.arange(20.0, 23.1, 0.5),
                T0 + np.arange(6) * 3 * HOUR, (0.0, 2.0, 4.0), None, None)[0]
    u[3] = np.nan
    path = write_hycom(tmp_path / "gap.nc", u_override=u)
    src = FileCurrentSource(path)
    untouched()
    one_line_error(lambda: src.hindcast(T0, T0 + 15 * HOUR), "gap.nc", "'water_u'",
                   "all-NaN", "2022-01-01T09")


def test_bad_request_outside_time_or_box(tmp_path, untouched):
    path = write_hycom(tmp_path / "archive.nc")
    src = FileCurrentSource(path)
    untouched()
    msg = one_line_error(lambda: src.hindcast(T0, T0 + 30 * HOUR), "archive.nc", "'time'",
                         "2022-01-02T06", "2022-01-01T15")
    assert "asked" in msg and "cover" in msg
    msg = one_line_error(lambda: src.hindcast(T0, T0 + 3 * HOUR, (-150.0, -140.0, 20, 22)),
                         "archive.nc", "'lon'", "-150..-140", "-160..-154")
    one_line_error(lambda: src.hindcast(T0, T0 + 3 * HOUR, (-159.0, -155.0, 10, 22)),
                   "archive.nc", "'lat'", "10..22", "20..23")
    one_line_error(lambda: src.forecast(T0 - HOUR), "archive.nc", "no forecast issued",
                   "2021-12-31T23")


# -------------------------------------------------------------------------- source
def test_hindcast_window_brackets_times_and_cells(tmp_path):
    path = write_hycom(tmp_path / "archive.nc", times=T0 + np.arange(8) * 3 * HOUR)
    src = FileCurrentSource(path)
    assert src.start == T0 and src.end == T0 + 21 * HOUR
    ds = src.hindcast(T0 + 4 * HOUR, T0 + 10 * HOUR, (-159.2, -157.1, 20.6, 21.4))
    check_currents(ds)
    # 4 h and 10 h fall between 3-hourly steps: 3 h .. 12 h are kept.
    np.testing.assert_array_equal(ds.time.values, T0 + np.array([3, 6, 9, 12]) * HOUR)
    np.testing.assert_allclose(ds.lon.values, [-159.5, -159.0, -158.5, -158.0, -157.5, -157.0])
    np.testing.assert_allclose(ds.lat.values, [20.5, 21.0, 21.5])
    assert ds.attrs["kind"] == "hindcast" and isinstance(ds.u.data, dask.array.Array)
    eu, _ = expected(ds)
    assert np.max(np.abs(ds.u.values - eu)) < 5.1e-4
    # On-grid bounds keep exactly the bounds.
    ds = src.hindcast(T0 + 3 * HOUR, T0 + 9 * HOUR, (-159.0, -158.0, 21.0, 22.0))
    assert ds.sizes == {"time": 3, "lat": 3, "lon": 3}


def test_forecast_picks_latest_run_from_metadata(tmp_path):
    fdir = tmp_path / "fmrc"
    fdir.mkdir()
    runs = T0 + np.array([0, 24, 48]) * HOUR
    # File names lie about the dates: the issue time must come from the metadata.
    write_hycom(fdir / "run_20991231.nc", times=runs[0] + np.arange(0, 145, 12) * HOUR,
                run_time=runs[0])
    write_hycom(fdir / "run_19990101.nc", times=runs[1] + np.arange(3, 148, 12) * HOUR,
                global_attrs={"forecast_reference_time": "2022-01-02T00:00:00Z"})
    write_hycom(fdir / "run_00000000.nc", times=runs[2] + np.arange(0, 169, 12) * HOUR)
    assert issue_time(fdir / "run_19990101.nc") == runs[1]
    hind = write_hycom(tmp_path / "hind.nc", times=T0 + np.arange(0, 100, 3) * HOUR)
    src = FileCurrentSource(hind, forecast_dir=fdir)
    np.testing.assert_array_equal(src.forecast_issue_times(), runs)
    fc = src.forecast(T0 + 36 * HOUR)  # between runs 2 and 3: run 2
    assert fc.attrs["forecast_issued"] == "2022-01-02T00:00:00"
    assert fc.attrs["source_files"].endswith("run_19990101.nc")
    assert fc.time.values[0] == runs[1] + 3 * HOUR
    check_currents(fc)
    # Exactly at an issue time: that run. Its 7-day file is cut to the 5-day horizon.
    fc = src.forecast(runs[2], (-159.0, -156.0, 20.5, 22.0))
    assert fc.attrs["forecast_issued"] == "2022-01-03T00:00:00"
    assert fc.time.values[-1] == runs[2] + 120 * HOUR
    assert fc.sizes["lon"] == 7 and fc.sizes["lat"] == 4
    # HYCOM's time_origin attribute (the 2000 epoch) is not mistaken for the run time.
    assert issue_time(fdir / "run_00000000.nc") == runs[2]
    with pytest.raises(ValueError, match="no forecast issued at or before"):
        src.forecast(T0 - HOUR)


def test_forecast_without_directory_is_the_hindcast(tmp_path):
    hind = write_hycom(tmp_path / "hind.nc", times=T0 + np.arange(0, 24 * 7, 6) * HOUR)
    src = FileCurrentSource(hind)
    np.testing.assert_array_equal(src.issue_times, T0 + np.arange(7) * 24 * HOUR)
    fc = src.forecast(T0 + 30 * HOUR)
    assert fc.attrs["forecast_issued"] == "2022-01-02T00:00:00"
    np.testing.assert_array_equal(fc.time.values[[0, -1]],
                                  [T0 + 24 * HOUR, T0 + 144 * HOUR])
    np.testing.assert_array_equal(fc.u.values, src.hindcast(
        T0 + 24 * HOUR, T0 + 144 * HOUR).u.values)


def test_canonical_dataset_round_trips_through_a_file(tmp_path):
    """A canonical Dataset written to NetCDF is a CF file the reader returns unchanged."""
    from strandrisk.ocean import analytic

    ds = analytic.double_gyre(region=(-2.0, 2.0, 10.0, 12.0), resolution_deg=0.25)
    ds.to_netcdf(tmp_path / "gyre.nc")
    back = open_currents(tmp_path / "gyre.nc")
    assert back.attrs["layout"] == "cf"
    np.testing.assert_array_equal(back.lon.values, ds.lon.values)
    np.testing.assert_array_equal(back.lat.values, ds.lat.values)
    np.testing.assert_array_equal(back.time.values, ds.time.values)
    np.testing.assert_array_equal(back.u.values, ds.u.values)
    np.testing.assert_array_equal(back.v.values, ds.v.values)
    assert not back.land.values.any()
