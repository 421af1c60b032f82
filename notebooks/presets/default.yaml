# Preset 'default': what `make reproduce` runs (the whole pipeline in well under an hour
# on 2 cores). One flat mapping; each key goes to every notebook that declares it.
# 02_obstacles
resolution_deg: 0.0833333333333333  # obstacle grid [deg] (paper: 1/12)
threshold_m: -150.0         # obstacle = shallower than this [m]
switch_distance_km: 20.0    # distance of the safety switch [km]
dpi: 150                    # figure resolution [dots per inch]
# 04-06 missions, benchmark, statistics
ocean_seed: 0               # synthetic ocean seed
mission_seed: 0             # mission generator seed
n_missions: 30              # missions (paper: 1146)
box_half_deg: 3.0           # half side of the mission box [deg]
horizon_h: 240.0            # mission horizon T_max [h]
ttr_min_h: 120.0            # true time-to-reach window at the start [h]
ttr_max_h: 216.0
n_workers: 2                # Dask LocalCluster workers (127.0.0.1)
scheduler: ""               # Dask scheduler address ("" = LocalCluster)
