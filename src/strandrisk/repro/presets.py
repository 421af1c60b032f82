"""Presets: the YAML files of ``notebooks/presets/`` read and checked before any work.

A preset is a mapping of notebook parameters (papermill) and scenario keys
(`strandrisk.repro.scenario`); the pipeline (`strandrisk.repro.pipeline`) and the
scenarios both read presets through here, so neither imports the other to do so.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from ..fields.grid import PAPER_REGION, as_region
from ..fields.paths import NOTEBOOKS_DIR
from .preset_keys import INJECTED, PresetError, check_keys, check_order

#: Preset keys that only the synthetic ocean (the paper's region) uses.
SYNTHETIC_ONLY_KEYS = ("ocean_seed", "ocean_region", "ocean_n_forecasts",
                       "ocean_n_shelf_forecasts", "ocean_max_speed_days",
                       "ocean_max_speed_step_h", "ocean_spectrum_days", "ocean_n_drifters",
                       "ocean_n_boxes")
#: Preset keys whose value must be empty with SSH-derived currents.
FILE_KEYS = ("hindcast_paths", "forecast_dir")


def resolve_data_path(path: str) -> Path:
    """A preset's data path: absolute, or relative to the repository root."""
    from ..fields import paths

    p = Path(path)
    return p if p.is_absolute() else Path(paths.ROOT) / p


def inside(inner, outer, eps: float = 1e-6) -> bool:
    """Whether region ``inner`` lies inside ``outer`` (degrees, to ``eps``)."""
    return as_region(outer).holds(inner, eps)


def _ssh_extent(path: Path, name: str):
    """(region of the cells, first time, last time) of an SSH file, read lazily."""
    from ..fields.file_lock import NETCDF_LOCK, open_netcdf
    from ..fields.geostrophy import SSH_NAMES

    if not path.is_file():
        raise PresetError(f"{name}: key 'ssh_paths' names no file: {path}")
    with NETCDF_LOCK, open_netcdf(path) as ds:
        lat = next((ds[n].values for n in ("lat", "latitude") if n in ds.coords), None)
        lon = next((ds[n].values for n in ("lon", "longitude") if n in ds.coords), None)
        if lat is None or lon is None or not any(n in ds for n in SSH_NAMES):
            raise PresetError(f"{name}: key 'ssh_paths' {path}: no sea-surface height on a "
                              "lat/lon grid")
        t = np.atleast_1d(ds["time"].values)
    from ..fields.grid import Region, wrap_lon

    lon = wrap_lon(lon)
    return (Region(float(lon.min()), float(lon.max()), float(lat.min()), float(lat.max())),
            np.datetime64(t.min(), "s"), np.datetime64(t.max(), "s"))


def _hindcast_extent(paths: str, name: str):
    """(region of the cells, first time, last time) of a hindcast archive, read lazily."""
    from ..fields.currents import FileCurrentSource
    from ..fields.grid import Region

    try:
        src = FileCurrentSource(str(resolve_data_path(paths)))
        box = Region(*src.region)
        return box, np.datetime64(src.start, "s"), np.datetime64(src.end, "s")
    except ValueError as err:
        raise PresetError(f"{name}: key 'hindcast_paths': {err}") from None


def _elevation_extent(path: str, name: str):
    """The region an elevation file covers (lon in [-180, 180])."""
    from ..fields.bathymetry import elevation_region, open_elevation

    try:
        return elevation_region(open_elevation(resolve_data_path(path)))
    except ValueError as err:
        raise PresetError(f"{name}: key 'elevation_path': {err}") from None


def _check_inside(values: dict, name: str, key: str, box, t0, t1) -> None:
    """``region`` (needed) and every period key inside the real data of ``key``."""
    src = values[key]
    if values.get("region") is None:
        raise PresetError(f"{name}: key 'region' is needed with {key}={src!r} (the data "
                          f"cover {tuple(round(x, 4) for x in box)})")
    r = as_region(values["region"])
    if not inside(r, box):
        raise PresetError(f"{name}: key 'region' {tuple(r)} is outside {src} "
                          f"(cells {tuple(round(x, 4) for x in box)})")
    _check_periods(values, name, src, t0, t1)


def _check_periods(values: dict, name: str, source: str, t0, t1) -> None:
    for key in ("period_start", "period_end", "study_start", "study_end"):
        if values.get(key):
            t = np.datetime64(values[key], "s")
            if t < t0 or t > t1:
                raise PresetError(f"{name}: key '{key}' {t} is outside {source} "
                                  f"({t0} .. {t1})")


def _refuse_synthetic_keys(values: dict, name: str, key: str) -> None:
    mixed = [k for k in SYNTHETIC_ONLY_KEYS if k in values]
    if mixed:
        raise PresetError(f"{name}: key '{mixed[0]}' belongs to the synthetic ocean of the "
                          f"paper's region, but {key}={values[key]!r} sets real currents; "
                          "remove it")


def check_preset(values: dict, name: str = "preset") -> None:
    """Refuse a preset with a bad key or one that leaves its data, in one line.

    Every key's type and range (`preset_keys.check_keys`; keys it does not know pass
    here, `load_preset` refuses them), then the data's extent (`check_data`).
    """
    from ..fields import paths

    check_keys(values, name, paths.ROOT, unknown_ok=True)
    check_data(values, name)


