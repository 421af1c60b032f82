"""One lock for every NetCDF file the package opens, reads, closes or writes.

The netCDF-C and HDF5 libraries of the netCDF4 wheels are not thread-safe, and
xarray's own locks leave parts of ``open_dataset`` and ``close`` unguarded
(pydata/xarray#9779, #10783). The simulator reads the next window of a file-backed
truth in a thread while the controller opens the day's forecast run in the main one
(`strandrisk.sim.simulation`): that segfaulted a notebook kernel in libhdf5 (a
user's own-waters run, 2026-12-25; two threads on one `FileCurrentSource` crash
within seconds, `tests/test_currents.py`). Every open, read and close of the
package's NetCDF files therefore holds one re-entrant lock, ``NETCDF_LOCK``:
`open_netcdf` holds it around the whole ``open_dataset`` and hands it to xarray as
the files' lock, so the lazy (dask) reads and the close of those files take it too.

It costs nothing where one thread reads (an uncontended lock), and only file I/O is
serialised: the two threads still overlap their compute.
"""

from __future__ import annotations

import threading

import xarray as xr

__all__ = ["NETCDF_LOCK", "open_netcdf"]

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
    """`xarray.open_dataset` under ``NETCDF_LOCK``, the lock of its later reads too."""
    with NETCDF_LOCK:
        return xr.open_dataset(path, lock=NETCDF_LOCK, **kwargs)
