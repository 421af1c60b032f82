"""HJ-MTR invariants that physics gives for free, on random obstacles and strong currents.

Closed forms live on tidy domains; these hold everywhere (issue 20: beside obstacles
the value ran away into phantom targets, J down to -1e19 h, TTR 0 far from the disc):

* nobody arrives faster than thrust plus the fastest current (the kinematic bound);
* J is nowhere below its value in the disc (the earliest arrival is at the target);
* no finite TTR in an obstacle;
* obstacles only lengthen trips, and change nothing where they were never in reach;
* hours in a hazard never exceed the trip, the trip never exceeds its cost.

Each bound allows the discretisation's own error: one cell crossed at the fastest
ground speed (a first-order front is a cell wide). Layouts and currents are drawn by
`hypothesis`: one-cell shoals, coasts across the box edge, channels, islands beside the
target; currents from calm to 14x the thrust, uniform plus a random wave.
"""

import numpy as np
import pytest
import xarray as xr
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from scipy import ndimage

from strandrisk.fields.grid import EARTH_RADIUS_M, M_PER_DEG
from strandrisk.fields.schema import currents_dataset
from strandrisk.reach.reachability import solve_mtr

U_MAX = 0.1
RES = 0.025
N = 33  # cells a side (0.8 deg): one compiled shape for every example
LON = -0.6 + RES * np.arange(N)
LAT = 10.0 + RES * np.arange(N)
T0 = np.datetime64("2022-03-01T00", "ns")
TIMES = T0 + np.arange(0, 49, 12).astype("timedelta64[h]")
RADIUS = 0.1


def currents(speed, heading, wave, k_deg, phase, turn):
    """Uniform ``speed`` at ``heading`` plus a wave of amplitude ``wave`` (m/s) that
    turns by ``turn`` (rad) over the horizon; the largest speed is at most 1.4 m/s."""
    X, Y = np.meshgrid(LON, LAT)
    s = np.linspace(0.0, 1.0, TIMES.size)[:, None, None]
    arg = 2 * np.pi * (X * np.cos(phase) + Y * np.sin(phase)) / k_deg + turn * s
    u = speed * np.cos(heading + turn * s) + wave * np.sin(arg)
    v = speed * np.sin(heading + turn * s) + wave * np.cos(1.3 * arg)
    u, v = np.broadcast_to(u, (TIMES.size, N, N)), np.broadcast_to(v, (TIMES.size, N, N))
    top = np.hypot(u, v).max()
    if top > 1.4:
        u, v = u * 1.4 / top, v * 1.4 / top
    return currents_dataset(u.astype(np.float32), v.astype(np.float32), TIMES, LAT, LON)


def layout(kind, rng, target):
    """A boolean obstacle mask of one kind, clear of the target disc by a cell."""
    X, Y = np.meshgrid(LON, LAT)
    if kind == "shoals":  # one-cell shoals, ~6 % of the box
        m = rng.random((N, N)) < 0.06
    elif kind == "coast":  # a straight coast across the box (and its edge), random angle
        a = rng.uniform(0, 2 * np.pi)
        c = rng.uniform(0.25, 0.5)
        m = ((X - LON.mean()) * np.cos(a) + (Y - LAT.mean()) * np.sin(a)) > c
    elif kind == "channel":  # two coasts a few cells apart, the target beside them
        w = rng.integers(1, 4) * RES
        y0 = target[1] + rng.choice([-1, 1]) * rng.uniform(0.2, 0.4)
        m = (np.abs(Y - y0) > w) & (np.abs(Y - y0) < w + rng.uniform(0.1, 0.3))
    else:  # "islands": a few blocks of 1-3 cells around the target
        m = np.zeros((N, N), bool)
        for _ in range(rng.integers(2, 7)):
            i, j = rng.integers(0, N, 2)
            h, w = rng.integers(1, 4, 2)
            m[i:i + h, j:j + w] = True
    clear = np.hypot(X - target[0], Y - target[1]) > target[2] + 1.5 * RES
    return m & clear


def obstacles(mask):
    return xr.Dataset({"obstacle": (("lat", "lon"), mask)}, coords={"lat": LAT, "lon": LON})


