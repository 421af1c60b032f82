"""The paper's six controllers behind the simulator's controller hook.

Every controller replans when a new forecast is issued (daily) and acts every 10
minutes through `strandrisk.sim.simulation.simulate` (the ``Controller`` protocol there):
``plan(t, t_ref)`` runs on the host at the start and at each replan time and returns a
pytree of arrays whose shapes never change for a given box, and the static
``thrust(params, lon, lat, t_s)`` is the jit-traced feedback law.

=====================  =========  ==============  =========================
name                   obstacles  disturbance     safety switch (20 km)
=====================  =========  ==============  =========================
``Floating``           --         --              --   (u = 0)
``MTR-no-Obs``         no         0               no
``Switch-MTR-no-Obs``  no         0               yes
``MTR``                yes        0               no
``Switch-MTR``         yes        0               yes
``SmallDist-MTR``      yes        0.05 m/s        no
=====================  =========  ==============  =========================

Beyond the paper: ``Hazard-MTR`` is MTR (obstacles hard) plus the soft hazard cost of
`strandrisk.reach.hazard_cost` (an hour in full hazard costs ``1 + w`` hours), ``w`` from the
benchmark settings (``BenchmarkSettings.hazard_weight``); ``Hazard-MTR-w2`` names a
weight of 2 explicitly. It is not in `CONTROLLERS` (the paper's Table I, the default).

Controllers that plan on the same forecast with the same obstacles and disturbance
share one HJ solve through a `SolveCache` (the switch only changes the feedback law).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
import xarray as xr

from ..fields.grid import M_PER_DEG
from ..fields.schema import LAT, LON


@dataclass(frozen=True)
class ControllerSpec:
    """What distinguishes the paper's controllers."""

    name: str
    hj: bool = True  # plans with HJ-MTR; False: floats
    use_obstacles: bool = False
    disturbance_mps: float = 0.0
    switch_km: float | None = None  # reactive safety switch threshold, None = off
    hazard_weight: float | None = None  # soft hazard weight; None: no hazard; nan: settings'


#: The controllers of the paper's Table I, in its order.
CONTROLLERS: dict[str, ControllerSpec] = {
    s.name: s
    for s in (
        ControllerSpec("MTR", use_obstacles=True),
        ControllerSpec("Switch-MTR", use_obstacles=True, switch_km=20.0),
        ControllerSpec("SmallDist-MTR", use_obstacles=True, disturbance_mps=0.05),
        ControllerSpec("Switch-MTR-no-Obs", switch_km=20.0),
        ControllerSpec("MTR-no-Obs"),
        ControllerSpec("Floating", hj=False),
    )
}


HAZARD_MTR = "Hazard-MTR"


def controller_spec(name: str) -> ControllerSpec:
    """Look a controller up by name; a clear error lists the valid names."""
    if name in CONTROLLERS:
        return CONTROLLERS[name]
    if name == HAZARD_MTR:
        return ControllerSpec(name, use_obstacles=True, hazard_weight=float("nan"))
    if name.startswith(HAZARD_MTR + "-w"):
        try:
            w = float(name[len(HAZARD_MTR) + 2:])
        except ValueError:
            w = -1.0
        if np.isfinite(w) and w >= 0:
            return ControllerSpec(name, use_obstacles=True, hazard_weight=w)
    raise ValueError(
        f"unknown controller {name!r}; valid: {', '.join(CONTROLLERS)}, {HAZARD_MTR}, "
        f"{HAZARD_MTR}-w<weight>"
    )


class DistanceMap(NamedTuple):
    """The obstacle distance map of the box as JAX arrays (for the safety switch)."""

    distance_km: jnp.ndarray  # (lat, lon)
    lat: jnp.ndarray
    lon: jnp.ndarray


def distance_map(obstacles: xr.Dataset) -> DistanceMap:
    """`DistanceMap` from a `load_obstacles` Dataset (cropped to the box)."""
    return DistanceMap(jnp.asarray(obstacles["distance_km"].values, dtype=jnp.float32),
                       jnp.asarray(obstacles[LAT].values, dtype=jnp.float32),
                       jnp.asarray(obstacles[LON].values, dtype=jnp.float32))


def _bilinear_with_gradient(dm: DistanceMap, lon, lat):
    """Distance (km) and its gradient (km per metre east, north) at points; clamped."""
    dlat = dm.lat[1] - dm.lat[0]
    dlon = dm.lon[1] - dm.lon[0]
    fy = jnp.clip((lat - dm.lat[0]) / dlat, 0.0, dm.lat.size - 1.0)
    fx = jnp.clip((lon - dm.lon[0]) / dlon, 0.0, dm.lon.size - 1.0)
    iy = jnp.clip(jnp.floor(fy).astype(jnp.int32), 0, dm.lat.size - 2)
    ix = jnp.clip(jnp.floor(fx).astype(jnp.int32), 0, dm.lon.size - 2)
    wy, wx = fy - iy, fx - ix
    d = dm.distance_km
    d00, d01 = d[iy, ix], d[iy, ix + 1]
    d10, d11 = d[iy + 1, ix], d[iy + 1, ix + 1]
    val = (1 - wy) * ((1 - wx) * d00 + wx * d01) + wy * ((1 - wx) * d10 + wx * d11)
    ddx = (1 - wy) * (d01 - d00) + wy * (d11 - d10)  # per cell in lon
    ddy = (1 - wx) * (d10 - d00) + wx * (d11 - d01)  # per cell in lat
    gx = ddx / (dlon * M_PER_DEG * jnp.cos(jnp.deg2rad(lat)))
    gy = ddy / (dlat * M_PER_DEG)
    return val, gx, gy


