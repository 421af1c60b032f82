# Preset 'sensitivity': the full-scale sweep of notebook 08 (issue 22), on the synthetic
# ocean of the paper's region: 300 missions per mission set, every level on Dask, each a
# resumable benchmark store. Not part of `paper`. Products: figures/sensitivity/.
# One flat mapping; each key goes to every notebook that declares it.
# the pipeline
figures_subdir: sensitivity  # products go to figures/sensitivity/
notebooks: ["08"]           # only the sensitivity study
# missions at the paper's setting
ocean_seed: 0               # synthetic ocean seed
mission_seed: 0             # mission generator seed (the same missions as `paper` and `default`, as far as they go)
box_half_deg: 3.0           # half side of the mission box [deg]
horizon_h: 240.0            # mission horizon T_max [h]
ttr_min_h: 120.0            # true time-to-reach window at the start [h] (the paper's 5-9 days)
ttr_max_h: 216.0
n_workers: 2                # Dask LocalCluster workers (127.0.0.1)
scheduler: ""               # Dask scheduler address ("" = LocalCluster)
# 08_sensitivity
sens_n_missions: 300        # missions per mission set
sens_factors: ["forecast_error", "tides", "mission_length", "feasibility", "shore_distance"]   # factors varied
sens_scales: [0.0, 0.5, 1.0, 1.5, 2.0]   # forecast error scales s (1: the synthetic forecasts)
sens_controllers: ["MTR", "Switch-MTR", "MTR-no-Obs", "Floating"]   # controllers flown at every level
sens_short_horizon_h: 150.0  # the other mission length [h] (Wiggert et al., CDC 2022)
sens_short_ttr_h: [20.0, 120.0]   # its time-to-reach window [h]
sens_shore_min_deg: 1.0     # the other shore distance: targets at least this far from obstacles [deg]
sens_skill_n_forecasts: 8   # forecasts pooled per scale for the skill (whole region)
sens_skill_n_forecasts_71h: 120   # forecasts pooled per scale for the correlation at 71 h (that lead only)
sens_refine: 2              # grid refinement of the perfect-forecast check
sens_n_explained: 9         # perfect-forecast strandings flown again and shown
