"""What comes in on a grid: the one xarray boundary of the package.

Currents (HYCOM, Copernicus, CF NetCDF; geostrophic currents from sea-surface height),
the sources that hand the simulator its truth and forecasts, obstacles and the distance
to them from GEBCO/ETOPO-style elevation (the paper's Sec. III-A: ``d(x) <= 0`` is
shallow water), hazard layers (shipping lanes, a garbage patch) and the embedded real
extracts. Imports no other wing.
"""

from .bathymetry import distance_map_km, load_obstacles, sample_free_points
from .currents import FileCurrentSource, open_currents
from .geostrophy import geostrophic_currents
from .grid import PAPER_REGION, PAPER_RESOLUTION_DEG, Region, as_region, haversine_km
from .hazards import garbage_patch, hazard_dataset, lane_hazard, load_lanes
from .schema import check_currents, currents_dataset, obstacles_dataset
from .sources import DatasetSource, PerfectForecast, PersistenceSource

__all__ = [
    "PAPER_REGION", "PAPER_RESOLUTION_DEG", "DatasetSource", "FileCurrentSource",
    "PerfectForecast", "PersistenceSource", "Region", "as_region", "check_currents",
    "currents_dataset", "distance_map_km", "garbage_patch", "geostrophic_currents",
    "haversine_km", "hazard_dataset", "lane_hazard", "load_lanes", "load_obstacles",
    "obstacles_dataset", "open_currents", "sample_free_points",
]
