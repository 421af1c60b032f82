"""Offline region maps: embedded Natural Earth 10m, obstacles, the -150 m contour, distance.

At import, cartopy is pointed at the embedded Natural Earth extract
(``cartopy.config["pre_existing_data_dir"]``, `strandrisk.fields.embedded.natural_earth_dir`)
and every registered cartopy downloader is replaced by one that raises instead of
going to the network, so a map either draws from ``data/`` or fails fast and says why.
Only the 10m ``physical`` coastline and land are embedded: draw with `map_axes`
(not ``ax.coastlines()``, whose default 110m layer is not here).
"""

from __future__ import annotations

import cartopy
import cartopy.crs as ccrs
import cartopy.feature as cfeature
import cartopy.io.shapereader  # noqa: F401  (registers the Natural Earth downloader)
import cmocean
import matplotlib.pyplot as plt
import numpy as np
from cartopy.io import Downloader
from matplotlib.colors import ListedColormap, TwoSlopeNorm

from ..fields import embedded
from ..fields.bathymetry import DEFAULT_THRESHOLD_M
from ..fields.grid import as_region

PLATE = ccrs.PlateCarree()
#: Zoom boxes (lon_min, lon_max, lat_min, lat_max) of notebook 02.
ZOOMS = {
    "Hawaii": (-160.0, -154.5, 18.5, 22.5),  # Niihau (160.1 W) is outside the region
    "California shelf": (-124.5, -117.0, 32.0, 38.5),
    "Baja California": (-117.5, -108.5, 22.5, 31.0),
}
#: Zooms of the Mediterranean (real-currents case study): islands and narrow seas.
MED_ZOOMS = {
    "Aegean": (22.5, 28.5, 35.0, 41.0),
    "Sicily channel": (10.0, 16.0, 35.0, 39.0),
    "Adriatic": (12.0, 20.0, 40.0, 45.75),
}


def zooms_for(region) -> dict:
    """The zoom boxes that lie inside ``region`` (the paper's or the Mediterranean's).

    A region of a user's own (none of the named boxes inside it): its three thirds
    along the longer side, named by where they lie.
    """
    r = tuple(region)
    inside = {name: box for name, box in {**ZOOMS, **MED_ZOOMS}.items()
              if as_region(r).holds(box, 1e-9)}
    if inside:
        return inside
    lon0, lon1, lat0, lat1 = r
    if lon1 - lon0 >= lat1 - lat0:
        e = np.linspace(lon0, lon1, 4)
        return {name: (float(e[k]), float(e[k + 1]), lat0, lat1)
                for k, name in enumerate(("west", "centre", "east"))}
    e = np.linspace(lat0, lat1, 4)
    return {name: (lon0, lon1, float(e[k]), float(e[k + 1]))
            for k, name in enumerate(("south", "centre", "north"))}


LAND_COLOUR = "0.82"
OBSTACLE_COLOUR = "#c9a227"


class OfflineDownloader(Downloader):
    """A cartopy downloader that never downloads: it raises naming the missing file."""

    def __init__(self, inner: Downloader):
        super().__init__(inner.url_template, inner.target_path_template,
                         inner.pre_downloaded_path_template)

    def acquire_resource(self, target_path, format_dict):  # noqa: D102
        raise OSError(
            f"strandrisk maps are offline: {target_path} is not embedded (only Natural "
            "Earth 10m physical coastline/land are, under data/natural_earth)"
        )


def configure_offline() -> None:
    """Point cartopy at the embedded Natural Earth data and disable all downloads."""
    try:
        cartopy.config["pre_existing_data_dir"] = embedded.natural_earth_dir()
    except FileNotFoundError:
        pass  # maps then fail at draw time with the offline error, not at import
    downloaders = cartopy.config["downloaders"]
    for key, dl in list(downloaders.items()):
        if not isinstance(dl, OfflineDownloader):
            downloaders[key] = OfflineDownloader(dl)