def kinematic_bound_h(ds, target):
    """Hours to the disc at thrust plus the fastest current: great-circle distance to
    the centre less the disc's largest metric radius (r degrees of latitude)."""
    X, Y = np.meshgrid(LON, LAT)
    la1, la2 = np.deg2rad(Y), np.deg2rad(target[1])
    hav = (np.sin((la2 - la1) / 2) ** 2
           + np.cos(la1) * np.cos(la2) * np.sin(np.deg2rad(X - target[0]) / 2) ** 2)
    dist_m = 2 * EARTH_RADIUS_M * np.arcsin(np.sqrt(hav)) - target[2] * M_PER_DEG
    ground = U_MAX + float(np.hypot(ds.u, ds.v).max())
    return np.maximum(dist_m, 0.0) / ground / 3600.0, RES * M_PER_DEG / ground / 3600.0


def disc(target):
    """The frozen cells: centres strictly inside the disc (as `solve_mtr` freezes them)."""
    X, Y = np.meshgrid(LON, LAT)
    return np.hypot(X - target[0], Y - target[1]) <= target[2] - 1e-6 * RES


case = st.fixed_dictionaries({
    "speed": st.floats(0.0, 1.4),
    "heading": st.floats(0.0, 2 * np.pi),
    "wave": st.floats(0.0, 0.8),
    "k_deg": st.floats(0.3, 2.0),
    "phase": st.floats(0.0, 2 * np.pi),
    "turn": st.floats(-1.0, 1.0),
    "kind": st.sampled_from(["shoals", "coast", "channel", "islands"]),
    "tx": st.integers(6, N - 7),
    "ty": st.integers(6, N - 7),
    "seed": st.integers(0, 2**31 - 1),
})


def _original_runaway_layouts():
    """The layouts on which the value ran away before the fix (issue 20), measured:
    one-cell shoals on the box edge (J to -1e19 h), an L-shaped coast's inner corner
    in a weak current (TTR 20 cells early)."""
    X, Y = np.meshgrid(LON, LAT)
    rng = np.random.default_rng(1)
    edge = np.ones((N, N), bool)
    edge[3:-3, 3:-3] = False
    shoals = (rng.random((N, N)) < 0.06) & edge
    corner = (X > LON[22]) & (Y > LAT[8]) | (Y > LAT[24]) & (X > LON[6])
    return [("edge shoals", shoals, (0.3, 0.3)), ("edge shoals", shoals, (1.0, 0.8)),
            ("coast corner", corner, (0.06, 0.06)), ("coast corner", corner, (0.07, 0.0))]


@pytest.mark.parametrize("name, mask, c", _original_runaway_layouts(),
                         ids=lambda x: x if isinstance(x, str) else None)
def test_no_phantom_target_where_the_value_ran_away(name, mask, c):
    ds = currents(float(np.hypot(*c)), float(np.arctan2(c[1], c[0])), 0.0, 1.0, 0.0, 0.0)
    target = (float(LON[8]), float(LAT[8]), RADIUS)
    mask = mask & (np.hypot(*np.meshgrid(LON - target[0], LAT - target[1])) > 0.15)
    sol = solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obstacles(mask), policy=False)
    bound_h, cell_h = kinematic_bound_h(ds, target)
    ttr, value = sol.ttr_h.values, sol.value.values
    assert np.where(np.isfinite(ttr), bound_h - ttr, -np.inf).max() <= cell_h
    j_disc = np.min(np.where(disc(target), value, np.inf), axis=(1, 2))
    assert np.where(np.isfinite(value), j_disc[:, None, None] - value, -np.inf).max() <= 0.0


# The first phantom that hypothesis found after the two fixes above: a pocket of free
# water walled in by one-cell shoals and their shadows, in a strong short wave, fell
# below its neighbours (TTR 0, 9.5 h = 18 cells under the kinematic bound): WENO
# stencils read the shadows' smeared values, above every obstacle-free terminal value
# but below the unsafe threshold. Kept as an example, fixed by the walled band `j_wall`.
POCKET = {"speed": 1.0, "heading": 1.0, "wave": 0.75, "k_deg": 0.30078125, "phase": 0.0,
          "turn": 0.0, "kind": "shoals", "tx": 11, "ty": 6, "seed": 0}


#: How many cells' crossing time (at the fastest ground speed) a TTR beside obstacles may
#: lie under the kinematic bound. The walled scheme's first-order front, among one-cell
#: shoals and their shadows in waves of 0.5 m/s: measured up to 4.3 cells in the
#: examples hypothesis drew (1.2 over 200 random cases), against 43 before the fix.
EARLY_CELLS = 6.0


