"""Where the embedded data, the cache and the figures live."""

from __future__ import annotations

import os
from pathlib import Path

#: Repository root (installed editable from ``src/``: this file is src/strandrisk/fields/).
ROOT = Path(__file__).resolve().parents[3]
#: Embedded real-data extracts (rebuilt by ``data/build.py``).
DATA_DIR = Path(os.environ.get("STRANDRISK_DATA", ROOT / "data"))
#: On-disk cache of derived products (obstacle grids, ...), safe to delete.
CACHE_DIR = Path(os.environ.get("STRANDRISK_CACHE", ROOT / "cache"))
FIGURES_DIR = ROOT / "figures"
NOTEBOOKS_DIR = ROOT / "notebooks"
