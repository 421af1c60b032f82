"""The embedded real-data extracts, their provenance, the build script and offline maps."""

import importlib.util
import io
import re
import sys
import urllib.request

import numpy as np
import pytest
import xarray as xr

from strandrisk.fields import embedded, paths
from strandrisk.fields.grid import PAPER_REGION, region_axes

BUILD_REGION = PAPER_REGION.pad(1.0)


def _build_module():
    spec = importlib.util.spec_from_file_location("strandrisk_data_build",
                                                  paths.ROOT / "data" / "build.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


def _check_provenance(attrs):
    for key in embedded.PROVENANCE_KEYS:
        assert attrs.get(key), f"missing provenance attribute {key}"
    assert re.fullmatch(r"[0-9a-f]{64}", attrs["source_member_sha256"])
    assert attrs["source_wheel"].endswith(".whl")
    assert attrs["source_version"] in attrs["source_wheel"]
    assert "build.py" in attrs["rebuild_command"]


def test_etopo_extract():
    z = embedded.load_etopo()
    _check_provenance(z.attrs)
    assert z.dims == ("lat", "lon") and z.dtype == np.float32 and z.attrs["units"] == "m"
    assert z.shape == (271, 571)
    np.testing.assert_allclose(z["lon"].values, np.round(-161 + 0.1 * np.arange(571), 6))
    np.testing.assert_allclose(z["lat"].values, np.round(14 + 0.1 * np.arange(271), 6))
    assert not bool(z.isnull().any())
    assert -8000 < float(z.min()) < -5000 and 2500 < float(z.max()) < 5000  # deep Pacific, Sierra
    inner = z.sel(lon=slice(-160.001, -104.999), lat=slice(14.999, 40.001))
    assert inner.shape == (251, 551)  # DATA.md: the region is 251 x 551 at 0.1 deg
    shallow = float(((inner < 0) & (inner > -150)).mean())
    assert 0.008 < shallow < 0.015  # measured 1.1 % of the region: 0 > z > -150 m
    assert 0.14 < float((inner > -150).mean()) < 0.16  # shallower than -150 m, land incl.
    # Mauna Kea is land, the abyssal plain north of Hawaii is ~ -5000 m.
    assert float(z.sel(lon=-155.5, lat=19.8, method="nearest")) > 1000
    assert float(z.sel(lon=-150.0, lat=30.0, method="nearest")) < -4000


def test_cmems_snapshot():
    ds = embedded.load_cmems_snapshot()
    _check_provenance(ds.attrs)
    assert set(ds.data_vars) == {"ugos", "vgos", "adt"}
    for name in ds.data_vars:
        assert ds[name].dims == ("lat", "lon") and ds[name].dtype == np.float32
    assert ds["ugos"].attrs["units"] == "m/s" and ds["adt"].attrs["units"] == "m"
    assert ds.sizes == {"lat": 108, "lon": 228}
    assert np.all(np.diff(ds["lon"].values) > 0) and ds["lon"].values.max() < 180
    assert str(ds["time"].values)[:10] == "2019-02-23"
    speed = np.hypot(ds["ugos"], ds["vgos"])
    nan_share = float(speed.isnull().mean())
    assert 0.10 < nan_share < 0.20  # land kept as NaN
    assert 0.6 < float(speed.max()) < 1.5 and 0.05 < float(speed.mean()) < 0.2
    assert bool((ds["ugos"].isnull() == ds["vgos"].isnull()).all())
    assert bool((ds["adt"].isnull() <= ds["ugos"].isnull()).all())  # adt reaches closer inshore
    assert "original_source" in ds.attrs  # the product's own attrs are kept


def test_island_mask():
    land = embedded.load_island_mask()
    _check_provenance(land.attrs)
    assert land.dtype == bool
    lon, lat = region_axes(BUILD_REGION, 1 / 12)
    np.testing.assert_allclose(land["lon"].values, lon, atol=1e-9)
    np.testing.assert_allclose(land["lat"].values, lat, atol=1e-9)
    paper = land.sel(lon=slice(-160.001, -104.999), lat=slice(14.999, 40.001))
    assert paper.shape == (301, 661)
    assert 0.135 < float(paper.mean()) < 0.155  # DATA.md: 14.4 %
    assert bool(land.sel(lon=-155.5, lat=19.6, method="nearest"))  # Big Island
    assert bool(land.sel(lon=-118.3, lat=29.0, method="nearest"))  # Isla Guadalupe
    assert not bool(land.sel(lon=-140.0, lat=30.0, method="nearest"))


def test_natural_earth_shapefiles_read_offline():
    from cartopy.io import shapereader

    root = embedded.natural_earth_dir()
    for name in embedded.NATURAL_EARTH_NAMES:
        base = root / "shapefiles" / "natural_earth" / "physical" / f"ne_10m_{name}"
        for ext in ("shp", "shx", "dbf", "prj"):
            assert base.with_suffix(f".{ext}").exists()
        _check_provenance(embedded.natural_earth_provenance(name))
        geoms = list(shapereader.Reader(str(base.with_suffix(".shp"))).geometries())
        assert len(geoms) > 10
        lon0, lat0, lon1, lat1 = np.array([g.bounds for g in geoms]).T
        r, eps = BUILD_REGION, 1e-9
        assert lon0.min() >= r.lon_min - eps and lon1.max() <= r.lon_max + eps
        assert lat0.min() >= r.lat_min - eps and lat1.max() <= r.lat_max + eps
    import shapely

    land = shapely.union_all(list(shapereader.Reader(
        str(root / "shapefiles/natural_earth/physical/ne_10m_land.shp")).geometries()))
    assert land.contains(shapely.Point(-116.0, 34.0))  # Mojave
    assert land.contains(shapely.Point(-155.5, 19.6))  # Hawaii (exterior ring orientation ok)
    assert not land.contains(shapely.Point(-140.0, 30.0))


def test_missing_file_says_make_data(tmp_path, monkeypatch):
    monkeypatch.setattr(paths, "DATA_DIR", tmp_path)
    for loader in (embedded.load_etopo, embedded.load_cmems_snapshot,
                   embedded.load_island_mask, embedded.natural_earth_dir):
        with pytest.raises(FileNotFoundError, match="make data"):
            loader()


def test_build_island_mask_sampling_matches_brute_force():
    build = _build_module()

    def is_land(lat, lon):  # a disc of radius 0.13 deg and a thin 0.004 deg strip
        lat, lon = np.broadcast_arrays(lat, lon)
        return ((lon - 0.31) ** 2 + (lat - 0.27) ** 2 < 0.13 ** 2) | (np.abs(lon - 0.7015) < 0.002)

    step = 1 / 12
    lon = np.arange(12) * step
    lat = np.arange(8) * step
    got = build.island_mask(is_land, lon, lat, step, n=10)
    brute = np.zeros_like(got)
    offs = ((np.arange(10) + 0.5) / 10 - 0.5) * step
    for i, y in enumerate(lat):
        for j, x in enumerate(lon):
            brute[i, j] = any(is_land(y + a, x + b) for a in offs for b in offs)
    np.testing.assert_array_equal(got, brute)
    assert 0 < got.sum() < got.size


def test_build_canonical_lonlat_wraps_and_slices():
    build = _build_module()
    lon = np.round(np.arange(0, 3601) * 0.1, 6)
    lat = np.round(np.arange(90, -91, -1) * 1.0, 6)  # descending, like some products
    da = xr.DataArray(np.add.outer(lat, lon), dims=("y", "x"), coords={"y": lat, "x": lon})
    out = build._canonical_lonlat(da, "x", "y")
    assert out["lon"].values[0] == -161.0 and out["lon"].values[-1] == -104.0
    assert out["lat"].values[0] == 14.0 and out["lat"].values[-1] == 41.0
    assert np.all(np.diff(out["lon"].values) > 0) and np.all(np.diff(out["lat"].values) > 0)
    # Values travelled with their coordinates: v = lat + (lon mod 360).
    v = out.sel(lon=-150.0, lat=20.0)
    assert float(v) == pytest.approx(20.0 + 210.0)


def test_map_draws_with_networking_impossible(monkeypatch):
    for var in ("http_proxy", "https_proxy", "HTTP_PROXY", "HTTPS_PROXY", "all_proxy"):
        monkeypatch.setenv(var, "http://127.0.0.1:9")

    def no_network(*args, **kwargs):
        raise AssertionError("a map tried to reach the network")

    monkeypatch.setattr(urllib.request, "urlopen", no_network)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from strandrisk.fields import bathymetry
    from strandrisk.plotting import maps

    obstacles = bathymetry.load_obstacles((-121.0, -116.0, 31.0, 35.0), cache=False)
    ax = maps.map_axes((-121.0, -116.0, 31.0, 35.0), title="offline")
    maps.plot_distance(ax, obstacles)
    maps.plot_obstacles(ax, obstacles)
    maps.contour_depth(ax, obstacles["elevation_m"])
    buf = io.BytesIO()
    ax.figure.savefig(buf, format="png", dpi=40)
    assert buf.tell() > 1000
    # Layers that are not embedded fail fast instead of downloading.
    ax2 = maps.map_axes((-121.0, -116.0, 31.0, 35.0), land=False, coastline=False,
                        gridlines=False)
    ax2.coastlines("110m")
    with pytest.raises(OSError, match="offline"):
        ax2.figure.savefig(io.BytesIO(), format="png", dpi=40)
    plt.close("all")


def test_map_axes_rejects_plain_axes():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from strandrisk.plotting import maps

    _, ax = plt.subplots()
    with pytest.raises(ValueError, match="GeoAxes"):
        maps.map_axes((-121.0, -116.0, 31.0, 35.0), ax=ax)
    plt.close("all")


def test_med_extracts_provenance_and_build_recipe():
    """The Mediterranean extracts name their wheel member, with its sha256, and the
    build script knows how to rebuild each of them."""
    build = _build_module()
    expected = {
        embedded.MED_SSH_FILE: build.CMEMS_MED, embedded.BLACKSEA_REFERENCE_FILE:
        build.CMEMS_BLACKSEA, embedded.MED_ETOPO_FILE: build.ETOPO,
        embedded.MED_ISLAND_FILE: build.GLOBE,
    }
    for name, src in expected.items():
        with xr.open_dataset(embedded._path(name)) as ds:
            _check_provenance(ds.attrs)
            assert ds.attrs["source_member"] == src.members[0]
            assert ds.attrs["source_package"] == src.package
            if "CMEMS" in name.upper():
                assert ds.attrs["attribution"] == build.COPERNICUS_ATTRIBUTION
            if name != embedded.BLACKSEA_REFERENCE_FILE:
                assert "Mediterranean" in ds.attrs["region"]
    assert {"med_ssh", "med_etopo", "med_islands", "blacksea_reference"} <= set(build.BUILDERS)
    total = sum((paths.DATA_DIR / n).stat().st_size for n in expected)
    assert total < 8e6  # the budget for what it adds to git


def test_extract_for_picks_the_region():
    assert embedded.extract_for("etopo") == embedded.ETOPO_FILE
    assert embedded.extract_for("etopo", (-150, -140, 20, 30)) == embedded.ETOPO_FILE
    assert embedded.extract_for("islands", (22, 28, 35, 41)) == embedded.MED_ISLAND_FILE
    # none holds it: the one it overlaps most (the caller refuses what lies outside)
    assert embedded.extract_for("islands", (0, 50, 0, 40)) == embedded.MED_ISLAND_FILE
    assert embedded.extract_for("etopo", (-170, -150, 10, 20)) == embedded.ETOPO_FILE


def test_a_map_has_no_default_region():
    # A hidden default to one case study drew the Mediterranean missions on a map of
    # the North-East Pacific (issue 24): a map shows the waters of its data.
    from strandrisk.plotting import maps

    with pytest.raises(ValueError, match="no default region"):
        maps.map_axes(None)
    box = maps.data_region([10.0, 12.0], [38.0, 39.0], pad_deg=0.5, within=(0, 11.8, 30, 45))
    assert tuple(box) == (9.5, 11.8, 37.5, 39.5)
