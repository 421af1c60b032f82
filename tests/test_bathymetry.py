"""Obstacles and the distance map: coarsening, thresholding, readers, exact distances."""

import numpy as np
import pytest
import xarray as xr

from strandrisk.fields import bathymetry, paths
from strandrisk.fields.grid import PAPER_REGION, haversine_km, region_axes


@pytest.fixture(autouse=True)
def _tmp_cache(tmp_path, monkeypatch):
    monkeypatch.setattr(paths, "CACHE_DIR", tmp_path / "cache")


@pytest.fixture(scope="module")
def paper_obstacles(tmp_path_factory):
    return bathymetry.load_obstacles(cache=False)


def _elevation(lon, lat, values, **attrs):
    return xr.DataArray(np.asarray(values, dtype=np.float32), dims=("lat", "lon"),
                        coords={"lat": lat, "lon": lon}, attrs={"units": "m", **attrs})


def _brute_max(elev, lon, lat, res, overlap):
    """Loop over cells: max over nodes in [c - r/2, c + r/2) or overlapping footprints."""
    slat, slon = elev["lat"].values, elev["lon"].values
    s_lat, s_lon = slat[1] - slat[0], slon[1] - slon[0]
    z = elev.values
    out = np.empty((lat.size, lon.size))
    eps = 1e-9
    for i, c_lat in enumerate(lat):
        if overlap:
            rows = ((slat + s_lat / 2 > c_lat - res / 2 + eps)
                    & (slat - s_lat / 2 < c_lat + res / 2 - eps))
        else:
            rows = (slat >= c_lat - res / 2 - eps) & (slat < c_lat + res / 2 - eps)
        for j, c_lon in enumerate(lon):
            if overlap:
                cols = ((slon + s_lon / 2 > c_lon - res / 2 + eps)
                        & (slon - s_lon / 2 < c_lon + res / 2 - eps))
            else:
                cols = (slon >= c_lon - res / 2 - eps) & (slon < c_lon + res / 2 - eps)
            out[i, j] = z[np.ix_(rows, cols)].max()
    return out


def test_coarsen_max_matches_brute_force_for_finer_source():
    rng = np.random.default_rng(1)
    slon = -10.0 + 0.02 * np.arange(151)  # 0.02 deg nodes onto a 0.1 deg grid
    slat = 5.0 + 0.02 * np.arange(101)
    elev = _elevation(slon, slat, rng.normal(-200, 300, (101, 151)))
    lon, lat = region_axes((-9.8, -7.2, 5.2, 6.8), 0.1)
    got = bathymetry.coarsen_max(elev, lon, lat, 0.1)
    assert got.attrs["coarsening"] == "max_points"
    np.testing.assert_array_equal(got.values, _brute_max(elev, lon, lat, 0.1, overlap=False))


def test_coarsen_max_overlap_for_coarser_source():
    rng = np.random.default_rng(2)
    slon = 20.0 + 0.1 * np.arange(41)  # 0.1 deg nodes onto 1/12 deg: some cells hold none
    slat = -3.0 + 0.1 * np.arange(31)
    elev = _elevation(slon, slat, rng.normal(-200, 300, (31, 41)))
    lon, lat = region_axes((20.5, 23.5, -2.5, -0.5), 1 / 12)
    got = bathymetry.coarsen_max(elev, lon, lat, 1 / 12)
    assert got.attrs["coarsening"] == "max_overlap"
    np.testing.assert_array_equal(got.values, _brute_max(elev, lon, lat, 1 / 12, overlap=True))
    # Conservative: never below the nearest node's value.
    nearest = bathymetry.sample_elevation(elev, lon, lat, "nearest").values
    assert np.all(got.values >= nearest)


def test_threshold_is_strict_and_land_counts():
    lon = np.arange(0, 10) * 0.1
    lat = np.arange(0, 4) * 0.1
    z = np.full((4, 10), -3000.0)
    z[1, 2] = -150.0  # exactly at the threshold: navigable
    z[2, 5] = -149.5  # shallower: obstacle
    z[3, 8] = 12.0  # land: obstacle
    ds = bathymetry.load_obstacles((0.0, 0.9, 0.0, 0.3), resolution_deg=0.1,
                                   elevation=_elevation(lon, lat, z), cache=False)
    expect = np.zeros((4, 10), bool)
    expect[2, 5] = expect[3, 8] = True
    np.testing.assert_array_equal(ds["obstacle"].values, expect)
    assert ds["obstacle"].dtype == bool and ds["distance_km"].dtype == np.float32


