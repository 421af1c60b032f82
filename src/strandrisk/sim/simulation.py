"""Particles and vessels in gridded currents: the one simulator of every run.

`simulate` advects free floaters and controlled vessels, vectorised over particles in
JAX (``jit`` + ``lax.scan`` over the steps of a time window), with RK4 (default) or
forward Euler (``method="euler"``, as in the authors' code), currents bilinear in
space and linear in time (`strandrisk.fields.interpolation`), positions in degrees and
velocities converted through the local metric::

    dlon/dt = (u + u_thrust) / (m_per_deg cos(lat)),   dlat/dt = (v + v_thrust) / m_per_deg

with ``m_per_deg`` = `strandrisk.fields.grid.M_PER_DEG` (mean Earth radius 6371.0088 km, the
convention of every distance in the package) unless given; OceanParcels uses 1852 * 60.

Clock and events
----------------
All particles share one clock that starts at the earliest start time and ticks by
``dt``; particle ``p`` is inactive (does not move, is not checked) before its own
``t0[p]`` and runs for ``duration`` from there. After every step, at the step's end
point only, events are checked in this order (first match wins):

1. ``stranded`` -- the nearest cell of ``obstacles.obstacle`` is True;
2. ``success`` -- inside the target disc, distance measured in degrees
   (``hypot(dlon, dlat) <= radius_deg``, as the paper does);
3. ``left_region`` -- outside the closed ``region`` box;

and a particle that reaches ``t0 + duration`` without one is a ``timeout``. A particle
stops at its first event and keeps the end time and place of that step. Between steps
nothing is checked: a particle may clip the corner of an obstacle cell inside one step
(0.3 m/s x 600 s = 180 m, against 9 km cells at 1/12 degree) without being stranded.

Controllers
-----------
A controller is any object with this protocol (`Controller`; `Floating` is the zero
controller, the same as ``controller=None``)::

    u_max_mps: float
    replan_interval: np.timedelta64 | None     # None = plan once at the start
    def plan(self, t, t_ref) -> params           # host side; a pytree of arrays whose
                                                 # shapes never change between calls
    @staticmethod
    def thrust(params, lon, lat, t_s) -> (u_east_mps, u_north_mps)   # pure, jit-traceable

``plan`` is called at the start and then every ``replan_interval`` of simulation time
(the run goes in chunks between replan times); ``t_s`` and all times inside ``params``
are seconds since ``t_ref``, the start of the run. ``thrust`` is evaluated at the
start of every step and held through its RK stages (zero-order hold: a vessel that
sets its heading every 10 minutes); its magnitude is capped at ``u_max_mps``. Arrays
of ``params`` with a leading particle axis line up with the input particle order. A
controller whose ``params`` hold no such array may say so with the class attribute
``params_shared_by_vessels = True``: its vessels are then padded to a power of two
(inactive copies), so runs with different numbers of vessels share a compiled step.

Streaming
---------
``currents`` is a canonical currents Dataset (sliced lazily, so an opened file is
read window by window) or a current source with ``hindcast(start, end, region)``.
The run goes in windows of ``window`` (default 2 days, or 6 field steps, of a
Dataset; 1 day of a source) of simulation time and only that window's fields, with
the time level on either side, are held (and the next window's, read and packed in a
background thread while the current one runs); consecutive windows share their
boundary level, so the time interpolation is continuous. For free floaters only the
particles whose run overlaps a window are integrated in it (padded to a power of
two, so few shapes compile).

Engines
-------
Free floaters in float64 run by default (``engine="auto"``) through the compiled loop
of `strandrisk.sim.drift` (Numba: blocks of particles, steps inside, no per-step
dispatch), the same arithmetic as the JAX loop to rounding and about 2x faster; the
stranding study's 10,000 floaters for 90 days take 8.4-9.2 s on one core
(benchmarks/bench_drift.py). Controlled vessels, and ``engine="jax"``, use the JAX
loop below, which takes any JAX-traceable controller.

Speed of the JAX loop
---------------------
About half of a step is its four gathers (16 contiguous float32 per particle each,
`strandrisk.fields.interpolation`), the rest XLA's loop fusions over the particles. XLA
would recompute ``cos(lat)`` and the stage velocities inside every consumer fusion,
so they are pinned with ``optimization_barrier``, and the stage cosines come from the
step's by the angle-sum rule. ``precision="float32"`` is 25-40 % faster; its
positions are summed with Kahan compensation (a 10-minute step is 1e-5 of a
longitude of 150 degrees, at the edge of float32's 7 digits), but its rounding in the
stages grows like any perturbation where the flow is chaotic, so float64 is the
default.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import partial
from typing import Any, Protocol, runtime_checkable

import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr
from tqdm.auto import tqdm

from ..fields import grid as _grid
from ..fields.interpolation import (
    GridAxes,
    blend,
    gather_rows,
    locate,
    nearest_cell,
    nearest_cell_np,
)
from ..fields.schema import (
    LAT,
    LON,
    OUTCOME_FLAGS,
    OUTCOME_MEANINGS,
    PARTICLE,
    TIME,
    bracket,
    check_currents,
    obstacles_dataset,
)
from . import drift

__all__ = ["Controller", "Floating", "simulate", "NEAR_OBSTACLE_KM"]

#: Distance (km) under which time is counted in ``time_near_obstacle_h`` (the paper's
#: switching distance).
NEAR_OBSTACLE_KM = 20.0
#: The paper's control / integration step.
DEFAULT_DT = np.timedelta64(600, "s")
#: Simulation time per streamed window: 2 days of a Dataset (or 6 of its time steps if
#: longer), 1 day of a source (hourly fields packed: 24 x 12.7 MB over the paper's region).
DEFAULT_WINDOW = np.timedelta64(2, "D")
DEFAULT_SOURCE_WINDOW = np.timedelta64(1, "D")
_RUNNING = -1
_STATE = ("lon", "lat", "outcome", "end_step", "min_d", "near_s", "thrust_m", "path_m")
#: Batches of free floaters at least this large run as two halves on two threads.
_SPLIT_AT = 2048
_METHODS = ("rk4", "euler")
_ENGINES = ("auto", "jax", "numba")


@runtime_checkable
class Controller(Protocol):
    """The controller hook of `simulate` (see the module docstring)."""

    u_max_mps: float
    replan_interval: np.timedelta64 | None

    def plan(self, t: np.datetime64, t_ref: np.datetime64) -> Any:
        """Return the controller's arrays (a pytree of fixed shapes) for time ``t``."""
        ...

    @staticmethod
    def thrust(params, lon, lat, t_s):
        """Return ``(u_east_mps, u_north_mps)``, each like ``lon``, with ``|u| <= u_max_mps``.

        ``lon`` holds the n vessels in order, or more (padded copies after them) where
        the controller sets ``params_shared_by_vessels``.
        """
        ...


