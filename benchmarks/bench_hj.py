"""HJ-MTR solve: strandrisk against StanfordASL's hj_reachability 0.7.0, one run.

Two problems of the issue's size (200 x 200 grid, 5-day horizon, hourly saved values):

* ``gyre+obstacle`` -- time-varying currents (a double gyre peaking at 1.4 m/s, 14x
  the thrust) and one obstacle of 1 x 1 degree on the 1/12-degree grid: wall times.
* ``mission74`` -- the size a controller solves ~30 times per mission: a 74 x 74 box
  (1/12 degree) cut from ``gyre+obstacle`` (holding part of the obstacle), 5 days.
* Zermelo error statistics (first, `error_statistics`) -- the TTR maps of the default
  (signed-distance) target, the old staircase and the peer (whose target is the same
  staircase) against the closed form at random starts, 6 currents weaker and stronger
  than the thrust at 1.39 km spacing: median, p90 and mean signed error.
* ``zermelo`` -- a uniform current of the same size (0.02-degree grid), where the
  minimum time to reach the disc has a closed form: wall times and each solver's
  error against it (cells with 0 < closed form < 100 h; the front near 120 h is
  smeared by both schemes alike).

strandrisk runs in this process, with and without the policy slopes: "value only"
(``policy=False``) computes what the peer computes -- the value tube, plus the TTR
map -- and is the like-for-like ratio; the default also writes the slopes
``dvalue_dx/dy`` the controllers steer by (a peer user computes those afterwards).
hj_reachability (accuracy "high": WENO3, TVD-RK3, global Lax-Friedrichs) runs as a
subprocess in its own venv on problem files written to /tmp
(``benchmarks/peers/hj_peer.py``, the same MTR formulation). "cold" includes
compilation; "warm" is the best of further solves (six for strandrisk, alternating
between two forecasts; three for the peer) -- for strandrisk of new
forecasts of the same shape (no recompile), for the peer repeats of its solve (its
dynamics object is a static argument: a new forecast recompiles). strandrisk's
"medium" (WENO3, TVD-RK2) is listed because its error equals "high"'s on zermelo; the
"TTR tube agreement" table shows how far "high" and "medium" are from "very_high" on
the gyre (no closed form there), so that "equal accuracy" can be judged on both.
Build the peer venv once::

    uv venv --python 3.11 .venv-hj
    VIRTUAL_ENV=.venv-hj uv pip install --require-hashes -r benchmarks/requirements-hj.txt
    .venv/bin/python benchmarks/bench_hj.py
"""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

from strandrisk.fields.grid import M_PER_DEG
from strandrisk.fields.schema import to_seconds
from strandrisk.ocean import analytic
from strandrisk.reach.reachability import SolverSettings, solve_mtr
from strandrisk.reach.zermelo import zermelo_time_s

ROOT = Path(__file__).resolve().parents[1]
PEER_PY = ROOT / ".venv-hj" / "bin" / "python"
N = 200
U_MAX = 0.1
T0 = np.datetime64("2022-01-01T00", "ns")
TIMES = (T0, T0 + np.timedelta64(5, "D"), np.timedelta64(3, "h"))
ZERMELO_C = (0.06, 0.03)
MAX_H = 100.0


