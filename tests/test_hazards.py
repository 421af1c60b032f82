"""Hazard layers: exact spherical lane bands, the approximate patch, user zones, checks."""

import json

import numpy as np
import pytest
import xarray as xr

from strandrisk.fields import hazards
from strandrisk.fields.grid import PAPER_REGION, haversine_km, region_axes


def _brute_distance_km(lines, lon, lat, n=4000):
    """Distance to densely slerped points of each segment (error < R * angle / n)."""
    best = np.full(np.shape(lon), np.inf)
    for line in lines:
        for (x0, y0), (x1, y1) in zip(line[:-1], line[1:], strict=True):
            a, b = hazards._unit(x0, y0), hazards._unit(x1, y1)
            om = np.arccos(np.clip(a @ b, -1, 1))
            f = np.linspace(0, 1, n)[:, None]
            pts = (np.sin((1 - f) * om) * a + np.sin(f * om) * b) / np.sin(om)
            plon = np.rad2deg(np.arctan2(pts[:, 1], pts[:, 0]))
            plat = np.rad2deg(np.arcsin(pts[:, 2]))
            d = haversine_km(plon[None, :], plat[None, :], np.ravel(lon)[:, None],
                             np.ravel(lat)[:, None]).min(axis=1)
            best = np.minimum(best, d.reshape(np.shape(lon)))
    return best


def test_distance_to_segments_is_exact_not_only_to_vertices():
    # A 600 km segment: points beside its middle are far from both vertices.
    lines = [np.array([[-150.0, 20.0], [-144.0, 22.0]]), np.array([[-140.0, 30.0],
                                                                  [-139.0, 31.0]])]
    rng = np.random.default_rng(3)
    lon = rng.uniform(-152, -137, 400)
    lat = rng.uniform(18, 33, 400)
    exact = hazards.distance_to_lines_km(lines, lon, lat, max_km=300.0)
    brute = _brute_distance_km(lines, lon, lat)
    near = brute <= 300.0
    assert near.sum() > 50
    # slerp spacing <= 600 km / 4000: brute force overestimates by < 0.01 km
    np.testing.assert_allclose(exact[near], brute[near], atol=0.01)
    assert np.isinf(exact[brute > 300.5]).all()
    # the vertex-only distance is far off beside the segment's middle
    mid = hazards.distance_to_lines_km(lines, [-147.0], [21.5], max_km=300.0)[0]
    vert = haversine_km(np.array([-150.0, -144.0]), np.array([20.0, 22.0]), -147.0, 21.5).min()
    assert mid < 0.5 * vert


def test_lane_band_on_the_paper_grid_and_its_share():
    lon, lat = region_axes(PAPER_REGION, 0.25)
    band = hazards.lane_hazard(lat, lon, half_width_km=10.0)
    lines, prov = hazards.load_lanes()
    assert prov["source_package"] == "searoute" and "Apache-2.0" in prov["licence"]
    assert len(lines) == prov["n_features"] >= 144
    glon, glat = np.meshgrid(lon, lat)
    d = _brute_distance_km(lines, glon[band.values > 0][:60], glat[band.values > 0][:60],
                           n=50)
    assert (d <= 10.0 + 0.05).all()
    share = hazards.area_share(band)
    assert 0.01 < share < 0.5
    wider = hazards.area_share(hazards.lane_hazard(lat, lon, half_width_km=20.0))
    assert share < wider < 2.2 * share  # about twice as wide, overlaps at junctions


def test_garbage_patch_half_maximum_area_is_lebreton_1_6_million_km2():
    p = hazards.GarbagePatch()
    lon, lat = region_axes((-170.0, -110.0, 10.0, 50.0), 0.05)
    dens = hazards.garbage_patch(lat, lon, p)
    assert "APPROXIMATE" in dens.attrs["long_name"]
    area = (hazards._cell_area_km2(lat, lon) * (dens.values >= 0.5)).sum()
    assert abs(area / 1.6e6 - 1) < 0.01, area
    peak = dens.values.max()
    assert 0.99 < peak <= 1.0
    j, i = np.unravel_index(dens.values.argmax(), dens.shape)
    assert abs(lon[i] - p.centre_lon) < 0.1 and abs(lat[j] - p.centre_lat) < 0.1