def _solves(c):
    ds = currents(c["speed"], c["heading"], c["wave"], c["k_deg"], c["phase"], c["turn"])
    target = (float(LON[c["tx"]]), float(LAT[c["ty"]]), RADIUS)
    mask = layout(c["kind"], np.random.default_rng(c["seed"]), target)
    sol = solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obstacles(mask), policy=False)
    free = solve_mtr(ds, target, u_max_mps=U_MAX, policy=False)
    return ds, target, mask, sol, free


def _assert_no_earlier_than_the_bound(c, free_cells):
    """Solve case ``c`` with and without its obstacles: no finite TTR more than
    `EARLY_CELLS` (among obstacles) or ``free_cells`` (open water) cells' crossing time
    under the kinematic bound."""
    ds, target, _, sol, free = _solves(c)
    bound_h, cell_h = kinematic_bound_h(ds, target)
    for name, t, tol in (("obstacles", sol.ttr_h.values, EARLY_CELLS),
                         ("free", free.ttr_h.values, free_cells)):
        early = np.where(np.isfinite(t), bound_h - t, -np.inf).max()
        assert early <= tol * cell_h, (name, early / cell_h)


@settings(max_examples=40, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(case)
def test_no_phantom_target_on_random_obstacles_and_turning_currents(c):
    ds, target, mask, sol, free = _solves(c)
    _, cell_h = kinematic_bound_h(ds, target)
    ttr, ttr_free, value = sol.ttr_h.values, free.ttr_h.values, sol.value.values
    # J is nowhere below its least value in the disc (at each time): the earliest
    # arrival is at the target. (Measured 0 over 500 random cases; -1e19 h before.)
    j_disc = np.min(np.where(disc(target), value, np.inf), axis=(1, 2))
    below = np.where(np.isfinite(value), j_disc[:, None, None] - value, -np.inf).max()
    assert below <= 0.01, below
    assert np.isnan(ttr[:, mask]).all() and np.isinf(value[:, mask]).all()
    # No cell reachable only among obstacles but a few along sub-cell ridges, where the
    # free scheme errs late (`test_obstacles_only_lengthen_trips`; measured up to 5 %).
    extra = (np.isfinite(ttr) & ~np.isfinite(ttr_free)).sum()
    assert extra <= 0.1 * np.isfinite(ttr_free).sum(), extra


@settings(max_examples=40, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(c=case)
@example(c=POCKET)
def test_nobody_arrives_faster_than_thrust_plus_the_fastest_current(c):
    # Stationary currents (turning ones: the two tests after this one).
    # Open water: a cell and a half, the first-order front is a cell wide (measured at
    # most 1.2 cells over 200 random cases at 2.8 km). Among obstacles: EARLY_CELLS
    # (43 cells before the fix).
    _assert_no_earlier_than_the_bound(dict(c, turn=0.0), free_cells=1.5)


# The first early arrival hypothesis found in a current that turns over the horizon:
# beside an outflow edge the steepened terminal's valley between two spikes, one hour
# before t_end, and a cell 2.7 cells outside the disc reached it at once (6.5 before
# the walled-band fix). Fixed by averaging the terminal's slope (`target_edge`).
TURNING_OUTFLOW = {"speed": 1.184047217230419, "heading": 5.154013705069619,
                   "wave": 0.7470833597220438, "k_deg": 0.48898603522358886,
                   "phase": 0.35380690342616916, "turn": 0.5030521815275721,
                   "kind": "shoals", "tx": 24, "ty": 14, "seed": 2123237475}

def test_the_turning_outflow_edge_arrives_no_faster_than_the_bound():
    # 2.7 cells early before the terminal's slope was averaged (0 after).
    _assert_no_earlier_than_the_bound(TURNING_OUTFLOW, free_cells=1.5)


# The second early arrival hypothesis found in a turning current: the free solve (no
# obstacles) reached 18 cells beside the disc at once at hours 18-31 of 48, 5.1 cells'
# crossing time under the kinematic bound, the disc 2-3 cells from the box's corner.
# The frozen extension's ``sigma`` read the current at the frozen cell's centre, up to
# 4 cells inside the disc, where the wave runs the other way than on the edge. It now
# reads the edge's current over water only (`target_edge.edge_stencil`): 0.4 cells.
# (Read bilinearly with land's zeros among the corners, an earlier try had MTR strand
# more often beside coasts on med2005.)
TURNING_CORNER = {"speed": 0.5, "heading": 1.0, "wave": 0.75, "k_deg": 0.5,
                  "phase": 0.0078125, "turn": 0.5, "kind": "shoals", "tx": 7, "ty": 6,
                  "seed": 0}


def test_the_turning_current_beside_the_corner_arrives_no_faster_than_the_bound():
    _assert_no_earlier_than_the_bound(TURNING_CORNER, free_cells=1.5)


def _turning_cases(n, seed):
    """``n`` random currents that turn by 0.2-1 rad over the horizon, with obstacles.

    Drawn with numpy, not hypothesis: hypothesis 6.177 derives its derandomized
    examples from the constants of the modules it has loaded, so the cases changed with
    the test selection (HypothesisWorks/hypothesis#4627) and a red could not be rerun.
    """
    rng = np.random.default_rng(seed)
    return [{"speed": rng.uniform(0, 1.4), "heading": rng.uniform(0, 2 * np.pi),
             "wave": rng.uniform(0, 0.8), "k_deg": rng.uniform(0.3, 2.0),
             "phase": rng.uniform(0, 2 * np.pi),
             "turn": rng.choice([-1, 1]) * rng.uniform(0.2, 1.0),
             "kind": str(rng.choice(["shoals", "coast", "channel", "islands"])),
             "tx": int(rng.integers(6, N - 6)), "ty": int(rng.integers(6, N - 6)),
             "seed": int(rng.integers(0, 2**31 - 1))} for _ in range(n)]


#: Open water in a turning current. Measured over 200 of these cases (seed 0): at most
#: 2.66 cells, 1 case above 2 cells (5.54 and 3 before the extension read the edge's
#: current, the corner family above); among obstacles at most 2.08. These 40 (seed
#: 2026): all within 3 cells.
TURNING_EARLY_CELLS = 3.0


@pytest.mark.parametrize("c", _turning_cases(40, seed=2026), ids=lambda c: f"{c['kind']}")
def test_nobody_arrives_faster_than_the_bound_in_a_turning_current(c):
    _assert_no_earlier_than_the_bound(c, free_cells=TURNING_EARLY_CELLS)


@pytest.mark.parametrize("kind", ["shoals", "coast", "channel", "islands"])
@pytest.mark.parametrize("speed", [0.05, 0.3, 1.4])
def test_obstacles_only_lengthen_trips(kind, speed):
    # J <= 0 is arrival time - t_end, and a route among obstacles is a route without
    # them: obstacles only raise J in the tube. Beside the disc's outflow edge TTR rises
    # by up to ~1/sigma x h per cell and the free (WENO + Lax-Friedrichs) and walled
    # (first-order Godunov) schemes place that rise a cell apart, so each cell is held
    # against the least free value of its 3 x 3 neighbourhood: the front within a cell.
    # (Uniform currents: in a random wave the free scheme's dissipation also loses
    # sub-cell ridges -- a divergence line where |u| < thrust, narrower than a cell --
    # that the walled scheme keeps beside a shoal: measured reachable along it at 0.25
    # m/s with a shoal, 25 h later or not at all without. The free map errs late there.)
    rng = np.random.default_rng(7)
    ds = currents(speed, rng.uniform(0, 2 * np.pi), 0.0, 1.0, 0.0, 0.0)
    target = (float(LON[12]), float(LAT[14]), RADIUS)
    mask = layout(kind, rng, target)
    sol = solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obstacles(mask), policy=False)
    free = solve_mtr(ds, target, u_max_mps=U_MAX, policy=False)
    _, cell_h = kinematic_bound_h(ds, target)
    value = sol.value.values
    j_free = ndimage.minimum_filter(np.minimum(free.value.values, 0.0), size=(1, 3, 3),
                                    mode="nearest")
    lower = np.max(np.where(np.isinf(value), -np.inf, j_free - np.minimum(value, 0.0)))
    assert lower <= cell_h, lower


def front_gap_cells(a, b):
    """How far (cells) the reachable set of ``a`` reaches beyond that of ``b`` at worst:
    the largest distance from a cell reachable in ``a`` only to the nearest cell
    reachable in ``b``, over the saved times (TTR maps, NaN = unreachable)."""
    gap = 0.0
    for ra, rb in zip(np.isfinite(a), np.isfinite(b), strict=True):
        extra = ra & ~rb
        if extra.any():
            gap = max(gap, ndimage.distance_transform_edt(~rb)[extra].max() if rb.any()
                      else np.inf)
    return gap


# Known open (issue 20): obstacles placed only in cells the free tube never reaches
# still move its front, which they cannot (such a cell lies on no optimal route).
# Measured as the front's position (a TTR difference is a front gap over the front's
# speed, and ill-conditioned where the front stalls), in a pure 1 deg wave of 0.3 m/s
# that the grid resolves. Not the scheme's order (first order everywhere gives the
# same gaps). First case: the walled front was 3 cells ahead (optimistic), now 1 (the
# two-axis Godunov slope, `test_one_shoal_on_the_box_edge_...` below), and 4.5 cells
# behind where shoals sit on the box's edge beside the disc's outflow: the floored
# ghost there falls as the shoal's shadow raises the cell inland, and the edge cell
# stops rising. Second case: 11 behind, shoals in cells adjacent to the free tube,
# whose square the free front crosses though their centre is never reached; ablations
# put the gap on two shoals 1.6 and 2.1 cells off the disc's edge, a cell clear of the
# tube, in a current 2.7x the thrust (one alone: 10 cells; both removed: 1): the
# mechanism of the closed-form xfail below (a shoal's shadow smears up the row).
# Behind is pessimistic. Strict: a fix turns it red.
NEVER_IN_REACH = [dict(speed=0.0, heading=0.0, wave=0.3, k_deg=1.0, phase=phase, turn=0.0,
                       kind="shoals", tx=6, ty=6, seed=0) for phase in (4.125, 1.5)]


@pytest.mark.xfail(strict=True, reason="issue 20: obstacles outside the free tube still "
                   "move its front (a shoal on the box edge, shoals beside the tube)")
@pytest.mark.parametrize("c", NEVER_IN_REACH, ids=["ahead", "behind"])
def test_obstacles_never_in_reach_do_not_move_the_front(c):
    ds = currents(c["speed"], c["heading"], c["wave"], c["k_deg"], c["phase"], c["turn"])
    target = (float(LON[c["tx"]]), float(LAT[c["ty"]]), RADIUS)
    free = solve_mtr(ds, target, u_max_mps=U_MAX, policy=False)
    never = np.isnan(free.ttr_h.values).all(axis=0)
    mask = layout(c["kind"], np.random.default_rng(c["seed"]), target) & never
    assert mask.any()
    sol = solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obstacles(mask), policy=False)
    a, b = sol.ttr_h.values, free.ttr_h.values
    assert front_gap_cells(a, b) <= 1.5 and front_gap_cells(b, a) <= 1.5