def gyre_problem(epsilon=0.25):
    res = 1.0 / 12.0
    region = (-140.0, -140.0 + (N - 1) * res, 20.0, 20.0 + (N - 1) * res)
    ds = analytic.double_gyre(0.13, epsilon=epsilon, omega_rad_s=2 * np.pi / (4 * 86400.0),
                              region=region, resolution_deg=res, times=TIMES)
    ds = ds.isel(lat=slice(0, N), lon=slice(0, N))
    lon, lat = ds.lon.values, ds.lat.values
    LON, LAT = np.meshgrid(lon, lat)
    c_lon, c_lat = lon[N // 2], lat[N // 2]
    obstacle = (np.abs(LON - (c_lon + 2.0)) <= 0.5) & (np.abs(LAT - (c_lat - 3.0)) <= 0.5)
    obs = xr.Dataset({"obstacle": (("lat", "lon"), obstacle)}, coords={"lat": lat, "lon": lon})
    return ds, obs, (float(c_lon), float(c_lat), 0.1)


def mission_problem(epsilon=0.25):
    ds, obs, _ = gyre_problem(epsilon)
    cut = dict(lat=slice(60, 134), lon=slice(100, 174))
    box = ds.isel(**cut)
    return box, obs.isel(**cut), (float(box.lon[37]), float(box.lat[37]), 0.1)


def zermelo_problem():
    res = 0.02
    region = (-2.0, -2.0 + (N - 1) * res, -2.0, -2.0 + (N - 1) * res)
    ds = analytic.uniform_current(*ZERMELO_C, region=region, resolution_deg=res, times=TIMES)
    ds = ds.isel(lat=slice(0, N), lon=slice(0, N))
    return ds, None, (0.5113, 0.3071, 0.1)  # off the grid's symmetry


def exact_h(ds, target):
    LON, LAT = np.meshgrid(ds.lon.values, ds.lat.values)
    tl, tb, r = target
    return zermelo_time_s((LON - tl) * M_PER_DEG * np.cos(np.deg2rad(tb)),
                          (LAT - tb) * M_PER_DEG, *ZERMELO_C, U_MAX, r * M_PER_DEG) / 3600.0


def ttr_from_value(value_s, save_t):
    """TTR (h) at the first saved time from J* in seconds (NaN where J* > 0 or blocked)."""
    span = save_t[-1] - save_t[0]
    v = value_s[0]
    return np.where(np.isfinite(v) & (v <= 0), (span + v) / 3600.0, np.nan)


def errors(ttr_h, exact):
    use = (exact > 0) & (exact < MAX_H)
    e = np.abs(ttr_h - exact)[use]
    missing = np.isnan(e).mean()
    return float(np.nanmean(e)), float(np.nanmax(e)), float(missing)


def ttr_agreement(a, b):
    """How far TTR tube ``a`` is from ``b`` (same grid): |a - b| where both reach, in h.

    Returns (mean, 99th percentile, max) of ``|a - b|`` over the cells and saved times
    where both reach the target, and the fraction of cells reachable in exactly one.
    """
    a, b = np.asarray(a), np.asarray(b)
    both = np.isfinite(a) & np.isfinite(b)
    d = np.abs(a - b)[both]
    either = np.isfinite(a) | np.isfinite(b)
    mismatch = (np.isfinite(a) != np.isfinite(b)).sum() / max(int(either.sum()), 1)
    return float(d.mean()), float(np.percentile(d, 99)), float(d.max()), float(mismatch)


def write_problem(path, ds, obs, target):
    save_t = np.linspace(0.0, to_seconds(ds.time.values[-1], ds.time.values[0]),
                         int(round(to_seconds(ds.time.values[-1], ds.time.values[0]) / 3600)) + 1)
    np.savez(path, lon=ds.lon.values, lat=ds.lat.values,
             field_t=to_seconds(ds.time.values, ds.time.values[0]),
             u=ds.u.values, v=ds.v.values,
             obstacle=(np.zeros((ds.sizes["lat"], ds.sizes["lon"]), bool) if obs is None
                       else obs.obstacle.values),
             target=np.asarray(target, float), u_max=U_MAX, save_t=save_t)
    return save_t


def run_peer(problem, result):
    if not PEER_PY.exists():
        print(f"  peer venv missing ({PEER_PY}); see the module docstring", flush=True)
        return None
    t0 = time.perf_counter()
    subprocess.run([str(PEER_PY), str(ROOT / "benchmarks" / "peers" / "hj_peer.py"),
                    str(problem), str(result)], check=True,
                   env={**os.environ, "PYTHONPATH": ""})
    out = dict(np.load(result))
    out["process_s"] = time.perf_counter() - t0
    return out


def time_ours(ds, obs, target, new_ds, settings=None, policy=True):
    t0 = time.perf_counter()
    sol = solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obs, settings=settings,
                    policy=policy)
    cold = time.perf_counter() - t0
    warm = np.inf
    for ds_k in (new_ds, ds) * 3:  # the best of six: the machine is shared
        t0 = time.perf_counter()
        sol2 = solve_mtr(ds_k, target, u_max_mps=U_MAX, obstacles=obs, settings=settings,
                         policy=policy)
        warm = min(warm, time.perf_counter() - t0)
    return sol, sol2, cold, warm


