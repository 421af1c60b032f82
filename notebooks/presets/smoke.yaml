# Preset 'smoke': tiny, for the tests (every notebook end to end in minutes).
# One flat mapping; each key goes to every notebook whose parameters cell declares it.
# 02_obstacles
resolution_deg: 0.25        # obstacle grid of the maps [deg]
threshold_m: -150.0         # obstacle = shallower than this [m]
switch_distance_km: 20.0    # distance of the safety switch [km]
dpi: 60                     # figure resolution [dots per inch]
# 04-06 missions, benchmark, statistics
ocean_seed: 0               # synthetic ocean seed
mission_seed: 0             # mission generator seed
n_missions: 2               # missions (paper: 1146)
box_half_deg: 1.0           # half side of the mission box [deg]
horizon_h: 48.0             # mission horizon T_max [h] (paper: 240)
ttr_min_h: 12.0             # true time-to-reach window at the start [h] (paper: 120)
ttr_max_h: 40.0             #   (paper: 216)
n_workers: 0                # Dask workers; 0 = in the notebook's process
scheduler: ""               # Dask scheduler address ("" = none)