configure_offline()


def land_feature(**kwargs):
    """Embedded Natural Earth 10m land polygons as a cartopy feature."""
    kw = {"facecolor": LAND_COLOUR, "edgecolor": "none", "zorder": 1} | kwargs
    return cfeature.NaturalEarthFeature("physical", "land", "10m", **kw)


def coastline_feature(**kwargs):
    """Embedded Natural Earth 10m coastline as a cartopy feature."""
    kw = {"facecolor": "none", "edgecolor": "k", "linewidth": 0.4, "zorder": 3} | kwargs
    return cfeature.NaturalEarthFeature("physical", "coastline", "10m", **kw)


def map_axes(region, ax=None, *, figsize=(10.0, 5.0), land=True, coastline=True,
             gridlines=True, title=None):
    """A PlateCarree map of ``region`` with the embedded coastline and land drawn.

    Parameters
    ----------
    region : (lon_min, lon_max, lat_min, lat_max)
        What to show. No default: a map shows the waters of its data (`data_region`),
        never one case study's by default (issue 24: the Mediterranean missions lay
        off a map of the North-East Pacific).
    ax : cartopy GeoAxes, optional
        Draw into it (must have a projection); default a new figure.
    figsize : (float, float)
        Inches, for a new figure.
    land, coastline, gridlines : bool
        What to draw.
    title : str, optional
        Wrapped to the map's width (`set_wrapped_title`).

    Returns
    -------
    cartopy.mpl.geoaxes.GeoAxes
    """
    if region is None:
        raise ValueError("map_axes: give the region to draw (a map shows the waters of its "
                         "data: see data_region); there is no default region")
    r = as_region(region)
    if ax is None:
        _, ax = plt.subplots(figsize=figsize, subplot_kw={"projection": PLATE})
    elif not hasattr(ax, "projection"):
        raise ValueError("map_axes: ax is not a cartopy GeoAxes (create it with "
                         "projection=ccrs.PlateCarree())")
    ax.set_extent([r.lon_min, r.lon_max, r.lat_min, r.lat_max], crs=PLATE)
    if land:
        ax.add_feature(land_feature())
    if coastline:
        ax.add_feature(coastline_feature())
    if gridlines:
        gl = ax.gridlines(crs=PLATE, draw_labels=True, linewidth=0.3, color="0.5",
                          alpha=0.5, linestyle=":")
        gl.top_labels = gl.right_labels = False
        gl.xlabel_style = gl.ylabel_style = {"size": 8}
    if title:
        set_wrapped_title(ax, title)
    return ax


def _wrapped(text: str, width_in: float, fontsize: float) -> str:
    """``text`` broken into lines no wider than ``width_in`` inches at ``fontsize``."""
    import textwrap

    chars = max(int(width_in * 72.0 / (0.55 * fontsize)), 20)  # ~0.55 em per character
    return "\n".join(textwrap.fill(part, chars) for part in str(text).split("\n"))


def set_wrapped_title(ax, title: str, fontsize: float = 10.0):
    """``ax.set_title`` with the text broken into lines no wider than the axes.

    A long caption (the data label names the currents and forecasts) ran past the map
    under the colour bar beside it, and out of the saved figure.
    """
    width_in = ax.get_position().width * ax.figure.get_figwidth()
    return ax.set_title(_wrapped(title, width_in, fontsize), fontsize=fontsize)


def set_wrapped_suptitle(fig, title: str, fontsize: float = 10.0):
    """``fig.suptitle`` broken into lines no wider than the figure (a user's own file
    names in the data label ran out of the saved figure).
    """
    return fig.suptitle(_wrapped(title, 0.95 * fig.get_figwidth(), fontsize),
                        fontsize=fontsize)


