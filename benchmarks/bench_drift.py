"""The stranding study's full drift problem in strandrisk and in OceanParcels 3.1.4 (JIT).

10,000 free floaters, 90 days at 10-minute steps (12,960 RK4 steps), a daily 1/12
degree field over the paper's region, the real obstacle mask (load_obstacles), starts
uniform outside obstacles. Both codes read the same NetCDF written to a temporary
folder; OceanParcels runs in its own venv (.venv-parcels, from
benchmarks/requirements-parcels.txt) in a subprocess.

Convention: OceanParcels converts m/s to degrees with 1852 * 60 m per degree, the
package with grid.M_PER_DEG (mean Earth radius, 111,195 m per degree). The comparison
is like-for-like: strandrisk runs here with ``m_per_deg=1852 * 60``; the package
default stays the mean radius, the one its haversine distances use.

strandrisk is timed with both engines: the Numba floater loop (`strandrisk.sim.drift`,
the default for free floaters) on one thread -- like for like with OceanParcels' one
-- and on two, and the JAX loop (which also carries controllers) in float64 and
float32. The headline ratio is Parcels / Numba on one thread.

The field is synthetic (a smooth random non-divergent eddy field plus a large-scale
gyre, speeds up to about 1 m/s), or the project's SyntheticOcean truth sampled daily
with ``--ocean synthetic``.

    .venv/bin/python benchmarks/bench_drift.py            # full size
    .venv/bin/python benchmarks/bench_drift.py --small    # 1,000 floaters, 10 days
    .venv/bin/python benchmarks/bench_drift.py --skip-jax # the numba engine only
"""

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

from strandrisk.fields import grid
from strandrisk.fields.bathymetry import load_obstacles, sample_free_points
from strandrisk.fields.schema import OUTCOME_FLAGS, currents_dataset
from strandrisk.sim.simulation import simulate

ROOT = Path(__file__).resolve().parents[1]
PARCELS_PY = ROOT / ".venv-parcels" / "bin" / "python"
PEER = ROOT / "benchmarks" / "peers" / "parcels_drift.py"
START = np.datetime64("2022-03-01T00:00", "ns")
M_PER_DEG_PARCELS = 1852.0 * 60.0


def random_field(days: int, seed: int = 0) -> xr.Dataset:
    """Daily smooth random streamfunction field over the paper's region (synthetic)."""
    lon, lat = grid.region_axes(grid.PAPER_REGION)
    rng = np.random.default_rng(seed)
    x = np.deg2rad(lon)[None, :] * grid.EARTH_RADIUS_M * np.cos(np.deg2rad(27.5))
    y = np.deg2rad(lat)[:, None] * grid.EARTH_RADIUS_M
    n_modes = 24
    wl = rng.uniform(150e3, 700e3, n_modes)  # wavelengths of the eddies
    ang = rng.uniform(0, 2 * np.pi, n_modes)
    kx, ky = 2 * np.pi / wl * np.cos(ang), 2 * np.pi / wl * np.sin(ang)
    amp = 0.08 * wl / (2 * np.pi) * rng.uniform(0.5, 1.0, n_modes)  # ~0.08 m/s per mode
    phase = rng.uniform(0, 2 * np.pi, n_modes)
    omega = 2 * np.pi / (rng.uniform(20, 80, n_modes) * 86400.0)  # drifting phases
    times = START + np.arange(days + 1) * np.timedelta64(1, "D")
    u = np.zeros((times.size, lat.size, lon.size), np.float32)
    v = np.zeros_like(u)
    # A weak basin-scale gyre: eastward in the north, westward in the south.
    ug = 0.1 * np.sin(np.pi * (lat - 15.0) / 25.0 - np.pi / 2)[:, None] * np.ones_like(x)
    for k, t in enumerate(np.arange(times.size) * 86400.0):
        uu = ug.copy()
        vv = np.zeros_like(uu)
        for m in range(n_modes):
            arg = kx[m] * x + ky[m] * y + phase[m] + omega[m] * t
            c = amp[m] * np.cos(arg)
            uu += -c * ky[m]  # u = -dpsi/dy, v = dpsi/dx for psi = amp sin(arg)
            vv += c * kx[m]
        u[k], v[k] = uu, vv
    return currents_dataset(u, v, times, lat, lon,
                            attrs={"title": "synthetic random eddy field (bench_drift)"})


