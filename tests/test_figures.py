"""Legends hide no data: every figure with a legend, rendered, legend boxes vs data areas.

Each case builds the figure the way its notebook does (layout, ``bbox_inches``) from
small synthetic inputs whose data fill the corners where legends used to sit (the
lower left of the maps: Hawaii and its missions).
"""

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
import xarray as xr

from strandrisk.fields.grid import PAPER_REGION
from strandrisk.fields.schema import OUTCOME_FLAGS
from strandrisk.plotting import benchmark as bplots
from strandrisk.plotting import drift as dplots
from strandrisk.plotting import legends
from strandrisk.plotting import ocean as oplots
from strandrisk.study.controllers import CONTROLLERS
from strandrisk.study.missions import MissionSettings, missions_dataset

RNG = np.random.default_rng(0)


def _obstacles():
    lon = np.arange(PAPER_REGION[0], PAPER_REGION[1], 0.5)
    lat = np.arange(PAPER_REGION[2], PAPER_REGION[3], 0.5)
    ob = (np.hypot(lon[None, :] + 156.0, lat[:, None] - 20.0) < 1.5) | (lon[None, :] > -115)
    return xr.DataArray(ob, coords={"lat": lat, "lon": lon}, dims=("lat", "lon"),
                        name="obstacle")


