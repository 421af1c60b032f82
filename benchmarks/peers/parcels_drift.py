"""OceanParcels 3.1.4 (JIT) peer of bench_drift.py: run in .venv-parcels, not the project venv.

    .venv-parcels/bin/python benchmarks/peers/parcels_drift.py FIELD.nc OBST.nc STARTS.npz OUT.npz

FIELD.nc: canonical currents (u, v on time, lat, lon); OBST.nc: ``obstacle`` (0/1) on
lat, lon; STARTS.npz: ``lon``, ``lat`` (degrees), ``days``, ``dt_s``. Writes the final
``lon``, ``lat``, ``alive`` (not deleted: neither stranded nor out of bounds) and
``wall_s`` (the execute call only, after the field set and particles are built).
"""

import sys
import time
from datetime import timedelta

import numpy as np
from parcels import (
    AdvectionRK4,
    Field,
    FieldSet,
    JITParticle,
    ParticleSet,
    StatusCode,
)


def Strand(particle, fieldset, time):  # noqa: N802 - Parcels kernel naming
    # Sampled into a local first: Parcels' code generator mistranslates a field
    # sample inside an ``if`` condition (every particle was deleted).
    ob = fieldset.obstacle[time, particle.depth, particle.lat, particle.lon]
    if ob > 0.5:
        particle.delete()


def OutOfBounds(particle, fieldset, time):  # noqa: N802
    if particle.state == StatusCode.ErrorOutOfBounds:
        particle.delete()


def main(field_nc, obst_nc, starts_npz, out_npz):
    st = np.load(starts_npz)
    fs = FieldSet.from_netcdf(field_nc, variables={"U": "u", "V": "v"},
                              dimensions={"lon": "lon", "lat": "lat", "time": "time"},
                              mesh="spherical", deferred_load=True)
    ob = Field.from_netcdf(obst_nc, variable=("obstacle", "obstacle"),
                           dimensions={"lon": "lon", "lat": "lat"}, mesh="spherical",
                           interp_method="nearest", allow_time_extrapolation=True)
    fs.add_field(ob)
    n = st["lon"].size
    pset = ParticleSet(fieldset=fs, pclass=JITParticle, lon=st["lon"], lat=st["lat"],
                       time=np.zeros(n), lonlatdepth_dtype=np.float64)
    ids = np.array([p.id for p in pset])
    dt = timedelta(seconds=float(st["dt_s"]))
    t0 = time.perf_counter()
    # Parcels 3.1.4 takes runtime / dt - 1 steps here (checked on a uniform flow: a
    # 1 h runtime at 10 min moves 5 steps), so one dt more gives the same step count.
    pset.execute([AdvectionRK4, Strand, OutOfBounds],
                 runtime=timedelta(days=float(st["days"])) + dt, dt=dt,
                 verbose_progress=False)
    wall = time.perf_counter() - t0
    alive = np.zeros(n, bool)
    lon = np.full(n, np.nan)
    lat = np.full(n, np.nan)
    pos = {int(i): k for k, i in enumerate(ids)}
    for p in pset:
        k = pos[int(p.id)]
        alive[k] = True
        lon[k], lat[k] = p.lon, p.lat
    np.savez(out_npz, lon=lon, lat=lat, alive=alive, wall_s=wall)
    print(f"parcels {n} particles: {wall:.2f} s, {alive.sum()} alive")


if __name__ == "__main__":
    main(*sys.argv[1:5])