@dataclass(frozen=True)
class Floating:
    """The zero controller: a free floater."""

    u_max_mps: float = 0.0
    replan_interval: np.timedelta64 | None = None

    def plan(self, t, t_ref):
        """No arrays to plan."""
        return ()

    @staticmethod
    def thrust(params, lon, lat, t_s):
        """No thrust."""
        z = jnp.zeros_like(lon)
        return z, z


# --------------------------------------------------------------------------- kernel


def _cos_near(c0, s0, d_deg):
    """cos(lat0 + d) from c0 = cos(lat0), s0 = sin(lat0) by the angle-sum rule.

    The series of cos d and sin d are exact to rounding for |d| < 0.01 rad (a step
    of 60 km); they replace three of the four cosines of an RK4 step.
    """
    d = jnp.deg2rad(d_deg)
    d2 = d * d
    return c0 * (1.0 - d2 * (0.5 - d2 / 24.0)) - s0 * d * (1.0 - d2 * (1.0 / 6.0 - d2 / 120.0))


@partial(jax.jit, static_argnames=("n_outer", "n_inner", "method", "thrust_fn",
                                   "save", "grid_n", "obs_n", "check_target",
                                   "check_obstacles", "track_distance"))
def _run_window(state, s_begin, field, tk, tw, grid_f, obs_vals, obs_f, consts,
                params, *, n_outer, n_inner, method, thrust_fn, save, grid_n, obs_n,
                check_target=True, check_obstacles=True, track_distance=True):
    """Advance ``state`` by ``n_outer * n_inner`` steps from global step ``s_begin``.

    ``tk``, ``tw`` (n_outer, n_inner, 3): the field's time index and weight at the
    start, middle and end of every step (computed on the host: the clock is shared);
    ``consts`` = (dt_s, m_per_deg, u_max, t_window_s, region(4), target(3 x (n,)),
    near_km). ``thrust_fn`` None is free floating. Returns the new state and, if
    ``save``, positions after each outer step.
    """
    (lon, lat, outcome, end_step, min_d, near_s, thrust_m, path_m, s0, s1) = state
    dt_s, m_per_deg, u_max, t_win_s, region, tgt, near_km = consts
    g = GridAxes(grid_f[0], grid_f[1], grid_n[0], grid_f[2], grid_f[3], grid_n[1])
    og = GridAxes(obs_f[0], obs_f[1], obs_n[0], obs_f[2], obs_f[3], obs_n[1])
    fdt = lon.dtype
    h = dt_s.astype(fdt)

    kahan = fdt == jnp.float32  # compensated sums keep float32 positions accurate

    def step(carry, kw):
        lon, lat, outcome, end_step, min_d, near_s, thrust_m, path_m, s, comp = carry
        k, w = kw
        active = (s >= s0) & (s < s1) & (outcome == _RUNNING)
        if thrust_fn is None:
            ue = un = jnp.zeros((), fdt)
        else:  # zero-order hold: the heading at the step's start, through all stages
            t_abs = t_win_s + (s - s_begin).astype(fdt) * h  # seconds since t_ref
            ue, un = thrust_fn(params, lon, lat, jnp.full_like(lon, t_abs))
            ue = jnp.asarray(ue, fdt)
            un = jnp.asarray(un, fdt)
            mag = jnp.hypot(ue, un)
            scale = jnp.where(mag > u_max, u_max / jnp.maximum(mag, 1e-30), 1.0)
            ue, un = ue * scale, un * scale
        lat_r = jnp.deg2rad(lat)
        # The barriers keep XLA from recomputing these inside every consumer fusion
        # (it duplicates elementwise work, transcendentals included: 4x slower).
        c0, s0_ = jax.lax.optimization_barrier((jnp.cos(lat_r), jnp.sin(lat_r)))

        def rates(c, a, b, i, coslat):  # from corner rows c at cell fractions a, b
            u, v = blend(c, w[i], a, b, fdt)
            return jax.lax.optimization_barrier(((u + ue) / (m_per_deg * coslat),
                                                 (v + un) / m_per_deg))

        def stage(i, dlon, dlat, coslat):
            row, a, b = locate(g, k[i], lon + dlon, lat + dlat)
            return rates(gather_rows(field, row), a, b, i, coslat)

        ax, ay = stage(0, 0.0, 0.0, c0)
        if method == "euler":
            inc_lon, inc_lat = h * ax, h * ay
        else:
            hh = 0.5 * h
            bx, by = stage(1, hh * ax, hh * ay, _cos_near(c0, s0_, hh * ay))
            cx, cy = stage(1, hh * bx, hh * by, _cos_near(c0, s0_, hh * by))
            ex, ey = stage(2, h * cx, h * cy, _cos_near(c0, s0_, h * cy))
            inc_lon = h / 6.0 * (ax + 2.0 * bx + 2.0 * cx + ex)
            inc_lat = h / 6.0 * (ay + 2.0 * by + 2.0 * cy + ey)
        if kahan:  # Kahan summation: the step is 1e-3 of |lon|, float32 keeps 7 digits
            y_lon, y_lat = inc_lon - comp[0], inc_lat - comp[1]
            nlon, nlat = lon + y_lon, lat + y_lat
            comp = (jnp.where(active, (nlon - lon) - y_lon, comp[0]),
                    jnp.where(active, (nlat - lat) - y_lat, comp[1]))
        else:
            nlon, nlat = lon + inc_lon, lat + inc_lat
        nlon = jnp.where(active, nlon, lon)
        nlat = jnp.where(active, nlat, lat)
        # Events at the step's end point, in the documented order.
        if check_obstacles:
            ov = nearest_cell(obs_vals, og, nlon, nlat, fill=(0.0, jnp.inf))
            strand = ov[:, 0] > 0.5
            dist = ov[:, 1]
        else:
            strand = jnp.zeros(nlon.shape, bool)
        if check_target:
            hit = jnp.hypot(nlon - tgt[0], nlat - tgt[1]) <= tgt[2]
        else:
            hit = jnp.zeros(nlon.shape, bool)
        out = ~((nlon >= region[0]) & (nlon <= region[1])
                & (nlat >= region[2]) & (nlat <= region[3]))
        code = jnp.where(strand, OUTCOME_FLAGS["stranded"],
                         jnp.where(hit, OUTCOME_FLAGS["success"],
                                   jnp.where(out, OUTCOME_FLAGS["left_region"], _RUNNING)))
        stop = active & (code != _RUNNING)
        outcome = jnp.where(stop, code.astype(outcome.dtype), outcome)
        end_step = jnp.where(stop, s + 1, end_step)
        if track_distance:
            min_d = jnp.where(active, jnp.minimum(min_d, dist.astype(min_d.dtype)), min_d)
            near_s = near_s + jnp.where(active & (dist < near_km), h, 0.0)
        if thrust_fn is not None:
            thrust_m = thrust_m + jnp.where(active, jnp.hypot(ue, un) * h, 0.0)
        # Step chords, with the metric at the step's start (a diagnostic).
        path_m = path_m + m_per_deg * jnp.hypot((nlon - lon) * c0, nlat - lat)
        return (nlon, nlat, outcome, end_step, min_d, near_s, thrust_m, path_m, s + 1,
                comp), None

    def outer(carry, kw):
        carry, _ = jax.lax.scan(step, carry, kw, length=n_inner)
        ys = (carry[0], carry[1]) if save else None
        return carry, ys

    comp = (jnp.zeros_like(lon), jnp.zeros_like(lat))
    carry = (lon, lat, outcome, end_step, min_d, near_s, thrust_m, path_m, s_begin, comp)
    carry, ys = jax.lax.scan(outer, carry, (tk, tw), length=n_outer)
    new_state = carry[:8] + (s0, s1)
    return new_state, ys