def check_data(values: dict, name: str = "preset") -> None:
    """Refuse a preset that mixes the regions or leaves its data, in one line.

    The keys themselves are checked already (`check_keys`). With ``ssh_paths`` or
    ``hindcast_paths`` (real currents) the synthetic ocean's keys
    (`SYNTHETIC_ONLY_KEYS`) are refused, and ``region`` and the periods must lie inside
    the files; without them, ``region`` must lie inside the synthetic ocean's (the
    paper's) region. The obstacles: ``region`` must lie inside ``elevation_path``'s
    file, or without it inside an embedded elevation extract (the paper's region, the
    Mediterranean).
    """
    region = values.get("region")
    ssh = values.get("ssh_paths") or ""
    hind = values.get("hindcast_paths") or ""
    if ssh:
        _refuse_synthetic_keys(values, name, "ssh_paths")
        other = [k for k in FILE_KEYS if values.get(k)]
        if other:
            raise PresetError(f"{name}: key '{other[0]}' sets another current source, but "
                              f"ssh_paths={ssh!r} sets real currents; give one of them")
        _check_inside(values, name, "ssh_paths", *_ssh_extent(resolve_data_path(ssh), name))
    elif hind:
        _refuse_synthetic_keys(values, name, "hindcast_paths")
        _check_inside(values, name, "hindcast_paths", *_hindcast_extent(hind, name))
    elif region is not None:
        r = as_region(region)
        if not inside(r, PAPER_REGION):
            raise PresetError(f"{name}: key 'region' {tuple(r)} is outside the synthetic "
                              f"ocean's region {tuple(PAPER_REGION)}; set hindcast_paths "
                              "(or ssh_paths) for real currents there")
    _check_elevation(values, name)
    check_order(values, name)


def _check_elevation(values: dict, name: str) -> None:
    """The region inside ``elevation_path``'s file, or inside an embedded extract."""
    from ..fields.embedded import MED_EXTRACT_REGION, PAPER_EXTRACT_REGION

    r = as_region(values.get("region"))  # none: the paper's
    elev = values.get("elevation_path") or ""
    if elev:
        box = _elevation_extent(elev, name)
        if not inside(r, box):
            raise PresetError(f"{name}: key 'region' {tuple(r)} is outside {elev} "
                              f"(cells {tuple(round(x, 4) for x in box)})")
    elif not any(inside(r, e) for e in (PAPER_EXTRACT_REGION, MED_EXTRACT_REGION)):
        raise PresetError(f"{name}: key 'region' {tuple(r)} is outside the embedded "
                          f"elevation extracts {tuple(PAPER_EXTRACT_REGION)} and "
                          f"{tuple(MED_EXTRACT_REGION)}; set elevation_path to a GEBCO or "
                          "ETOPO file for the obstacles there")


def presets_dir(notebooks_dir: Path = NOTEBOOKS_DIR) -> Path:
    """The folder that holds the preset YAML files."""
    return Path(notebooks_dir) / "presets"


def available_presets(notebooks_dir: Path = NOTEBOOKS_DIR) -> list[str]:
    """Names of the presets shipped beside the notebooks."""
    return sorted(p.stem for p in presets_dir(notebooks_dir).glob("*.yaml"))


def load_preset(name: str, notebooks_dir: Path = NOTEBOOKS_DIR) -> dict:
    """Read a preset by name (``smoke``, ``default``, ``paper``) or by path, and check it.

    Every key is checked here (`preset_keys`: type, unit, range, the rules between keys,
    paths that exist; unknown keys with the nearest known one), then the region and
    periods against the data (`check_data`), before any work.

    Raises
    ------
    PresetError
        (a `ValueError`) in one line ``<file>: key '<key>' <what is wrong>``: unknown
        preset name (the valid ones are listed), broken YAML (line and column), a file
        that is not a mapping, a bad key.
    """
    from ..fields import paths

    path = Path(name)
    if path.suffix not in (".yaml", ".yml"):
        path = presets_dir(notebooks_dir) / f"{name}.yaml"
    if not path.is_file():
        raise PresetError(
            f"unknown preset {name!r}; available: {', '.join(available_presets(notebooks_dir))}"
        )
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        what = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise PresetError(f"{path}: not valid YAML: {where}{what}") from None
    if not isinstance(data, dict):
        raise PresetError(f"{path}: a preset must be a mapping of parameter names to values")
    clash = sorted(set(data) & set(INJECTED))
    if clash:
        raise PresetError(f"{path}: key '{clash[0]}' is injected by the pipeline and cannot "
                          "be preset")
    # The schema is this project's notebooks'; another folder of notebooks (a user's,
    # the pipeline's tests) has its unknown keys refused by what they declare
    # (`pipeline.plan_runs`), its known ones checked here all the same.
    own = Path(notebooks_dir).resolve() == Path(NOTEBOOKS_DIR).resolve()
    check_keys(data, str(path), paths.ROOT, unknown_ok=not own)
    check_data(data, str(path))
    return data