def test_lon_0_360_input_gives_the_same_obstacles():
    rng = np.random.default_rng(3)
    lon = np.round(np.arange(-130.0, -120.0 + 1e-9, 0.05), 6)
    lat = np.round(np.arange(30.0, 35.0 + 1e-9, 0.05), 6)
    z = rng.normal(-400, 400, (lat.size, lon.size))
    a = _elevation(lon, lat, z)
    # Same data stored 0..360 and with the longitudes scrambled in blocks.
    b = _elevation(lon + 360.0, lat, z).isel(lon=np.r_[100:lon.size, 0:100])
    region = (-129.0, -121.0, 31.0, 34.0)
    oa = bathymetry.load_obstacles(region, elevation=a, cache=False)
    ob = bathymetry.load_obstacles(region, elevation=b, cache=False)
    np.testing.assert_array_equal(oa["obstacle"].values, ob["obstacle"].values)
    np.testing.assert_array_equal(oa["distance_km"].values, ob["distance_km"].values)
    assert oa["obstacle"].values.any() and not oa["obstacle"].values.all()


def test_paper_grid_obstacle_share_and_axes(paper_obstacles):
    ds = paper_obstacles
    lon, lat = region_axes(PAPER_REGION, 1 / 12)
    np.testing.assert_array_equal(ds["lon"].values, lon)
    np.testing.assert_array_equal(ds["lat"].values, lat)
    share = float(ds["obstacle"].mean())
    # DATA.md: ETOPO -150 m 14.9 % (point-sampled), GLOBE 14.4 %, union 15.0 %.
    assert 0.145 < share < 0.165
    assert bool((ds["island"] <= ds["obstacle"]).all())
    # Known places: Big Island of Hawaii, LA basin inland; open ocean is free.
    sel = ds["obstacle"].sel
    assert bool(sel(lon=-155.5, lat=19.6, method="nearest"))
    assert bool(sel(lon=-117.0, lat=34.5, method="nearest"))
    assert not bool(sel(lon=-140.0, lat=30.0, method="nearest"))


def test_distance_matches_brute_force_haversine():
    ds = bathymetry.load_obstacles(distance_pad_deg=0.0, cache=False)
    ob = ds["obstacle"].values
    glon, glat = np.meshgrid(ds["lon"].values, ds["lat"].values)
    olon, olat = glon[ob], glat[ob]
    rng = np.random.default_rng(4)
    free = np.flatnonzero(~ob.ravel())
    pick = rng.choice(free, 300, replace=False)
    brute = np.array([haversine_km(glon.ravel()[k], glat.ravel()[k], olon, olat).min()
                      for k in pick])
    got = ds["distance_km"].values.ravel()[pick]
    assert np.max(np.abs(got - brute)) < 0.5
    # It is exact up to float32 rounding, far inside the 0.5 km requirement.
    assert np.max(np.abs(got - brute) / brute) < 1e-6 + 1e-3 / brute.min()


def test_distance_zero_on_obstacles_positive_elsewhere(paper_obstacles):
    d = paper_obstacles["distance_km"].values
    ob = paper_obstacles["obstacle"].values
    assert np.all(d[ob] == 0.0)
    assert np.all(d[~ob] > 0.0)
    # A free cell is at least about half a cell from any obstacle centre.
    assert d[~ob].min() > 0.5 * 1 / 12 * 111.195 * np.cos(np.deg2rad(40.0))


def test_padding_only_brings_obstacles_closer():
    region = (-125.0, -118.0, 30.0, 36.0)
    pad = bathymetry.load_obstacles(region, cache=False)
    nopad = bathymetry.load_obstacles(region, distance_pad_deg=0.0, cache=False)
    np.testing.assert_array_equal(pad["obstacle"].values, nopad["obstacle"].values)
    diff = nopad["distance_km"].values - pad["distance_km"].values
    assert diff.min() >= 0.0 and diff.max() > 1.0  # the coast east of -118 counts


def test_cache_hit_returns_identical_data(tmp_path):
    region = (-122.0, -117.0, 31.0, 35.0)
    a = bathymetry.load_obstacles(region)
    files = list((tmp_path / "cache").glob("obstacles_*.nc"))
    assert len(files) == 1 and not list((tmp_path / "cache").glob(".tmp_*"))
    b = bathymetry.load_obstacles(region)
    xr.testing.assert_identical(a[["obstacle", "distance_km", "elevation_m"]],
                                b[["obstacle", "distance_km", "elevation_m"]])
    assert b["obstacle"].dtype == bool
    bathymetry.load_obstacles(region, threshold_m=-200.0)
    assert len(list((tmp_path / "cache").glob("obstacles_*.nc"))) == 2


