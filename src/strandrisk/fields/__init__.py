"""What comes in on a grid: the one xarray boundary of the package.

Currents (HYCOM, Copernicus, CF NetCDF; geostrophic currents from sea-surface height),
the sources that hand the simulator its truth and forecasts, obstacles and the distance
to them from GEBCO/ETOPO-style elevation (the paper's Sec. III-A: ``d(x) <= 0`` is
shallow water), hazard layers (shipping lanes, a garbage patch) and the embedded real
extracts. Imports no other wing.
"""

from .exports import lazy

#: Public name -> the module of this wing that defines it, imported on first use
#: (`exports`): importing the wing (as `strandrisk.fields.paths` does for the command
#: line) loads no xarray, so the command refuses a bad preset in well under a second.
_EXPORTS = {
    "distance_map_km": "bathymetry",
    "load_obstacles": "bathymetry",
    "sample_free_points": "bathymetry",
    "FileCurrentSource": "currents",
    "open_currents": "currents",
    "geostrophic_currents": "geostrophy",
    "PAPER_REGION": "grid",
    "PAPER_RESOLUTION_DEG": "grid",
    "Region": "grid",
    "as_region": "grid",
    "haversine_km": "grid",
    "garbage_patch": "hazards",
    "hazard_dataset": "hazards",
    "lane_hazard": "hazards",
    "load_lanes": "hazards",
    "check_currents": "schema",
    "currents_dataset": "schema",
    "obstacles_dataset": "schema",
    "DatasetSource": "sources",
    "PerfectForecast": "sources",
    "PersistenceSource": "sources",
}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy(__name__, _EXPORTS)
