"""Every preset key: its type, unit and range, and the rules between keys.

One table for every notebook and command (issue 26): `strandrisk benchmark`,
`strandrisk reproduce` and the notebooks' `Scenario` check a preset here when it is
loaded, before a mission is drawn or a kernel started, and refuse it in one line that
names the file and the key (``<file>: key '<key>' <what is wrong>``). An unknown key
is refused with the nearest known one, so that a typo never falls back to a default
(``n_mission: 10`` used to start the paper's 1146 missions).

Imports nothing heavy (no JAX, no xarray): a refusal takes well under a second. The
controller names are checked by their grammar (`CONTROLLER_NAMES`, ``Hazard-MTR-w<w>``),
which `tests/test_preset_keys.py` holds equal to `strandrisk.study.controllers`.
"""

from __future__ import annotations

import difflib
import glob
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: The controllers of Table I (`strandrisk.study.controllers.CONTROLLERS`, in order).
CONTROLLER_NAMES = ("MTR", "Switch-MTR", "SmallDist-MTR", "Switch-MTR-no-Obs",
                    "MTR-no-Obs", "Floating")
HAZARD_MTR = "Hazard-MTR"


#: Parameters the pipeline injects itself; every notebook may declare them, no preset.
INJECTED = ("figures_dir", "results_dir", "preset")


class PresetError(ValueError):
    """A preset refused before any work: the message is one line naming file and key."""


@dataclass(frozen=True)
class Key:
    """One preset key.

    Attributes
    ----------
    kind : str
        ``int``, ``float``, ``bool``, ``str``, ``time`` (ISO 8601, "" = unset),
        ``box`` ([lon_min, lon_max, lat_min, lat_max] deg), ``target`` ([lon, lat,
        radius deg]), ``floats`` (a non-empty list of numbers), ``controllers`` (a
        non-empty list of controller names), ``controller`` (one name), ``file``,
        ``glob``, ``dir`` (paths relative to the repository root, "" = unset),
        ``prefixes`` (notebook name prefixes), ``subdir`` (a relative folder name),
        ``factors`` (a non-empty list of the sensitivity study's factors).
    lo, hi : float, optional
        The closed range of a number (of every element of a list).
    lo_open : bool
        ``lo`` itself is refused (a count of 0, a duration of 0 h).
    unit : str
        What the number is in, for the messages.
    """

    kind: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    unit: str = ""


def _count(lo=1):
    return Key("int", lo=lo)


def _pos(unit, hi=None):
    return Key("float", lo=0.0, hi=hi, lo_open=True, unit=unit)


def _nonneg(unit, hi=None):
    return Key("float", lo=0.0, hi=hi, unit=unit)


_SEED = Key("int", lo=0)

