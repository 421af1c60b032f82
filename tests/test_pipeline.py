"""The papermill pipeline: refusals before anything runs, failures named, the manifest."""

import json
from pathlib import Path

import nbformat
import numpy as np
import pytest
import yaml

from strandrisk.repro import pipeline, presets


def _notebook(path: Path, params_src: str | None, body: str) -> None:
    nb = nbformat.v4.new_notebook()
    if params_src is not None:
        cell = nbformat.v4.new_code_cell(params_src)
        cell.metadata["tags"] = ["parameters"]
        nb.cells.append(cell)
    nb.cells.append(nbformat.v4.new_code_cell(body))
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, str(path))


@pytest.fixture()
def project(tmp_path):
    nbs = tmp_path / "notebooks"
    (nbs / "presets").mkdir(parents=True)
    params = ('figures_dir = "../figures"  # output folder\n'
              'results_dir = "../figures/data"  # intermediate data\n'
              'preset = "default"  # preset name\n'
              'n_points = 3  # number of points [-]\n')
    body = ("from pathlib import Path\n"
            "Path(figures_dir, f'points_{n_points}.txt').write_text(str(list(range(n_points))))\n"
            "Path(results_dir, 'n.json').write_text(str(n_points))\n")
    _notebook(nbs / "01_first.ipynb", params, body)
    _notebook(nbs / "02_second.ipynb", params.replace("n_points = 3", "scale = 1.0"),
              "from pathlib import Path\n"
              "n = int(Path(results_dir, 'n.json').read_text())\n"
              "Path(figures_dir, 'table.csv').write_text(f'n,scale\\n{n},{scale}\\n')\n")
    _notebook(nbs / "helper_not_numbered.ipynb", None, "raise RuntimeError('must not run')")
    (nbs / "presets" / "smoke.yaml").write_text(yaml.safe_dump({"n_points": 5, "scale": 2.0}))
    return tmp_path


def test_runs_in_order_writes_products_and_manifest(project):
    figs = project / "figures"
    manifest = pipeline.run_pipeline("smoke", figures_dir=figs,
                                     notebooks_dir=project / "notebooks", progress=False,
                                     kernel_name="python3")
    assert (figs / "points_5.txt").read_text() == "[0, 1, 2, 3, 4]"
    # the second notebook read what the first wrote: order and shared results_dir
    assert (figs / "table.csv").read_text() == "n,scale\n5,2.0\n"
    # executed copies beside the figures, never in place
    assert (figs / "notebooks" / "01_first.ipynb").is_file()
    src = nbformat.read(str(project / "notebooks" / "01_first.ipynb"), as_version=4)
    assert all(not c.get("outputs") for c in src.cells if c.cell_type == "code")
    records = json.loads((figs / "manifest.json").read_text())
    assert records["points_5.txt"]["notebook"] == "01_first.ipynb"
    assert records["table.csv"]["notebook"] == "02_second.ipynb"
    assert records["table.csv"]["preset"] == "smoke"
    assert "table.csv" in manifest.read_text()
    assert "jax" in (figs / "ENVIRONMENT.md").read_text()


def test_unknown_preset_lists_valid_ones(project):
    with pytest.raises(ValueError, match="unknown preset 'nope'.*smoke"):
        pipeline.run_pipeline("nope", figures_dir=project / "f",
                              notebooks_dir=project / "notebooks", progress=False)
    assert not (project / "f").exists()


def test_undeclared_key_refused_before_running(project):
    (project / "notebooks" / "presets" / "bad.yaml").write_text("n_points: 2\nn_pionts: 3\n")
    with pytest.raises(ValueError, match="declared by no notebook: n_pionts"):
        pipeline.run_pipeline("bad", figures_dir=project / "f",
                              notebooks_dir=project / "notebooks", progress=False)
    assert not (project / "f").exists()


def test_missing_parameters_cell_refused(project):
    _notebook(project / "notebooks" / "03_third.ipynb", None, "x = 1")
    with pytest.raises(ValueError, match="03_third.ipynb: no cell tagged 'parameters'"):
        pipeline.run_pipeline("smoke", figures_dir=project / "f",
                              notebooks_dir=project / "notebooks", progress=False)


def test_failing_notebook_named_with_cell_and_later_ones_not_run(project):
    nbs = project / "notebooks"
    _notebook(nbs / "01_first.ipynb", 'figures_dir = "."\nresults_dir = "."\npreset = "x"\n'
              "n_points = 1\n", "1 / 0")
    with pytest.raises(pipeline.PipelineError, match=r"01_first.ipynb: cell \[\d+\] failed: "
                       "ZeroDivisionError"):
        pipeline.run_pipeline("smoke", figures_dir=project / "f", notebooks_dir=nbs,
                              progress=False, kernel_name="python3")
    assert not (project / "f" / "table.csv").exists()