#: (accuracy, policy slopes) of the strandrisk runs; "value only" (policy=False) is the
#: like-for-like one: the value tube (and TTR) and nothing else, as the peer computes.
VARIANTS = (("high", True), ("high", False), ("medium", True), ("medium", False),
            ("very_high", True))


#: The TTR error statistics of the issue (as tests/test_reachability.py's
#: ``ZERMELO_CURRENTS``): uniform currents weaker and stronger than the thrust, a 0.1-degree
#: disc, 0.0125-degree (1.39 km) grid over a 1.2-degree box, 3 days; starts uniform in
#: the box with a closed-form time below 48 h, the map interpolated bilinearly there.
STATS_CURRENTS = ((0.03, 0.01), (-0.05, 0.04), (0.0, -0.08), (0.12, 0.05), (-0.1, -0.15),
                  (0.2, 0.0))
STATS_TIMES = (T0, T0 + np.timedelta64(3, "D"), np.timedelta64(6, "h"))


def error_statistics(tmp, res=0.0125, half=0.6, n=250, seed=0):
    """Median, p90 and mean signed TTR error (h) of strandrisk (default, staircase), peer."""
    rng = np.random.default_rng(seed)
    target = (0.0113, 0.0071, 0.1)
    errs = {"strandrisk default (signed distance)": [], "strandrisk staircase (margin 0)": [],
            "hj_reachability high": []}
    for k, c in enumerate(STATS_CURRENTS):
        ds = analytic.uniform_current(*c, region=(-half, half, -half, half),
                                      resolution_deg=res, times=STATS_TIMES)
        lon, lat = rng.uniform(-half + 0.05, half - 0.05, (2, 8 * n))
        ex = zermelo_time_s((lon - target[0]) * M_PER_DEG * np.cos(np.deg2rad(target[1])),
                            (lat - target[1]) * M_PER_DEG, *c, U_MAX,
                            target[2] * M_PER_DEG) / 3600.0
        use = np.where((ex > 0) & (ex < 48.0))[0][:n]
        pts = dict(lon=xr.DataArray(lon[use]), lat=xr.DataArray(lat[use]))
        maps = {}
        for label, margin in (("strandrisk default (signed distance)", None),
                              ("strandrisk staircase (margin 0)", 0.0)):
            sol = solve_mtr(ds, target, u_max_mps=U_MAX, policy=False,
                            settings=SolverSettings(target_margin_cells=margin))
            maps[label] = sol.ttr_h.isel(time=0)
        problem, result = tmp / f"stats{k}.npz", tmp / f"stats{k}_hj.npz"
        save_t = write_problem(problem, ds, None, target)
        peer = run_peer(problem, result)
        if peer is not None:
            maps["hj_reachability high"] = xr.DataArray(
                ttr_from_value(peer["value"], save_t), coords=maps[label].coords,
                dims=maps[label].dims)
        for label, m in maps.items():
            errs[label].append(m.interp(**pts).values - ex[use])
    out = {}
    for label, e in errs.items():
        if e:
            e = np.concatenate(e)
            a = np.abs(e[np.isfinite(e)])
            out[label] = (float(np.median(a)), float(np.percentile(a, 90)),
                          float(np.nanmean(e)), float(np.isnan(e).mean()), e.size)
    return out


