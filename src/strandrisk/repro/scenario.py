"""A preset as an experiment: which currents, obstacles, missions and controllers.

The notebooks and the ``strandrisk benchmark`` command read the same preset keys, so
the CLI and ``make reproduce`` run the very same experiment:

``ocean_seed``      seed of the synthetic ocean (ignored with real archives)
``hindcast_paths``  optional glob of real hindcast files (truth), e.g. Copernicus
``forecast_dir``    optional folder of one-file-per-run forecasts, e.g. HYCOM
``mission_seed``    seed of the mission generator
``n_missions``      how many missions (paper: 1146)
``box_half_deg``    half side of each mission's solve/simulation box
``horizon_h``       mission horizon T_max (paper: 240 h)
``ttr_min_h``, ``ttr_max_h``  window of the true time-to-reach at the start (5-9 days)
``controllers``     which controllers fly (default: all six)
``region``          study region [lon_min, lon_max, lat_min, lat_max] (default the paper's)
``ssh_paths``       a real sea-surface height file (e.g. the embedded
                    ``data/cmems_med_adt_2005.nc``): the truth is its geostrophic
                    currents (`strandrisk.fields.currents.geostrophic_currents`), the forecasts
                    persistence (`strandrisk.fields.sources.PersistenceSource`)
``period_start``, ``period_end``  when missions end (default: 2022)
``study_resolution_deg``  obstacle grid of the study and missions (default 1/12 degree)

`check_preset` refuses, in one line naming the key, a preset that mixes the two
regions (the synthetic ocean's keys with real Mediterranean currents, or a region
the chosen currents do not cover) and a period outside the data.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..fields import paths
from ..fields.grid import PAPER_REGION, PAPER_RESOLUTION_DEG, as_region
from ..study.benchmark import BenchmarkSettings
from ..study.controllers import CONTROLLERS
from ..study.missions import MissionSettings
from .preset_keys import check_keys
from .presets import FILE_KEYS, check_data, inside, load_preset, resolve_data_path


@dataclass(frozen=True)
class Scenario:
    """The experiment a preset describes (defaults: the paper's)."""

    name: str = "paper"
    ocean_seed: int = 0
    hindcast_paths: str | None = None
    forecast_dir: str | None = None
    mission_seed: int = 0
    n_missions: int = 1146
    box_half_deg: float = 3.0
    horizon_h: float = 240.0
    ttr_min_h: float = 120.0
    ttr_max_h: float = 216.0
    controllers: tuple = field(default_factory=lambda: tuple(CONTROLLERS))
    region: tuple | None = None
    ssh_paths: str | None = None
    period_start: str | None = None  # None: the paper's 2022 (cut to a real source's)
    period_end: str | None = None
    study_resolution_deg: float = PAPER_RESOLUTION_DEG  # obstacles of the study and missions
    elevation_path: str | None = None  # GEBCO/ETOPO file; None: the embedded extracts

    def __post_init__(self):
        if self.region is not None:
            object.__setattr__(self, "region", tuple(float(x) for x in self.region))
        # Every field by the preset schema (`preset_keys`), so that a notebook's
        # Scenario refuses what `strandrisk benchmark` refuses; then the data's extent.
        where = f"scenario {self.name}"
        fields = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "name"}
        check_keys({k: v for k, v in fields.items() if v is not None}, where, paths.ROOT,
                   unknown_ok=True)
        values = {k: getattr(self, k) for k in ("region", "ssh_paths", "period_start",
                                                 "period_end", "elevation_path", *FILE_KEYS)}
        check_data({k: v for k, v in values.items() if v}, where)

    @property
    def study_region(self):
        """The region of the study (the preset's, or the paper's)."""
        return as_region(self.region) if self.region is not None else PAPER_REGION

    @property
    def truth_label(self) -> str:
        """What the true currents are (REAL or SYNTHETIC): the free floaters' caption.

        Floaters use no forecast, so their figures name none (`data_label` does).
        """
        if self.ssh_paths:
            from ..fields.sources import REAL_MED_LABEL

            return REAL_MED_LABEL
        if self.hindcast_paths:
            return f"REAL hindcast {self.hindcast_paths}"
        return "SYNTHETIC ocean"

    @property
    def data_label(self) -> str:
        """What the currents are, for every figure and table (REAL or SYNTHETIC).

        The truth (`truth_label`) and, for real currents, the forecasts planned on.
        """
        if not (self.ssh_paths or self.hindcast_paths):
            return self.truth_label  # the synthetic ocean's own forecasts
        fc = (f"REAL forecasts {self.forecast_dir}" if self.hindcast_paths and self.forecast_dir
              else "persistence forecasts")
        return f"{self.truth_label}, {fc}"

    def source(self):
        """The current source: real SSH or archives when given, else the synthetic ocean."""
        if self.ssh_paths:
            return _ssh_source(str(resolve_data_path(self.ssh_paths)))
        if self.hindcast_paths:
            # Without forecasts: persistence of the hindcast (the paper plans on forecasts,
            # never on the truth itself).
            return _file_source(str(resolve_data_path(self.hindcast_paths)),
                                None if self.forecast_dir is None
                                else str(resolve_data_path(self.forecast_dir)))
        from ..ocean.synthetic import SyntheticOcean

        return SyntheticOcean(seed=self.ocean_seed)

    def obstacles(self, region=None):
        """Obstacles and distance map over the study region (or ``region``; cached).

        With SSH-derived currents the waters without a velocity (beyond the altimetry's
        domain, e.g. the Black Sea and the Bay of Biscay in the Mediterranean file, and
        the coastal cells next to its land) are obstacles too: nothing may start or
        plan there, and a floater that reaches them counts as stranded.
        """
        from ..fields.bathymetry import add_obstacles, load_obstacles

        box = self.study_region if region is None else as_region(region)
        elevation = (None if not self.elevation_path
                     else str(resolve_data_path(self.elevation_path)))
        if self.hindcast_paths:  # the archive's cells without a velocity are obstacles too
            ob = load_obstacles(box, resolution_deg=self.study_resolution_deg,
                                elevation=elevation)
            src, pad = self.source(), box.pad(0.5)  # the land just beyond, as it reaches
            a = src.region
            cut = (max(pad.lon_min, a[0]), min(pad.lon_max, a[1]), max(pad.lat_min, a[2]),
                   min(pad.lat_max, a[3]))
            return add_obstacles(ob, src.land_mask(cut),
                                 f"no velocity in the hindcast {self.hindcast_paths}")
        if not self.ssh_paths:
            return load_obstacles(box, resolution_deg=self.study_resolution_deg,
                                  elevation=elevation)
        land = self.source().truth["land"]
        # On the data's own cells when the grids match (the solver then regrids nothing).
        step = float(land["lon"].values[1] - land["lon"].values[0])
        align = float(land["lon"].values[0]) % step if np.isclose(
            step, self.study_resolution_deg) else 0.0
        ob = load_obstacles(box, resolution_deg=self.study_resolution_deg, align_deg=align,
                            elevation=elevation)
        return add_obstacles(ob, land, "no geostrophic velocity in the SSH data")

    def mission_settings(self) -> MissionSettings:
        """Mission generator settings of this scenario."""
        period = {k: getattr(self, k) for k in ("period_start", "period_end")
                  if getattr(self, k)}
        return MissionSettings(n_missions=self.n_missions, seed=self.mission_seed,
                               region=tuple(self.study_region), **period,
                               box_half_deg=self.box_half_deg, horizon_h=self.horizon_h,
                               ttr_min_h=self.ttr_min_h, ttr_max_h=self.ttr_max_h)

    def benchmark_settings(self, controllers=None) -> BenchmarkSettings:
        """Benchmark settings, optionally for a subset of controllers."""
        return BenchmarkSettings(controllers=tuple(controllers or self.controllers))

    def hazard_layers(self, half_width_km: float = 10.0, resolution_deg: float = 1 / 12):
        """Shipping lanes (REAL SeaRoute) and the garbage patch (APPROXIMATE) over the
        study region, half a degree beyond it (the mission boxes' grids reach past it).

        Raises
        ------
        ValueError
            Outside the paper's region: the embedded lane extract covers only that.
        """
        from ..study.hazard_study import region_layers

        r = self.study_region
        if not inside(r, PAPER_REGION):
            raise ValueError(f"{self.name}: hazard layers exist for the paper's region only "
                             f"(data/searoute_lanes_region.geojson); region is {tuple(r)}")
        return region_layers(r.pad(0.5), resolution_deg, half_width_km=half_width_km)

    def run_benchmark(self, results, *, controllers=None, scheduler: str | None = None,
                      workers: int | None = None, hazard_half_width_km: float | None = None,
                      perfect_forecast: bool = False):
        """Missions and closed-loop runs of this scenario into the store ``results``.

        ``strandrisk benchmark`` and notebooks 04-05 do the same. Resumable: missions are
        drawn once (``results/missions.nc``), finished runs are skipped. ``scheduler``:
        "serial", a scheduler address, or None for a LocalCluster of ``workers``.
        ``hazard_half_width_km``: with a lane half width, the hazard layers of the paper's
        region (`hazard_layers`) ride along: every record gets its hours and km inside
        each layer, and ``Hazard-MTR-w<w>`` controllers can fly. ``perfect_forecast``:
        the controllers plan on the truth (`strandrisk.fields.sources.PerfectForecast`), the
        paper's known-currents case; the store is the preset's name + "+perfect".
        Returns `strandrisk.study.benchmark.load_results` of the store.
        """
        import os
        from pathlib import Path

        from ..study.benchmark import run_benchmark
        from ..study.cluster import dask_client

        results = Path(results)
        source, obstacles = self.source(), self.obstacles()
        hazard = (None if hazard_half_width_km is None
                  else self.hazard_layers(hazard_half_width_km))
        missions_path = results / "missions.nc"
        if missions_path.is_file():
            from ..study.missions import load_missions

            missions = load_missions(missions_path)
        else:
            from ..study.missions import generate_missions

            missions = generate_missions(self.mission_settings(), source, obstacles)
        if perfect_forecast:  # after the missions: they are drawn on the truth anyway
            from ..fields.sources import PerfectForecast

            source = PerfectForecast(source)
        name = f"{self.name}+perfect" if perfect_forecast else self.name
        client = None if scheduler == "serial" else dask_client(
            scheduler, workers or os.cpu_count() or 1)
        try:
            return run_benchmark(missions, source, obstacles, results, preset=name,
                                 settings=self.benchmark_settings(controllers), client=client,
                                 hazard=hazard)
        finally:
            if client is not None:
                client.close()