def switch_thrust(dm: DistanceMap, switch_km, u_max_mps, lon, lat, ux, uy):
    """Replace ``(ux, uy)`` by full thrust up the distance gradient where closer than
    ``switch_km`` to an obstacle (the paper's reactive safety switch).

    Where the distance map is flat (gradient 0, e.g. deep inside an obstacle cell block)
    the planned thrust is kept. ``switch_km <= 0`` disables the switch.
    """
    d, gx, gy = _bilinear_with_gradient(dm, lon, lat)
    norm = jnp.hypot(gx, gy)
    on = (d < switch_km) & (norm > 0)
    safe = jnp.where(norm > 0, norm, 1.0)
    return (jnp.where(on, u_max_mps * gx / safe, ux),
            jnp.where(on, u_max_mps * gy / safe, uy))


class HJParams(NamedTuple):
    """Arrays an HJ controller's feedback law needs (fixed shapes per box).

    ``plan`` steers until ``switch_s`` (seconds since the run's ``t_ref``), ``next_plan``
    (the forecast issued then) from it on: a forecast issued inside a planning window
    takes over at its issue time, inside the compiled loop.
    """

    plan: object  # strandrisk.reach.reachability.Plan
    next_plan: object  # the same shapes; == plan when nothing is issued in the window
    switch_s: jnp.ndarray  # scalar; +inf: no switch
    distance: DistanceMap
    switch_km: jnp.ndarray  # scalar; <= 0 disables the switch
    u_max_mps: jnp.ndarray  # scalar


class SolveCache:
    """One HJ solve per (forecast issue time, obstacles used, disturbance).

    Controllers of one mission share it, so MTR and Switch-MTR (and MTR-no-Obs and
    Switch-MTR-no-Obs) plan on the very same value function.
    """

    def __init__(self, source, box, target, obstacles, *, u_max_mps: float,
                 forecast_hours: float | None = None, hazard=None, hazard_weight: float = 1.0):
        self.hazard, self.hazard_weight = hazard, float(hazard_weight)
        self.source, self.box, self.target = source, tuple(box), tuple(target)
        self.obstacles, self.u_max_mps = obstacles, float(u_max_mps)
        self.forecast_hours = forecast_hours
        self._solutions: dict = {}
        self._forecasts: dict = {}
        self.solve_seconds = 0.0
        self.n_solves = 0

    def latest_issue(self, t) -> np.datetime64:
        """The newest forecast issued at or before ``t`` (the source's own rule if it
        has one, else daily at 00 UTC).
        """
        rule = getattr(self.source, "latest_issue", None)
        return np.datetime64(rule(t) if rule is not None else latest_issue_time(t), "s")

    def forecast(self, issued: np.datetime64) -> xr.Dataset:
        """The forecast issued at ``issued`` over the box, generated or read once."""
        if issued not in self._forecasts:
            fc = self.source.forecast(issued, self.box)
            if self.forecast_hours is not None:
                fc = fc.sel(time=slice(None, fc.time.values[0]
                                       + np.timedelta64(int(self.forecast_hours), "h")))
            # Kept for the mission: each controller flies the whole mission in turn and
            # asks for every issue again (~10 forecasts of a few MB).
            self._forecasts[issued] = fc.load()
        return self._forecasts[issued]

    def solution(self, issued: np.datetime64, use_obstacles: bool, disturbance_mps: float,
                 hazard_weight: float = 0.0):
        """The `solve_mtr` Dataset on the forecast issued at ``issued``.

        ``hazard_weight`` > 0 solves with the cache's hazard (Hazard-MTR); 0 is the
        plain solve, shared with MTR.
        """
        import time

        from ..reach.reachability import solve_mtr

        key = (np.datetime64(issued, "s"), bool(use_obstacles), float(disturbance_mps),
               float(hazard_weight))
        if key not in self._solutions:
            t0 = time.perf_counter()
            fc = self.forecast(key[0])
            if hazard_weight > 0 and self.hazard is None:
                raise ValueError("Hazard-MTR needs hazard layers (hazard=None)")
            self._solutions[key] = solve_mtr(
                fc, self.target, u_max_mps=self.u_max_mps,
                obstacles=self.obstacles if use_obstacles else None,
                disturbance_mps=disturbance_mps,
                **({} if hazard_weight == 0 else dict(hazard=self.hazard,
                                                      hazard_weight=hazard_weight)))
            self.solve_seconds += time.perf_counter() - t0
            self.n_solves += 1
            # All of a mission's solves are kept (controllers fly one after another, each
            # over the whole mission): ~10 issue times x 3 variants, a few MB each.
        return self._solutions[key]