def _leg_s(d_m, v, ueff):
    """Seconds to cross the displacement ``d_m`` (m) in the uniform current ``v`` (m/s)
    at thrust ``ueff``: the ground speed along ``d`` is ``v . e + sqrt(ueff^2 - (v x
    e)^2)`` (inf where the cross-current beats the thrust or the speed is <= 0)."""
    e = d_m / np.hypot(*d_m)
    cross = v[0] * e[1] - v[1] * e[0]
    if abs(cross) > ueff:
        return np.inf
    speed = v @ e + np.sqrt(ueff**2 - cross**2)
    return np.hypot(*d_m) / speed if speed > 0 else np.inf


# The mechanism behind both cases above (measured, session of 2026-12-25). A one-cell
# shoal in a uniform 0.27 m/s current (2.7x the thrust) towards the disc, 10 cells up
# the disc's row: the continuum's inescapable shadow ends 0.5 (1 + sqrt(v^2 - u^2) /
# u) = 1.75 cells upstream (half a cell sideways at the best ratio u / sqrt(v^2 - u^2)
# before the shoal's face; the solver's inf cells: 1, right), and every start
# further up slips past the shoal's corner at most 0.8 h later than without it (the
# detour below). The solver makes the starts 6-14 cells up 2.0-15.9 h later than that
# detour and those 3-5 cells up unreachable (NaN, 18-23 h without the shoal; at 0.5
# m/s 6.2-27.1 h, and 4 cells NaN); first order everywhere: twice that;
# refine=2: 1.4-11 h and 3.5 cells. Why: next to a capped cell the walled scheme's
# Godunov slope, where the current beats the thrust into it, is the upwind cap slope
# whatever the other axis offers -- it treats the capped cell as a full square of
# wall. A shadow tip narrower than a cell is then a cell tall, and its own upstream
# neighbour sees a wall again: the cap's smear runs up the row at ~|v| - u (it is
# stopped only by the j_wall / j_high thresholds), where the continuum's tip narrows
# to nothing within 1.75 cells. It errs late (pessimistic: no unsafe plan), but it
# moves the front where the shoal is never in reach. A fix needs the shadow's edge
# below the cell (an avoid value of its own, smooth, whose zero level is the tip).
@pytest.mark.xfail(strict=True, reason="issue 20: a capped cell is a full square of wall "
                   "to its upstream neighbour, so a shoal's shadow smears up the row")
