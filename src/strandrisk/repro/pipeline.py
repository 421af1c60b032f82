"""The reproduction pipeline: every numbered notebook through papermill with a preset.

A preset (``notebooks/presets/NAME.yaml``) is one flat mapping of parameter names to
values. Each notebook receives the preset keys that its ``parameters`` cell declares,
plus ``figures_dir``, ``results_dir`` and ``preset``, which the pipeline injects. A key
that no notebook declares is an error before anything runs, as are an unknown preset
and a notebook without a ``parameters`` cell. Executed copies go to
``figures/notebooks/`` (never in place) and ``figures/MANIFEST.md`` lists every figure
and table with the notebook, preset, time and git commit that made it.

Kernels run over local IPC sockets (`LocalKernelManager`), not TCP: nothing listens on
a port, and ipykernel has no reason for its "running over TCP without encryption"
warning at the start of every notebook.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
import weakref
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path

from jupyter_client import AsyncKernelManager

from ..fields.paths import FIGURES_DIR, NOTEBOOKS_DIR, ROOT
from .presets import load_preset

NOTEBOOK_RE = re.compile(r"^\d\d_[A-Za-z0-9_]+\.ipynb$")
#: Keys a preset may give the pipeline itself (not notebooks): a sub-folder of the
#: figures for the preset's products (e.g. ``med2005``, never overwriting the paper
#: region's) and which notebooks it runs (name prefixes, e.g. ``["01", "02"]``).
PIPELINE_KEYS = ("figures_subdir", "notebooks")
#: Libraries whose versions the environment record lists.
RECORDED_LIBRARIES = (
    "strandrisk", "jax", "jaxlib", "numpy", "scipy", "xarray", "netCDF4", "dask",
    "distributed", "pandas", "cartopy", "matplotlib", "cmocean", "shapely", "statsmodels",
    "papermill", "tqdm",
)
#: Files the pipeline writes itself (not products of a notebook).
OWN_FILES = ("MANIFEST.md", "manifest.json", "ENVIRONMENT.md")


class PipelineError(RuntimeError):
    """A notebook failed, or the run was refused before it started."""


@dataclass(frozen=True)
class NotebookRun:
    """One planned notebook execution."""

    notebook: Path
    parameters: dict = field(default_factory=dict)


def find_notebooks(notebooks_dir: Path = NOTEBOOKS_DIR) -> list[Path]:
    """The numbered notebooks ``NN_name.ipynb`` in run order."""
    return sorted(p for p in Path(notebooks_dir).iterdir() if NOTEBOOK_RE.match(p.name))


def declared_parameters(notebook: Path) -> dict:
    """Parameters declared in a notebook's tagged ``parameters`` cell (name -> default text).

    Raises
    ------
    ValueError
        If the notebook has no cell tagged ``parameters``.
    """
    import nbformat

    nb = nbformat.read(str(notebook), as_version=4)
    tagged = [c for c in nb.cells if "parameters" in c.get("metadata", {}).get("tags", [])]
    if not tagged:
        raise ValueError(f"{notebook}: no cell tagged 'parameters' (papermill needs one)")
    import ast

    import papermill

    found = {k: v["default"] for k, v in papermill.inspect_notebook(str(notebook)).items()}
    # papermill silently drops lines it cannot parse (e.g. '=' or ';' in a comment):
    # every name the cell assigns must have been understood.
    tree = ast.parse("".join(tagged[0].source))
    assigned = {t.id for node in tree.body if isinstance(node, ast.Assign)
                for t in node.targets if isinstance(t, ast.Name)}
    missed = sorted(assigned - set(found))
    if missed:
        raise ValueError(f"{notebook}: papermill cannot parse the parameters line(s) of "
                         f"{', '.join(missed)} (keep one 'name = value  # comment' per line, "
                         "no '=' or ';' in the comment)")
    return found


def plan_runs(preset: dict, notebooks: list[Path]) -> list[NotebookRun]:
    """Match preset keys to the notebooks that declare them; refuse undeclared keys."""
    runs, used = [], set(PIPELINE_KEYS) & set(preset)
    for nb in notebooks:
        declared = declared_parameters(nb)
        params = {k: v for k, v in preset.items() if k in declared and k not in PIPELINE_KEYS}
        used.update(params)
        runs.append(NotebookRun(nb, params))
    unused = sorted(set(preset) - used)
    if unused:
        raise ValueError(f"preset keys declared by no notebook: {', '.join(unused)}")
    return runs


#: What a notebook reads that another one makes: prefix -> ((product under the results
#: folder, the producer's prefix), ...). ``{preset}`` is the preset's name, ``{version}``
#: the code version that names a benchmark store (`strandrisk.study.benchmark`).
NEEDS = {
    "05": (("missions_{preset}.nc", "04"),),
    "06": (("benchmark_{preset}_{version}/store.json", "05"),),
}


def check_inputs(runs: list[NotebookRun], notebooks: list[Path], results_dir: Path,
                 preset: str) -> None:
    """Refuse a run (``--only``) whose notebook reads a product that no notebook of the
    run makes and that is not there yet: one line naming the producer and the command.
    """
    name = Path(preset).stem

    def missing(prefix, have):
        """The first product ``prefix`` reads that ``have`` does not make and is absent."""
        for product, producer in NEEDS.get(prefix, ()):
            if producer in have:
                continue
            if "{version}" in product:
                from ..study.benchmark import code_version

                product = product.replace("{version}", code_version())
            path = results_dir / product.format(preset=name)
            if not path.exists():
                return path, producer
        return None

    prefixes = [r.notebook.name[:2] for r in runs]
    for run in runs:
        gap = missing(run.notebook.name[:2], prefixes)
        if gap is None:
            continue
        path, producer = gap
        need, todo = set(prefixes), [producer]
        while todo:  # the producers' own missing inputs too
            p = todo.pop()
            need.add(p)
            more = missing(p, need)
            if more:
                todo.append(more[1])
        maker = next((n.name for n in notebooks if n.name.startswith(producer)), producer)
        raise ValueError(f"{run.notebook.name} reads {path}, which {maker} makes and which "
                         f"is not there; run: strandrisk reproduce --preset {preset} --only "
                         f"{' '.join(sorted(need))}")


def git_commit(root: Path = ROOT) -> str:
    """The current commit (with ``+dirty`` if the tree has changes), or ``unknown``."""
    try:
        sha = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=root,
                             capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=root, capture_output=True, text=True, check=True).stdout
        return sha + ("+dirty" if dirty.strip() else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def environment_report() -> str:
    """Markdown record of the interpreter, library versions and JAX devices."""
    import jax

    lines = ["# Environment of the last pipeline run", "",
             f"- python: {sys.version.split()[0]} ({platform.platform()})",
             f"- commit: {git_commit()}"]
    for lib in RECORDED_LIBRARIES:
        try:
            lines.append(f"- {lib}: {metadata.version(lib)}")
        except metadata.PackageNotFoundError:
            lines.append(f"- {lib}: not installed")
    lines.append(f"- jax devices: {', '.join(str(d) for d in jax.devices())}")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        jax.print_environment_info()
    lines += ["", "## jax.print_environment_info()", "", "```", buf.getvalue().rstrip(), "```"]
    return "\n".join(lines) + "\n"


def _snapshot(folder: Path) -> dict[str, float]:
    """Modification times of the product files under ``folder``."""
    out = {}
    for p in folder.rglob("*"):
        rel = p.relative_to(folder).as_posix()
        if p.is_file() and not rel.startswith("notebooks/") and rel not in OWN_FILES:
            out[rel] = p.stat().st_mtime_ns
    return out


def _kernel_name() -> str:
    """The project's kernel if registered (``make setup`` does), else this interpreter's."""
    from jupyter_client.kernelspec import KernelSpecManager

    return "strandrisk" if "strandrisk" in KernelSpecManager().find_kernel_specs() else "python3"


#: Longest folder for the sockets: a Unix socket path has at most 107 bytes on Linux.
_MAX_SOCKET_DIR = 64


class LocalKernelManager(AsyncKernelManager):
    """A kernel manager whose kernel talks over IPC sockets in a private temporary folder.

    The connection file and the ``kernel-ipc-N`` sockets live in one folder made by
    `tempfile.mkdtemp` (mode 0700, so only this user can connect); the folder is removed
    when the kernel's resources are cleaned up (nbclient does so after every notebook)
    or, at the latest, when the manager is garbage collected or the interpreter exits.
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        base = tempfile.gettempdir()
        if len(base) > _MAX_SOCKET_DIR:  # a long $TMPDIR would overflow the socket path
            base = "/tmp"
        self.socket_dir = tempfile.mkdtemp(prefix="strandrisk-kernel-", dir=base)
        self._remove_dir = weakref.finalize(self, shutil.rmtree, self.socket_dir, True)
        self.transport = "ipc"
        self.connection_file = os.path.join(self.socket_dir, "kernel.json")
        self.ip = os.path.join(self.socket_dir, "kernel-ipc")

    async def _async_cleanup_resources(self, restart: bool = False) -> None:
        await super()._async_cleanup_resources(restart=restart)
        if not restart:
            self._remove_dir()

    cleanup_resources = _async_cleanup_resources

    async def _async_interrupt_kernel(self) -> None:
        # jupyter_client sends SIGINT before every shutdown request. nbclient shuts the
        # kernel down right after the last reply, when it is idle or still inside that
        # reply's handler; in the latter case (a race that IPC's fast round trip makes
        # likely) ipykernel prints "KeyboardInterrupt caught in kernel". A kernel still
        # busy in a cell (a timeout) is then stopped by SIGTERM a few seconds later.
        if not self.shutting_down:
            await super()._async_interrupt_kernel()

    interrupt_kernel = _async_interrupt_kernel


