"""Presets that refuse mistakes (issue 26): one line naming the file and the key, a
non-zero exit, nothing written, before any work -- through both commands."""

import subprocess
import sys

import pytest

from strandrisk.repro import pipeline
from strandrisk.repro.preset_keys import (
    CONTROLLER_NAMES,
    KEYS,
    PresetError,
    known_controller,
)
from strandrisk.repro.presets import INJECTED, available_presets, load_preset

# The cases a new user tried (issue 26's table): (file text, the key the line must name).
TABLE = {
    "abc": ('n_missions: "abc"\n', "n_missions"),
    "negative": ("n_missions: -5\n", "n_missions"),
    "horizon": ("horizon_h: 0\n", "horizon_h"),
    "ttr": ("ttr_min_h: 300\nttr_max_h: 100\n", "ttr_min_h"),
    "typo": ("n_mission: 10\n", "n_mission"),
    "controller": ("controllers: [MTR, Nope]\n", "controllers"),
    "box": ("box_half_deg: 0\n", "box_half_deg"),
    "yaml": ("n_missions: [10\n", None),
    "durations": ("durations_days: [10, -1]\n", "durations_days"),
}


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "strandrisk.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("command", ["benchmark", "reproduce"])
@pytest.mark.parametrize("case", sorted(TABLE))
def test_every_case_of_the_table_is_one_line_naming_the_key(tmp_path, case, command):
    text, key = TABLE[case]
    preset = tmp_path / f"{case}.yaml"
    preset.write_text(text)
    out = tmp_path / "out"
    if command == "benchmark":
        args = ["benchmark", "--preset", str(preset), "--results", str(out),
                "--scheduler", "serial"]
    else:
        args = ["reproduce", "--preset", str(preset), "--only", "04", "--figures-dir", str(out)]
    r = _cli(*args, cwd=tmp_path)
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr  # no traceback
    assert lines[0].startswith(f"strandrisk {command}: {preset}: "), lines[0]
    if key is None:  # broken YAML: the line and column
        assert "not valid YAML: line 2, column 1" in lines[0]
    else:
        assert f"key '{key}'" in lines[0]
    assert not out.exists()  # nothing written
    assert sorted(p.name for p in tmp_path.iterdir()) == [preset.name]


def test_a_typo_names_the_key_it_meant(tmp_path):
    (tmp_path / "t.yaml").write_text("n_mission: 10\n")
    with pytest.raises(PresetError, match="unknown key 'n_mission'; did you mean 'n_missions'"):
        load_preset(str(tmp_path / "t.yaml"))


# The keys of the other presets: hazard zones, the synthetic ocean, floaters, real data.
OTHERS = [
    ("hz_ttr_min_h: 80\n", "key 'hz_ttr_min_h' must be below hz_ttr_max_h (72 h)"),
    ("hz_ttr_max_h: 200\n", "key 'hz_ttr_max_h' must be <= hz_horizon_h (96 h)"),
    ("hz_box: [-120, -122, 33, 34]\n", "key 'hz_box' must have lon_min < lon_max"),
    ("hz_target: [-121, 33]\n", "key 'hz_target' must be [lon, lat, radius]"),
    ("hz_target: [-121, 33, 0]\n", "key 'hz_target' must have a radius in (0, 10]"),
    ("hz_weights: [0, -1]\n", "key 'hz_weights' element -1: must be >= 0"),
    ("hz_starts_meet_hazard: 'yes'\n", "key 'hz_starts_meet_hazard' must be true or false"),
    ("hz_start: '2022-13-01'\n", "key 'hz_start' must be an ISO 8601"),
    ("hz_bench_controllers: [MTR, Hazard-MTR-w-1]\n", "key 'hz_bench_controllers' names no"),
    ("ocean_n_drifters: 0\n", "key 'ocean_n_drifters' must be >= 1"),
    ("ocean_region: [-160, -105, 40, 15]\n", "key 'ocean_region' must have"),
    ("ocean_spectrum_days: .nan\n", "key 'ocean_spectrum_days' must be a finite number"),
    ("n_floaters: 0\n", "key 'n_floaters' must be >= 1"),
    ("n_floaters: 12.5\n", "key 'n_floaters' must be a whole number"),
    ("durations_days: []\n", "key 'durations_days' must be a non-empty list"),
    ("traj_step_h: -6\n", "key 'traj_step_h' must be > 0 h"),
    ("dpi: true\n", "key 'dpi' must be a whole number"),
    ("threshold_m: 150\n", "key 'threshold_m' must be <= 0 m"),
    ("region: [-130, -120, 30]\n", "key 'region' must be [lon_min, lon_max, lat_min, lat_max]"),
    ("ssh_paths: data/nope.nc\n", "key 'ssh_paths' names no file"),
    ("hindcast_paths: 'nowhere/*.nc'\n", "key 'hindcast_paths' matches no file"),
    ("forecast_dir: nowhere\n", "key 'forecast_dir' names no folder"),
    ("period_start: '2022-06-01'\nperiod_end: '2022-03-01'\n", "key 'period_end' must be after"),
    ("baseline: MTR-no-obs\n", "key 'baseline' names no controller"),
    ("notebooks: 4\n", "key 'notebooks' must be a non-empty list"),
    ("figures_subdir: ../elsewhere\n", "key 'figures_subdir' must be a folder name"),
    ("figures_dir: x\n", "key 'figures_dir' is injected by the pipeline"),
]


