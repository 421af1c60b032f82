"""Geostrophic currents from sea-surface height: closed forms, land, CMEMS's own ugos/vgos."""

import numpy as np
import pytest
import xarray as xr

from strandrisk.fields import embedded
from strandrisk.fields.currents import geostrophic_currents, open_currents
from strandrisk.fields.geostrophy import GRAVITY_MPS2, OMEGA_RAD_S
from strandrisk.fields.grid import EARTH_RADIUS_M
from strandrisk.fields.schema import check_currents


def _ssh(eta, lat, lon, times=None, name="adt", lat_name="latitude", lon_name="longitude"):
    times = np.array(["2005-04-01"], "datetime64[ns]") if times is None else times
    return xr.Dataset({name: (("time", lat_name, lon_name), eta, {"units": "m"})},
                      coords={"time": times, lat_name: lat, lon_name: lon})


def _rms_ratio(ds, ref_u, ref_v):
    g = geostrophic_currents(ds)
    u, v = g["u"].values[0].astype(float), g["v"].values[0].astype(float)
    ok = ~g["land"].values & np.isfinite(ref_u) & np.isfinite(ref_v)
    diff = np.sqrt(np.mean((u[ok] - ref_u[ok]) ** 2 + (v[ok] - ref_v[ok]) ** 2))
    speed = np.sqrt(np.mean(ref_u[ok] ** 2 + ref_v[ok] ** 2))
    return diff / speed, int(ok.sum()), int(np.isfinite(ref_u).sum())


def test_closed_form_on_the_sphere_converges_second_order():
    # eta = A sin(k lon) cos(m lat): u = -(g/f) deta/dy, v = (g/f) deta/dx exactly.
    a, k, m = 0.3, 3.0, 4.0
    errors = []
    for step in (0.25, 0.125):
        lat = np.arange(30.0, 46.0 + 1e-9, step)
        lon = np.arange(0.0, 20.0 + 1e-9, step)
        la, lo = np.deg2rad(lat)[:, None], np.deg2rad(lon)[None, :]
        eta = a * np.sin(k * lo) * np.cos(m * la)
        f = 2 * OMEGA_RAD_S * np.sin(la)
        u_true = -(GRAVITY_MPS2 / f) * (-a * m * np.sin(k * lo) * np.sin(m * la)) / EARTH_RADIUS_M
        v_true = (GRAVITY_MPS2 / f) * (a * k * np.cos(k * lo) * np.cos(m * la)) / (
            EARTH_RADIUS_M * np.cos(la))
        g = geostrophic_currents(_ssh(eta[None], lat, lon))
        inner = (slice(1, -1), slice(1, -1))
        err = np.hypot(g["u"].values[0][inner] - u_true[inner],
                       g["v"].values[0][inner] - v_true[inner]).max()
        errors.append(err / np.hypot(u_true, v_true).max())
        assert g["land"].values[0].all() and g["land"].values[:, 0].all()  # edges: no value
        assert not g["land"].values[inner].any()
    assert errors[1] < 1e-3
    assert 3.5 < errors[0] / errors[1] < 4.5  # centred differences: second order


def test_no_invented_values_next_to_land():
    lat, lon = np.arange(35.0, 37.01, 0.125), np.arange(10.0, 12.01, 0.125)
    eta = np.tile(0.001 * np.arange(lon.size), (lat.size, 1))[None].copy()
    eta[0, 8, 8] = np.nan  # one land cell
    g = geostrophic_currents(_ssh(eta, lat, lon))
    land = g["land"].values
    # the cell and its four neighbours have no velocity, the diagonals do
    for dy, dx in ((0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)):
        assert land[8 + dy, 8 + dx]
    assert not land[9, 9] and not land[7, 7]
    assert float(np.abs(g["u"].values[0][land]).max()) == 0.0  # filled with 0
    check_currents(g, "geostrophic")
    assert g["u"].dtype == np.float32 and g["u"].attrs["units"] == "m s-1"
    assert "d(eta)/dy" in g.attrs["derived"] and g.attrs["derived_from_variable"] == "adt"


def test_global_0_360_grid_is_periodic_and_wrapped():
    lat = np.arange(20.125, 30.0, 0.25)
    lon = np.arange(0.125, 360.0, 0.25)
    eta = 0.2 * np.sin(np.deg2rad(lon))[None, None, :] * np.ones((1, lat.size, 1))
    g = geostrophic_currents(_ssh(eta, lat[::-1], lon))  # descending lat too
    assert g["lon"].values[0] == -179.875 and np.all(np.diff(g["lon"].values) > 0)
    assert np.all(np.diff(g["lat"].values) > 0)
    assert not g["land"].values[1:-1].any()  # no seam at 0/360
    v = g["v"].sel(lat=25.125, method="nearest").values[0]
    expected = (GRAVITY_MPS2 / (2 * OMEGA_RAD_S * np.sin(np.deg2rad(25.125)))) * 0.2 * np.cos(
        np.deg2rad(g["lon"].values)) / (EARTH_RADIUS_M * np.cos(np.deg2rad(25.125)))
    np.testing.assert_allclose(v, expected, rtol=2e-3, atol=1e-6)