@pytest.mark.parametrize("speed", [0.27, 0.5])
def test_a_shoal_delays_the_starts_up_current_of_it_by_no_more_than_the_detour(speed):
    u = np.full((TIMES.size, N, N), speed, np.float32)
    ds = currents_dataset(u, np.zeros_like(u), TIMES, LAT, LON)
    row, shoal, centre = 16, 18, 28
    target = (float(LON[centre]), float(LAT[row]), RADIUS)
    m = np.zeros((N, N), bool)
    m[row, shoal] = True
    sol = solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obstacles(m), policy=False)
    _, cell_h = kinematic_bound_h(ds, target)
    hx = RES * M_PER_DEG * np.cos(np.deg2rad(LAT[row]))
    hy = RES * M_PER_DEG
    current = np.array([speed, 0.0])
    # A route round the shoal's south side (shoal centre at the origin, metres): to its
    # south-west corner, along its south side, then on along that line (half a cell
    # south of the centre line) to just inside the disc's edge: a feasible route with
    # the shoal, so an upper bound of its trip.
    sw, se = np.array([-hx / 2, -hy / 2]), np.array([hx / 2, -hy / 2])
    r_cells = RADIUS / RES
    into_disc = np.array([(centre - shoal - np.sqrt(r_cells**2 - 0.25) + 0.01) * hx, se[1]])
    # The continuum's shadow (above): starts closer cannot reach at all.
    tip = 0.5 * (1 + np.sqrt(speed**2 - U_MAX**2) / U_MAX)
    late = []
    for j in range(4, shoal - int(np.ceil(tip))):
        start = np.array([(j - shoal) * hx, 0.0])
        detour_h = (_leg_s(sw - start, current, U_MAX) + _leg_s(se - sw, current, U_MAX)
                    + _leg_s(into_disc - se, current, U_MAX)) / 3600.0
        ttr = float(sol.ttr_h.values[0, row, j])
        late.append(np.inf if np.isnan(ttr) else ttr - detour_h)
    assert max(late) <= cell_h, np.round(late, 1)

