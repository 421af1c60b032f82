"""Experiment (not part of the package): a shoal's shadow below the cell (issue 20).

The solver's walled scheme holds a cap in obstacles and transports it upstream where
the current beats the thrust; a capped cell is then a full square of wall to its
upstream neighbour, so a one-cell shoal's shadow (1.75 cells long in the continuum at
2.7x the thrust) smears up the row (`tests/test_reach_invariants.py`,
``test_a_shoal_delays_the_starts_up_current_of_it_by_no_more_than_the_detour``).

This brute-force semi-Lagrangian MTR (steady currents, a uniform metric grid, 48
headings, bilinear foot values) compares two ways of keeping a vessel out of an
obstacle:

* ``cap``: +inf in the obstacle, foot values interpolated through it (the grid sees a
  full square; the same defect as the solver's scheme, larger);
* ``avoid``: an avoid value ``A`` of its own, the min over headings of the max along
  the path of the signed distance to the obstacle squares (> 0: the obstacle cannot be
  avoided before the target is reached; the target holds -1e9). A foot point is valid
  where the interpolated ``A <= 0`` (the shadow's edge below the cell); J's corners
  with ``A > 0`` are filled from the valid corners: their mean (default) or, with the
  argument ``max``, their largest value.

Run ``.venv/bin/python docs/experiments/avoid_value.py [max]`` (about 10 s).
Measured 2026-12-25, in a uniform current, 10 cells up the disc's row from a one-cell
shoal: ``cap`` makes the whole row unreachable; ``avoid`` ends the shadow where the
continuum does (1 cell at 0.27 m/s, 2 at 0.5 m/s; closed form 1.75 and 2.95) and
delays the starts up the row by 0.7-1.7 h (mean fill; max fill 1.3-7.2 h) against the
same scheme without the shoal: within the test's bound (the route round the shoal's
corner takes at most 0.8 h more, and one cell's crossing, 2.1 h, is allowed). In the
two never-in-reach layouts of the test module (a pure 0.3 m/s wave, shoals only where
the free tube never reaches) ``avoid`` moves the front 1 cell ahead and 0 behind in
both (the test allows 1.5), on the box's edge beside edge shoals. (A first version
let feet outside the box raise ``A``, so the box edge acted as a shadow to be filled:
2 and 15 cells ahead. Outside the box says nothing of the obstacles.) So an avoid
value of its own passes analogues of both the closed-form and the never-in-reach
tests here (against this scheme's own obstacle-free solve, on a uniform metric grid,
steady currents, the fronts at the first time only), with a brute-force scheme; the
solver's walled WENO scheme does not have it yet.

``solve_eulerian`` tries it in a first-order Lax-Friedrichs scheme like the solver's:
with ``cap`` it shows the solver's defect (the row 7-25 h late or unreachable; the
never-in-reach fronts 3 and 13 cells behind). An Eulerian avoid value ends the
shadow alike, but J's slope toward a doomed neighbour decides the rest: 0 (``zero``)
leaves the row 1.8-8.3 h late (fails near the shoal) and the fronts (1 ahead, 1
behind) and (2, 0); the other side's slope (``linear``) passes the row (-0.1 h) but
leaks: 16 cells ahead in the second wave layout. Neither is a fix; the semi-Lagrangian
rule (a foot valid where the interpolated ``A <= 0``) is what works here.
"""

import sys
from pathlib import Path

import numpy as np
from scipy import ndimage

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "tests"))
FILL = sys.argv[1] if len(sys.argv) > 1 else "mean"


