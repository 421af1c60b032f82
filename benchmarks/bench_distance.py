"""Obstacle map and distance map: speed and accuracy against the paper's BFS.

The paper computes the distance to obstacles with a 4-connected breadth-first search
on the grid (and notes its error). Its peer here is the exact shortest path on the
4-connected grid graph with great-circle edge lengths (multi-source Dijkstra, scipy
csgraph), which is what such a search measures at best. strandrisk uses the exact
nearest obstacle centre on the sphere (KD-tree on unit vectors). Both run in this
process on the same obstacle mask; the script prints times, their ratio and the
4-connected metric's error against the exact distance.

    .venv/bin/python benchmarks/bench_distance.py
"""

import time

import numpy as np
import xarray as xr
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from strandrisk.fields import bathymetry
from strandrisk.fields.grid import PAPER_REGION, haversine_km


def four_connected_km(obstacle: xr.DataArray) -> np.ndarray:
    """Shortest 4-connected path (km) from each cell to the nearest obstacle cell."""
    mask = obstacle.values
    ny, nx = mask.shape
    lon, lat = obstacle["lon"].values, obstacle["lat"].values
    idx = np.arange(ny * nx).reshape(ny, nx)
    glon, glat = np.meshgrid(lon, lat)
    rows, cols, w = [], [], []
    for a, b in (((slice(None), slice(0, -1)), (slice(None), slice(1, None))),
                 ((slice(0, -1), slice(None)), (slice(1, None), slice(None)))):
        rows.append(idx[a].ravel())
        cols.append(idx[b].ravel())
        w.append(haversine_km(glon[a], glat[a], glon[b], glat[b]).ravel())
    rows, cols, w = (np.concatenate(x) for x in (rows, cols, w))
    graph = coo_matrix((np.r_[w, w], (np.r_[rows, cols], np.r_[cols, rows])),
                       shape=(ny * nx, ny * nx)).tocsr()
    d = dijkstra(graph, indices=idx[mask], min_only=True)
    return d.reshape(ny, nx)


def main():
    t0 = time.perf_counter()
    ds = bathymetry.load_obstacles(PAPER_REGION, cache=False, distance_pad_deg=0.0)
    t_load = time.perf_counter() - t0
    t0 = time.perf_counter()
    bathymetry.load_obstacles(PAPER_REGION, cache=True)
    bathymetry.load_obstacles(PAPER_REGION, cache=True)  # second call: a cache hit
    t1 = time.perf_counter()
    bathymetry.load_obstacles(PAPER_REGION, cache=True)
    t_hit = time.perf_counter() - t1

    t0 = time.perf_counter()
    exact = bathymetry.distance_map_km(ds["obstacle"]).values.astype(np.float64)
    t_kd = time.perf_counter() - t0
    t0 = time.perf_counter()
    bfs = four_connected_km(ds["obstacle"])
    t_bfs = time.perf_counter() - t0

    free = ~ds["obstacle"].values
    err = bfs[free] - exact[free]
    rel = err / exact[free]
    near = free & (exact < 50.0)
    print(f"grid {ds.sizes['lat']} x {ds.sizes['lon']}, obstacles {ds.attrs['obstacle_share']:.2%}")
    print(f"load_obstacles uncached (incl. distance map): {t_load:.2f} s; cache hit {t_hit:.3f} s")
    print(f"distance map: KD-tree {t_kd:.3f} s, 4-connected Dijkstra {t_bfs:.3f} s, "
          f"ratio {t_bfs / t_kd:.1f}x")
    print(f"4-connected minus exact: mean {err.mean():.1f} km, max {err.max():.1f} km, "
          f"relative mean {rel.mean():.1%}, max {rel.max():.1%}")
    print(f"within 50 km of obstacles: mean {(bfs[near] - exact[near]).mean():.2f} km, "
          f"max {(bfs[near] - exact[near]).max():.2f} km")
    print(f"cells < 20 km: exact {(free & (exact < 20)).sum()}, 4-connected "
          f"{(free & (bfs < 20)).sum()}")


if __name__ == "__main__":
    main()
