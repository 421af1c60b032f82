"""Figures. One module per topic (``maps``, ...); import them explicitly.

`strandrisk.plotting.maps` sets cartopy up for offline use with the embedded Natural
Earth data at import; every map in the package goes through its `map_axes`.
"""
