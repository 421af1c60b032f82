"""Dask set-up and the one task loop that missions and the benchmark share.

Every service binds to 127.0.0.1 (scheduler, workers, dashboard) unless the user gives
a scheduler address of their own.
"""

from __future__ import annotations

import os


def local_client(n_workers: int | None = None):
    """A Dask `LocalCluster` client bound to 127.0.0.1 (dashboard too)."""
    import dask
    from dask.distributed import Client, LocalCluster

    n = n_workers or max(1, (os.cpu_count() or 1))
    # Dask sets MALLOC_TRIM_THRESHOLD_=65536 in every worker so that freed memory goes
    # back to the OS at once. The HJ solves and the simulator allocate and free many
    # short-lived XLA and numpy buffers of a few MB, and with that threshold each one is
    # handed back and page-faulted in again: the same benchmark missions flew 2.8x slower
    # in a one-worker LocalCluster than in this process (6.7 s against 2.4 s a mission,
    # benchmarks/bench_benchmark.py), a quarter of it in the kernel. None unsets it (Dask's
    # documented override), so glibc keeps its own adaptive threshold, as in any Python
    # process; a value the user exported still reaches the workers, which inherit this
    # process's environment. The nanny reads it here, once; a worker's restart reuses it.
    with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None}):
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address="127.0.0.1:0")
    return Client(cluster)


def dask_client(scheduler: str | None = None, n_workers: int = 0):
    """A Dask client for ``scheduler``, or a LocalCluster of ``n_workers``; None for 0."""
    if scheduler:
        import warnings

        from dask.distributed import Client

        client = Client(scheduler)
        slow = trimming_workers(client)
        if slow:
            warnings.warn(f"{len(slow)} worker(s) of {scheduler} trim glibc's heap "
                          f"(MALLOC_TRIM_THRESHOLD_ below 1 MiB, Dask's default 65536): HJ "
                          "solves run about 2x slower there; unset it in the workers' Dask "
                          "config (docs/cluster-and-jupyterlab.md: 'The benchmark from a "
                          "shell, on a cluster')",
                          RuntimeWarning, stacklevel=2)
        return client
    return local_client(n_workers) if n_workers else None


def trimming_workers(client) -> list[str]:
    """Addresses of the workers whose glibc trims its heap below 1 MiB (see `local_client`).

    Workers that join after this call are not seen.
    """
    def small(value) -> bool:
        try:
            return value is not None and int(value) < 1 << 20
        except ValueError:  # not a number: glibc ignores it
            return False

    env = client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_"))
    return sorted(w for w, v in env.items() if small(v))


def map_unordered(fn, items, shared: tuple = (), *, client=None):
    """Yield ``(item, fn(item, *shared))`` as each finishes.

    In this process, in order, when ``client`` is None; else one Dask task per item,
    with the (large) ``shared`` arguments scattered to every worker once instead of
    pickled into every task.
    """
    if client is None:
        for item in items:
            yield item, fn(item, *shared)
        return
    from dask.distributed import as_completed

    # hash=False: two calls scattering equal data (the same source, the same flag) must
    # not share one key, or the first call's release cancels the second's tasks
    # ("lost dependencies", seen with notebook 08's two skill pools)
    scattered = tuple(client.scatter(s, broadcast=True, hash=False) for s in shared)
    futures = {client.submit(fn, item, *scattered, pure=False): item for item in items}
    for fut in as_completed(futures):
        yield futures[fut], fut.result()