def _corners(F, fx, fy):
    ny, nx = F.shape
    i0 = np.clip(np.floor(fx).astype(int), 0, nx - 2)
    j0 = np.clip(np.floor(fy).astype(int), 0, ny - 2)
    a, b = np.clip(fx - i0, 0, 1), np.clip(fy - j0, 0, 1)
    values = [F[j0, i0], F[j0, i0 + 1], F[j0 + 1, i0], F[j0 + 1, i0 + 1]]
    weights = [(1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b]
    return values, weights


def _blend(values, weights):
    """Bilinear value; +inf where a corner of positive weight is +inf."""
    hit = np.zeros(values[0].shape, bool)
    total = np.zeros(values[0].shape)
    for c, w in zip(values, weights, strict=True):
        finite = np.isfinite(c)
        hit |= (w > 0) & ~finite
        total += w * np.where(finite, c, 0.0)
    return np.where(hit, np.inf, total)


def solve(vx, vy, u, h, target, obstacle, horizon_s, *, mode, n_head=48, cfl=0.5):
    """J (s, <= 0 reachable: arrival time - t_end) after ``horizon_s`` of backward time."""
    ny, nx = target.shape
    dt = cfl * h / (np.abs(vx).max() + np.abs(vy).max() + u)
    n = int(np.ceil(horizon_s / dt))
    dt = horizon_s / n
    heads = np.linspace(0, 2 * np.pi, n_head, endpoint=False)
    X, Y = np.meshgrid(np.arange(nx, dtype=float), np.arange(ny, dtype=float))
    d = ndimage.distance_transform_edt(~target) * h
    J = np.where(target, 0.0, d / (u + np.hypot(vx, vy).max()) + 1.0)
    if obstacle.any():
        inside = ndimage.distance_transform_edt(obstacle) - 0.5
        outside = ndimage.distance_transform_edt(~obstacle) - 0.5
        A = np.where(obstacle, inside, -outside) * h
    else:
        A = np.full(target.shape, -1e9)
    A = np.where(target, -1e9, A)
    tau = 0.0
    for _ in range(n):
        best_j = np.full(J.shape, np.inf)
        best_a = np.full(J.shape, np.inf)
        for th in heads:
            fx = X + (vx + u * np.cos(th)) * dt / h
            fy = Y + (vy + u * np.sin(th)) * dt / h
            out = (fx < 0) | (fx > nx - 1) | (fy < 0) | (fy > ny - 1)
            cj, w = _corners(J, fx, fy)
            if mode == "avoid":
                ca, _ = _corners(A, fx, fy)
                a_foot = sum(wi * ci for wi, ci in zip(w, ca, strict=True))
                bad = [ci > 0 for ci in ca]
                ok = [~b_ & np.isfinite(c) for b_, c in zip(bad, cj, strict=True)]
                n_ok = sum(o.astype(float) for o in ok)
                mean = sum(np.where(o, c, 0.0) for o, c in zip(ok, cj, strict=True))
                mean = np.where(n_ok > 0, mean / np.maximum(n_ok, 1), np.inf)
                if FILL == "max":
                    mean = np.max([np.where(o, c, -np.inf)
                                   for o, c in zip(ok, cj, strict=True)], axis=0)
                    mean = np.where(n_ok > 0, mean, np.inf)
                cj = [np.where(b_, mean, c) for b_, c in zip(bad, cj, strict=True)]
                jf = np.where(a_foot > 0, np.inf, _blend(cj, w))
                best_a = np.minimum(best_a, np.where(out, np.inf, a_foot))
            else:
                jf = _blend(cj, w)
            best_j = np.minimum(best_j, np.where(out, np.inf, jf))
        tau += dt
        J = np.where(target, -tau, best_j)
        if mode == "avoid":
            # (A foot outside the box says nothing of the obstacle: where every
            # heading leaves the box, A keeps its value.)
            A = np.where(target, -1e9, np.where(np.isfinite(best_a),
                                                 np.maximum(A, best_a), A))
            J = np.where(A > 0, np.inf, J)
        else:
            J = np.where(obstacle, np.inf, J)
    return J, tau


def _pad_slopes(F, h):
    P = np.pad(F, 1, mode="edge")
    return ((P[1:-1, 1:-1] - P[1:-1, :-2]) / h, (P[1:-1, 2:] - P[1:-1, 1:-1]) / h,
            (P[1:-1, 1:-1] - P[:-2, 1:-1]) / h, (P[2:, 1:-1] - P[1:-1, 1:-1]) / h)


def _lf_rate(xm, xp, ym, yp, vx, vy, u):
    p, q = 0.5 * (xm + xp), 0.5 * (ym + yp)
    return (p * vx + q * vy - u * np.hypot(p, q)
            + 0.5 * (np.abs(vx) + u) * (xp - xm) + 0.5 * (np.abs(vy) + u) * (yp - ym))


def solve_eulerian(vx, vy, u, h, target, obstacle, horizon_s, *, mode, ghost="zero",
                   cfl=0.5):
    """First-order Lax-Friedrichs J as the solver's scheme is, the obstacles either
    capped (``cap``) or doomed by an Eulerian avoid value (``avoid``: ``A_tau = max(0,
    H(grad A))``), J's slope toward a doomed or obstacle neighbour then 0 (``ghost``
    ``zero``) or the other side's (``linear``).
    """
    rate = (np.abs(vx).max() + u) / h + (np.abs(vy).max() + u) / h
    n = int(np.ceil(horizon_s * rate / cfl))
    dt = horizon_s / n
    d = ndimage.distance_transform_edt(~target) * h
    J = np.where(target, 0.0, d / (u + np.hypot(vx, vy).max()) + 1.0)
    cap = 2 * J.max() + horizon_s + 3600
    if obstacle.any():
        A = np.where(obstacle, ndimage.distance_transform_edt(obstacle) - 0.5,
                     -(ndimage.distance_transform_edt(~obstacle) - 0.5)) * h
    else:
        A = np.full(J.shape, -1e7)
    A = np.where(target, -1e7, A)
    tau = 0.0
    for _ in range(n):
        unsafe = obstacle
        if mode == "avoid":
            A = np.where(target, -1e7,
                         A + dt * np.maximum(0.0, _lf_rate(*_pad_slopes(A, h), vx, vy, u)))
            unsafe = obstacle | (A > 0)
        Jw = np.where(unsafe, cap, J)
        xm, xp, ym, yp = _pad_slopes(Jw, h)
        if mode == "avoid":
            U = np.pad(unsafe, 1, mode="constant")
            w, e, s_, n_ = U[1:-1, :-2], U[1:-1, 2:], U[:-2, 1:-1], U[2:, 1:-1]
            if ghost == "zero":
                xm, xp = np.where(w, 0.0, xm), np.where(e, 0.0, xp)
                ym, yp = np.where(s_, 0.0, ym), np.where(n_, 0.0, yp)
            else:
                xm, xp = (np.where(w, np.where(e, 0.0, xp), xm),
                          np.where(e, np.where(w, 0.0, xm), xp))
                ym, yp = (np.where(s_, np.where(n_, 0.0, yp), ym),
                          np.where(n_, np.where(s_, 0.0, ym), yp))
        J = np.minimum(Jw + dt * _lf_rate(xm, xp, ym, yp, vx, vy, u), cap)
        tau += dt
        J = np.where(unsafe, cap, np.where(target, -tau, J))
    return J, tau


def _row_delays():
    n, h, u = 33, 2780.0, 0.1
    Y, X = np.mgrid[0:n, 0:n]
    target = np.hypot(X - 28, Y - 16) <= 4 - 1e-6
    shoal = np.zeros((n, n), bool)
    shoal[16, 18] = True
    for speed in (0.27, 0.5):
        vx, vy = np.full((n, n), speed), np.zeros((n, n))
        free, tau = solve(vx, vy, u, h, target, np.zeros_like(shoal), 48 * 3600.0, mode="cap")
        print(f"uniform {speed} m/s, the shoal's row 5..17 cells, h later than without it:")
        for mode in ("cap", "avoid"):
            J, _ = solve(vx, vy, u, h, target, shoal, 48 * 3600.0, mode=mode)
            late = (np.where(J <= 0, J, np.nan) - np.where(free <= 0, free, np.nan)) / 3600
            print(f"  {mode:6s}", np.round(late[16, 5:18], 1))
        free, _ = solve_eulerian(vx, vy, u, h, target, np.zeros_like(shoal), 48 * 3600.0,
                                 mode="cap")
        for mode, ghost in (("cap", ""), ("avoid", "zero"), ("avoid", "linear")):
            J, _ = solve_eulerian(vx, vy, u, h, target, shoal, 48 * 3600.0, mode=mode,
                                  ghost=ghost)
            late = (np.where(J <= 0, J, np.nan) - np.where(free <= 0, free, np.nan)) / 3600
            print(f"  eulerian {mode} {ghost:6s}", np.round(late[16, 5:18], 1))


def _never_in_reach():
    import test_reach_invariants as T

    for c in T.NEVER_IN_REACH:
        ds = T.currents(c["speed"], c["heading"], c["wave"], c["k_deg"], c["phase"],
                        c["turn"])
        vx, vy = ds.u.values[0].astype(float), ds.v.values[0].astype(float)
        tgt = (float(T.LON[c["tx"]]), float(T.LAT[c["ty"]]), T.RADIUS)
        target = T.disc(tgt)
        free, _ = solve(vx, vy, 0.1, 2760.0, target, np.zeros_like(target), 48 * 3600.0,
                        mode="cap")
        mask = T.layout(c["kind"], np.random.default_rng(c["seed"]), tgt) & ~(free <= 0)
        gaps = {}
        for mode in ("cap", "avoid"):
            J, _ = solve(vx, vy, 0.1, 2760.0, target, mask, 48 * 3600.0, mode=mode)
            a = np.where(J <= 0, 1.0, np.nan)[None]
            b = np.where(free <= 0, 1.0, np.nan)[None]
            gaps[mode] = (float(T.front_gap_cells(a, b)), float(T.front_gap_cells(b, a)))
        print(f"never-in-reach phase {c['phase']}: (ahead, behind) cells", gaps)
        free, _ = solve_eulerian(vx, vy, 0.1, 2760.0, target, np.zeros_like(target),
                                 48 * 3600.0, mode="cap")
        mask = T.layout(c["kind"], np.random.default_rng(c["seed"]), tgt) & ~(free <= 0)
        gaps = {}
        for mode, ghost in (("cap", ""), ("avoid", "zero"), ("avoid", "linear")):
            J, _ = solve_eulerian(vx, vy, 0.1, 2760.0, target, mask, 48 * 3600.0,
                                  mode=mode, ghost=ghost)
            a = np.where(J <= 0, 1.0, np.nan)[None]
            b = np.where(free <= 0, 1.0, np.nan)[None]
            gaps[f"{mode} {ghost}"] = (float(T.front_gap_cells(a, b)),
                                      float(T.front_gap_cells(b, a)))
        print("  eulerian:", gaps)


if __name__ == "__main__":
    _row_delays()
    _never_in_reach()