#: Every key a preset may hold: the notebooks' parameters and the pipeline's own.
KEYS: dict[str, Key] = {
    # the pipeline
    "figures_subdir": Key("subdir"),
    "notebooks": Key("prefixes"),
    # the case study: region, period, data (01, 02, 04-06)
    "region": Key("box"),
    "ssh_paths": Key("file"),
    "hindcast_paths": Key("glob"),
    "forecast_dir": Key("dir"),
    "elevation_path": Key("file"),
    "period_start": Key("time"),
    "period_end": Key("time"),
    "study_resolution_deg": _pos("deg", hi=5.0),
    # 02 obstacles
    "resolution_deg": _pos("deg", hi=5.0),
    "threshold_m": Key("float", lo=-11000.0, hi=0.0, unit="m"),
    "switch_distance_km": _nonneg("km", hi=1000.0),
    "dpi": Key("int", lo=20, hi=1200),
    # 04-06 missions, benchmark, statistics
    "ocean_seed": _SEED,
    "mission_seed": _SEED,
    "n_missions": _count(),
    "box_half_deg": _pos("deg", hi=30.0),
    "horizon_h": _pos("h"),
    "ttr_min_h": _nonneg("h"),
    "ttr_max_h": _pos("h"),
    "controllers": Key("controllers"),
    "baseline": Key("controller"),
    "n_workers": _count(lo=0),
    "scheduler": Key("str"),
    "skill_n_forecasts": _count(lo=0),
    # 03 the analytic jet
    "hj_resolution_deg": _pos("deg", hi=1.0),
    "hj_n_starts": _count(),
    "hj_jet_speed_mps": _nonneg("m/s", hi=10.0),
    "u_max_mps": _pos("m/s", hi=10.0),
    "hj_horizon_h": _pos("h"),
    "hj_seed": _SEED,
    # 00 the synthetic ocean
    "ocean_region": Key("box"),
    "ocean_map_issue": Key("time"),
    "ocean_map_lead_h": _nonneg("h"),
    "ocean_n_forecasts": _count(),
    "ocean_n_forecasts_71h": _count(),
    "ocean_n_shelf_forecasts": _count(),
    "ocean_max_speed_days": _pos("days"),
    "ocean_max_speed_step_h": _pos("h"),
    "ocean_spectrum_days": _pos("days"),
    "ocean_n_drifters": _count(),
    "ocean_n_boxes": _count(),
    # 01 the free floaters
    "floater_seed": _SEED,
    "n_floaters": _count(),
    "durations_days": Key("floats", lo=0.0, lo_open=True, unit="days"),
    "study_start": Key("time"),
    "study_end": Key("time"),
    "start_span_days": _pos("days"),
    "field_step_h": _pos("h"),
    "traj_step_h": _pos("h"),
    "rate_bin_deg": _pos("deg", hi=60.0),
    "n_examples": _count(lo=0),
    # 07 hazard zones
    "hz_map_resolution_deg": _pos("deg", hi=5.0),
    "hz_lane_half_width_km": _pos("km"),
    "hz_box": Key("box"),
    "hz_start": Key("time"),
    "hz_horizon_h": _pos("h"),
    "hz_target": Key("target"),
    "hz_weights": Key("floats", lo=0.0, unit=""),
    "hz_n_starts": _count(),
    "hz_ttr_min_h": _nonneg("h"),
    "hz_ttr_max_h": _pos("h"),
    "hz_seed": _SEED,
    "hz_starts_meet_hazard": Key("bool"),
    "hz_ship_radius_km": _nonneg("km"),
    "hz_bench_missions": _count(),
    "hz_bench_max_draws": _count(),
    "hz_bench_controllers": Key("controllers"),
    # 08 the sensitivity study
    "sens_n_missions": _count(),
    "sens_factors": Key("factors"),
    "sens_scales": Key("floats", lo=0.0, hi=100.0, unit=""),
    "sens_controllers": Key("controllers"),
    "sens_short_horizon_h": _pos("h"),
    "sens_short_ttr_h": Key("floats", lo=0.0, unit="h"),
    "sens_shore_min_deg": _pos("deg", hi=30.0),
    "sens_skill_n_forecasts": _count(),
    "sens_skill_n_forecasts_71h": _count(),
    "sens_refine": Key("int", lo=1, hi=8),
    "sens_n_explained": _count(lo=0),
}

#: The factors of the sensitivity study (`strandrisk.study.sensitivity.FACTORS`).
FACTOR_NAMES = ("forecast_error", "tides", "mission_length", "feasibility", "shore_distance")

#: Defaults of the keys the cross-key rules read (the paper's; notebooks 04-07).
_DEFAULTS = {"ttr_min_h": 120.0, "ttr_max_h": 216.0, "horizon_h": 240.0,
             "hz_ttr_min_h": 24.0, "hz_ttr_max_h": 72.0, "hz_horizon_h": 96.0}


def known_controller(name) -> bool:
    """Whether ``name`` is a controller `strandrisk.study.controllers` can fly."""
    if not isinstance(name, str):
        return False
    if name in CONTROLLER_NAMES or name == HAZARD_MTR:
        return True
    if name.startswith(HAZARD_MTR + "-w"):
        try:
            w = float(name[len(HAZARD_MTR) + 2:])
        except ValueError:
            return False
        return math.isfinite(w) and w >= 0
    return False


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _fmt(x) -> str:
    return repr(x) if isinstance(x, str) else str(x)


def _check_range(x, k: Key) -> str | None:
    unit = f" {k.unit}" if k.unit else ""
    if not math.isfinite(float(x)):
        return f"must be a finite number, got {x}"
    if k.lo is not None and (x <= k.lo if k.lo_open else x < k.lo):
        op = ">" if k.lo_open else ">="
        return f"must be {op} {k.lo:g}{unit}, got {x:g}"
    if k.hi is not None and x > k.hi:
        return f"must be <= {k.hi:g}{unit}, got {x:g}"
    return None


def _check_int(x, k):
    if not _is_number(x) or (isinstance(x, float) and not x.is_integer()):
        return f"must be a whole number, got {_fmt(x)}"
    return _check_range(int(x), k)


