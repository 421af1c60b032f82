"""Saving a figure with a record of what it shows, for the render tests.

Every notebook saves through `save_figure`. Beside the pixels the PNG carries a text
chunk ``strandrisk`` (JSON): for each map its extent and the bounding box of the points
and lines drawn on it (missions, floaters, trajectories), every title and label, and
`legends.text_overlaps` / `legends.overlaps` of the figure as saved. So a test can read
a preset's products -- the figures `make test`'s smoke runs made, no second run -- and
assert that a map shows its own waters with every mission on it and that no text hides
another (issue 24: the Mediterranean missions lay off a map of the North-East Pacific).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .legends import overlaps, text_artists, text_overlaps

#: The PNG text chunk that holds the record.
RECORD_KEY = "strandrisk"


def _points_bbox(ax):
    """(lon_min, lon_max, lat_min, lat_max, n) of the scatter points and lines of ``ax``."""
    xy = []
    for c in ax.collections:
        if type(c).__name__ == "PathCollection":  # scatter
            off = np.asarray(c.get_offsets(), dtype=float)
            if off.size:
                xy.append(off.reshape(-1, 2))
    for line in ax.lines:
        d = np.asarray(line.get_xydata(), dtype=float)
        if d.size:
            xy.append(d.reshape(-1, 2))
    if not xy:
        return None
    pts = np.concatenate(xy)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if not len(pts):
        return None
    return [float(pts[:, 0].min()), float(pts[:, 0].max()), float(pts[:, 1].min()),
            float(pts[:, 1].max()), int(len(pts))]


def figure_record(fig, *, tight: bool) -> dict:
    """What `save_figure` writes: the maps, the texts and the overlaps of ``fig``."""
    maps = []
    for ax in fig.axes:
        if hasattr(ax, "projection") and hasattr(ax, "get_extent"):
            maps.append({"title": ax.get_title(),
                         "extent": [float(x) for x in ax.get_extent()],
                         "points": _points_bbox(ax)})
    texts = [t.get_text() for _, t, _ in text_artists(fig)]
    return {"maps": maps, "texts": texts,
            "overlaps": text_overlaps(fig, tight=tight) + overlaps(fig, tight=tight)}


def save_figure(fig, path, *, dpi: int = 150, tight: bool = False) -> Path:
    """``fig.savefig(path)`` (``bbox_inches="tight"`` with ``tight``) with its record.

    Returns the path. The record is computed on the figure as it is saved.
    """
    path = Path(path)
    record = json.dumps(figure_record(fig, tight=tight))
    kw = {"bbox_inches": "tight"} if tight else {}
    fig.savefig(path, dpi=dpi, metadata={RECORD_KEY: record} if path.suffix == ".png" else None,
                **kw)
    return path


def read_record(path) -> dict | None:
    """The record `save_figure` wrote into a PNG, or None (saved otherwise)."""
    from PIL import Image

    with Image.open(path) as im:
        text = im.text.get(RECORD_KEY) if hasattr(im, "text") else None
    return json.loads(text) if text else None