def issue_spacing(source) -> np.timedelta64:
    """The shortest spacing of ``source``'s forecast issues, whole hours, at most a day.

    From its ``issue_every`` or its ``issue_times``; a day (the paper's daily 00 UTC
    forecasts) when it states neither.
    """
    day = np.timedelta64(24, "h")
    every = getattr(source, "issue_every", None)
    if every is None:
        times = getattr(source, "issue_times", None)
        times = times() if callable(times) else times
        if times is not None and len(times) > 1:
            every = np.min(np.diff(np.asarray(times, "datetime64[s]")))
    if every is None:
        return day
    hours = int(np.timedelta64(every, "s") // np.timedelta64(1, "h"))
    return min(day, np.timedelta64(max(hours, 1), "h"))


def latest_issue_time(t: np.datetime64) -> np.datetime64:
    """The most recent daily 00 UTC forecast issue time at or before ``t``."""
    return np.datetime64(t, "D").astype("datetime64[s]")


class HJController:
    """An HJ-MTR controller (with or without obstacles, switch, disturbance).

    Parameters
    ----------
    spec : ControllerSpec
    cache : SolveCache
        Shared by the controllers of one mission.
    distance : DistanceMap
        The box's obstacle distance map (used only with the switch).
    """

    #: the plan is the solve's grids, the same for every vessel (`simulate` pads)
    params_shared_by_vessels = True

    def __init__(self, spec: ControllerSpec, cache: SolveCache, distance: DistanceMap):
        self.spec, self.cache, self.distance = spec, cache, distance
        self.u_max_mps = cache.u_max_mps
        self.name = spec.name
        #: Planning windows of the source's shortest issue spacing (at most a day), so a
        #: window holds at most one new issue; its plan switches to that forecast at its
        #: issue time (`HJParams`): the paper replans as each forecast arrives, whatever
        #: the mission's start hour. (Hourly windows did the same with 24x the windows:
        #: ~0.4 s more per controller and mission, `benchmarks/bench_benchmark.py`.)
        self.replan_interval = issue_spacing(cache.source)
        self._plans: dict = {}  # (issue time, t_ref) -> Plan
        w = spec.hazard_weight
        self.hazard_weight = 0.0 if w is None else (cache.hazard_weight if np.isnan(w) else w)

    def _plan_of(self, issued, t_ref):
        from ..reach.reachability import plan_from_solution

        key = (issued, np.datetime64(t_ref, "s"))
        if key not in self._plans:
            sol = self.cache.solution(issued, self.spec.use_obstacles,
                                      self.spec.disturbance_mps, self.hazard_weight)
            self._plans[key] = plan_from_solution(sol, t_ref)
        return self._plans[key]

    def plan(self, t, t_ref):
        """Plans for the window from ``t``: the forecast issued last at or before ``t``,
        and the one issued inside the window (if any) from its issue time on.
        """
        issued = self.cache.latest_issue(t)
        later = self.cache.latest_issue(np.datetime64(t, "s") + self.replan_interval
                                        - np.timedelta64(1, "s"))
        plan = self._plan_of(issued, t_ref)
        if later > issued:
            next_plan = self._plan_of(later, t_ref)
            switch_s = float((later - np.datetime64(t_ref, "s")) / np.timedelta64(1, "s"))
        else:
            next_plan, switch_s = plan, np.inf
        switch = self.spec.switch_km if self.spec.switch_km is not None else -1.0
        return HJParams(plan, next_plan, jnp.float32(switch_s), self.distance,
                        jnp.float32(switch), jnp.float32(self.u_max_mps))

    @staticmethod
    def thrust(params: HJParams, lon, lat, t_s):
        """u* = -u_max grad J*/|grad J*| (paper), then the optional safety switch."""
        from ..reach.reachability import policy_thrust

        ux, uy = policy_thrust(params.plan, lon, lat, t_s)
        nx, ny = policy_thrust(params.next_plan, lon, lat, t_s)
        later = t_s >= params.switch_s
        ux, uy = jnp.where(later, nx, ux), jnp.where(later, ny, uy)
        return switch_thrust(params.distance, params.switch_km, params.u_max_mps,
                             lon, lat, ux, uy)


def make_controller(name: str, cache: SolveCache, distance: DistanceMap):
    """Build the named controller for one mission."""
    from ..sim.simulation import Floating

    spec = controller_spec(name)
    if not spec.hj:
        return Floating(u_max_mps=cache.u_max_mps)  # the simulator's own zero controller
    return HJController(spec, cache, distance)