def test_cache_key_depends_on_user_elevation_content():
    lon = np.arange(0, 40) * 0.05
    lat = np.arange(0, 40) * 0.05
    z = np.full((40, 40), -1000.0)
    region = (0.2, 1.7, 0.2, 1.7)
    a = bathymetry.load_obstacles(region, resolution_deg=0.1, elevation=_elevation(lon, lat, z))
    z[20, 20] = 5.0
    b = bathymetry.load_obstacles(region, resolution_deg=0.1, elevation=_elevation(lon, lat, z))
    assert not a["obstacle"].values.any() and b["obstacle"].values.sum() == 1
    assert a.attrs["cache_key"] != b.attrs["cache_key"]


def test_gebco_layout_file_is_read(tmp_path):
    # GEBCO 2022: int16 `elevation` on lat/lon cell centres every 15 arc-seconds.
    step = 1 / 240
    lon = -120.0 + step * (np.arange(480) + 0.5)
    lat = 33.0 + step * (np.arange(360) + 0.5)
    glon, glat = np.meshgrid(lon, lat)
    z = (-1000 + 1200 * np.exp(-((glon + 119) ** 2 + (glat - 33.75) ** 2) / 0.05)).astype(np.int16)
    ds = xr.Dataset({"elevation": (("lat", "lon"), z, {"units": "m"})},
                    coords={"lat": lat, "lon": lon})
    path = tmp_path / "gebco_2022_sub.nc"
    ds.to_netcdf(path)
    da = bathymetry.open_elevation(path)
    assert da.dtype == np.int16 and da.name == "elevation"
    region = (-119.75, -118.25, 33.25, 34.25)
    obs = bathymetry.load_obstacles(region, elevation=path, cache=False)
    assert obs.attrs["coarsening"] == "max_points"
    grid_lon, grid_lat = region_axes(region, 1 / 12)
    canon = bathymetry.canonical_elevation(da, region, pad_deg=0.5)
    brute = _brute_max(canon, grid_lon, grid_lat, 1 / 12, overlap=False)
    np.testing.assert_array_equal(obs["elevation_m"].values, brute)
    np.testing.assert_array_equal(obs["obstacle"].values, brute > -150)
    assert 0 < obs["obstacle"].values.sum() < obs["obstacle"].size


def test_etopo_style_file_with_lon_0_360(tmp_path):
    lon = np.round(np.arange(0, 3601) * 0.1, 6)
    lat = np.round(np.arange(-50, 51) * 0.1 + 20, 6)
    z = np.full((lat.size, lon.size), -4000.0, np.float32)
    z[:, np.isclose(lon, 240.0)] = -10.0  # a ridge along 120 W
    path = tmp_path / "etopo_like.grd"
    xr.Dataset({"z": (("lat", "lon"), z)}, coords={"lat": lat, "lon": lon}).to_netcdf(path)
    obs = bathymetry.load_obstacles((-121.0, -119.0, 17.0, 23.0), elevation=path, cache=False)
    col = obs["obstacle"].any("lat")
    assert bool(col.sel(lon=-120.0, method="nearest")) and int(col.sum()) <= 3


@pytest.mark.parametrize("case, match", [
    ("novar", "no elevation variable"),
    ("units", "units 'ft'"),
    ("nan", "NaN"),
    ("outside", "outside the elevation data"),
])
def test_bad_input_raises_one_line_value_error(tmp_path, case, match):
    lon = np.arange(0, 20) * 0.1
    lat = np.arange(0, 20) * 0.1
    z = np.full((20, 20), -500.0, np.float32)
    attrs = {"units": "ft" if case == "units" else "m"}
    if case == "nan":
        z[10, 10] = np.nan
    name = "depth_ft" if case == "novar" else "elevation"
    path = tmp_path / f"{case}.nc"
    xr.Dataset({name: (("lat", "lon"), z, attrs)},
               coords={"lat": lat, "lon": lon}).to_netcdf(path)
    region = (5.0, 8.0, 0.5, 1.5) if case == "outside" else (0.5, 1.5, 0.5, 1.5)
    with pytest.raises(ValueError, match=match) as err:
        bathymetry.load_obstacles(region, resolution_deg=0.1, elevation=path)
    assert "\n" not in str(err.value) and str(path) in str(err.value)
    assert not (paths.CACHE_DIR).exists() or not list(paths.CACHE_DIR.glob("*.nc"))


def test_point_lookups_agree_with_the_grid(paper_obstacles):
    ds = paper_obstacles
    rng = np.random.default_rng(5)
    i = rng.integers(0, ds.sizes["lat"], 500)
    j = rng.integers(0, ds.sizes["lon"], 500)
    lon, lat = ds["lon"].values[j], ds["lat"].values[i]
    grid = ds["distance_km"].values[i, j]
    for method in ("exact", "nearest", "bilinear"):
        got = bathymetry.distance_to_obstacle_km(ds, lon, lat, method=method)
        np.testing.assert_allclose(got, grid, rtol=1e-5, atol=1e-3, err_msg=method)
    np.testing.assert_array_equal(bathymetry.obstacle_at(ds, lon, lat),
                                  ds["obstacle"].values[i, j])
    assert np.isnan(bathymetry.distance_to_obstacle_km(ds, [-170.0], [20.0])).all()