def test_injected_names_cannot_be_preset(project):
    (project / "notebooks" / "presets" / "inj.yaml").write_text("figures_dir: /tmp\n")
    with pytest.raises(ValueError, match="injected by the pipeline"):
        presets.load_preset("inj", project / "notebooks")


def test_unparseable_parameter_line_refused(project):
    _notebook(project / "notebooks" / "03_third.ipynb",
              'figures_dir = "."\nk = 0  # workers; 0 = none\n', "x = 1")
    with pytest.raises(ValueError, match="03_third.ipynb: papermill cannot parse.* k "):
        pipeline.run_pipeline("smoke", figures_dir=project / "f",
                              notebooks_dir=project / "notebooks", progress=False)


def test_cli_benchmark_refuses_a_store_of_another_preset(tmp_path, capsys):
    import numpy as np

    from strandrisk import cli
    from strandrisk.study import benchmark
    from strandrisk.study.missions import MissionSettings, missions_dataset

    row = {"mission": 0, "target_lon": -140.0, "target_lat": 30.0, "target_radius_deg": 0.1,
           "t_start": np.datetime64("2022-03-01T00"), "t_final": np.datetime64("2022-03-03T00"),
           "start_lon": -140.5, "start_lat": 30.0, "ttr_true_h": 20.0,
           "target_obstacle_distance_deg": 2.0, "box_lon_min": -141.0, "box_lon_max": -139.0,
           "box_lat_min": 29.0, "box_lat_max": 31.0, "draws": 1}
    missions = missions_dataset([row], MissionSettings(n_missions=1))
    store = tmp_path / "store"
    benchmark.ResultsStore(store, preset="other", settings=benchmark.BenchmarkSettings(),
                           missions=missions)
    rc = cli.main(["benchmark", "--preset", "smoke", "--results", str(store),
                   "--scheduler", "serial"])
    err = capsys.readouterr().err
    assert rc == 1 and err.count("\n") == 1
    assert err.startswith("strandrisk benchmark: ") and "different preset" in err


TCP_WARNING = "Kernel is running over TCP without encryption"
#: A cell that writes down how its own kernel is connected.
WHERE_AM_I = ("import json\nfrom pathlib import Path\n"
              "from ipykernel.kernelapp import IPKernelApp\n"
              "app = IPKernelApp.instance()\n"
              "Path(figures_dir, 'kernel.json').write_text(json.dumps(\n"
              "    {'transport': app.transport, 'ip': app.ip,\n"
              "     'connection_file': app.abs_connection_file}))\n")


def test_kernels_run_over_private_ipc_without_the_tcp_warning(project, capfd):
    nbs = project / "notebooks"
    params = 'figures_dir = "."\nresults_dir = "."\npreset = "x"\nn_points = 1\n'
    _notebook(nbs / "01_first.ipynb", params, WHERE_AM_I)
    figs = project / "figures"
    pipeline.run_pipeline("smoke", figures_dir=figs, notebooks_dir=nbs, only=["01"],
                          progress=False, kernel_name="python3")
    out, err = capfd.readouterr()  # file descriptors: the kernel process's output too
    assert TCP_WARNING not in out + err
    seen = json.loads((figs / "kernel.json").read_text())
    assert seen["transport"] == "ipc"
    folder = Path(seen["connection_file"]).parent
    assert Path(seen["ip"]).parent == folder and folder.name.startswith("strandrisk-kernel-")
    assert not folder.exists(), "the private socket folder is removed after the notebook"
    assert not list(nbs.glob("kernel-ipc*")), "no sockets beside the notebooks"


def test_tcp_kernel_prints_the_warning_the_pipeline_avoids(project, capfd):
    # The control of the test above: papermill's default kernel (TCP) does print it.
    import papermill

    nbs = project / "notebooks"
    _notebook(nbs / "01_first.ipynb", 'figures_dir = "."\n', WHERE_AM_I)
    papermill.execute_notebook(str(nbs / "01_first.ipynb"), str(project / "out.ipynb"),
                               parameters={"figures_dir": str(project)},
                               kernel_name="python3", progress_bar=False)
    out, err = capfd.readouterr()
    assert json.loads((project / "kernel.json").read_text())["transport"] == "tcp"
    assert TCP_WARNING in out + err


