"""The paper's guarantee, flown: on the currents it planned on, MTR never strands.

Doering et al. (abstract; Sec. III): applying the HJ-MTR policy closed-loop "guarantees
safe operation when the currents are known". Here the benchmark's own path
(`strandrisk.study.benchmark.fly_mission`: daily replanning on 48-h forecasts, a heading every
10 minutes) flies MTR with the truth as its forecast, from starts that the full-horizon
solve on the truth marks safe and reachable, among analytic obstacle fields: an island
in a current, a coast the current sets onto, a strait between two islands, a jet
through a gap. Before issue 20's fix the value ran away beside obstacles into phantom
targets that pulled MTR ashore even on a perfect forecast.
"""

import numpy as np
import pytest
import xarray as xr
from scipy import ndimage

from strandrisk.fields.bathymetry import load_obstacles
from strandrisk.fields.sources import DatasetSource, PerfectForecast
from strandrisk.ocean import analytic
from strandrisk.reach.reachability import solve_mtr
from strandrisk.study import benchmark as bm

REGION = (-118.0, -115.0, 30.0, 33.0)
T0 = np.datetime64("2022-01-01T00")
TIMES = np.arange(T0, T0 + np.timedelta64(121, "h"), np.timedelta64(3, "h"))
TARGET = (-116.2, 31.5, 0.1)
HORIZON = np.timedelta64(72, "h")
BENCH = bm.BenchmarkSettings(controllers=("MTR", "MTR-no-Obs"), forecast_hours=72.0)


def elevation(bumps):
    """Seabed at -3000 m with Gaussian shoals ``(lon, lat, radius_deg)`` (shallower than
    150 m within the radius) and straight coasts ``("coast", lon)`` (land east of it)."""
    lon = np.arange(REGION[0] - 0.3, REGION[1] + 0.3, 0.02)
    lat = np.arange(REGION[2] - 0.3, REGION[3] + 0.3, 0.02)
    X, Y = np.meshgrid(lon, lat)
    z = np.full(X.shape, -3000.0)
    for b in bumps:
        if b[0] == "coast":
            z = np.maximum(z, -3000.0 + 3500.0 * (X > b[1]))
        else:
            # above -150 m where exp(-r^2 / R^2) > 2850 / 3500: r < 0.45 R
            R = b[2] / 0.45
            z = np.maximum(z, -3000.0 + 3500.0 * np.exp(-((X - b[0]) ** 2 + (Y - b[1]) ** 2)
                                                        / R ** 2))
    return xr.DataArray(z.astype("float32"), coords={"lat": lat, "lon": lon},
                        dims=("lat", "lon"), name="z", attrs={"units": "m"})


def uniform(u, v):
    return lambda: analytic.uniform_current(u, v, region=REGION, resolution_deg=1 / 12,
                                            times=TIMES)


CASES = {
    # a chain of islands across a current 1.6x the thrust, upstream of the target
    "islands": (uniform(0.16, 0.03), [(-116.9, 31.8, 0.12), (-116.9, 31.45, 0.12),
                                     (-116.9, 31.1, 0.12), (-117.4, 31.6, 0.1)]),
    # a coast just east of the target, the current setting onto it at 2x the thrust
    "coast": (uniform(0.18, -0.08), [("coast", -115.95)]),
    # a strait between two large islands across the current
    "strait": (uniform(0.15, 0.02), [(-116.8, 32.05, 0.45), (-116.8, 30.95, 0.45)]),
    # a jet 5x the thrust through a field of shoals
    "jet": (lambda: analytic.highway(0.5, centre_lat=31.5, half_width_km=30.0, region=REGION,
                                     resolution_deg=1 / 12, times=TIMES),
            [(-116.9, 31.75, 0.1), (-116.9, 31.3, 0.08), (-117.4, 31.5, 0.08),
             (-116.55, 31.6, 0.06)]),
}


@pytest.mark.parametrize("name", list(CASES))
def test_mtr_never_strands_on_known_currents_from_a_safe_reachable_start(name):
    make, bumps = CASES[name]
    truth = make()
    obstacles = load_obstacles(REGION, elevation=elevation(bumps), cache=False)
    source = PerfectForecast(DatasetSource(truth))
    sol = solve_mtr(truth, TARGET, obstacles=obstacles, t_end=T0 + HORIZON, policy=False)
    free = solve_mtr(truth, TARGET, t_end=T0 + HORIZON, policy=False)
    ttr0, free0 = sol.ttr_h.isel(time=0).values, free.ttr_h.isel(time=0).values
    # Safe and reachable, a cell clear of the unsafe set (the map is resolution-limited
    # there: `test_reachability`), 3-48 h out (the 72-h mission leaves a day to spare for
    # the map's resolution-limited misses by the outflow edge); half of them, where
    # the obstacles lengthen the trip by over 3 h (the route must go round).
    unsafe = ndimage.binary_dilation(np.isinf(sol.value.isel(time=0).values),
                                     np.ones((3, 3), bool))
    ok = np.isfinite(ttr0) & ~unsafe & (ttr0 > 3.0) & (ttr0 < 48.0)
    around = ok & ~(np.nan_to_num(free0, nan=np.inf) > ttr0 - 3.0)
    rng = np.random.default_rng(0)
    starts = []
    for sel in (around, ok & ~around):
        jj, ii = np.nonzero(sel)
        starts += [(jj[k], ii[k]) for k in rng.permutation(jj.size)[:6]]
    assert len(starts) >= 6, (len(starts), around.sum())
    outcomes = {"MTR": [], "MTR-no-Obs": []}
    for k, (j, i) in enumerate(starts):
        mission = {"mission": k, "t_start": str(T0), "t_final": str(T0 + HORIZON),
                   "box_lon_min": REGION[0], "box_lon_max": REGION[1],
                   "box_lat_min": REGION[2], "box_lat_max": REGION[3],
                   "target_lon": TARGET[0], "target_lat": TARGET[1],
                   "target_radius_deg": TARGET[2],
                   "start_lon": float(sol.lon[i]), "start_lat": float(sol.lat[j])}
        flown = bm.fly_mission(mission, BENCH, source, obstacles)
        for c in outcomes:
            outcomes[c].append(int(flown[c][0]["outcome"].values[0]))
    mtr = np.array(outcomes["MTR"])
    assert not (mtr == 2).any(), mtr  # never stranded
    assert (mtr == 1).all(), mtr  # and it keeps the map's promise: it arrives


def test_perfect_forecast_is_the_truth_and_travels_to_a_worker():
    import pickle

    truth = CASES["coast"][0]()
    source = PerfectForecast(DatasetSource(truth))
    fc = source.forecast(T0 + np.timedelta64(1, "D"), REGION)
    hc = source.hindcast(T0 + np.timedelta64(1, "D"), T0 + np.timedelta64(5, "D"), REGION)
    xr.testing.assert_identical(fc, hc)  # 5 days from T0 + 1 d, cut at the truth's end
    assert source.latest_issue(T0 + np.timedelta64(30, "h")) == T0 + np.timedelta64(1, "D")
    back = pickle.loads(pickle.dumps(source))  # a Dask worker gets it pickled
    xr.testing.assert_identical(back.forecast(T0, REGION), source.forecast(T0, REGION))