def _check_float(x, k):
    if not _is_number(x):
        return f"must be a number{f' ({k.unit})' if k.unit else ''}, got {_fmt(x)}"
    return _check_range(float(x), k)


def _check_time(x, k):
    if x is None or x == "":
        return None
    if not isinstance(x, str):
        return f"must be a date or time in quotes, e.g. \"2022-03-01T00\", got {_fmt(x)}"
    try:
        np.datetime64(x, "s")
    except ValueError:
        return f"must be an ISO 8601 date or time (e.g. \"2022-03-01T00\"), got {x!r}"
    return None


def _numbers(x, n=None):
    ok = isinstance(x, (list, tuple)) and all(_is_number(e) for e in x)
    return ok and (n is None or len(x) == n)


def _check_box(x, k):
    if not _numbers(x, 4):
        return f"must be [lon_min, lon_max, lat_min, lat_max] in degrees, got {_fmt(x)}"
    lo0, lo1, la0, la1 = (float(e) for e in x)
    if not (lo0 < lo1 and la0 < la1):
        return f"must have lon_min < lon_max and lat_min < lat_max, got {list(x)}"
    if not (-180.0 <= lo0 and lo1 <= 180.0 and -90.0 <= la0 and la1 <= 90.0):
        return f"must lie in lon [-180, 180], lat [-90, 90], got {list(x)}"
    return None


def _check_target(x, k):
    if not _numbers(x, 3):
        return f"must be [lon, lat, radius] in degrees, got {_fmt(x)}"
    lon, lat, r = (float(e) for e in x)
    if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
        return f"must have lon in [-180, 180] and lat in [-90, 90], got {list(x)}"
    if not 0.0 < r <= 10.0:
        return f"must have a radius in (0, 10] degrees, got {r:g}"
    return None


def _check_floats(x, k):
    if not _numbers(x) or len(x) == 0:
        return f"must be a non-empty list of numbers, got {_fmt(x)}"
    for e in x:
        why = _check_range(float(e), k)
        if why:
            return f"element {e:g}: {why}"
    return None


def _check_controller(x, k):
    if not known_controller(x):
        return (f"names no controller: {_fmt(x)}; valid: {', '.join(CONTROLLER_NAMES)}, "
                f"{HAZARD_MTR}, {HAZARD_MTR}-w<weight>")
    return None


def _check_controllers(x, k):
    if not isinstance(x, (list, tuple)) or len(x) == 0:
        return f"must be a non-empty list of controller names, got {_fmt(x)}"
    for name in x:
        why = _check_controller(name, k)
        if why:
            return why
    if len(set(x)) < len(x):
        return f"names a controller twice: {list(x)}"
    return None


def _check_factors(x, k):
    if not isinstance(x, (list, tuple)) or len(x) == 0:
        return f"must be a non-empty list of factors, got {_fmt(x)}"
    for name in x:
        if name not in FACTOR_NAMES:
            return f"names no factor: {_fmt(name)}; valid: {', '.join(FACTOR_NAMES)}"
    if len(set(x)) < len(x):
        return f"names a factor twice: {list(x)}"
    return None


def _check_str(x, k):
    return None if isinstance(x, str) else f"must be a string, got {_fmt(x)}"


def _check_bool(x, k):
    return None if isinstance(x, bool) else f"must be true or false, got {_fmt(x)}"


def _check_path(x, k, root):
    if x is None or x == "":
        return None
    if not isinstance(x, str):
        return f"must be a path in quotes, got {_fmt(x)}"
    p = Path(x) if Path(x).is_absolute() else Path(root) / x
    if k.kind == "file" and not p.is_file():
        return f"names no file: {p}"
    if k.kind == "dir" and not p.is_dir():
        return f"names no folder: {p}"
    if k.kind == "glob" and not glob.glob(str(p)):
        return f"matches no file: {p}"
    return None


def _check_prefixes(x, k):
    if not isinstance(x, (list, tuple)) or not x or not all(isinstance(e, str) for e in x):
        return ("must be a non-empty list of notebook prefixes in quotes, e.g. [\"01\"], "
                f"got {_fmt(x)}")
    return None


def _check_subdir(x, k):
    if not isinstance(x, str) or not x.strip("/") or Path(x).is_absolute() or ".." in Path(x).parts:
        return f"must be a folder name inside the figures folder, got {_fmt(x)}"
    return None


