"""One lock for every NetCDF file the package opens, reads, closes or writes.

The netCDF-C and HDF5 libraries of the netCDF4 wheels are not thread-safe, and
xarray's own locks leave parts of ``open_dataset`` and ``close`` unguarded
(pydata/xarray#9779, #10783). The simulator reads the next window of a file-backed
truth in a thread while the controller opens the day's forecast run in the main one
(`strandrisk.sim.simulation`): that segfaulted a notebook kernel in libhdf5 (the
own-waters pipeline of a fresh clone's ``make test``, 2026-12-25; two threads on one
`FileCurrentSource` crash within seconds, ``tests/test_own_waters.py``). Every open,
read and close of the package's NetCDF files therefore holds one re-entrant lock,
``NETCDF_LOCK``: `open_netcdf` holds it around the whole ``open_dataset`` and hands
it to xarray as the files' lock, so the lazy (dask) reads and the close of those
files take it too.

It costs nothing where one thread reads (an uncontended lock), and only file I/O is
serialised: the two threads still overlap their compute.

Two rules keep it so:

* never compute a lazy (dask) array while holding it: dask's threaded scheduler
  reads the chunks in other threads, which would wait for this one (a deadlock);
  writers load their data first;
* it guards the package's own files only. It is not xarray's default lock
  (``HDF5_LOCK``), so NetCDF that other code in the process opens with plain
  `xarray.open_dataset` while a simulation runs is not kept apart from the
  simulator's reads: open such files with `open_netcdf`, or hold ``NETCDF_LOCK``.
"""

from __future__ import annotations

import threading

import xarray as xr

__all__ = ["NETCDF_LOCK", "load_netcdf", "open_netcdf"]

_RLOCK = threading.RLock()


class _ProcessLock:
    """The process's re-entrant NetCDF lock, in the lock protocol xarray takes.

    Pickled (a lazy Dataset sent to a Dask worker) it stands for the receiving
    process's own lock: a lock cannot cross processes, and each process has its own
    libraries to guard.
    """

    def acquire(self, blocking: bool = True, timeout: float = -1) -> bool:
        return _RLOCK.acquire(blocking, timeout)

    def release(self) -> None:
        _RLOCK.release()

    def __enter__(self):
        _RLOCK.acquire()
        return self

    def __exit__(self, *exc) -> None:
        _RLOCK.release()

    def __reduce__(self):
        return (_process_lock, ())

    def __repr__(self) -> str:
        return "strandrisk.fields.file_lock.NETCDF_LOCK"


NETCDF_LOCK = _ProcessLock()


def _process_lock() -> _ProcessLock:
    return NETCDF_LOCK


def open_netcdf(path, **kwargs) -> xr.Dataset:
    """`xarray.open_dataset` under ``NETCDF_LOCK``, the lock of its later reads too.

    Parameters
    ----------
    path : str or Path
        A NetCDF file.
    **kwargs
        Passed to `xarray.open_dataset`. The engine is netCDF4 (xarray's own first
        choice): h5netcdf's file manager would close its files without the lock.

    Returns
    -------
    xr.Dataset
        Lazily read, as `xarray.open_dataset` returns it.
    """
    engine = kwargs.pop("engine", "netcdf4")
    if engine != "netcdf4":
        raise ValueError(f"{path}: open_netcdf reads with the netcdf4 engine only, "
                         f"got engine={engine!r}")
    with NETCDF_LOCK:
        return xr.open_dataset(path, engine="netcdf4", lock=NETCDF_LOCK, **kwargs)


def load_netcdf(path, **kwargs) -> xr.Dataset:
    """`xarray.load_dataset` under ``NETCDF_LOCK``: opened, read into memory, closed.

    ``kwargs`` as `open_netcdf`'s.
    """
    with NETCDF_LOCK, open_netcdf(path, **kwargs) as ds:
        return ds.load()