def synthetic_ocean_field(days: int, seed: int = 0) -> xr.Dataset:
    """The project's SyntheticOcean truth, sampled daily (synthetic)."""
    from strandrisk.ocean import SyntheticOcean

    ocean = SyntheticOcean(seed=seed)
    start = max(START, ocean.start)
    return ocean.hindcast(start, start + np.timedelta64(days, "D"), grid.PAPER_REGION,
                          step=np.timedelta64(1, "D"))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--small", action="store_true", help="1,000 floaters for 10 days")
    ap.add_argument("--n", type=int, default=None, help="number of floaters")
    ap.add_argument("--days", type=int, default=None, help="run length in days")
    ap.add_argument("--ocean", choices=("random", "synthetic"), default="random")
    ap.add_argument("--threads", type=int, choices=(1, 2), default=1,
                    help="threads of the jax engine runs (2: two halves on two threads)")
    ap.add_argument("--skip-jax", action="store_true",
                    help="only the numba engine (the default for free floaters)")
    ap.add_argument("--no-parcels", action="store_true", help="strandrisk only")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    n = a.n or (1000 if a.small else 10_000)
    days = a.days or (10 if a.small else 90)
    dt_s = 600.0

    t_setup = time.perf_counter()
    # One day more than the run: the Parcels peer asks for one step past the end.
    ds = (random_field if a.ocean == "random" else synthetic_ocean_field)(days + 1, a.seed)
    obst_full = load_obstacles(grid.PAPER_REGION)
    lon0, lat0 = sample_free_points(obst_full, n, seed=a.seed)
    # Like for like: the Parcels peer only checks the mask, so no distance tracking.
    obst = obst_full[["obstacle"]]
    speed = np.hypot(ds["u"].values, ds["v"].values)
    print(f"field: {a.ocean}, {ds.sizes['time']} daily levels of {ds.sizes['lat']} x "
          f"{ds.sizes['lon']} (1/12 deg), speed p99 {np.percentile(speed, 99):.2f} m/s, "
          f"max {speed.max():.2f} m/s; obstacles {float(obst['obstacle'].mean()):.1%} of cells")
    print(f"problem: {n} floaters, {days} days, dt {dt_s:.0f} s "
          f"({int(days * 86400 / dt_s)} RK4 steps)")

    with tempfile.TemporaryDirectory(prefix="bench_drift_") as tmp:
        tmp = Path(tmp)
        field_nc, obst_nc = tmp / "field.nc", tmp / "obstacles.nc"
        starts, out = tmp / "starts.npz", tmp / "parcels.npz"
        enc = {"time": {"units": "seconds since 2022-01-01", "dtype": "float64"}}
        ds[["u", "v"]].to_netcdf(field_nc, encoding=enc)
        xr.Dataset({"obstacle": obst["obstacle"].astype(np.float32)}).to_netcdf(obst_nc)
        np.savez(starts, lon=lon0, lat=lat0, days=days, dt_s=dt_s)
        print(f"setup {time.perf_counter() - t_setup:.1f} s")

        # strandrisk: read the same file lazily, window by window.
        def run_strandrisk(engine, precision="float64", threads=1, nudge_deg=0.0):
            with xr.open_dataset(field_nc) as f:
                t0 = time.perf_counter()
                r = simulate(f, lon0 + nudge_deg, lat0, f["time"].values[0],
                             duration=np.timedelta64(days, "D"),
                             dt=np.timedelta64(int(dt_s), "s"), obstacles=obst,
                             m_per_deg=M_PER_DEG_PARCELS, precision=precision,
                             threads=threads, engine=engine, progress=False)
                return r, time.perf_counter() - t0

        # name -> (result, wall s of the first call, wall s of the second call or None)
        runs = {}
        r, first = run_strandrisk("numba")
        runs["numba float64, 1 thread"] = (r, first, run_strandrisk("numba")[1])
        r, first = run_strandrisk("numba", threads=2)
        runs["numba float64, 2 threads"] = (r, first, None)
        if not a.skip_jax:
            for prec in ("float64", "float32"):
                r, first = run_strandrisk("jax", prec, threads=a.threads)
                runs[f"jax {prec}, {a.threads} thread(s)"] = (r, first, None)
        r = runs["numba float64, 1 thread"][0]
        counts = {k: int((r.outcome.values == v).sum()) for k, v in OUTCOME_FLAGS.items()}
        print(f"outcomes (numba float64): {counts}")
        for name, (_, first, second) in runs.items():
            warm = f", {second:.2f} s (second call)" if second is not None else ""
            print(f"strandrisk {name}: {first:.2f} s (first call, with compile or cache "
                  f"load){warm}")
        if "jax float64, 1 thread(s)" in runs:
            rj = runs["jax float64, 1 thread(s)"][0]
            both = (r.outcome.values == 0) & (rj.outcome.values == 0)
            d = np.hypot(r.end_lon.values - rj.end_lon.values,
                         r.end_lat.values - rj.end_lat.values)[both]
            disp = grid.haversine_km(lon0, lat0, r.end_lon.values, r.end_lat.values)[both]
            rel = grid.haversine_km(r.end_lon.values, r.end_lat.values, rj.end_lon.values,
                                    rj.end_lat.values)[both] / np.maximum(disp, 1e-9)
            print(f"numba vs jax engine (float64, rounding differences only): same outcome "
                  f"for {int((r.outcome.values == rj.outcome.values).sum())} of {n}; final "
                  f"positions of {int(both.sum())} that ran to the end differ by max "
                  f"{d.max():.2e} deg, median {np.median(d):.2e} deg; "
                  f"{int((rel > 0.005).sum())} over 0.5 % of the displacement")
        # Control: the same run from starts 1e-7 degree (1 cm) further east. Where the
        # flow is chaotic such a difference grows like any rounding difference does.
        r_nudge, _ = run_strandrisk("numba", nudge_deg=1e-7)
        ok = ((r.outcome.values == 0) & (r_nudge.outcome.values == 0))
        disp = grid.haversine_km(lon0, lat0, r.end_lon.values, r.end_lat.values)
        ok &= disp > 1.0
        rel = grid.haversine_km(r.end_lon.values, r.end_lat.values, r_nudge.end_lon.values,
                                r_nudge.end_lat.values)[ok] / disp[ok]
        print(f"control, starts moved by 1 cm: final positions differ by max {rel.max():.3%}, "
              f"p99 {np.percentile(rel, 99):.4%} of the displacement; "
              f"{int((rel > 0.005).sum())} of {rel.size} over 0.5 %")
        if a.no_parcels:
            return
        if not PARCELS_PY.exists():
            sys.exit(f"no {PARCELS_PY}: build it with `uv venv --python 3.11 .venv-parcels && "
                     "uv pip install --python .venv-parcels/bin/python --require-hashes "
                     "-r benchmarks/requirements-parcels.txt`")
        t0 = time.perf_counter()
        subprocess.run([str(PARCELS_PY), str(PEER), str(field_nc), str(obst_nc), str(starts),
                        str(out)], check=True)
        wall_proc = time.perf_counter() - t0
        p = np.load(out)
        wall_p = float(p["wall_s"])
        print(f"parcels:    {wall_p:.2f} s (execute, JIT), {wall_proc:.2f} s (whole process)")
        for name, (_, first, second) in runs.items():
            warm = (f", {wall_p / second:.2f}x (second call)" if second is not None else "")
            print(f"ratio parcels / strandrisk {name}: {wall_p / first:.2f}x (first call)"
                  f"{warm}")

        for name, (res, _, _) in runs.items():
            both = (res.outcome.values == OUTCOME_FLAGS["timeout"]) & p["alive"]
            same = int(((res.outcome.values != OUTCOME_FLAGS["timeout"])
                        == ~p["alive"]).sum())
            disp = grid.haversine_km(lon0, lat0, res.end_lon.values, res.end_lat.values)
            diff = grid.haversine_km(p["lon"], p["lat"], res.end_lon.values, res.end_lat.values)
            ok = both & (disp > 1.0)
            rel = diff[ok] / disp[ok]
            print(f"[{name}] stopped: strandrisk {int((res.outcome.values != 0).sum())}, "
                  f"parcels {int((~p['alive']).sum())}; same stopped/running verdict for "
                  f"{same} of {n}; {int(both.sum())} ran to the end in both")
            print(f"[{name}] final positions vs parcels (both ran to the end, displacement > "
                  f"1 km): difference max {diff[both].max():.3f} km, median "
                  f"{np.median(diff[both]) * 1e3:.2f} m; relative to displacement max "
                  f"{rel.max():.3%}, p99 {np.percentile(rel, 99):.4%}, median "
                  f"{np.median(rel):.5%}; {int((rel > 0.005).sum())} of {rel.size} over 0.5 %")


if __name__ == "__main__":
    main()