# --------------------------------------------------------------------------- host side


def _td_seconds(x, name) -> float:
    try:
        td = np.timedelta64(x)
    except (TypeError, ValueError) as err:
        raise ValueError(f"simulate: {name} must be a numpy timedelta64, got {x!r}") from err
    if not np.issubdtype(td.dtype, np.timedelta64):
        raise ValueError(f"simulate: {name} must be a numpy timedelta64, got {x!r}")
    return float(td / np.timedelta64(1, "ns")) / 1e9


def _which(mask, limit=10) -> str:
    idx = np.flatnonzero(mask)
    shown = ", ".join(str(i) for i in idx[:limit])
    more = f", ... ({idx.size - limit} more)" if idx.size > limit else ""
    return f"{idx.size} particle(s) (index {shown}{more})"


class _DatasetSource:
    """Windows of an in-memory or lazily opened canonical currents Dataset."""

    def __init__(self, ds: xr.Dataset):
        check_currents(ds, "simulate: currents", check_nan=False)
        self.ds = ds
        self.times = ds[TIME].values.astype("datetime64[ns]")
        self.lon = ds[LON].values
        self.lat = ds[LAT].values

    def window(self, start, end):
        t = self.times
        if t.size == 1:  # a steady field: one level for all times
            sub = self.ds.isel({TIME: [0, 0]})
            u, v = sub["u"].values, sub["v"].values
            return np.array([start, end], dtype="datetime64[ns]"), u, v
        sub = self.ds.isel({TIME: bracket(t, start, end)})
        return sub[TIME].values.astype("datetime64[ns]"), sub["u"].values, sub["v"].values

    def coverage(self):
        if self.times.size == 1:
            return None
        return self.times[0], self.times[-1]


class _HindcastSource:
    """Windows of a current source with ``hindcast(start, end, region)``."""

    def __init__(self, source, region):
        self.source = source
        self.region = region
        self.lon = self.lat = None
        self._last = (None, None)

    def _fetch(self, start, end):
        if self._last[0] == (start, end):  # the first window is asked for twice
            return self._last[1]
        ds = self.source.hindcast(start, end, self.region)
        check_currents(ds, f"simulate: {type(self.source).__name__}.hindcast", check_nan=False)
        self._last = ((start, end), ds)
        return ds

    def first(self, start, end):
        ds = self._fetch(start, end)
        self.lon, self.lat = ds[LON].values, ds[LAT].values
        return ds

    def window(self, start, end):
        ds = self._fetch(start, end)
        t = ds[TIME].values.astype("datetime64[ns]")
        if t.size and (t[0] > start or t[-1] < end):
            # Ask again with one source step of margin on either side, kept inside the
            # source's coverage (a source sampled every few hours from its first time
            # returns only the levels inside [start, end]).
            step = (t[1] - t[0]) if t.size > 1 else np.timedelta64(1, "h")
            lo, hi = start - step, end + step
            first, last = getattr(self.source, "start", None), getattr(self.source, "end", None)
            if first is not None:
                lo = max(lo, np.datetime64(first, "ns"))
            if last is not None:
                hi = min(hi, np.datetime64(last, "ns"))
            ds = self._fetch(lo, hi)
            t = ds[TIME].values.astype("datetime64[ns]")
        if ds[LON].size != self.lon.size or ds[LAT].size != self.lat.size:
            raise ValueError("simulate: the current source changed its grid between windows")
        ds = ds.isel({TIME: bracket(t, start, end)})
        return ds[TIME].values.astype("datetime64[ns]"), ds["u"].values, ds["v"].values

    def coverage(self):
        return None


def _obstacle_arrays(obstacles):
    """Return (values (lat, lon, 2) float32 [obstacle, distance_km], GridAxes, has_dist)."""
    if obstacles is None:
        vals = np.zeros((2, 2, 2), np.float32)
        vals[..., 1] = np.inf
        return vals, GridAxes(0.0, 1.0, 2, 0.0, 1.0, 2), False
    obstacles = obstacles_dataset(obstacles, "simulate")
    ob = obstacles["obstacle"]
    has_dist = "distance_km" in obstacles
    vals = np.empty(ob.shape + (2,), np.float32)
    vals[..., 0] = ob.values.astype(np.float32)
    vals[..., 1] = obstacles["distance_km"].values if has_dist else np.inf
    return vals, GridAxes.from_axes(ob[LON].values, ob[LAT].values), has_dist


