"""The cost of a hazard solve relative to a plain one (same problem, same run).

Problems of `bench_hj.py`: ``mission74`` (the 74 x 74 box a controller solves ~30
times per mission, 5 days, an obstacle) and ``gyre+obstacle`` (200 x 200). The hazard is
a shipping-lane-like band (10 km half-width, diagonal) plus a smooth patch, on the
solver grid. Variants, all with the policy slopes (what a controller needs):

* ``plain``         -- ``solve_mtr`` without a hazard (the peer of every ratio);
* ``w=0 (+hours)``  -- a hazard with weight 0: the plain kernel plus the transport of
  the hours in hazard (what scoring MTR's exposure costs);
* ``w=1``           -- the running cost in the kernel plus the transport;
* ``w=1, h(t)``     -- a hazard moving in time (hourly slices): interpolated per stage.

Warm times, interleaved A/B (the machine is shared), the best of ``REPEATS`` each, a
new hazard field every call (no recompile). Run: ``.venv/bin/python
benchmarks/bench_hazard.py``.
"""

import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_hj import U_MAX, gyre_problem, mission_problem  # noqa: E402

from strandrisk.fields import hazards  # noqa: E402
from strandrisk.reach.reachability import solve_mtr  # noqa: E402

REPEATS = 5


def band_and_patch(ds, shift_deg=0.0):
    lat, lon = ds.lat.values, ds.lon.values
    x0, x1 = lon[0] + shift_deg, lon[-1] + shift_deg
    lane = hazards.lane_hazard(lat, lon, lanes=[np.array([[x0, lat[0]], [x1, lat[-1]]])])
    patch = hazards.garbage_patch(lat, lon, hazards.GarbagePatch(
        centre_lon=float(lon.mean()) + shift_deg, centre_lat=float(lat.mean()), area_km2=2e5))
    return hazards.hazard_dataset(lane, patch)


def moving(ds, hz):
    times = np.arange(ds.time.values[0], ds.time.values[-1] + np.timedelta64(1, "h"),
                      np.timedelta64(1, "h"))
    k = np.arange(times.size)
    shifted = np.stack([np.roll(hz.hazard.values, int(i // 6), axis=1) for i in k])
    return xr.DataArray(shifted, dims=("time", "lat", "lon"),
                        coords={"time": times, "lat": ds.lat.values, "lon": ds.lon.values},
                        name="hazard")


def main():
    for name, (ds, obs, target) in (("mission74", mission_problem()),
                                    ("gyre+obstacle", gyre_problem())):
        hz = [band_and_patch(ds, s) for s in (0.0, 0.25)]
        hzt = [moving(ds, h) for h in hz]
        variants = {
            "plain": lambda k: dict(),
            "w=0 (+hours)": lambda k, h=hz: dict(hazard=h[k % 2], hazard_weight=0.0),
            "w=1": lambda k, h=hz: dict(hazard=h[k % 2], hazard_weight=1.0),
            "w=1, h(t)": lambda k, h=hzt: dict(hazard=h[k % 2], hazard_weight=1.0),
        }
        for kw in variants.values():  # compile once each
            solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obs, **kw(0))
        best = {v: np.inf for v in variants}
        for k in range(REPEATS):
            for v, kw in variants.items():
                t0 = time.perf_counter()
                solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obs, **kw(k + 1))
                best[v] = min(best[v], time.perf_counter() - t0)
        print(f"\n{name}: {ds.sizes['lat']} x {ds.sizes['lon']}, {ds.sizes['time']} current "
              f"times, warm best of {REPEATS}")
        for v, t in best.items():
            print(f"  {v:14s} {t:8.3f} s   {t / best['plain']:5.2f}x plain")


if __name__ == "__main__":
    main()