def test_user_polygons_lines_and_shapefile(tmp_path):
    lon, lat = region_axes((-10.0, 10.0, -10.0, 10.0), 0.5)
    square = {"type": "Polygon", "coordinates": [[[-2, -2], [2, -2], [2, 2], [-2, 2], [-2, -2]]]}
    line = {"type": "LineString", "coordinates": [[5, -8], [5, 8]]}  # a meridian: great circle
    fc = {"type": "FeatureCollection",
          "features": [{"type": "Feature", "properties": {}, "geometry": g}
                       for g in (square, line)]}
    path = tmp_path / "zones.geojson"
    path.write_text(json.dumps(fc))
    z = hazards.zones_from_geojson(path, lat, lon, half_width_km=60.0)
    G_LON, G_LAT = np.meshgrid(lon, lat)
    in_square = (np.abs(G_LON) < 2) & (np.abs(G_LAT) < 2)
    near_line = (np.abs(G_LAT) <= 8) & (
        np.abs(G_LON - 5) * 111.195 * np.cos(np.deg2rad(G_LAT)) <= 59.9)
    assert (z.values[in_square] == 1).all() and (z.values[near_line] == 1).all()
    far = ((np.abs(G_LON - 5) > 0.6) | (np.abs(G_LAT) > 8.6)) & ~(
        (np.abs(G_LON) <= 2) & (np.abs(G_LAT) <= 2))
    assert (z.values[far] == 0).all()
    import shapefile

    with shapefile.Writer(str(tmp_path / "zones"), shapeType=shapefile.POLYGON) as w:
        w.field("name", "C")
        w.poly([[[-2, -2], [-2, 2], [2, 2], [2, -2], [-2, -2]]])
        w.record("square")
    zs = hazards.zones_from_shapefile(tmp_path / "zones.shp", lat, lon)
    np.testing.assert_array_equal(zs.values, in_square.astype(np.float32))


def _raster(values, lat, lon, time=None):
    dims = ("lat", "lon") if time is None else ("time", "lat", "lon")
    coords = {"lat": lat, "lon": lon, **({} if time is None else {"time": time})}
    return xr.DataArray(np.asarray(values, np.float32), dims=dims, coords=coords,
                        name="hazard")


@pytest.mark.parametrize("case, match", [
    ("above", r"in \[0, 1\]"), ("negative", r"in \[0, 1\]"), ("nan", "contains NaN"),
    ("dims", "dims must be"), ("irregular", "irregular"), ("type", "must be an xr.DataArray"),
])
def test_bad_hazard_rasters_give_one_line_errors(case, match):
    lat = np.linspace(0, 1, 5)
    lon = np.linspace(0, 2, 9)
    v = np.full((5, 9), 0.5)
    if case == "above":
        v[2, 2] = 1.5
    elif case == "negative":
        v[0, 0] = -0.1
    elif case == "nan":
        v[1, 1] = np.nan
    r = _raster(v, lat, lon)
    if case == "dims":
        r = r.rename({"lat": "y"})
    elif case == "irregular":
        r = r.assign_coords(lon=np.r_[lon[:-1], 2.5])
    elif case == "type":
        r = v
    with pytest.raises(ValueError, match=match) as err:
        hazards.hazard_from_raster(r)
    assert "\n" not in str(err.value)


