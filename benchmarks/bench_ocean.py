"""Synthetic ocean: speed and peak memory against the targets of issue 4.

Targets: a 5-day forecast over a 4x4 degree box (1/12 degree, hourly, 121 steps) in
under 1 s after warm-up; a 10-day whole-region hindcast in under 20 s; peak memory
of any call under 4 GB. Times are wall clock (the machine's other load counts);
"process CPU s" is the child process's CPU time, imports included. Each case runs in
a fresh subprocess so its peak resident memory (``ru_maxrss``) is its own. The peer,
measured in the same run, is reading the same 10-day whole-region field back from a
local NetCDF file (what a real-archive source would do at best): the ratio says what
generating costs against reading.

    .venv/bin/python benchmarks/bench_ocean.py
"""

import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BOX = (-124.0, -120.0, 30.0, 34.0)
ISSUE = np.datetime64("2022-06-15")
TARGETS = {"forecast_warm": 1.0, "hindcast_10d": 20.0}
GB = 1024.0**3


def _case(name: str, tmp: str) -> dict:
    import xarray as xr

    from strandrisk.ocean import SyntheticOcean

    t0 = time.perf_counter()
    out = {}
    if name == "forecast_cold":
        SyntheticOcean(seed=0).forecast(ISSUE, BOX)
        out["seconds"] = time.perf_counter() - t0
    elif name == "forecast_warm":
        ocean = SyntheticOcean(seed=0)
        ocean.forecast(ISSUE, BOX)
        times = []
        for k in range(1, 6):
            t0 = time.perf_counter()
            ocean.forecast(ISSUE + np.timedelta64(k, "D"), BOX)
            times.append(time.perf_counter() - t0)
        out["seconds"] = float(np.median(times))
    elif name == "hindcast_10d":
        ocean = SyntheticOcean(seed=0)
        ocean.forecast(ISSUE, BOX)  # warm: static fields built
        t0 = time.perf_counter()
        ds = ocean.hindcast(ISSUE, ISSUE + np.timedelta64(10, "D"), progress=False)
        out["seconds"] = time.perf_counter() - t0
        out["shape"] = list(ds["u"].shape)
        ds.to_netcdf(Path(tmp) / "hindcast.nc")
    elif name == "peer_read_netcdf":
        t0 = time.perf_counter()
        with xr.open_dataset(Path(tmp) / "hindcast.nc") as ds:
            ds.load()
        out["seconds"] = time.perf_counter() - t0
    out["cpu_seconds"] = time.process_time()
    out["maxrss_gb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / GB
    return out


def _run(name: str, tmp: str) -> dict:
    res = subprocess.run([sys.executable, __file__, "--child", name, tmp], check=True,
                         capture_output=True, text=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main():
    with tempfile.TemporaryDirectory() as tmp:
        r = {name: _run(name, tmp) for name in
             ("forecast_cold", "forecast_warm", "hindcast_10d", "peer_read_netcdf")}
    print(f"{'case':<22}{'seconds':>10}{'target':>10}{'peak RSS GB':>14}"
          f"{'process CPU s':>16}")
    for name, v in r.items():
        target = TARGETS.get(name)
        t = f"< {target:g}" if target else "-"
        print(f"{name:<22}{v['seconds']:>10.3f}{t:>10}{v['maxrss_gb']:>14.2f}"
              f"{v['cpu_seconds']:>16.1f}")
    peak = max(v["maxrss_gb"] for v in r.values())
    print(f"hindcast shape {r['hindcast_10d']['shape']} (time, lat, lon)")
    print(f"peak memory of any call: {peak:.2f} GB (target < 4 GB)")
    ratio = r["hindcast_10d"]["seconds"] / r["peer_read_netcdf"]["seconds"]
    print(f"ratio generate / read the same field from local NetCDF: {ratio:.2f}")
    ok = (r["forecast_warm"]["seconds"] < 1.0 and r["hindcast_10d"]["seconds"] < 20.0
          and peak < 4.0)
    print("all targets met" if ok else "TARGET MISSED")


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        print(json.dumps(_case(sys.argv[2], sys.argv[3])))
    else:
        main()