def _bucket(n_sel: int, n_all: int | None = None, least: int = 256) -> int:
    """Return the padded batch size: a power of two from ``least``, at most ``n_all``.

    So windows with different numbers of running particles, and runs with different
    numbers of vessels (``n_all`` None, ``least`` 1), reuse few compilations: each
    new batch size is a new XLA program of the window, 1.7 s to compile.
    """
    b = least
    while b < n_sel:
        b *= 2
    return b if n_all is None else min(b, n_all)


def _starts(lon0, lat0, t0):
    """Start positions (float64, 1-D) and times (datetime64[ns], one per particle), checked."""
    lon0 = np.atleast_1d(np.asarray(lon0, dtype=np.float64))
    lat0 = np.atleast_1d(np.asarray(lat0, dtype=np.float64))
    if lon0.ndim != 1 or lon0.shape != lat0.shape:
        raise ValueError(f"simulate: lon0 and lat0 must be 1-D of one length, got "
                         f"{lon0.shape} and {lat0.shape}")
    n = lon0.size
    if n == 0:
        raise ValueError("simulate: no particles (lon0 is empty)")
    bad = ~(np.isfinite(lon0) & np.isfinite(lat0))
    if bad.any():
        raise ValueError(f"simulate: NaN or infinite start position for {_which(bad)}")
    t0 = np.broadcast_to(np.asarray(t0).astype("datetime64[ns]"), (n,)).copy()
    if np.isnat(t0).any():
        raise ValueError(f"simulate: NaT start time for {_which(np.isnat(t0))}")
    return lon0, lat0, t0