@pytest.mark.parametrize("text, message", OTHERS, ids=[t.split(":")[0] for t, _ in OTHERS])
def test_the_other_presets_keys_are_checked_too(tmp_path, text, message):
    path = tmp_path / "p.yaml"
    path.write_text(text)
    with pytest.raises(PresetError) as err:
        load_preset(str(path))
    assert str(err.value).startswith(f"{path}: ")
    assert message in str(err.value), str(err.value)
    assert "\n" not in str(err.value)


def test_the_schema_holds_every_key_the_notebooks_declare_and_no_other():
    declared = set(pipeline.PIPELINE_KEYS)
    for nb in pipeline.find_notebooks():
        declared |= set(pipeline.declared_parameters(nb))
    assert set(KEYS) == declared - set(INJECTED)


def test_the_schema_knows_the_controllers_the_study_flies():
    from strandrisk.study.controllers import CONTROLLERS, controller_spec

    assert CONTROLLER_NAMES == tuple(CONTROLLERS)
    for name in [*CONTROLLERS, "Hazard-MTR", "Hazard-MTR-w0", "Hazard-MTR-w2.5",
                 "Hazard-MTR-w-1", "Hazard-MTR-wx", "Hazard-MTR-winf", "mtr", "Nope", 3]:
        try:
            controller_spec(name)
            flies = True
        except (ValueError, TypeError, AttributeError):
            flies = False
        assert known_controller(name) == flies, name


@pytest.mark.parametrize("name", available_presets())
def test_every_shipped_preset_passes(name):
    load_preset(name)


def test_the_notebooks_scenario_refuses_what_the_command_refuses():
    from strandrisk.repro.scenario import Scenario

    with pytest.raises(PresetError, match="scenario x: key 'n_missions' must be >= 1"):
        Scenario(name="x", n_missions=0)
    with pytest.raises(PresetError, match="key 'ttr_max_h' must be <= horizon_h"):
        Scenario(name="x", horizon_h=100.0)
    with pytest.raises(PresetError, match="key 'controllers' names no controller: 'Nope'"):
        Scenario(name="x", controllers=("MTR", "Nope"))


def test_the_checks_load_neither_jax_nor_xarray():
    # So that a refusal is immediate (0.2 s measured, against 4 s with JAX loaded).
    code = ("import sys, strandrisk.cli, strandrisk.repro.presets; "
            "print(sorted(m for m in ('jax', 'xarray') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=60)
    assert r.stdout.strip() == "[]", r.stdout + r.stderr


@pytest.mark.parametrize("only, producer, command", [
    ("05", "04_missions.ipynb", "--only 04 05"),
    ("06", "05_controller_benchmark.ipynb", "--only 04 05 06"),
])
def test_a_run_that_lacks_its_inputs_names_the_notebook_that_makes_them(
        tmp_path, only, producer, command):
    out = tmp_path / "figs"
    r = _cli("reproduce", "--preset", "smoke", "--only", only, "--figures-dir", str(out),
             cwd=tmp_path)
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert f"which {producer} makes" in lines[0]
    assert lines[0].endswith(f"strandrisk reproduce --preset smoke {command}")
    assert not out.exists()


def test_the_docs_page_lists_every_key():
    from pathlib import Path

    text = (Path(__file__).parents[1] / "docs" / "presets.md").read_text()
    missing = [k for k in KEYS if f"| `{k}` |" not in text]
    assert not missing, missing
