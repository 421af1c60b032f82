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
#: JAX's persistent compilation cache (issue 23): compiled solver, policy and simulator
#: kernels, reused by every process that imports strandrisk -- the notebook kernels of
#: one ``make reproduce``, its Dask workers, the test processes, the next run.
JAX_CACHE_DIR = CACHE_DIR / "jax"


def use_compilation_cache(folder: Path | None = None) -> str | None:
    """Point JAX's persistent compilation cache at ``folder`` (default `JAX_CACHE_DIR`).

    Through the environment, so that the processes this one starts (papermill's
    kernels, Dask's workers) inherit it, and through ``jax.config`` when JAX is already
    imported. Every compilation is kept (``min_compile_time`` 0): a notebook kernel
    compiles dozens of sub-second programs that the next kernel would compile again.
    A cache the user chose (``JAX_COMPILATION_CACHE_DIR``) is kept;
    ``STRANDRISK_JAX_CACHE=0`` turns this off. The key covers the JAX and XLA versions,
    the device and the flags, so a stale entry is never used; the folder is safe to
    delete.

    Returns
    -------
    str or None
        The cache folder in use, None when off.
    """
    import sys

    if os.environ.get("STRANDRISK_JAX_CACHE", "1") == "0":
        return None
    chosen = os.environ.get("JAX_COMPILATION_CACHE_DIR")
    if chosen is None:
        chosen = os.environ["JAX_COMPILATION_CACHE_DIR"] = str(folder or JAX_CACHE_DIR)
        os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")
    if "jax" in sys.modules:  # imported before strandrisk: the variables came too late
        import jax

        if jax.config.jax_compilation_cache_dir is None:
            jax.config.update("jax_compilation_cache_dir", chosen)
            seconds = os.environ.get("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")
            jax.config.update("jax_persistent_cache_min_compile_time_secs", float(seconds))
    return chosen