def _clock(t0, dt, duration):
    """The shared clock: dt and duration (s and ns), its origin, each particle's steps.

    Returns ``dt_s, dt_ns, dur_s, dur_ns, t_ref, s0, s1``: particle ``p`` runs the steps
    ``s0[p] <= s < s1[p]`` of a clock ticking by ``dt`` from ``t_ref`` (the earliest start).
    """
    n = t0.size
    dt_s = _td_seconds(dt, "dt")
    dur_s = _td_seconds(duration, "duration")
    if dt_s <= 0:
        raise ValueError(f"simulate: dt must be positive, got {dt}")
    dt_ns = int(round(dt_s * 1e9))
    dur_ns = int(round(dur_s * 1e9))
    if dur_ns <= 0 or dur_ns % dt_ns:
        raise ValueError(f"simulate: dt = {dt_s:g} s does not divide duration = {dur_s:g} s "
                         f"(all {n} particles)")
    n_dur = dur_ns // dt_ns
    t_ref = t0.min()
    off_ns = (t0 - t_ref).astype(np.int64)
    off_grid = off_ns % dt_ns != 0
    if off_grid.any():
        raise ValueError(f"simulate: start time not a whole number of dt = {dt_s:g} s after the "
                         f"earliest start {t_ref} for {_which(off_grid)}")
    s0 = (off_ns // dt_ns).astype(np.int64)
    s1 = s0 + n_dur
    return dt_s, dt_ns, dur_s, dur_ns, t_ref, s0, s1


def _source(currents, region):
    """The windowed source of ``currents`` and the region that stops particles."""
    # A Dataset is windowed in place; a source is asked window by window.
    if isinstance(currents, xr.Dataset):
        src = _DatasetSource(currents)
        reg = _grid.Region(float(src.lon[0]), float(src.lon[-1]),
                           float(src.lat[0]), float(src.lat[-1]))
        if region is not None:
            reg = _grid.as_region(region)
    elif hasattr(currents, "hindcast"):
        reg = _grid.as_region(region if region is not None
                              else getattr(currents, "region", None))
        src = _HindcastSource(currents, tuple(reg))
    else:
        raise ValueError("simulate: currents must be a currents Dataset or have "
                         f"hindcast(start, end, region), got {type(currents).__name__}")
    return src, reg


def _controller(controller, engine, precision):
    """The controller (`Floating` for None), whether it floats, whether numba runs it."""
    ctrl = Floating() if controller is None else controller
    if not all(hasattr(ctrl, a) for a in ("u_max_mps", "replan_interval", "plan", "thrust")):
        raise ValueError(f"simulate: controller {type(ctrl).__name__} lacks u_max_mps, "
                         "replan_interval, plan or thrust (see strandrisk.sim.Controller)")
    floating = isinstance(ctrl, Floating)
    if engine == "numba" and not (floating and precision == "float64"):
        raise ValueError("simulate: engine='numba' runs free floaters in float64 only "
                         f"(got controller {type(ctrl).__name__}, precision {precision}); "
                         "use engine='jax'")
    use_numba = engine == "numba" or (engine == "auto" and floating and precision == "float64")
    return ctrl, floating, use_numba


def _windowing(ctrl, src, window, save_every, dt_ns):
    """Steps per streamed window (a replan interval of a controller) and per saved row.

    Returns ``k_save, n_win, n_inner, n_outer``: save every ``k_save`` steps (0: never),
    ``n_win = n_outer * n_inner`` steps per window.
    """
    dt_s = dt_ns / 1e9
    k_save = int(save_every) if save_every else 0
    if save_every is not None and k_save <= 0:
        raise ValueError(f"simulate: save_every must be a positive integer, got {save_every!r}")
    if ctrl.replan_interval is not None:
        r_s = _td_seconds(ctrl.replan_interval, "controller.replan_interval")
        r_ns = int(round(r_s * 1e9))
        if r_ns <= 0 or r_ns % dt_ns:
            raise ValueError(f"simulate: dt = {dt_s:g} s does not divide the controller's "
                             f"replan_interval = {r_s:g} s")
        n_win = r_ns // dt_ns
        if k_save and n_win % k_save:
            raise ValueError(f"simulate: save_every = {k_save} does not divide the "
                             f"{n_win} steps between replans")
    else:
        if window is None and isinstance(src, _DatasetSource):
            window = DEFAULT_WINDOW
            if src.times.size > 1:
                window = max(window, 6 * np.median(np.diff(src.times)))
        elif window is None:
            window = DEFAULT_SOURCE_WINDOW
        n_win = max(int(round(_td_seconds(window, "window") * 1e9)) // dt_ns, 1)
        if k_save:
            n_win = -(-n_win // k_save) * k_save
    n_inner, n_outer = (k_save, n_win // k_save) if k_save else (n_win, 1)
    return k_save, n_win, n_inner, n_outer


def simulate(currents, lon0, lat0, t0, *, duration, dt=DEFAULT_DT,
             obstacles=None, region=None, target=None, controller=None,
             method: str = "rk4", save_every: int | None = None,
             window=None, m_per_deg: float = _grid.M_PER_DEG,
             on_obstacle: str = "raise", precision: str = "float64", threads: int = 1,
             engine: str = "auto", progress: bool = True) -> xr.Dataset:
    """Advect particles (free floaters or controlled vessels) through currents.

    Parameters
    ----------
    currents : xr.Dataset or current source
        The canonical currents Dataset (`strandrisk.fields.schema`) or an object with
        ``hindcast(start, end, region) -> Dataset`` (fed window by window).
    lon0, lat0 : array_like (n,)
        Start positions in degrees.
    t0 : datetime64 scalar or array (n,)
        Start times; each must lie a whole number of ``dt`` after the earliest.
    duration : np.timedelta64
        Run time of every particle from its own start; a multiple of ``dt``.
    dt : np.timedelta64
        Time step (default 10 minutes).
    obstacles : xr.Dataset, optional
        `strandrisk.fields.bathymetry.load_obstacles` output: bool ``obstacle`` on a regular
        (lat, lon) grid, optionally ``distance_km`` (then ``min_distance_km`` and
        ``time_near_obstacle_h`` are recorded).
    region : (lon_min, lon_max, lat_min, lat_max), optional
        Leaving it stops a particle; default the extent of ``currents`` (for a source:
        its ``region`` attribute, else `strandrisk.fields.grid.PAPER_REGION`).
    target : (lon, lat, radius_deg), optional
        The target disc; each entry a scalar or an (n,) array (one mission each).
    controller : Controller, optional
        None (or `Floating`) is free floating.
    method : {"rk4", "euler"}
    save_every : int, optional
        Save positions every ``save_every`` steps (``traj_lon``, ``traj_lat`` on
        ``("particle", "obs")``, NaN before a particle's start, at its end point after its
        stop).
    window : np.timedelta64, optional
        Simulation time per streamed window of currents; default 2 days, or 6 time
        steps of a Dataset's field if longer, and 1 day of a source (a controller's
        ``replan_interval`` replaces it).
    m_per_deg : float
        Metres per degree of latitude (OceanParcels: 1852 * 60).
    on_obstacle : {"raise", "report"}
        A start on an obstacle cell raises, or is reported as stranded at ``t0``
        without being simulated.
    precision : {"float64", "float32"}
        Float type of positions and times in the kernel (fields stay float32).
    threads : {1, 2}
        2 runs batches of at least 2048 free floaters as two halves on two threads
        (helps on an idle multi-core machine, hurts on a loaded one).
    engine : {"auto", "jax", "numba"}
        "numba" runs free floaters in float64 through the compiled loop of
        `strandrisk.sim.drift` (the same arithmetic, ~2x faster); "jax" the vectorised JAX
        loop that also carries controllers. "auto" (default): numba for free floaters
        in float64, jax otherwise.
    progress : bool
        Show a progress bar over the windows.

    Returns
    -------
    xr.Dataset
        Dim ``particle``: ``outcome`` (CF flags), ``end_time``, ``end_lon``,
        ``end_lat``, ``start_time``, ``start_lon``, ``start_lat``,
        ``path_length_km``, ``thrust_integral_m`` and, with ``distance_km``,
        ``min_distance_km`` and ``time_near_obstacle_h``.

    Raises
    ------
    ValueError
        Bad input, naming how many particles and which: NaN or non-finite starts,
        starts outside the field or the region or on obstacles, start times off the
        ``dt`` grid or outside the currents' time coverage, ``dt`` not dividing
        ``duration``.
    """
    _check_options(method, precision, threads, engine, on_obstacle)
    run = _Run(currents, lon0, lat0, t0, duration=duration, dt=dt, obstacles=obstacles,
               region=region, target=target, controller=controller, method=method,
               save_every=save_every, window=window, m_per_deg=m_per_deg,
               on_obstacle=on_obstacle, precision=precision, threads=threads, engine=engine)
    run.execute(progress)
    return run.result()


def _check_options(method, precision, threads, engine, on_obstacle) -> None:
    if method not in _METHODS:
        raise ValueError(f"simulate: method must be one of {_METHODS}, got {method!r}")
    if precision not in ("float64", "float32"):
        raise ValueError(f"simulate: precision must be 'float64' or 'float32', got {precision!r}")
    if threads not in (1, 2):
        raise ValueError(f"simulate: threads must be 1 or 2, got {threads!r}")
    if engine not in _ENGINES:
        raise ValueError(f"simulate: engine must be one of {_ENGINES}, got {engine!r}")
    if on_obstacle not in ("raise", "report"):
        raise ValueError(f"simulate: on_obstacle must be 'raise' or 'report', got {on_obstacle!r}")


def _target_array(target, n: int) -> np.ndarray:
    """(3, n) lon, lat, radius of each particle's target; radius -1 without one."""
    if target is None:
        tgt = np.zeros((3, n))
        tgt[2] = -1.0
        return tgt
    if len(target) != 3:
        raise ValueError(f"simulate: target must be (lon, lat, radius_deg), got {target!r}")
    return np.stack([np.broadcast_to(np.asarray(x, np.float64), (n,)) for x in target])


class _Run:
    """One `simulate` call: its clock, fields, particles' state and the window loop.

    ``__init__`` checks the starts against the fields and sets the state up,
    `execute` runs the windows (reading the next one in a thread while the current one
    runs, in the numba or the JAX engine) and `result` is the output Dataset.
    """

    def __init__(self, currents, lon0, lat0, t0, *, duration, dt, obstacles, region, target,
                 controller, method, save_every, window, m_per_deg, on_obstacle, precision,
                 threads, engine):
        self.method, self.m_per_deg, self.precision, self.threads = (method, m_per_deg,
                                                                      precision, threads)
        self.lon0, self.lat0, self.t0 = _starts(lon0, lat0, t0)
        self.n = n = self.lon0.size
        (self.dt_s, self.dt_ns, self.dur_s, self.dur_ns, self.t_ref, self.s0,
         self.s1) = _clock(self.t0, dt, duration)
        self.n_total = int(self.s1.max())
        self.src, self.reg = _source(currents, region)
        self.ctrl, self.floating, self.use_numba = _controller(controller, engine, precision)
        (self.k_save, self.n_win, self.n_inner,
         self.n_outer) = _windowing(self.ctrl, self.src, window, save_every, self.dt_ns)
        self._check_starts()
        self.has_target, self.has_obstacles = target is not None, obstacles is not None
        self.obs_vals, self.og, self.has_dist = _obstacle_arrays(obstacles)
        start_ov = nearest_cell_np(self.obs_vals, self.og, self.lon0, self.lat0,
                                   fill=(0.0, np.inf))
        on_obs = start_ov[:, 0] > 0.5
        if on_obs.any() and on_obstacle == "raise":
            raise ValueError(f"simulate: start position on an obstacle cell for "
                             f"{_which(on_obs)} (on_obstacle='report' marks them stranded "
                             "at t0)")
        self.tgt = _target_array(target, n)
        self.fdt = fdt = np.float64 if precision == "float64" else np.float32
        outcome = np.full(n, _RUNNING, np.int32)
        end_step = self.s1.astype(np.int32)
        # Reported, not simulated: on an obstacle, or already in the target, at t0.
        hit0 = np.hypot(self.lon0 - self.tgt[0], self.lat0 - self.tgt[1]) <= self.tgt[2]
        outcome[hit0] = OUTCOME_FLAGS["success"]
        outcome[on_obs] = OUTCOME_FLAGS["stranded"]
        end_step[outcome != _RUNNING] = self.s0[outcome != _RUNNING]
        self.state = dict(
            lon=self.lon0.astype(fdt), lat=self.lat0.astype(fdt), outcome=outcome,
            end_step=end_step, min_d=start_ov[:, 1].astype(fdt), near_s=np.zeros(n, fdt),
            thrust_m=np.zeros(n, fdt), path_m=np.zeros(n, fdt),
        )
        self.traj = self._saved_positions()

    def _check_starts(self) -> None:
        """Read the field grid (a source's first window) and check every start on it."""
        src, lon0, lat0, t0 = self.src, self.lon0, self.lat0, self.t0
        t_end = self.t_ref + np.timedelta64(self.n_total * self.dt_ns, "ns")
        if isinstance(src, _HindcastSource):
            src.first(self.t_ref,
                      min(t_end, self.t_ref + np.timedelta64(self.n_win * self.dt_ns, "ns")))
        self.g = GridAxes.from_axes(src.lon, src.lat)
        field_box = _grid.Region(float(src.lon[0]), float(src.lon[-1]),
                                 float(src.lat[0]), float(src.lat[-1]))
        bad = ~field_box.contains(lon0, lat0)
        if bad.any():
            raise ValueError(f"simulate: start position outside the currents' extent "
                             f"{tuple(round(x, 4) for x in field_box)} for {_which(bad)}")
        bad = ~self.reg.contains(lon0, lat0)
        if bad.any():
            raise ValueError(f"simulate: start position outside the region {tuple(self.reg)} "
                             f"for {_which(bad)}")
        cov = src.coverage()
        if cov is not None:
            bad = (t0 < cov[0]) | (t0 + np.timedelta64(self.dur_ns, "ns") > cov[1])
            if bad.any():
                raise ValueError(f"simulate: run [t0, t0 + duration] outside the currents' "
                                 f"time coverage {cov[0]} .. {cov[1]} for {_which(bad)}")

    def _saved_positions(self):
        """The (2, saved steps, n) trajectory array (None without ``save_every``)."""
        k_save, s0 = self.k_save, self.s0
        self.n_obs_saved = -(-self.n_total // k_save) + 1 if k_save else 0
        if not k_save:
            return None
        traj = np.full((2, self.n_obs_saved, self.n), np.nan, self.fdt)
        on_row = s0 % k_save == 0  # a start on a saved step is saved as it is
        traj[0, s0[on_row] // k_save, np.flatnonzero(on_row)] = self.lon0[on_row]
        traj[1, s0[on_row] // k_save, np.flatnonzero(on_row)] = self.lat0[on_row]
        return traj

    def load(self, wi):
        """Fields of window ``wi``, packed, with the time index/weight of every step."""
        n_win, n_total, dt_ns, t_ref = self.n_win, self.n_total, self.dt_ns, self.t_ref
        s_w = wi * n_win
        t_w = t_ref + np.timedelta64(s_w * dt_ns, "ns")
        t_w1 = t_ref + np.timedelta64(min(s_w + n_win, n_total) * dt_ns, "ns")
        times, u, v = self.src.window(t_w, t_w1)
        if times.size == 0 or times[0] > t_w or times[-1] < t_w1:
            need = (self.s0 < s_w + n_win) & (self.s1 > s_w)
            got = f"{times[0]} .. {times[-1]}" if times.size else "nothing"
            raise ValueError(f"simulate: the currents cover {got}, but {_which(need)} "
                             f"need {t_w} .. {t_w1}")
        if not (np.isfinite(u).all() and np.isfinite(v).all()):
            raise ValueError(f"simulate: currents u/v contain NaN in {t_w} .. {t_w1}")
        ft = ((times - t_w).astype("timedelta64[ns]").astype(np.int64) / 1e9)
        if times.size < 2:
            u, v = np.concatenate([u, u]), np.concatenate([v, v])
            ft = np.array([ft[0], ft[0] + 1.0])
        # Time index and weight at the start, middle and end of every step.
        ts = (np.arange(n_win)[:, None] + np.array([0.0, 0.5, 1.0])[None, :]) * self.dt_s
        tk = np.clip(np.searchsorted(ft, ts, side="right") - 1, 0, ft.size - 2)
        tw = np.clip((ts - ft[tk]) / (ft[tk + 1] - ft[tk]), 0.0, 1.0)
        # pack_corners' layout in one compiled pass (10x faster than its numpy).
        f32 = np.float32
        packed = drift.pack_window(np.ascontiguousarray(u, f32), np.ascontiguousarray(v, f32))
        return (packed.reshape(-1, 16) if self.use_numba else packed), tk, tw

    def execute(self, progress: bool) -> None:
        """The window loop: windows some particle's run overlaps, the next one read and
        packed in a thread while the current one runs.
        """
        s0, s1, n_win, state = self.s0, self.s1, self.n_win, self.state
        todo = [wi for wi in range(-(-self.n_total // n_win))
                if np.any((s0 < (wi + 1) * n_win) & (s1 > wi * n_win))]
        pool = ThreadPoolExecutor(max_workers=1)  # reads the next window
        self.workers = ThreadPoolExecutor(max_workers=1)  # the second half of a batch
        pending = {todo[0]: pool.submit(self.load, todo[0])} if todo else {}
        self.cap_t, params = 0, None
        with jax.enable_x64(self.precision == "float64"):
            self._constants()
            for pos, wi in enumerate(tqdm(todo, desc="simulate", unit="window",
                                          disable=not progress)):
                s_w = wi * n_win
                t_w = self.t_ref + np.timedelta64(s_w * self.dt_ns, "ns")
                job = pending.pop(wi)
                if pos + 1 < len(todo):
                    pending[todo[pos + 1]] = pool.submit(self.load, todo[pos + 1])
                if self.floating:
                    sel = np.flatnonzero((s0 < s_w + n_win) & (s1 > s_w)
                                         & (state["outcome"] == _RUNNING))
                    if sel.size == 0:
                        continue
                else:
                    if (state["outcome"] != _RUNNING).all():
                        break  # every vessel has stopped: no more plans or steps
                    sel = np.arange(self.n)
                if self.ctrl.replan_interval is not None or params is None:
                    params = self.ctrl.plan(t_w, self.t_ref)
                try:
                    packed, tk, tw = job.result()
                except BaseException:
                    pool.shutdown(wait=True, cancel_futures=True)
                    raise
                if self.use_numba:
                    self.in_halves(self.numba_part, sel, s_w, packed, tk, tw)
                else:
                    self.in_halves(self.jax_part, sel, s_w,
                                   *self._jax_window(packed, tk, tw, t_w), params)
        pool.shutdown(wait=True, cancel_futures=True)
        self.workers.shutdown(wait=True)

    def _constants(self) -> None:
        """The grids, region and flags as the engines take them (once per run)."""
        g, og, fdt = self.g, self.og, self.fdt
        self.g_arr = np.array([g.lon0, g.dlon, g.nlon, g.lat0, g.dlat, g.nlat], np.float64)
        self.og_arr = np.array([og.lon0, og.dlon, og.nlon, og.lat0, og.dlat, og.nlat],
                               np.float64)
        self.region_arr = np.array(tuple(self.reg), np.float64)
        self.consts_np = np.array([self.dt_s, self.m_per_deg, NEAR_OBSTACLE_KM], np.float64)
        self.flags_np = np.array([_RUNNING, OUTCOME_FLAGS["stranded"],
                                  OUTCOME_FLAGS["success"], OUTCOME_FLAGS["left_region"]],
                                 np.int64)
        self.grid_f = jnp.asarray([g.lon0, g.dlon, g.lat0, g.dlat], fdt)
        self.obs_f = jnp.asarray([og.lon0, og.dlon, og.lat0, og.dlat], fdt)
        self.obs_j = jnp.asarray(self.obs_vals)
        self.region_j = jnp.asarray(tuple(self.reg), fdt)

    def in_halves(self, run, sel, *args):
        """``run(part, *args)`` on ``sel``; with ``threads=2`` and a large batch of free
        floaters, on two halves in two threads (numba releases the GIL, and XLA's CPU
        gather runs on one core).
        """
        if self.floating and self.threads == 2 and sel.size >= _SPLIT_AT:
            halves = np.array_split(sel, 2)
            other = self.workers.submit(run, halves[1], *args)
            run(halves[0], *args)
            other.result()
        else:
            run(sel, *args)

    def save_part(self, part, s_w, new, ys, keep):
        """Write a batch's new state (and saved positions) back, in place."""
        for key in _STATE:
            self.state[key][part] = np.asarray(new[key])[keep]
        if self.k_save:
            traj, s0 = self.traj, self.s0
            ylon, ylat = (np.asarray(y)[:, keep] for y in ys)
            steps = s_w + self.n_inner * np.arange(1, self.n_outer + 1)
            rows = steps // self.k_save
            ok = steps <= self.n_total
            vis = steps[:, None] >= s0[part][None, :]
            traj[0, rows[ok][:, None], part[None, :]] = np.where(vis, ylon, np.nan)[ok]
            traj[1, rows[ok][:, None], part[None, :]] = np.where(vis, ylat, np.nan)[ok]

    def numba_part(self, part, s_w, packed, tk, tw):
        """One batch of free floaters through one window in `strandrisk.sim.drift`."""
        st = {k: self.state[k][part] for k in _STATE}  # copies (fancy indexing)
        ys = (np.full((2, self.n_outer, part.size), np.nan) if self.k_save
              else np.empty((2, 0, 0)))
        drift.run_floaters(
            st["lon"], st["lat"], st["outcome"], st["end_step"], st["min_d"], st["near_s"],
            st["path_m"], self.s0[part], self.s1[part],
            np.ascontiguousarray(self.tgt[:, part]), s_w, self.n_win, packed, self.g_arr, tk,
            tw, self.obs_vals, self.og_arr, self.region_arr, self.consts_np, self.flags_np,
            self.method == "rk4", self.has_target, self.has_obstacles, self.has_dist,
            self.k_save, ys)
        self.save_part(part, s_w, st, (ys[0], ys[1]), np.ones(part.size, bool))

    def _jax_window(self, packed, tk, tw, t_w):
        """A window's fields and step weights as the JAX loop takes them."""
        self.cap_t = max(self.cap_t, packed.shape[0])
        if packed.shape[0] < self.cap_t:  # fixed shapes: pad with unused copies
            packed = np.concatenate(
                [packed, np.repeat(packed[-1:], self.cap_t - packed.shape[0], axis=0)])
        shape = (self.n_outer, self.n_inner, 3)
        t_w_s = float((t_w - self.t_ref) / np.timedelta64(1, "ns")) / 1e9
        return (jnp.asarray(packed), jnp.asarray(tk.reshape(shape), jnp.int32),
                jnp.asarray(tw.reshape(shape), self.fdt), jnp.asarray(t_w_s, self.fdt))

    def jax_part(self, part, s_w, packed_j, tk_j, tw_j, t_w_s, params):
        """One batch (free floaters or every vessel) through one window, in JAX."""
        with jax.enable_x64(self.precision == "float64"):  # the flag is per thread
            fdt, s0, s1, n = self.fdt, self.s0, self.s1, self.n
            if self.floating:
                nb = _bucket(part.size, n)
            elif getattr(self.ctrl, "params_shared_by_vessels", False):
                nb = _bucket(part.size, least=1)  # no per-vessel params to pad
            else:
                nb = n
            idx = (np.concatenate([part, np.full(nb - part.size, part[0])])
                   if nb > part.size else part)
            pad_mask = np.arange(nb) >= part.size
            s0_b = np.where(pad_mask, 0, s0[idx]).astype(np.int32)
            s1_b = np.where(pad_mask, 0, s1[idx]).astype(np.int32)
            st = tuple(jnp.asarray(self.state[k][idx]) for k in _STATE) + (
                jnp.asarray(s0_b), jnp.asarray(s1_b))
            consts = (jnp.asarray(self.dt_s, fdt), jnp.asarray(self.m_per_deg, fdt),
                      jnp.asarray(float(self.ctrl.u_max_mps), fdt), t_w_s,
                      self.region_j, jnp.asarray(self.tgt[:, idx], fdt),
                      jnp.asarray(NEAR_OBSTACLE_KM, fdt))
            new, ys = _run_window(
                st, jnp.asarray(s_w, jnp.int32), packed_j, tk_j, tw_j,
                self.grid_f, self.obs_j, self.obs_f, consts, params,
                n_outer=self.n_outer, n_inner=self.n_inner, method=self.method,
                thrust_fn=None if self.floating else self.ctrl.thrust,
                save=bool(self.k_save), grid_n=(self.g.nlon, self.g.nlat),
                obs_n=(self.og.nlon, self.og.nlat), check_target=self.has_target,
                check_obstacles=self.has_obstacles, track_distance=self.has_dist)
            self.save_part(part, s_w, dict(zip(_STATE, new[:8], strict=True)), ys, ~pad_mask)

    def result(self) -> xr.Dataset:
        """The output Dataset; after its stop a particle stays at its end point."""
        state, traj, k_save = self.state, self.traj, self.k_save
        if k_save:
            rows_step = np.arange(self.n_obs_saved)[:, None] * k_save
            after = (rows_step >= state["end_step"][None, :]) & (rows_step >= self.s0[None, :])
            traj[0] = np.where(after, state["lon"][None, :], traj[0])
            traj[1] = np.where(after, state["lat"][None, :], traj[1])
        return _result(state, self.lon0, self.lat0, self.t0, self.t_ref, self.dt_ns,
                       end_step=state["end_step"], has_dist=self.has_dist, traj=traj,
                       k_save=k_save, n_obs=self.n_obs_saved,
                       attrs=dict(method=self.method, dt_s=self.dt_s, duration_s=self.dur_s,
                                  m_per_deg=self.m_per_deg, region=list(self.reg),
                                  precision=self.precision,
                                  controller=type(self.ctrl).__name__))


def _result(state, lon0, lat0, t0, t_ref, dt_ns, *, end_step, has_dist, traj, k_save, n_obs,
            attrs) -> xr.Dataset:
    outcome = state["outcome"].copy()
    outcome[outcome == _RUNNING] = OUTCOME_FLAGS["timeout"]
    end_time = t_ref + (end_step.astype(np.int64) * dt_ns).astype("timedelta64[ns]")
    p = (PARTICLE,)
    flags = {"flag_values": np.array(list(OUTCOME_FLAGS.values()), np.int8),
             "flag_meanings": OUTCOME_MEANINGS, "long_name": "first event of the run"}
    ds = xr.Dataset(
        {
            "outcome": (p, outcome.astype(np.int8), flags),
            "end_time": (p, end_time),
            "end_lon": (p, state["lon"].astype(np.float64), {"units": "degrees_east"}),
            "end_lat": (p, state["lat"].astype(np.float64), {"units": "degrees_north"}),
            "start_time": (p, t0),
            "start_lon": (p, lon0, {"units": "degrees_east"}),
            "start_lat": (p, lat0, {"units": "degrees_north"}),
            "path_length_km": (p, state["path_m"].astype(np.float64) / 1e3,
                               {"units": "km", "long_name": "distance travelled"}),
            "thrust_integral_m": (p, state["thrust_m"].astype(np.float64),
                                  {"units": "m", "long_name": "integral of |thrust| dt"}),
        },
        coords={PARTICLE: np.arange(lon0.size)},
        attrs=attrs,
    )
    if has_dist:
        ds["min_distance_km"] = (p, state["min_d"].astype(np.float64),
                                 {"units": "km", "long_name": "closest approach to an obstacle"})
        ds["time_near_obstacle_h"] = (
            p, state["near_s"].astype(np.float64) / 3600.0,
            {"units": "h", "long_name": f"time within {NEAR_OBSTACLE_KM:g} km of an obstacle"})
    if k_save:
        tt = t_ref + (np.arange(n_obs, dtype=np.int64) * k_save * dt_ns).astype("timedelta64[ns]")
        ds = ds.assign_coords(traj_time=("obs", tt))
        ds["traj_lon"] = ((PARTICLE, "obs"), traj[0].T.astype(np.float64))
        ds["traj_lat"] = ((PARTICLE, "obs"), traj[1].T.astype(np.float64))
    return ds