def from_preset(preset: str, values: dict | None = None) -> Scenario:
    """The `Scenario` of a preset (name or YAML path); keys it does not know are ignored
    here (they belong to other notebooks).

    ``values``: the preset as `load_preset` returned it, if the caller has it already
    (it is read and checked only once).
    """
    if values is None:
        values = load_preset(preset)  # every key checked (preset_keys), the data's extent
    known = {f for f in Scenario.__dataclass_fields__ if f != "name"}
    kwargs = {k: v for k, v in values.items() if k in known}
    for key in ("hindcast_paths", "forecast_dir", "ssh_paths", "elevation_path"):  # "": none
        if key in kwargs and not kwargs[key]:
            kwargs[key] = None
    if "controllers" in kwargs:
        kwargs["controllers"] = tuple(kwargs["controllers"])
    return replace(Scenario(name=Path(preset).stem), **kwargs)


_SSH_SOURCES: dict = {}
_FILE_SOURCES: dict = {}


def _file_source(hindcast: str, forecast_dir: str | None):
    """The source over a user's archive (cached: its files are opened once)."""
    key = (hindcast, forecast_dir)
    if key not in _FILE_SOURCES:
        from ..fields.currents import FileCurrentSource

        _FILE_SOURCES[key] = FileCurrentSource(hindcast, forecast_dir=forecast_dir,
                                               persistence=forecast_dir is None)
    return _FILE_SOURCES[key]


def _ssh_source(path: str):
    """The persistence source over the geostrophic currents of an SSH file (cached)."""
    if path not in _SSH_SOURCES:
        from ..fields.currents import geostrophic_currents
        from ..fields.sources import REAL_MED_LABEL, PersistenceSource

        truth = geostrophic_currents(path)
        _SSH_SOURCES[path] = PersistenceSource(truth, label=REAL_MED_LABEL)
    return _SSH_SOURCES[path]