def test_regridding_rule_same_grid_bilinear_or_error():
    lat = np.linspace(0, 1, 11)
    lon = np.linspace(0, 1, 11)
    r = _raster(np.add.outer(lat, lon) / 2, lat, lon)
    same = hazards.hazard_on_grid(r, lat, lon)
    np.testing.assert_array_equal(same.values, r.values)
    sub = hazards.hazard_on_grid(r, lat[2:7] + 0.05, lon[1:4] + 0.05)
    np.testing.assert_allclose(sub.values, np.add.outer(lat[2:7] + 0.05, lon[1:4] + 0.05) / 2,
                               atol=1e-6)  # bilinear is exact on a bilinear field
    with pytest.raises(ValueError, match="does not cover the solver grid"):
        hazards.hazard_on_grid(r, lat + 0.5, lon)


def test_dataset_is_the_maximum_of_components_and_exposure_matches_by_hand():
    lon, lat = region_axes((-1.0, 1.0, -1.0, 1.0), 0.1)
    a = hazards.hazard_from_raster(_raster((lat[:, None] < 0) * np.ones(lon.size), lat, lon),
                                   name="south")
    b = hazards.hazard_from_raster(_raster((lon[None, :] > 0.5) * np.ones((lat.size, 1)) * 0.7,
                                           lat, lon), name="east")
    ds = hazards.hazard_dataset(a, b)
    np.testing.assert_array_equal(ds.hazard.values, np.maximum(a.values, b.values))
    # a track due north along lon 0.8: 10 steps of 1 h, 0.1 deg each, from -0.43
    t = np.datetime64("2022-01-01T00") + np.arange(11) * np.timedelta64(1, "h")
    ylat = -0.43 + 0.1 * np.arange(11)
    ex = hazards.exposure(ds, np.full((1, 11), 0.8), ylat[None, :], t)
    starts_south = (ylat[:-1] < -0.05).sum()  # nearest cell centre south of 0
    assert ex["south_h"][0] == pytest.approx(starts_south)
    assert ex["east_h"][0] == pytest.approx(10.0)
    assert ex["hazard_h"][0] == pytest.approx(10.0)
    assert ex["south_km"][0] == pytest.approx(starts_south * 0.1 * 111.195, rel=1e-3)


def test_demo_starts_can_be_kept_to_routes_that_meet_a_hazard():
    """The notebook-07 filter: with a north-south band (lon 0.1..0.3) west of the target,
    only starts in the band or beyond it are kept, none from the target's side."""
    from strandrisk.ocean import analytic
    from strandrisk.reach.reachability import solve_mtr
    from strandrisk.study import hazard_study

    t0 = np.datetime64("2022-01-01T00", "ns")
    times = (t0, t0 + np.timedelta64(2, "D"), np.timedelta64(6, "h"))
    still = analytic.uniform_current(0.0, 0.0, region=(-1.0, 1.0, -1.0, 1.0),
                                     resolution_deg=0.05, times=times)
    target = (0.6, 0.0, 0.1)
    sol = solve_mtr(still, target, u_max_mps=1.0, policy=False)
    band = xr.DataArray((np.abs(still.lon.values - 0.2) < 0.1)[None, :]
                        * np.ones((still.lat.size, 1)), dims=("lat", "lon"),
                        coords={"lat": still.lat.values, "lon": still.lon.values},
                        name="hazard_band").astype(np.float32)
    layer = hazards.hazard_dataset(band)
    lon, lat = hazard_study.reachable_starts(sol, 200, seed=0, ttr_min_h=1.0, ttr_max_h=60.0,
                                             hazard=layer, target=target)
    assert lon.size > 50 and (lon < 0.3).all() and (lon < 0.1).mean() > 0.5
    every = hazard_study.reachable_starts(sol, 10_000, seed=0, ttr_min_h=1.0, ttr_max_h=60.0)
    assert (every[0] > 0.3).any()  # without the filter the near side is drawn too
    with pytest.raises(ValueError, match="meets the hazard"):
        hazard_study.reachable_starts(sol, 5, seed=0, ttr_min_h=1.0, ttr_max_h=2.0,
                                      hazard=layer, target=target)
