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

#: Parameters the pipeline injects itself; every notebook may declare them.
INJECTED = ("figures_dir", "results_dir", "preset")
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
    return (inner.lon_min >= outer.lon_min - eps and inner.lon_max <= outer.lon_max + eps
            and inner.lat_min >= outer.lat_min - eps and inner.lat_max <= outer.lat_max + eps)


def _ssh_extent(path: Path):
    """(region of the cells, first time, last time) of an SSH file, read lazily."""
    import xarray as xr

    from ..fields.geostrophy import SSH_NAMES

    if not path.is_file():
        raise ValueError(f"ssh_paths: {path}: no such file")
    with xr.open_dataset(path) as ds:
        lat = next((ds[n].values for n in ("lat", "latitude") if n in ds.coords), None)
        lon = next((ds[n].values for n in ("lon", "longitude") if n in ds.coords), None)
        if lat is None or lon is None or not any(n in ds for n in SSH_NAMES):
            raise ValueError(f"ssh_paths: {path}: no sea-surface height on a lat/lon grid")
        t = np.atleast_1d(ds["time"].values)
    from ..fields.grid import Region, wrap_lon

    lon = wrap_lon(lon)
    return (Region(float(lon.min()), float(lon.max()), float(lat.min()), float(lat.max())),
            np.datetime64(t.min(), "s"), np.datetime64(t.max(), "s"))


def check_preset(values: dict, name: str = "preset") -> None:
    """Refuse a preset that mixes the regions or leaves its data, in one line.

    With ``ssh_paths`` (real currents) the synthetic ocean's keys
    (`SYNTHETIC_ONLY_KEYS`) and real velocity archives are refused, and ``region`` and
    the periods must lie inside the file; without it, ``region`` must lie inside the
    synthetic ocean's (the paper's) region.
    """
    region = values.get("region")
    ssh = values.get("ssh_paths") or ""
    if ssh:
        mixed = [k for k in SYNTHETIC_ONLY_KEYS if k in values]
        if mixed:
            raise ValueError(f"{name}: key '{mixed[0]}' belongs to the synthetic ocean of the "
                             f"paper's region, but ssh_paths={ssh!r} sets real currents; "
                             "remove it")
        other = [k for k in FILE_KEYS if values.get(k)]
        if other:
            raise ValueError(f"{name}: key '{other[0]}' sets another current source, but "
                             f"ssh_paths={ssh!r} sets real currents; give one of them")
        box, t0, t1 = _ssh_extent(resolve_data_path(ssh))
        if region is None:
            raise ValueError(f"{name}: key 'region' is needed with ssh_paths={ssh!r} (the "
                             f"file covers {tuple(round(x, 4) for x in box)})")
        r = as_region(region)
        if not inside(r, box):
            raise ValueError(f"{name}: key 'region' {tuple(r)} is outside {ssh} "
                             f"(cells {tuple(round(x, 4) for x in box)})")
        for key in ("period_start", "period_end", "study_start", "study_end"):
            if values.get(key):
                t = np.datetime64(values[key], "s")
                if t < t0 or t > t1:
                    raise ValueError(f"{name}: key '{key}' {t} is outside {ssh} "
                                     f"({t0} .. {t1})")
    elif region is not None:
        r = as_region(region)
        if not inside(r, PAPER_REGION):
            raise ValueError(f"{name}: key 'region' {tuple(r)} is outside the synthetic "
                             f"ocean's region {tuple(PAPER_REGION)}; set ssh_paths for "
                             "real currents there")



def presets_dir(notebooks_dir: Path = NOTEBOOKS_DIR) -> Path:
    """The folder that holds the preset YAML files."""
    return Path(notebooks_dir) / "presets"


def available_presets(notebooks_dir: Path = NOTEBOOKS_DIR) -> list[str]:
    """Names of the presets shipped beside the notebooks."""
    return sorted(p.stem for p in presets_dir(notebooks_dir).glob("*.yaml"))


def load_preset(name: str, notebooks_dir: Path = NOTEBOOKS_DIR) -> dict:
    """Read a preset by name (``smoke``, ``default``, ``paper``) or by path to a YAML file.

    Raises
    ------
    ValueError
        Unknown preset name (the valid ones are listed), or a file that is not a mapping.
    """
    path = Path(name)
    if path.suffix not in (".yaml", ".yml"):
        path = presets_dir(notebooks_dir) / f"{name}.yaml"
    if not path.is_file():
        raise ValueError(
            f"unknown preset {name!r}; available: {', '.join(available_presets(notebooks_dir))}"
        )
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a preset must be a mapping of parameter names to values")
    clash = sorted(set(data) & set(INJECTED))
    if clash:
        raise ValueError(f"{path}: {clash} are injected by the pipeline and cannot be preset")
    return data
