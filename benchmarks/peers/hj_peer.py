"""Peer solver for benchmarks/bench_hj.py: the same HJ-MTR problem in hj_reachability 0.7.0.

Run in its own venv (``.venv-hj``, from benchmarks/requirements-hj.txt)::

    .venv-hj/bin/python benchmarks/peers/hj_peer.py PROBLEM.npz RESULT.npz

PROBLEM.npz (written by bench_hj.py): ``lon``, ``lat`` (deg), ``field_t`` (s), ``u``, ``v``
(time, lat, lon) m/s, ``obstacle`` (lat, lon) bool, ``target`` (lon, lat, r_deg),
``u_max``, ``save_t`` (s, ascending, t_end last). RESULT.npz: ``value`` (save times
ascending, lat, lon; seconds, J* = arrival - t_end), ``cold_s`` (first solve, with
compilation) and ``warm_s`` (best of three repeats).

The MTR formulation is the one strandrisk solves: a custom Hamiltonian with the
dynamics frozen in the target and running cost -1 there, terminal value = distance to
the target in seconds, obstacles as a value post-processor holding a cap there (the
way hj_reachability expresses a static obstacle). State = (lon, lat) in degrees, the
currents bilinear in space and linear in time, as a user of the library writes it.
Accuracy "high" (WENO3, TVD-RK3, global Lax-Friedrichs, CFL 0.75).
"""

import sys
import time

import hj_reachability as hj
import jax
import jax.numpy as jnp
import numpy as np

M_PER_DEG = 6_371_008.8 * np.pi / 180.0


class Currents(hj.ControlAndDisturbanceAffineDynamics):
    """dlon/dt = (v_e + u_e) / (M cos lat), dlat/dt = (v_n + u_n) / M, |u| <= u_max."""

    def __init__(self, p):
        self.lon0, self.dlon = float(p["lon"][0]), float(p["lon"][1] - p["lon"][0])
        self.lat0, self.dlat = float(p["lat"][0]), float(p["lat"][1] - p["lat"][0])
        self.u = jnp.asarray(p["u"], jnp.float32)
        self.v = jnp.asarray(p["v"], jnp.float32)
        self.field_t = jnp.asarray(p["field_t"], jnp.float32)
        self.t_end = float(p["save_t"][-1])
        tl, tb, r = (float(x) for x in p["target"])
        # Frozen where the cell centre is strictly inside the disc, as in strandrisk.
        self.target = (tl, tb, r - 1e-6 * min(self.dlon, self.dlat))
        self.u_max = float(p["u_max"])
        ball = hj.sets.Ball(jnp.zeros(2), self.u_max)
        super().__init__("min", "max", ball, hj.sets.Box(jnp.zeros(2), jnp.zeros(2)))

    def _current(self, state, time):
        # hj runs time from 0 down to -T; our clock runs up to t_end.
        t = self.t_end + time
        nt = self.field_t.shape[0]
        k = jnp.clip(jnp.searchsorted(self.field_t, t, side="right") - 1, 0, nt - 2)
        wt = jnp.clip((t - self.field_t[k]) / (self.field_t[k + 1] - self.field_t[k]), 0, 1)
        fi = (state[0] - self.lon0) / self.dlon
        fj = (state[1] - self.lat0) / self.dlat
        ny, nx = self.u.shape[1:]
        i = jnp.clip(jnp.floor(fi).astype(int), 0, nx - 2)
        j = jnp.clip(jnp.floor(fj).astype(int), 0, ny - 2)
        wx, wy = jnp.clip(fi - i, 0, 1), jnp.clip(fj - j, 0, 1)

        def bil(f):
            return ((1 - wy) * ((1 - wx) * f[j, i] + wx * f[j, i + 1])
                    + wy * ((1 - wx) * f[j + 1, i] + wx * f[j + 1, i + 1]))

        ue = (1 - wt) * bil(self.u[k]) + wt * bil(self.u[k + 1])
        vn = (1 - wt) * bil(self.v[k]) + wt * bil(self.v[k + 1])
        return ue, vn

    def _metric(self, state):
        return jnp.array([1.0 / (M_PER_DEG * jnp.cos(jnp.deg2rad(state[1]))), 1.0 / M_PER_DEG])

    def _in_target(self, state):
        tl, tb, r = self.target
        return jnp.hypot(state[0] - tl, state[1] - tb) <= r

    def open_loop_dynamics(self, state, time):
        ue, vn = self._current(state, time)
        return jnp.where(self._in_target(state), 0.0, jnp.array([ue, vn]) * self._metric(state))

    def control_jacobian(self, state, time):
        return jnp.where(self._in_target(state), 0.0, jnp.diag(self._metric(state)))

    def disturbance_jacobian(self, state, time):
        return jnp.zeros((2, 2))

    def hamiltonian(self, state, time, value, grad_value):
        # MTR: min_u grad J . f_a + l, with l = -1 in the target (Doshi et al. 2022).
        h = super().hamiltonian(state, time, value, grad_value)
        return jnp.where(self._in_target(state), -1.0, h)


def main(problem, result):
    p = dict(np.load(problem))
    dyn = Currents(p)
    lon, lat = p["lon"], p["lat"]
    grid = hj.Grid.from_lattice_parameters_and_boundary_conditions(
        hj.sets.Box(np.array([lon[0], lat[0]]), np.array([lon[-1], lat[-1]])),
        (lon.size, lat.size))
    tl, tb, r = (float(x) for x in p["target"])
    LON, LAT = np.meshgrid(lon, lat, indexing="ij")  # hj's grid is (lon, lat)
    v_max = float(np.sqrt((p["u"].astype(float) ** 2 + p["v"].astype(float) ** 2).max()))
    inside = np.hypot(LON - tl, LAT - tb) <= dyn.target[2]
    g0 = np.where(inside, 0.0, np.maximum(np.hypot(LON - tl, LAT - tb) - r, 0.0) * M_PER_DEG
                  / (dyn.u_max + v_max) + 1.0)
    obstacle = p["obstacle"].T
    span = float(p["save_t"][-1] - p["save_t"][0])
    cap = float(2 * g0.max() + span + 3600.0)
    obstacle_value = jnp.where(jnp.asarray(obstacle), cap, -jnp.inf)
    settings = hj.SolverSettings.with_accuracy(
        "high", value_postprocessor=lambda t, v: jnp.maximum(v, obstacle_value))
    times = jnp.asarray(p["save_t"][::-1] - p["save_t"][-1], jnp.float32)  # 0 .. -T
    v0 = jnp.asarray(np.where(obstacle, cap, g0), jnp.float32)
    t0 = time.perf_counter()
    values = hj.solve(settings, dyn, grid, times, v0, progress_bar=False).block_until_ready()
    cold = time.perf_counter() - t0
    warm = np.inf
    for _ in range(3):  # the best of three: the machine is shared
        t0 = time.perf_counter()
        values = hj.solve(settings, dyn, grid, times, v0, progress_bar=False)
        values = values.block_until_ready()
        warm = min(warm, time.perf_counter() - t0)
    out = np.asarray(values)[::-1].transpose(0, 2, 1)  # ascending time, (lat, lon)
    out = np.where(p["obstacle"][None], np.inf, out)
    np.savez(result, value=out, cold_s=cold, warm_s=warm, jax_version=jax.__version__,
             hj_version=getattr(hj, "__version__", "0.7.0"))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