def test_a_busy_kernel_is_still_stopped_and_its_folder_removed(project):
    # LocalKernelManager skips the SIGINT before shutdown: a kernel stuck in a cell
    # must still end (SIGTERM), and its socket folder go.
    import os

    import papermill
    from nbclient.exceptions import CellTimeoutError

    nbs = project / "notebooks"
    _notebook(nbs / "01_first.ipynb", 'figures_dir = "."\n',
              WHERE_AM_I + "import os\nPath(figures_dir, 'pid').write_text(str(os.getpid()))\n")
    nb = nbformat.read(str(nbs / "01_first.ipynb"), as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell("while True:\n    pass"))
    nbformat.write(nb, str(nbs / "01_first.ipynb"))
    with pytest.raises(CellTimeoutError):
        papermill.execute_notebook(str(nbs / "01_first.ipynb"), str(project / "out.ipynb"),
                                   parameters={"figures_dir": str(project)},
                                   kernel_name="python3", progress_bar=False,
                                   execution_timeout=2,
                                   kernel_manager_class=pipeline.LocalKernelManager)
    with pytest.raises(ProcessLookupError):
        os.kill(int((project / "pid").read_text()), 0)
    seen = json.loads((project / "kernel.json").read_text())
    assert seen["transport"] == "ipc" and not Path(seen["connection_file"]).parent.exists()


def test_cli_benchmark_records_hazard_exposure(tmp_path):
    """`strandrisk benchmark --hazard-half-width-km` flies Hazard-MTR and records the
    hours inside each layer; outside the paper's region it refuses in one line."""
    from strandrisk import cli
    from strandrisk.repro.scenario import from_preset
    from strandrisk.study import benchmark
    from strandrisk.study.missions import MissionSettings, missions_dataset

    # one short mission next to the (approximate) garbage patch's centre, 142W 32N
    row = {"mission": 0, "target_lon": -141.0, "target_lat": 31.5, "target_radius_deg": 0.1,
           "t_start": np.datetime64("2022-03-01T00"), "t_final": np.datetime64("2022-03-02T12"),
           "start_lon": -141.3, "start_lat": 31.5, "ttr_true_h": 20.0,
           "target_obstacle_distance_deg": 2.0, "box_lon_min": -142.0, "box_lon_max": -140.0,
           "box_lat_min": 30.5, "box_lat_max": 32.5, "draws": 1}
    store = tmp_path / "store"
    store.mkdir()
    missions_dataset([row], MissionSettings(n_missions=1)).to_netcdf(store / "missions.nc")
    rc = cli.main(["benchmark", "--preset", "smoke", "--results", str(store), "--scheduler",
                   "serial", "--controllers", "MTR", "Hazard-MTR-w2",
                   "--hazard-half-width-km", "10"])
    assert rc == 0
    df = benchmark.load_results(store).set_index("controller")
    assert set(df.index) == {"MTR", "Hazard-MTR-w2"}
    for col in ("lanes_h", "lanes_km", "patch_h", "patch_km"):
        assert col in df and (df[col] >= 0).all()
    assert (df["patch_h"] > 0).all()  # they sail inside the patch's half maximum
    with pytest.raises(ValueError, match="paper's region only"):
        from_preset("med2005").hazard_layers()


def _cache_in_child(env, code):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("JAX_COMPILATION", "JAX_PERSISTENT", "STRANDRISK_JAX"))} | env
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True)
    return out.stdout.split()


PROBE = """
import os, jax, strandrisk
print(os.environ.get("JAX_COMPILATION_CACHE_DIR"), jax.config.jax_compilation_cache_dir,
      jax.config.jax_persistent_cache_min_compile_time_secs)
jax.jit(lambda x: x * 2.0 + 1.0)(jax.numpy.ones(3)).block_until_ready()
"""


def test_every_process_shares_one_compilation_cache_unless_told_otherwise(tmp_path):
    # issue 23: the notebook kernels and Dask workers of a run inherit the cache through
    # the environment (so 07's solver kernels are not compiled again by 08); JAX
    # imported first is configured too, a user's own folder wins, and 0 turns it off
    folder = tmp_path / "jax"
    env = {"STRANDRISK_CACHE": str(tmp_path)}
    assert _cache_in_child(env, PROBE) == [str(folder), str(folder), "0.0"]
    assert any(folder.iterdir()), "the compiled program is written"
    assert _cache_in_child(env, PROBE.replace("import os, jax, strandrisk",
                                              "import os, strandrisk, jax")) == [
        str(folder), str(folder), "0.0"]
    own = tmp_path / "mine"
    assert _cache_in_child({**env, "JAX_COMPILATION_CACHE_DIR": str(own)}, PROBE)[:2] == [
        str(own), str(own)]
    assert _cache_in_child({**env, "STRANDRISK_JAX_CACHE": "0"}, PROBE)[:2] == ["None", "None"]