@pytest.mark.parametrize("scheme", ["first", "weno3"])
def test_one_shoal_on_the_box_edge_beside_an_outflow_edge_makes_nothing_reachable(scheme):
    # One shoal on the box's south edge beside the disc's outflow edge, where the
    # current sets south-west faster than the thrust: the cell between the shoal, the
    # box edge and the (correctly inescapable) cell inland of the shoal is Godunov on
    # both axes. x took the interior maximiser p* at the free sides' average slope of
    # y, then y its upwind end: H(p*, 0) < 0 = H(0, 0) at a cell lower than all its
    # neighbours, which fell at a constant rate and made 9 cells reachable that are not
    # without the shoal, 3 cells ahead of the free front. x is now solved again at the
    # slope of y that H uses: 1 cell.
    from strandrisk.reach.reachability import SolverSettings

    c = NEVER_IN_REACH[0]
    ds = currents(c["speed"], c["heading"], c["wave"], c["k_deg"], c["phase"], c["turn"])
    target = (float(LON[c["tx"]]), float(LAT[c["ty"]]), RADIUS)
    st_ = SolverSettings(scheme=scheme, rk_order=1 if scheme == "first" else 3)
    free = solve_mtr(ds, target, u_max_mps=U_MAX, policy=False, settings=st_)
    m = np.zeros((N, N), bool)
    m[0, 3] = True
    assert np.isnan(free.ttr_h.values[:, 0, 3]).all()  # never in reach
    sol = solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obstacles(m), policy=False,
                    settings=st_)
    assert front_gap_cells(sol.ttr_h.values, free.ttr_h.values) <= 1.5