def _failure_message(notebook: Path, err: Exception) -> str:
    cell = getattr(err, "exec_count", None)
    ename = getattr(err, "ename", type(err).__name__)
    evalue = getattr(err, "evalue", str(err))
    return f"{notebook.name}: cell [{cell}] failed: {ename}: {evalue}"


def write_manifest(figures_dir: Path, records: dict) -> None:
    """Write ``manifest.json`` and the human-readable ``MANIFEST.md``."""
    (figures_dir / "manifest.json").write_text(json.dumps(records, indent=1, sort_keys=True))
    rows = ["# Figures and tables", "",
            "Every product of `make reproduce`, the notebook and preset that made it.", "",
            "| file | notebook | preset | notebook run time (s) | commit | made at (UTC) |",
            "|---|---|---|---|---|---|"]
    for name, r in sorted(records.items(), key=lambda kv: (kv[1]["notebook"], kv[0])):
        rows.append(f"| `{name}` | {r['notebook']} | {r['preset']} | {r['seconds']:.1f} | "
                    f"{r['commit']} | {r['made_at']} |")
    (figures_dir / "MANIFEST.md").write_text("\n".join(rows) + "\n")


def run_pipeline(preset: str = "default", *, figures_dir: Path = FIGURES_DIR,
                 notebooks_dir: Path = NOTEBOOKS_DIR, only: list[str] | None = None,
                 progress: bool = True, kernel_name: str | None = None) -> Path:
    """Execute every numbered notebook with ``preset``; return the manifest path.

    Parameters
    ----------
    preset : str
        A preset name or a path to a preset YAML file.
    figures_dir : Path
        Where figures, tables, executed notebooks (``notebooks/``), intermediate data
        (``data/``) and the manifest go.
    only : list of str, optional
        Run only the notebooks whose names start with one of these prefixes (e.g.
        ``["02"]``); the preset is still checked against all notebooks.

    Raises
    ------
    ValueError
        Before anything runs: unknown preset, missing ``parameters`` cell, preset key
        declared by no notebook.
    PipelineError
        At the first failing notebook, naming it and the failing cell.
    """
    values = load_preset(preset, notebooks_dir)  # every key, the data's extent: first
    import papermill
    from tqdm.auto import tqdm

    name = Path(preset).stem
    notebooks = find_notebooks(notebooks_dir)
    if not notebooks:
        raise ValueError(f"{notebooks_dir}: no numbered notebooks (NN_name.ipynb)")
    runs = plan_runs(values, notebooks)
    only = only or values.get("notebooks")
    if only:
        runs = [r for r in runs if any(r.notebook.name.startswith(o) for o in only)]
        if not runs:
            raise ValueError(f"no notebook matches {only}; have "
                             f"{', '.join(n.name for n in notebooks)}")
    figures_dir = Path(figures_dir).resolve()
    root_dir, prefix = figures_dir, ""
    if values.get("figures_subdir"):  # the preset's own folder; the manifest stays at the root
        prefix = str(values["figures_subdir"]).strip("/") + "/"
        figures_dir = figures_dir / prefix
    executed_dir = figures_dir / "notebooks"
    results_dir = figures_dir / "data"
    check_inputs(runs, notebooks, results_dir, preset)  # before anything is written
    for d in (executed_dir, results_dir):
        d.mkdir(parents=True, exist_ok=True)
    (figures_dir / "ENVIRONMENT.md").write_text(environment_report())
    manifest_json = root_dir / "manifest.json"
    records = json.loads(manifest_json.read_text()) if manifest_json.is_file() else {}
    commit = git_commit()
    kernel = kernel_name or _kernel_name()
    os.environ.setdefault("MPLBACKEND", "Agg")  # kernels inherit it: headless figures
    bar = tqdm(runs, desc=f"reproduce [{name}]", unit="notebook", disable=not progress)
    for run in bar:
        bar.set_postfix_str(run.notebook.name)
        params = {**run.parameters, "figures_dir": str(figures_dir),
                  "results_dir": str(results_dir), "preset": name}
        before = _snapshot(figures_dir)
        t0 = time.perf_counter()
        try:
            papermill.execute_notebook(
                str(run.notebook), str(executed_dir / run.notebook.name), parameters=params,
                kernel_name=kernel, cwd=str(run.notebook.parent), progress_bar=False,
                log_output=False, kernel_manager_class=LocalKernelManager,
            )
        except papermill.PapermillExecutionError as err:
            raise PipelineError(_failure_message(run.notebook, err)) from None
        seconds = time.perf_counter() - t0
        after = _snapshot(figures_dir)
        made_at = time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime())
        for rel, mtime in after.items():
            if before.get(rel) != mtime:
                records[prefix + rel] = {"notebook": run.notebook.name, "preset": name,
                                "seconds": round(seconds, 1), "commit": commit,
                                "made_at": made_at}
        write_manifest(root_dir, records)
    return root_dir / "MANIFEST.md"
