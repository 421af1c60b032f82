"""Closed-form minimum time to reach a disc in a uniform current (Zermelo's problem).

A vessel with holonomic thrust of speed ``u`` in a uniform current ``c`` starting at
offset ``p`` from the centre of a disc of radius ``r`` can be anywhere in the disc of
radius ``u T`` around ``p + c T`` at time ``T``. It reaches the target first at the
smallest ``T >= 0`` with ``|p + c T| = r + u T``; with ``|c| < u`` that root always
exists, with ``|c| >= u`` it may not (unreachable). Squaring gives the quadratic

    (|c|^2 - u^2) T^2 + 2 (p.c - r u) T + (|p|^2 - r^2) = 0.
"""

from __future__ import annotations

import numpy as np


def zermelo_time_s(px_m, py_m, cx_mps, cy_mps, u_mps, r_m):
    """Minimum time (s) to reach the disc; ``inf`` where it cannot be reached (broadcasts).

    Parameters
    ----------
    px_m, py_m : array_like
        Start position relative to the disc centre (east, north), metres.
    cx_mps, cy_mps : float or array_like
        Uniform current (east, north), m/s.
    u_mps : float
        Thrust speed, m/s (> 0).
    r_m : float
        Disc radius, metres.
    """
    px, py = np.asarray(px_m, float), np.asarray(py_m, float)
    a = cx_mps**2 + cy_mps**2 - u_mps**2
    b = 2.0 * (px * cx_mps + py * cy_mps - r_m * u_mps)
    c0 = px**2 + py**2 - r_m**2
    disc = b * b - 4.0 * a * c0
    sq = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        if abs(a) > 1e-15:
            roots = np.stack([(-b - sq) / (2 * a), (-b + sq) / (2 * a)])
        else:
            lin = np.where(b < 0, -c0 / b, np.inf)
            roots = np.stack([lin, lin])
    # A root is the first arrival only where r + u T >= 0 (true for T >= 0) and the
    # squared equation did not introduce it: check |p + cT| - r - uT = 0 with T >= 0.
    ok = (disc >= 0) & (roots >= 0) & np.isfinite(roots)
    t = np.where(ok, roots, np.inf).min(axis=0)
    return np.where(c0 <= 0, 0.0, t)