def test_exact_point_distance_vs_brute_force():
    ds = bathymetry.load_obstacles((-121.0, -116.0, 30.0, 34.0), distance_pad_deg=0.0,
                                   cache=False)
    ob = ds["obstacle"].values
    glon, glat = np.meshgrid(ds["lon"].values, ds["lat"].values)
    rng = np.random.default_rng(6)
    lon = rng.uniform(-121, -116, 200)
    lat = rng.uniform(30, 34, 200)
    got = bathymetry.distance_to_obstacle_km(ds, lon, lat)
    brute = np.array([haversine_km(x, y, glon[ob], glat[ob]).min()
                      for x, y in zip(lon, lat, strict=True)])
    brute[bathymetry.obstacle_at(ds, lon, lat)] = 0.0
    np.testing.assert_allclose(got, brute, atol=1e-6)


def test_sample_free_points(paper_obstacles):
    ds = paper_obstacles
    kw = dict(margin_deg=0.5, min_distance_km=2.78, max_distance_km=333.6)
    lon, lat = bathymetry.sample_free_points(ds, 2000, seed=7, **kw)
    assert lon.shape == lat.shape == (2000,)
    assert not bathymetry.obstacle_at(ds, lon, lat).any()
    d = bathymetry.distance_to_obstacle_km(ds, lon, lat)
    assert d.min() >= 2.78 and d.max() <= 333.6
    assert lon.min() >= -159.5 and lon.max() <= -105.5 and lat.min() >= 15.5 and lat.max() <= 39.5
    lon2, lat2 = bathymetry.sample_free_points(ds, 2000, seed=7, **kw)
    np.testing.assert_array_equal(lon, lon2)
    lon3, _ = bathymetry.sample_free_points(ds, 2000, seed=8, **kw)
    assert not np.array_equal(lon, lon3)
    # Area weighting: more points per degree of latitude in the south (cos 15 / cos 40).
    lon, lat = bathymetry.sample_free_points(ds, 20000, seed=9, max_distance_km=np.inf)
    south = np.mean(lat < 27.5)
    assert 0.51 < south < 0.60


def test_compare_masks_reports_what_point_sampling_misses():
    table = bathymetry.compare_masks()
    for _, rows in table.groupby("resolution_deg"):
        maxed = rows[rows.method.str.startswith("max")].iloc[0]
        for _, row in rows.iterrows():
            assert row.extra_vs_max == 0  # the maximum is an upper bound
            assert row.obstacle_share <= maxed.obstacle_share
        assert (rows.missed_vs_max > 0).sum() >= 2


def test_region_outside_embedded_data_and_bad_settings():
    with pytest.raises(ValueError, match="outside the elevation data"):
        bathymetry.load_obstacles((-175.0, -165.0, 15.0, 20.0), cache=False)
    with pytest.raises(ValueError, match="resolution_deg"):
        bathymetry.load_obstacles(resolution_deg=0.0)
    with pytest.raises(ValueError, match="threshold_m"):
        bathymetry.load_obstacles(threshold_m=np.nan)
    with pytest.raises(ValueError, match="method"):
        bathymetry.distance_to_obstacle_km(xr.Dataset(), [0.0], [0.0], method="bfs")
    with pytest.raises(ValueError, match="'obstacle'"):
        bathymetry.distance_to_obstacle_km(xr.Dataset(), [0.0], [0.0])


def test_island_mask_regrid_is_block_any():
    from strandrisk.fields import embedded

    land = embedded.load_island_mask()
    lon, lat = region_axes((-125.0, -115.0, 30.0, 36.0), 0.25)
    got = bathymetry.regrid_mask_any(land, lon, lat, 0.25)
    # 0.25 deg cells are aligned 3 x 3 blocks of 1/12 deg cells.
    brute = np.zeros_like(got)
    glon, glat = land["lon"].values, land["lat"].values
    for i, y in enumerate(lat):
        rows = np.abs(glat - y) < 0.125 - 1e-6
        for j, x in enumerate(lon):
            cols = np.abs(glon - x) < 0.125 - 1e-6
            assert rows.sum() == 3 and cols.sum() == 3
            brute[i, j] = land.values[np.ix_(rows, cols)].any()
    np.testing.assert_array_equal(got, brute)
    assert 0 < got.sum() < got.size
