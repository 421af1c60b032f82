"""Every numbered notebook runs end to end with the smoke preset, with no network.

Notebooks must also be committed without outputs and without function definitions.
"""

import json
import re

import pytest

from strandrisk.fields.paths import NOTEBOOKS_DIR
from strandrisk.repro import pipeline, presets

NOTEBOOKS = pipeline.find_notebooks(NOTEBOOKS_DIR)


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_clean(nb):
    cells = json.loads(nb.read_text())["cells"]
    code = [c for c in cells if c["cell_type"] == "code"]
    assert all(not c.get("outputs") and c.get("execution_count") is None for c in code)
    src = "\n".join("".join(c["source"]) for c in code)
    assert not re.search(r"^\s*(def|class)\s", src, re.M), "move functions into the package"
    assert "parameters" in code[0]["metadata"].get("tags", []), "first code cell: parameters"


def test_presets_match_notebooks():
    for name in ("smoke", "default", "paper", "med2005", "med2005_smoke", "sensitivity"):
        pipeline.plan_runs(presets.load_preset(name), NOTEBOOKS)


@pytest.mark.skipif(not NOTEBOOKS, reason="no numbered notebook yet")
def test_smoke_pipeline_offline(smoke_run):
    # The run (conftest's `smoke_run`, shared with the render tests) had networking made
    # impossible: any HTTP(S) client went to a closed port.
    out, printed = smoke_run
    records = json.loads((out / "manifest.json").read_text())
    made = {r["notebook"] for r in records.values()}
    # every notebook produced at least one figure or table
    assert made == {nb.name for nb in NOTEBOOKS}
    assert (out / "MANIFEST.md").is_file()
    # the kernels' own output too (they inherit the file descriptors): no TCP warning
    assert "Kernel is running over TCP" not in printed


@pytest.mark.skipif(not NOTEBOOKS, reason="no numbered notebook yet")
def test_med2005_smoke_pipeline(med2005_smoke_run):
    """The real-currents path (preset med2005 at smoke size) through the same notebooks,
    into its own folder."""
    out, _ = med2005_smoke_run
    records = json.loads((out / "manifest.json").read_text())
    assert "med2005_smoke/table1.csv" in records
    assert "med2005_smoke/forecast_skill.csv" in records
    assert all(name.startswith("med2005_smoke/") for name in records)
    made = {r["notebook"] for r in records.values()}
    run = ("01", "02", "04", "05", "06", "08")
    assert made == {nb.name for nb in NOTEBOOKS if nb.name[:2] in run}
    caption = (out / "med2005_smoke" / "table1.md").read_text()
    assert "REAL" in caption and "no tides" in caption