def main():
    tmp = Path(tempfile.mkdtemp(prefix="bench_hj_"))
    stats = error_statistics(tmp)
    print("Zermelo TTR error at 1.39 km (0.0125 deg), 6 currents 0.03-0.2 m/s, random starts:")
    print(f"  {'solver':38s} {'median |e| h':>12s} {'p90 |e| h':>10s} {'mean e h':>9s} "
          f"{'missing':>8s} {'starts':>7s}")
    for label, (med, p90, mean, miss, n) in stats.items():
        print(f"  {label:38s} {med:12.3f} {p90:10.3f} {mean:+9.3f} {miss:8.4f} {n:7d}")
    print(flush=True)
    rows = []
    sols = {}
    gyre, gyre_obs, gyre_target = gyre_problem()
    new_gyre = gyre_problem(epsilon=0.3)[0]  # another forecast, same shape
    mission, mission_obs, mission_target = mission_problem()
    new_mission = mission_problem(epsilon=0.3)[0]
    zer, _, zer_target = zermelo_problem()
    new_zer = zer.copy()
    new_zer["u"] = zer["u"] * np.float32(1.0)  # same field, new arrays
    exact = exact_h(zer, zer_target)

    print(f"grid {N}x{N} (mission74: 74x74), horizon 5 d, {TIMES[2]} currents, hourly saves; "
          f"u_max {U_MAX} m/s", flush=True)
    for name, (ds, obs, target, new) in {
        "gyre+obstacle": (gyre, gyre_obs, gyre_target, new_gyre),
        "mission74": (mission, mission_obs, mission_target, new_mission),
        "zermelo": (zer, None, zer_target, new_zer),
    }.items():
        for acc, policy in VARIANTS:
            s = SolverSettings.with_accuracy(acc)
            sol, sol2, cold, warm = time_ours(ds, obs, target, new, s, policy)
            if policy:
                sols[name, acc] = sol.ttr_h.values
            label = f"strandrisk {acc}" + ("" if policy else " value only")
            row = dict(problem=name, solver=label, cold_s=cold, warm_s=warm)
            if name == "zermelo":
                row["err"] = errors(sol.ttr_h.isel(time=0).values, exact)
            if acc == "high" and policy:
                path = tmp / f"ours_{name}.nc"
                sol.to_netcdf(path)
                row["saved_mb"] = path.stat().st_size / 1e6
                row["memory_mb"] = sol.nbytes / 1e6
            rows.append(row)
            print("  ", row, flush=True)
        problem, result = tmp / f"{name}.npz", tmp / f"{name}_hj.npz"
        save_t = write_problem(problem, ds, obs, target)
        peer = run_peer(problem, result)
        if peer is not None:
            row = dict(problem=name, solver="hj_reachability high", cold_s=float(peer["cold_s"]),
                       warm_s=float(peer["warm_s"]))
            if name == "zermelo":
                row["err"] = errors(ttr_from_value(peer["value"], save_t), exact)
            rows.append(row)
            print("  ", row, flush=True)

    print()
    print(f"{'problem':15s} {'solver':26s} {'cold s':>8s} {'warm s':>8s} "
          f"{'mean err h':>10s} {'max err h':>9s} {'missing':>8s} {'saved MB':>9s}")
    for r in rows:
        e = r.get("err", (np.nan, np.nan, np.nan))
        print(f"{r['problem']:15s} {r['solver']:26s} {r['cold_s']:8.2f} {r['warm_s']:8.3f} "
              f"{e[0]:10.3f} {e[1]:9.3f} {e[2]:8.4f} {r.get('saved_mb', np.nan):9.1f}")
    print()
    print("ratio hj_reachability high / strandrisk, warm (cold):")
    for name in ("gyre+obstacle", "mission74", "zermelo"):
        peer = [r for r in rows if r["problem"] == name and r["solver"].startswith("hj_")]
        if not peer:
            continue
        p = peer[0]
        for acc, policy in VARIANTS:
            label = f"strandrisk {acc}" + ("" if policy else " value only")
            ours = next(r for r in rows if r["problem"] == name and r["solver"] == label)
            print(f"  {name:15s} {label:32s} {p['warm_s'] / ours['warm_s']:5.1f}x "
                  f"({p['cold_s'] / ours['cold_s']:.1f}x)")
    # Is "medium" (WENO3, TVD-RK2) as accurate as "high"? On the gyre there is no closed
    # form: compare both TTR tubes (all saved times) with "very_high" (WENO5, TVD-RK3).
    print()
    print(f"{'TTR tube agreement':34s} {'mean h':>8s} {'p99 h':>8s} {'max h':>8s} "
          f"{'reach mismatch':>14s}")
    for name in ("gyre+obstacle", "zermelo"):
        for a, b in (("high", "very_high"), ("medium", "very_high"), ("medium", "high")):
            m, p99, mx, mis = ttr_agreement(sols[name, a], sols[name, b])
            print(f"{name:15s} {a:>7s} vs {b:9s} {m:8.3f} {p99:8.3f} {mx:8.3f} {mis:14.5f}")
    print(f"cell crossing time at u_max on the zermelo grid: "
          f"{0.02 * M_PER_DEG / U_MAX / 3600:.2f} h; files in {tmp}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