@settings(max_examples=30, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(c=case, band=st.floats(0.1, 0.5), w=st.sampled_from([0.0, 1.0, 5.0]))
def test_hazard_hours_never_exceed_the_trip_nor_the_trip_its_cost(c, band, w):
    # Before (issue 20): ttr_h up to 23 h inside the disc at w = 1, hazard_h above
    # ttr_h in 15 % of a lane's cells (up to 2x).
    ds = currents(c["speed"], c["heading"], c["wave"], c["k_deg"], c["phase"], 0.0)
    target = (float(LON[c["tx"]]), float(LAT[c["ty"]]), RADIUS)
    mask = layout(c["kind"], np.random.default_rng(c["seed"]), target)
    _, Y = np.meshgrid(LON, LAT)
    lane = np.abs(Y - target[1] - band / 2) < band / 2  # a lane beside the target
    hz = xr.DataArray(lane.astype(np.float32), dims=("lat", "lon"),
                      coords={"lat": LAT, "lon": LON}, name="hazard")
    sol = solve_mtr(ds, target, u_max_mps=U_MAX, obstacles=obstacles(mask), hazard=hz,
                    hazard_weight=w, policy=False)
    bound_h, cell_h = kinematic_bound_h(ds, target)
    ttr, cost, hh = sol.ttr_h.values, sol.cost_h.values, sol.hazard_h.values
    inside = disc(target)
    assert (ttr[:, inside] == 0).all() and (cost[:, inside] == 0).all()
    ok = np.isfinite(ttr)
    assert (np.isfinite(cost) == ok).all() and (np.isfinite(hh) == ok).all()
    assert np.isnan(ttr[:, mask]).all()
    assert (hh[ok] >= 0).all()
    assert (hh[ok] <= ttr[ok] + 1e-3).all(), np.max(hh[ok] - ttr[ok])
    assert (ttr[ok] <= cost[ok] + 1e-3).all(), np.max(ttr[ok] - cost[ok])
    # A route's cost is at least its travel time, which the bound holds. (At w > 0,
    # ttr_h = cost_h - w x hazard_h inherits w x the transported hours' error: measured
    # 4.5 cells under the bound at w = 5; docs/known-limits.md.)
    t_route = ttr if w == 0 else cost
    assert np.where(ok, bound_h - t_route, -np.inf).max() <= EARLY_CELLS * cell_h


def test_the_frozen_cells_read_the_current_on_the_disc_edge_over_water_only():
    # Brute force against scipy's bilinear interpolation at the edge point nearest each
    # frozen cell, in a smooth field; beside a shoal the stencil drops its corners (a
    # coast holds no current) and renormalises; the centre and every cell outside the
    # disc read their own current.
    from scipy.interpolate import RegularGridInterpolator

    from strandrisk.reach.target_edge import edge_fields, edge_stencil

    target = (float(LON[12]) + 0.011, float(LAT[14]) - 0.007, RADIUS)
    frozen = disc(target)
    X, Y = np.meshgrid(LON, LAT)
    u = np.sin(3 * X) + Y ** 2
    v = np.cos(2 * Y) * X
    idx, w = edge_stencil(X, Y, target, frozen, np.zeros((N, N), bool))
    eu, ev = (a[0] for a in edge_fields(u[None], v[None], frozen, idx, w))
    d = np.hypot(X - target[0], Y - target[1])
    inside = frozen & (d > 0)
    pts = np.c_[(target[1] + RADIUS * (Y - target[1]) / d)[inside],
                (target[0] + RADIUS * (X - target[0]) / d)[inside]]
    for field, got in ((u, eu), (v, ev)):
        ref = RegularGridInterpolator((LAT, LON), field)(pts)
        np.testing.assert_allclose(got[inside], ref, rtol=1e-5, atol=1e-6)
        np.testing.assert_array_equal(got[~inside], field[~inside].astype(np.float32))
    # A shoal on a corner of one frozen cell's edge stencil: its weight goes to water.
    j, i, corner = next((j, i, c) for j, i in np.argwhere(inside)
                        if (c := idx[:, j, i][np.argmax(w[:, j, i])]) != j * N + i)
    shoal = np.zeros((N, N), bool)
    shoal.flat[corner] = True
    idx2, w2 = edge_stencil(X, Y, target, frozen & ~shoal, shoal)
    assert np.isclose(w2[:, j, i].sum(), 1.0)
    assert not (shoal.flat[idx2[:, j, i]] & (w2[:, j, i] > 0)).any()
    assert (w2[:, j, i] > 0).sum() >= 2  # the rest of the stencil, not the cell alone
    assert (w2.sum(axis=0) > 0.999).all() and (w2 >= 0).all()