def data_region(lon, lat, *, pad_deg: float = 0.5, within=None):
    """The lon/lat box of the points ``lon``, ``lat`` padded by ``pad_deg`` (degrees).

    ``within``: a region to clip the box to (the study's). The box of a map's own data,
    where a caller names no region.
    """
    lon = np.asarray(lon, dtype=float).ravel()
    lat = np.asarray(lat, dtype=float).ravel()
    ok = np.isfinite(lon) & np.isfinite(lat)
    if not ok.any():
        raise ValueError("data_region: no finite point to draw")
    box = [lon[ok].min() - pad_deg, lon[ok].max() + pad_deg,
           lat[ok].min() - pad_deg, lat[ok].max() + pad_deg]
    box = [max(box[0], -180.0), min(box[1], 180.0), max(box[2], -90.0), min(box[3], 90.0)]
    if within is not None:
        w = as_region(within)
        box = [max(box[0], w.lon_min), min(box[1], w.lon_max), max(box[2], w.lat_min),
               min(box[3], w.lat_max)]
    return as_region(box)


def _lonlat(da):
    return da["lon"].values, da["lat"].values


def plot_obstacles(ax, obstacles, *, colour=OBSTACLE_COLOUR, alpha=0.85, zorder=2):
    """Shade obstacle cells (``obstacles`` a Dataset with ``obstacle`` or the DataArray)."""
    ob = obstacles["obstacle"] if hasattr(obstacles, "data_vars") else obstacles
    lon, lat = _lonlat(ob)
    field = np.where(np.asarray(ob.values, dtype=bool), 1.0, np.nan)
    return ax.pcolormesh(lon, lat, field, transform=PLATE, shading="nearest",
                         cmap=ListedColormap([colour]), vmin=0, vmax=1, alpha=alpha,
                         zorder=zorder, rasterized=True)


def plot_distance(ax, obstacles, *, vmax_km=None, colorbar=True, cmap=None, zorder=1.5):
    """Colour map of ``distance_km`` (cmocean ``deep``), obstacles left blank."""
    d = obstacles["distance_km"]
    lon, lat = _lonlat(d)
    values = np.asarray(d.values, dtype=np.float64)
    field = np.where(values > 0, values, np.nan)
    vmax = float(np.nanpercentile(field, 99)) if vmax_km is None else float(vmax_km)
    m = ax.pcolormesh(lon, lat, field, transform=PLATE, shading="nearest",
                      cmap=cmap or cmocean.cm.deep, vmin=0.0, vmax=vmax, zorder=zorder,
                      rasterized=True)
    if colorbar:
        plt.colorbar(m, ax=ax, shrink=0.8, pad=0.02, label="distance to obstacle (km)",
                     extend="max")
    return m


def plot_elevation(ax, elevation, *, vmin_m=-6000.0, vmax_m=3000.0, colorbar=True,
                   zorder=0.5):
    """Elevation (m) with cmocean ``topo`` split at sea level."""
    lon, lat = _lonlat(elevation)
    m = ax.pcolormesh(lon, lat, np.asarray(elevation.values), transform=PLATE,
                      shading="nearest", cmap=cmocean.cm.topo,
                      norm=TwoSlopeNorm(vcenter=0.0, vmin=vmin_m, vmax=vmax_m),
                      zorder=zorder, rasterized=True)
    if colorbar:
        plt.colorbar(m, ax=ax, shrink=0.8, pad=0.02, label="elevation (m)", extend="both")
    return m


def contour_depth(ax, elevation, level_m=DEFAULT_THRESHOLD_M, *, colour="crimson",
                  linewidth=0.7, zorder=4):
    """Draw the ``level_m`` elevation contour (the paper's -150 m obstacle edge)."""
    lon, lat = _lonlat(elevation)
    return ax.contour(lon, lat, np.asarray(elevation.values, dtype=np.float64),
                      levels=[level_m], colors=[colour], linewidths=linewidth,
                      linestyles="solid",
                      transform=PLATE, zorder=zorder)
