"""Every figure of the smoke runs shows its own waters and reads cleanly (issue 24).

The figures are the ones `make test`'s smoke runs of ``smoke`` and ``med2005_smoke``
made (conftest's session fixtures, no second run); each PNG carries the record that
`strandrisk.plotting.figure_file.save_figure` wrote as it saved it: each map's extent
and the box of the points and lines on it, every title and label, and the text and
legend overlaps of the saved figure. Before: the med2005 mission and outcome maps
showed the North-East Pacific with none of the Mediterranean missions on them.
"""

import pytest
import xarray as xr

from strandrisk.fields.grid import as_region
from strandrisk.plotting.figure_file import read_record
from strandrisk.repro.presets import load_preset

EPS = 1e-6
RUNS = {"smoke": ("smoke_run", ""), "med2005_smoke": ("med2005_smoke_run", "med2005_smoke")}


def _inside(inner, outer, tol=EPS):
    return (inner[0] >= outer[0] - tol and inner[1] <= outer[1] + tol
            and inner[2] >= outer[2] - tol and inner[3] <= outer[3] + tol)


def _figures(request, preset):
    fixture, subdir = RUNS[preset]
    out, _ = request.getfixturevalue(fixture)
    folder = out / subdir if subdir else out
    pngs = sorted(folder.glob("*.png"))
    assert pngs, folder
    return folder, {p.name: read_record(p) for p in pngs}


@pytest.mark.parametrize("preset", sorted(RUNS))
def test_every_figure_is_saved_with_its_record_and_no_text_hides_another(request, preset):
    _, records = _figures(request, preset)
    unrecorded = [name for name, r in records.items() if r is None]
    assert not unrecorded, f"saved without save_figure: {unrecorded}"
    problems = {name: r["overlaps"] for name, r in records.items() if r["overlaps"]}
    assert not problems, problems


@pytest.mark.parametrize("preset", sorted(RUNS))
def test_every_map_lies_in_its_presets_region_and_holds_what_it_draws(request, preset):
    region = tuple(as_region(load_preset(preset).get("region")))  # none: the paper's
    _, records = _figures(request, preset)
    n_maps = 0
    for name, r in records.items():
        for m in r["maps"]:
            n_maps += 1
            assert _inside(m["extent"], region), (name, m["title"], m["extent"], region)
            if m["points"]:
                assert _inside(m["points"][:4], m["extent"], 1e-3), (name, m["title"], m)
    assert n_maps >= 4


@pytest.mark.parametrize("preset", sorted(RUNS))
def test_the_mission_maps_hold_every_mission(request, preset):
    folder, records = _figures(request, preset)
    with xr.open_dataset(folder / "missions.nc") as ms:
        lon = [float(ms.start_lon.min()), float(ms.start_lon.max()),
               float(ms.target_lon.min()), float(ms.target_lon.max())]
        lat = [float(ms.start_lat.min()), float(ms.start_lat.max()),
               float(ms.target_lat.min()), float(ms.target_lat.max())]
    box = (min(lon), max(lon), min(lat), max(lat))
    for name in ("fig_missions_map.png", "fig_outcome_maps.png"):
        maps = records[name]["maps"]
        assert maps, name
        for m in maps:
            assert _inside(box, m["extent"]), (name, m["title"], box, m["extent"])


@pytest.mark.parametrize("preset", sorted(RUNS))
def test_a_caption_names_a_forecast_only_where_forecasts_were_used(request, preset):
    # Free floaters (notebook 01) drift on the truth: no forecast in their captions.
    _, records = _figures(request, preset)
    floaters = {n: r for n, r in records.items() if n.startswith("stranding_")}
    assert floaters
    for name, r in floaters.items():
        said = [t for t in r["texts"] if "forecast" in t.lower()]
        assert not said, (name, said)
