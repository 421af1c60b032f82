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
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from .benchmark import BenchmarkSettings
from .controllers import CONTROLLERS
from .grid import PAPER_REGION
from .missions import MissionSettings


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

    def source(self):
        """The current source: real archives when given, else the synthetic ocean."""
        if self.hindcast_paths:
            from .currents import FileCurrentSource

            return FileCurrentSource(self.hindcast_paths, forecast_dir=self.forecast_dir)
        from .ocean import SyntheticOcean

        return SyntheticOcean(seed=self.ocean_seed)

    def obstacles(self):
        """Obstacles and distance map over the paper's region (cached on disk)."""
        from .bathymetry import load_obstacles

        return load_obstacles(PAPER_REGION)

    def mission_settings(self) -> MissionSettings:
        """Mission generator settings of this scenario."""
        return MissionSettings(n_missions=self.n_missions, seed=self.mission_seed,
                               box_half_deg=self.box_half_deg, horizon_h=self.horizon_h,
                               ttr_min_h=self.ttr_min_h, ttr_max_h=self.ttr_max_h)

    def benchmark_settings(self, controllers=None) -> BenchmarkSettings:
        """Benchmark settings, optionally for a subset of controllers."""
        return BenchmarkSettings(controllers=tuple(controllers or self.controllers))

    def run_benchmark(self, results, *, controllers=None, scheduler: str | None = None,
                      workers: int | None = None):
        """Missions and closed-loop runs of this scenario into the store ``results``.

        ``strandrisk benchmark`` and notebooks 04-05 do the same. Resumable: missions are
        drawn once (``results/missions.nc``), finished runs are skipped. ``scheduler``:
        "serial", a scheduler address, or None for a LocalCluster of ``workers``.
        Returns `strandrisk.benchmark.load_results` of the store.
        """
        import os
        from pathlib import Path

        import xarray as xr

        from .benchmark import run_benchmark
        from .cluster import dask_client

        results = Path(results)
        source, obstacles = self.source(), self.obstacles()
        missions_path = results / "missions.nc"
        if missions_path.is_file():
            missions = xr.load_dataset(missions_path)
        else:
            from .missions import generate_missions

            missions = generate_missions(self.mission_settings(), source, obstacles)
        client = None if scheduler == "serial" else dask_client(
            scheduler, workers or os.cpu_count() or 1)
        try:
            return run_benchmark(missions, source, obstacles, results, preset=self.name,
                                 settings=self.benchmark_settings(controllers), client=client)
        finally:
            if client is not None:
                client.close()


def from_preset(preset: str) -> Scenario:
    """The `Scenario` of a preset (name or YAML path); keys it does not know are ignored
    here (they belong to other notebooks).
    """
    from pathlib import Path

    from .pipeline import load_preset

    values = load_preset(preset)
    known = {f for f in Scenario.__dataclass_fields__ if f != "name"}
    kwargs = {k: v for k, v in values.items() if k in known}
    for key in ("hindcast_paths", "forecast_dir"):  # "" in a preset means: not given
        if key in kwargs and not kwargs[key]:
            kwargs[key] = None
    if "controllers" in kwargs:
        kwargs["controllers"] = tuple(kwargs["controllers"])
    return replace(Scenario(name=Path(preset).stem), **kwargs)
