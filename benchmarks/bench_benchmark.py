"""Cost of the closed-loop benchmark: per-mission breakdown, Dask scaling, paper projection.

Run on demand (not a unit test):

    .venv/bin/python benchmarks/bench_benchmark.py [--missions 6]

1. draws ``--missions`` missions of the paper's settings (6 x 6 degree boxes, 240 h);
2. flies them in this process, printing solve / simulate / overhead seconds per
   mission (the first mission, which compiles, is reported apart);
3. flies them again on a Dask LocalCluster of 1 and of 2 workers (127.0.0.1), and
   prints the wall times and the parallel efficiency t1 / (2 t2); then on Dask's stock
   one-worker LocalCluster (its 64 KiB glibc trim threshold), the peer of
   `strandrisk.study.cluster.local_client`;
4. projects the paper preset (1146 missions x 6 controllers) on this machine.
Goal (issue): the paper preset in under 2 hours here.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np
from dask.distributed import Client, LocalCluster

from strandrisk.repro.scenario import Scenario
from strandrisk.study import benchmark as bm
from strandrisk.study import missions as ms
from strandrisk.study.cluster import local_client

PAPER_MISSIONS = 1146


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--missions", type=int, default=6)
    p.add_argument("--seed", type=int, default=7)
    args = p.parse_args(argv)

    cfg = Scenario(name="bench", mission_seed=args.seed, n_missions=args.missions)
    source, obstacles = cfg.source(), cfg.obstacles()
    settings = cfg.benchmark_settings()

    t = time.perf_counter()
    missions = ms.generate_missions(cfg.mission_settings(), source, obstacles, progress=False)
    t_gen = time.perf_counter() - t
    rows = bm.mission_rows(missions)

    per = []
    for m in rows:
        t = time.perf_counter()
        rec = bm.run_mission(m, settings, source, obstacles)
        wall = time.perf_counter() - t
        solve = sum(r["planning_s"] for r in rec)
        sim = sum(r["simulate_s"] for r in rec)
        per.append((wall, solve, sim, wall - solve - sim))
    per = np.array(per)
    warm = per[1:] if len(per) > 1 else per
    print(f"mission generation: {t_gen:.1f} s for {len(rows)} missions "
          f"({t_gen / len(rows):.2f} s each, incl. compile)")
    print("per mission, in process (s):   wall   solve+forecast   simulate   overhead")
    print(f"  first (compiles)            {per[0, 0]:6.2f}   {per[0, 1]:6.2f}"
          f"           {per[0, 2]:6.2f}     {per[0, 3]:6.2f}")
    print(f"  median of the others        {np.median(warm[:, 0]):6.2f}   "
          f"{np.median(warm[:, 1]):6.2f}           {np.median(warm[:, 2]):6.2f}     "
          f"{np.median(warm[:, 3]):6.2f}")

    def timed(client, n_workers):
        """Warm every worker (compile) on one mission each, then time all of them."""
        try:
            client.run(lambda: None)
            with tempfile.TemporaryDirectory() as d:
                bm.run_benchmark(missions.isel(mission=slice(0, n_workers)), source, obstacles,
                                 f"{d}/warm", settings=settings, client=client, progress=False)
                t = time.perf_counter()
                bm.run_benchmark(missions, source, obstacles, f"{d}/s", settings=settings,
                                 client=client, progress=False)
                return time.perf_counter() - t
        finally:
            client.close()

    walls = {n: timed(local_client(n), n) for n in (1, 2)}
    for n_workers in (1, 2):
        print(f"Dask LocalCluster, {n_workers} worker(s): {walls[n_workers]:.1f} s for "
              f"{len(rows)} missions ({walls[n_workers] / len(rows):.2f} s per mission)")
    # The peer: a LocalCluster as Dask makes it, whose workers trim glibc's heap at 64 KiB.
    stock = timed(Client(LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1",
                                      dashboard_address="127.0.0.1:0")), 1)
    print(f"Dask's stock LocalCluster (MALLOC_TRIM_THRESHOLD_=65536), 1 worker: {stock:.1f} s "
          f"({stock / len(rows):.2f} s per mission): local_client is {stock / walls[1]:.2f}x "
          f"faster")
    eff = walls[1] / (2 * walls[2])
    print(f"parallel efficiency 1 -> 2 workers: {eff:.2f} (1.00 = linear)")
    per_mission_2 = walls[2] / len(rows)
    gen_each = t_gen / len(rows)
    projected_h = PAPER_MISSIONS * (per_mission_2 + gen_each / 2) / 3600
    print(f"projected paper preset ({PAPER_MISSIONS} missions x {len(settings.controllers)} "
          f"controllers, 2 workers): {projected_h:.2f} h (goal < 2 h)")


if __name__ == "__main__":
    main()