def _missions(n=40):
    lon = np.r_[RNG.uniform(-159.5, -150.0, n // 2), RNG.uniform(-140.0, -118.0, n - n // 2)]
    lat = np.r_[RNG.uniform(15.5, 23.0, n // 2), RNG.uniform(18.0, 39.0, n - n // 2)]
    rows = [{"mission": m, "target_lon": lon[m] + 0.5, "target_lat": lat[m] + 0.3,
             "target_radius_deg": 0.1, "t_start": np.datetime64("2022-03-01T00"),
             "t_final": np.datetime64("2022-03-11T00"), "start_lon": lon[m],
             "start_lat": lat[m], "ttr_true_h": 150.0, "target_obstacle_distance_deg": 2.0,
             "box_lon_min": lon[m] - 3, "box_lon_max": lon[m] + 3, "box_lat_min": lat[m] - 3,
             "box_lat_max": lat[m] + 3, "draws": 1} for m in range(n)]
    return missions_dataset(rows, MissionSettings(n_missions=n))


def _results(missions):
    outcomes = list(OUTCOME_FLAGS)
    return pd.DataFrame([{"controller": c, "mission": m, "outcome": outcomes[(m + k) % 4]}
                         for k, c in enumerate(CONTROLLERS)
                         for m in range(missions.sizes["mission"])])


def _outcome_maps():
    missions = _missions()
    return bplots.plot_outcome_maps(_results(missions), missions, _obstacles()), True


def _missions_map():
    return bplots.plot_missions(_missions(), _obstacles()).figure, True


def _rates():
    from strandrisk.study.stats import outcome_table

    fig = bplots.plot_rates(outcome_table(_results(_missions())))[0].figure
    fig.suptitle("Table I", fontsize=9)
    fig.tight_layout()  # notebook 06 saves without bbox_inches="tight"
    return fig, False


def _trajectories():
    mission = {"box_lon_min": -128.0, "box_lon_max": -122.0, "box_lat_min": 19.0,
               "box_lat_max": 25.0, "target_lon": -124.0, "target_lat": 21.0,
               "target_radius_deg": 0.3, "start_lon": -127.0, "start_lat": 19.5,
               "mission": 0}
    flown = {}
    for k, name in enumerate(CONTROLLERS):
        s = np.linspace(0, 1, 30)
        tl, ta = -127.0 + 3 * s + 0.1 * k, 19.5 + 1.5 * s - 0.1 * k
        res = xr.Dataset({"traj_lon": (("particle", "obs"), tl[None]),
                          "traj_lat": (("particle", "obs"), ta[None]),
                          "end_lon": ("particle", tl[-1:]), "end_lat": ("particle", ta[-1:]),
                          "outcome": ("particle", [k % 4])})
        flown[name] = (res,)
    return bplots.plot_mission_trajectories(flown, mission, _obstacles()).figure, True


def _histogram():
    speeds = np.abs(RNG.normal(0.2, 0.25, 20000))
    return oplots.speed_histogram(speeds, max_speed=float(speeds.max())).figure, False


def _skill():
    lead = np.arange(0, 121, 3.0)
    skill = xr.Dataset({"rmse_mps": ("lead_h", 0.1 + 0.001 * lead),
                        "vector_correlation": ("lead_h", 1.7 - 0.008 * lead)},
                       coords={"lead_h": lead})
    axes = oplots.skill_by_lead(skill)
    axes[0].figure.suptitle("SYNTHETIC ocean: forecast error")
    return axes[0].figure, False


def _spectrum():
    t = np.arange(24 * 20)
    om = 2 * np.pi / 12.42
    pt = xr.Dataset({"u": ("time", np.cos(om * t) + 0.1 * RNG.normal(size=t.size)),
                     "v": ("time", np.sin(om * t) + 0.1 * RNG.normal(size=t.size))})
    ax = oplots.tidal_spectrum(pt, pt * 0.5)
    ax.set_title("SYNTHETIC: spectrum")
    return ax.figure, False


def _shares():
    summary = pd.DataFrame({"outcome": ["stranded", "left_region"] * 2,
                            "duration_days": [10, 10, 90, 90],
                            "share": [0.01, 0.003, 0.05, 0.02],
                            "ci_low": [0.005, 0.0, 0.04, 0.01],
                            "ci_high": [0.06, 0.04, 0.07, 0.055],
                            "paper_share": [0.006, 0.004, 0.06, 0.03]})
    ax = dplots.plot_shares(summary, title="Free floaters")
    ax.figure.tight_layout()
    return ax.figure, False


def _drift():
    drift = pd.DataFrame({"distance_km": RNG.uniform(0, 50, 30),
                          "path_km": RNG.uniform(0, 80, 30),
                          "days_to_strand": RNG.uniform(0, 10, 30)})
    axes = dplots.plot_drift_before_stranding(drift)
    axes[0].figure.suptitle("Stranded floaters", fontsize=10)
    axes[0].figure.tight_layout()
    return axes[0].figure, False


FIGURES = {"fig_outcome_maps": _outcome_maps, "fig_missions_map": _missions_map,
           "fig_table1_rates": _rates, "fig_example_trajectories": _trajectories,
           "ocean_speed_histogram": _histogram, "ocean_skill_by_lead": _skill,
           "ocean_tidal_spectrum": _spectrum, "stranding_shares": _shares,
           "stranding_drift": _drift}


@pytest.mark.parametrize("name", FIGURES)
def test_legends_hide_no_data(name):
    fig, tight = FIGURES[name]()
    try:
        assert legends.legends_of(fig), "the figure has its legend"
        assert legends.overlaps(fig, tight=tight) == []
    finally:
        plt.close(fig)


def test_overlap_check_flags_a_legend_inside_the_axes():
    # the control: the old placement (lower left, inside) is caught, as is a cut-off one
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1], label="data")
    ax.legend(loc="lower left")
    assert len(legends.overlaps(fig)) == 1
    ax.get_legend().remove()
    ax.legend(loc="upper left", bbox_to_anchor=(1.5, 1.0))
    assert legends.overlaps(fig, tight=False) == ["legend [data] outside the saved figure"]
    plt.close(fig)


def test_legend_beside_refuses_an_unknown_side():
    fig, ax = plt.subplots()
    with pytest.raises(ValueError, match="side must be one of"):
        legends.legend_beside(ax, side="inside")
    plt.close(fig)


def test_a_long_data_label_in_a_suptitle_is_wrapped_inside_the_figure():
    # a user's own file names (a deep temporary folder under pytest-xdist) ran the
    # forecast-skill title of notebook 04 out of the saved figure; the control is caught
    from strandrisk.plotting.maps import set_wrapped_suptitle

    label = ("Forecast skill, 1 forecasts: REAL hindcast " + "/tmp/a-user/deep/folder" * 8
             + "/copernicus_*.nc; forecasts hycom_fmrc/*.nc (persistence)")
    for wrap, expect in ((False, 1), (True, 0)):
        fig, axs = plt.subplots(1, 2, figsize=(10, 3.4))
        axs[0].plot([0, 1], [0, 1])
        if wrap:
            set_wrapped_suptitle(fig, label, fontsize=9)
        else:
            fig.suptitle(label, fontsize=9)
        fig.tight_layout()
        found = [o for o in legends.text_overlaps(fig, tight=False) if "outside the saved" in o]
        plt.close(fig)
        assert len(found) == expect, (wrap, found)
