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
# 03_hj_analytical_demo
hj_resolution_deg: 0.05       # grid of the analytical demo [deg]
hj_n_starts: 6              # random starts per controller [-]
hj_jet_speed_mps: 0.5       # jet speed (5x the thrust) [m/s]
u_max_mps: 0.1              # vessel thrust [m/s]
hj_horizon_h: 72.0          # demo horizon [h]
hj_seed: 0                  # seed of the demo's starts
# 00_ocean
ocean_region: [-125.0, -117.0, 28.0, 36.0]   # box of the calibration [lon_min, lon_max, lat_min, lat_max] deg
ocean_n_forecasts: 1          # whole forecasts pooled for the skill by lead (RMSE)
ocean_n_forecasts_71h: 2   # forecasts at 71 h pooled for the correlations and scales
ocean_n_shelf_forecasts: 1    # forecasts for the shelf tidal share
ocean_max_speed_days: 5       # days searched for the maximum speed
ocean_max_speed_step_h: 24.0     # sampling step of that search [h]
ocean_spectrum_days: 6        # length of the tidal spectrum series [days]
ocean_n_drifters: 20           # drifters for the separation by lead
# 01_stranding_study
floater_seed: 0             # seed of the floaters' starts
n_floaters: 100             # free floaters (paper: 10,000)
durations_days: [2, 5]        # drift durations [days] (paper: 10 and 90)
start_span_days: 3.0       # start times uniform over this span of 2022 [days]
field_step_h: 6.0           # hindcast sampling step fed to the simulator [h]
traj_step_h: 6.0            # saved trajectory step [h]
rate_bin_deg: 2.5           # bin of the stranding-rate map [deg]
n_examples: 6             # stranded trajectories shown
# real archives for notebooks 04-05 and `strandrisk benchmark` ("" = synthetic ocean)
hindcast_paths: ""          # glob of hindcast files (truth), e.g. Copernicus
forecast_dir: ""            # folder of one-file-per-run forecasts, e.g. HYCOM FMRC
# 07_hazard_zones
hz_map_resolution_deg: 0.25   # grid of the region-wide hazard maps [deg]
hz_lane_half_width_km: 10.0   # half width of the lane band [km]
hz_box: [-122.0, -120.0, 33.0, 34.6]   # demo box [lon_min, lon_max, lat_min, lat_max] deg
hz_start: "2022-03-01T00"   # start of the demo horizon (UTC)
hz_horizon_h: 48.0   # demo horizon [h]
hz_target: [-121.5, 33.8, 0.1]   # demo target [lon, lat, radius deg]
hz_weights: [0.0, 4.0]   # hazard weights flown in the demo [-]
hz_n_starts: 4   # starts flown per weight [-]
hz_ttr_min_h: 12.0   # starts: shortest plain time-to-reach [h]
hz_ttr_max_h: 36.0   # starts: longest plain time-to-reach [h]
hz_seed: 0   # seed of the starts [-]
hz_starts_meet_hazard: false   # demo starts only where the straight route to the target meets a lane [-]
hz_ship_radius_km: 15.0   # radius of the ship's exclusion zone [km]
hz_bench_missions: 1   # hazard missions kept [-]
hz_bench_max_draws: 6   # missions drawn at most to find them [-]
hz_bench_controllers: ["MTR", "Hazard-MTR-w5"]   # controllers flown [-]
# 08_sensitivity (tiny: seconds per level)
sens_n_missions: 2          # missions per mission set
sens_factors: ["forecast_error", "tides", "mission_length", "feasibility", "shore_distance"]   # factors varied
sens_scales: [0.0, 1.0]     # forecast error scales s
sens_controllers: ["MTR", "MTR-no-Obs"]   # controllers flown at every level
sens_short_horizon_h: 30.0  # the other mission length [h] (Wiggert et al.: 150)
sens_short_ttr_h: [6.0, 24.0]   # its time-to-reach window [h] (Wiggert et al.: 20-120)
sens_shore_min_deg: 0.5     # the other shore distance [deg] (1 in the default)
sens_skill_n_forecasts: 1   # forecasts pooled per scale for the skill
sens_skill_n_forecasts_71h: 2   # forecasts pooled per scale for the correlation at 71 h (that lead only)
sens_refine: 2              # grid refinement of the perfect-forecast check
sens_n_explained: 1         # perfect-forecast strandings flown again