@pytest.mark.parametrize("load, label", [
    (embedded.load_cmems_snapshot, "paper region 2019-02-23"),  # real CMEMS NRT; measured 10.0 %
    (embedded.load_blacksea_reference, "Black Sea 2016-07-07"),  # real CMEMS DT; measured 8.6 %
])
def test_against_cmems_ugos_vgos(load, label):
    ref = load()  # adt + CMEMS's own ugos/vgos
    ratio, n, n_ref = _rms_ratio(ref[["adt"]], ref["ugos"].values, ref["vgos"].values)
    print(f"{label}: RMS vector difference {ratio:.1%} of the RMS speed "
          f"on {n} of CMEMS's {n_ref} velocity cells")
    assert ratio < 0.15
    assert n > 0.95 * n_ref


def test_med_extract_provenance_and_currents():
    ssh = embedded.load_med_ssh()
    for key in embedded.PROVENANCE_KEYS:
        assert ssh.attrs.get(key), key
    assert ssh.attrs["source_member"].endswith("dt_med_allsat_phy_l4_2005T2.nc")
    assert ssh.attrs["source_version"] == "3.6.1"
    assert "Copernicus Marine Service Information" in ssh.attrs["attribution"]
    assert ssh["adt"].shape == (91, 128, 344)
    t = ssh["time"].values
    assert str(t[0])[:10] == "2005-04-01" and str(t[-1])[:10] == "2005-06-30"
    g = geostrophic_currents(ssh)
    sp = np.hypot(g["u"], g["v"]).values[:, ~g["land"].values]
    # DATA.md: naive geostrophic speed median 0.10, p99 0.44, max 0.85 m/s
    assert 0.08 < np.median(sp) < 0.12 and 0.35 < np.percentile(sp, 99) < 0.5
    assert g.attrs["source_files"].endswith("cmems_med_adt_2005.nc")


def test_med_obstacle_extracts_cover_the_aegean_islands():
    from strandrisk.fields.bathymetry import load_obstacles

    for name in (embedded.MED_ETOPO_FILE, embedded.MED_ISLAND_FILE):
        ds = xr.open_dataset(embedded._path(name))
        for key in embedded.PROVENANCE_KEYS:
            assert ds.attrs.get(key), (name, key)
    ob = load_obstacles((22.5, 28.5, 35.0, 41.0), resolution_deg=0.125)
    # Aegean islands (Naxos 25.5E 37.1N, Lesbos 26.3E 39.2N) are obstacles; deep Aegean not
    for lon, lat in ((25.45, 37.05), (26.3, 39.2)):
        assert bool(ob["obstacle"].sel(lon=lon, lat=lat, method="nearest"))
    assert not bool(ob["obstacle"].sel(lon=25.5, lat=36.0, method="nearest"))
    assert int(ob["island"].sum()) > 0
    with pytest.raises(ValueError, match="outside the elevation data"):
        load_obstacles((50.0, 55.0, 10.0, 12.0), resolution_deg=0.125, cache=False)


def test_bad_ssh_inputs_are_one_line_errors(tmp_path):
    lat, lon = np.arange(35.0, 36.01, 0.125), np.arange(10.0, 11.01, 0.125)
    eta = np.zeros((2, lat.size, lon.size))
    times = np.array(["2005-04-01", "2005-04-02"], "datetime64[ns]")
    bad = eta.copy()
    bad[1] = np.nan
    path = tmp_path / "allnan.nc"
    _ssh(bad, lat, lon, times).to_netcdf(path)
    with pytest.raises(ValueError, match=r"allnan\.nc: variable 'adt' is NaN everywhere at "
                                         r"2005-04-02") as err:
        geostrophic_currents(path)
    assert "\n" not in str(err.value)
    irregular = lon.copy()
    irregular[3] += 0.05
    with pytest.raises(ValueError, match="coordinate 'longitude' is irregular"):
        geostrophic_currents(_ssh(eta, lat, irregular, times))
    with pytest.raises(ValueError, match="no sea-surface height variable"):
        geostrophic_currents(_ssh(eta, lat, lon, times, name="sst"))
    with pytest.raises(ValueError, match="no latitude dimension"):
        geostrophic_currents(_ssh(eta, lat, lon, times, lat_name="row"))


def test_open_currents_refuses_ssh_only_and_names_the_function(tmp_path):
    lat, lon = np.arange(35.0, 36.01, 0.125), np.arange(10.0, 11.01, 0.125)
    path = tmp_path / "adt_only.nc"
    _ssh(np.zeros((1, lat.size, lon.size)), lat, lon).to_netcdf(path)
    with pytest.raises(ValueError, match=r"adt_only\.nc: no velocity variables.*"
                                         r"geostrophic_currents") as err:
        open_currents(path)
    assert "\n" not in str(err.value)