_CHECKS = {"int": _check_int, "float": _check_float, "bool": _check_bool, "str": _check_str,
           "time": _check_time, "box": _check_box, "target": _check_target,
           "floats": _check_floats, "controllers": _check_controllers,
           "controller": _check_controller, "prefixes": _check_prefixes,
           "subdir": _check_subdir, "factors": _check_factors}


def _cross_key(values: dict) -> tuple[str, str] | None:
    """The first broken rule between keys: ``(key, what is wrong)``, or None."""
    sens = _sensitivity_rules(values)
    if sens:
        return sens
    get = {k: values.get(k, d) for k, d in _DEFAULTS.items()}
    for p in ("", "hz_"):
        lo, hi, hor = get[f"{p}ttr_min_h"], get[f"{p}ttr_max_h"], get[f"{p}horizon_h"]
        given_lo = f"{p}ttr_min_h" in values
        if not lo < hi:
            key = f"{p}ttr_min_h" if given_lo else f"{p}ttr_max_h"
            return key, (f"must be below {p}ttr_max_h ({hi:g} h), got {lo:g} h" if given_lo
                         else f"must be above {p}ttr_min_h ({lo:g} h), got {hi:g} h")
        if not hi <= hor:
            key = f"{p}ttr_max_h" if f"{p}ttr_max_h" in values else f"{p}horizon_h"
            return key, (f"must be <= {p}horizon_h ({hor:g} h), got {hi:g} h"
                         if key.endswith("ttr_max_h")
                         else f"must be >= {p}ttr_max_h ({hi:g} h), got {hor:g} h")
    return None


def _sensitivity_rules(values: dict) -> tuple[str, str] | None:
    """Notebook 08's rules: a [min, max] window inside its horizon; tides only where
    the truth has them (the synthetic ocean).
    """
    window = values.get("sens_short_ttr_h")
    if window is not None:
        hor = values.get("sens_short_horizon_h", 150.0)
        if len(window) != 2 or not window[0] < window[1] <= hor:
            return "sens_short_ttr_h", (f"must be [min, max] with min < max <= "
                                        f"sens_short_horizon_h ({hor:g} h), got {list(window)}")
    real = next((k for k in ("ssh_paths", "hindcast_paths") if values.get(k)), None)
    if real and "tides" in (values.get("sens_factors") or ()):
        return "sens_factors", (f"names 'tides', but the truth is real currents ({real}: "
                                f"{values[real]}); only the synthetic ocean's tides switch off")
    return None


def check_order(values: dict, where: str) -> None:
    """Refuse a period that ends before it starts.

    Called after the data's extent is checked: a start outside the file is the first
    thing to say.
    """
    for a, b in (("period_start", "period_end"), ("study_start", "study_end")):
        if values.get(a) and values.get(b):
            if np.datetime64(values[a], "s") >= np.datetime64(values[b], "s"):
                raise PresetError(f"{where}: key '{b}' must be after {a} ({values[a]}), "
                                  f"got {values[b]}")


def nearest_key(key: str) -> str | None:
    """The known key nearest to ``key`` (a typo's fix), or None."""
    match = difflib.get_close_matches(key, [*KEYS, *INJECTED], n=1, cutoff=0.6)
    return match[0] if match else None


def check_keys(values: dict, where: str, root, unknown_ok: bool = False) -> None:
    """Refuse ``values`` at its first bad key: `PresetError` ``<where>: key '<k>' ...``.

    Parameters
    ----------
    values : dict
        A preset's mapping (or a `Scenario`'s fields).
    where : str
        The preset's file (or name), first in the message.
    root : path
        What relative data paths are relative to (the repository root).
    unknown_ok : bool
        Skip keys this table does not know (a `Scenario`'s own fields).
    """
    for key, x in values.items():
        k = KEYS.get(key)
        if k is None:
            if unknown_ok:
                continue
            near = nearest_key(str(key))
            hint = f"; did you mean '{near}'?" if near else "; see docs/presets.md"
            raise PresetError(f"{where}: unknown key '{key}'{hint}")
        if k.kind in ("file", "glob", "dir"):
            why = _check_path(x, k, root)
        else:
            why = _CHECKS[k.kind](x, k)
        if why:
            raise PresetError(f"{where}: key '{key}' {why}")
    broken = _cross_key(values)
    if broken:
        raise PresetError(f"{where}: key '{broken[0]}' {broken[1]}")
