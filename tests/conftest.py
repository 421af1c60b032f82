"""Shared test set-up: headless matplotlib, CPU JAX, no network needed."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("JAX_PLATFORMS", "cpu")


import contextlib  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

_PROXIES = ("http_proxy", "https_proxy", "HTTP_PROXY", "HTTPS_PROXY", "NO_PROXY", "no_proxy")


@contextlib.contextmanager
def _offline_and_captured(log: Path):
    """Networking made impossible (any HTTP(S) client goes to a closed port) and the
    process's stdout/stderr -- which the notebook kernels inherit -- written to ``log``."""
    saved = {k: os.environ.get(k) for k in _PROXIES}
    for var in _PROXIES[:4]:
        os.environ[var] = "http://127.0.0.1:9"
    os.environ["NO_PROXY"] = os.environ["no_proxy"] = ""
    fds = [os.dup(1), os.dup(2)]
    with open(log, "w") as out:
        os.dup2(out.fileno(), 1)
        os.dup2(out.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(fds[0], 1)
            os.dup2(fds[1], 2)
            for fd in fds:
                os.close(fd)
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v


def _smoke_run(tmp_path_factory, preset):
    from strandrisk.repro import pipeline

    out = tmp_path_factory.mktemp(preset)
    log = Path(tempfile.mkdtemp()) / "kernels.log"
    with _offline_and_captured(log):
        pipeline.run_pipeline(preset, figures_dir=out, progress=False)
    return out, log.read_text()


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory):
    """The smoke preset through every notebook, once per test run (offline): the
    folder of its products and what the kernels printed."""
    return _smoke_run(tmp_path_factory, "smoke")


@pytest.fixture(scope="session")
def med2005_smoke_run(tmp_path_factory):
    """The med2005 preset at smoke size through its notebooks, once per test run."""
    return _smoke_run(tmp_path_factory, "med2005_smoke")


#: session fixtures that run notebooks: the tests that use one go to one xdist worker
#: (``--dist loadgroup``), so that each runs once per test run, not once per worker
_NOTEBOOK_RUNS = ("smoke_run", "med2005_smoke_run")


def _notebook_run(item):
    """The notebook-run fixture an item uses: by name, or as a parameter (the render
    and product tests take it with ``request.getfixturevalue``, by fixture or preset)."""
    params = getattr(getattr(item, "callspec", None), "params", {}).values()
    for name in _NOTEBOOK_RUNS:
        if (name in getattr(item, "fixturenames", ())
                or any(v in (name, name.removesuffix("_run")) for v in params
                       if isinstance(v, str))):
            return name
    return None


def pytest_collection_modifyitems(config, items):
    for item in items:
        if name := _notebook_run(item):
            item.add_marker(pytest.mark.xdist_group(name))


@pytest.fixture(autouse=True)
def _notebook_run_in_setup(request):
    """A test's shared notebook run, started in its set-up: ``--durations`` then lists
    the run as the set-up of the first test that needs it, and each test's call as its
    own work (the render and product tests take the run in their body, by preset)."""
    if name := _notebook_run(request.node):
        request.getfixturevalue(name)
