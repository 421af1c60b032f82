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
n_missions: 60              # missions (paper: 1146)
box_half_deg: 3.0           # half side of the mission box [deg]
horizon_h: 240.0            # mission horizon T_max [h]
ttr_min_h: 120.0            # true time-to-reach window at the start [h]
ttr_max_h: 216.0
n_workers: 2                # Dask LocalCluster workers (127.0.0.1)
scheduler: ""               # Dask scheduler address ("" = LocalCluster)
# 03_hj_analytical_demo
hj_resolution_deg: 0.025       # grid of the analytical demo [deg]
hj_n_starts: 24              # random starts per controller [-]
hj_jet_speed_mps: 0.5       # jet speed (5x the thrust) [m/s]
u_max_mps: 0.1              # vessel thrust [m/s]
hj_horizon_h: 72.0          # demo horizon [h]
hj_seed: 0                  # seed of the demo's starts
# 00_ocean
ocean_region: [-160.0, -105.0, 15.0, 40.0]   # box of the calibration [lon_min, lon_max, lat_min, lat_max] deg
ocean_n_forecasts: 16          # whole forecasts pooled for the skill by lead (RMSE)
ocean_n_forecasts_71h: 120   # forecasts at 71 h pooled for the correlations and scales
ocean_n_shelf_forecasts: 4    # forecasts for the shelf tidal share
ocean_max_speed_days: 365       # days searched for the maximum speed
ocean_max_speed_step_h: 3.0     # sampling step of that search [h]
ocean_spectrum_days: 30        # length of the tidal spectrum series [days]
ocean_n_drifters: 200           # drifters for the separation by lead
# 01_stranding_study
floater_seed: 0             # seed of the floaters' starts
n_floaters: 1000             # free floaters (paper: 10,000)
durations_days: [10, 90]        # drift durations [days] (paper: 10 and 90)
start_span_days: 365.0       # start times uniform over this span of 2022 [days]
field_step_h: 3.0           # hindcast sampling step fed to the simulator [h]
traj_step_h: 12.0            # saved trajectory step [h]
rate_bin_deg: 2.5           # bin of the stranding-rate map [deg]
n_examples: 12             # stranded trajectories shown
# real archives for notebooks 04-05 and `strandrisk benchmark` ("" = synthetic ocean)
hindcast_paths: ""          # glob of hindcast files (truth), e.g. Copernicus
forecast_dir: ""            # folder of one-file-per-run forecasts, e.g. HYCOM FMRC
# 07_hazard_zones
hz_map_resolution_deg: 0.083333333333   # grid of the region-wide hazard maps [deg]
hz_lane_half_width_km: 10.0   # half width of the lane band [km]
hz_box: [-122.5, -119.5, 32.5, 35.0]   # demo box [lon_min, lon_max, lat_min, lat_max] deg
hz_start: "2022-03-01T00"   # start of the demo horizon (UTC)
hz_horizon_h: 96.0   # demo horizon [h]
hz_target: [-121.3, 33.3, 0.1]   # demo target [lon, lat, radius deg]: just north of a lane, so the crossing starts must meet it
hz_weights: [0.0, 0.5, 1.0, 2.0, 5.0]   # hazard weights flown in the demo [-]
hz_n_starts: 12   # starts flown per weight [-]
hz_ttr_min_h: 24.0   # starts: shortest plain time-to-reach [h]
hz_ttr_max_h: 90.0   # starts: longest plain time-to-reach [h]
hz_seed: 0   # seed of the starts [-]
hz_starts_meet_hazard: true   # demo starts only where the straight route to the target meets a lane [-]
hz_ship_radius_km: 15.0   # radius of the ship's exclusion zone [km]
hz_bench_missions: 20   # hazard missions kept [-]
hz_bench_max_draws: 100   # missions drawn at most to find them [-]
hz_bench_controllers: ["Floating", "MTR-no-Obs", "Switch-MTR-no-Obs", "MTR", "Switch-MTR", "SmallDist-MTR", "Hazard-MTR-w0.5", "Hazard-MTR-w1", "Hazard-MTR-w2", "Hazard-MTR-w5"]   # controllers flown [-]
# 08_sensitivity (one factor at a time; within 15 min here)
sens_n_missions: 60         # missions per mission set: the paper-setting set is notebook 04's 60 (sensitivity preset: 300)
sens_factors: ["forecast_error", "tides", "mission_length", "feasibility", "shore_distance"]   # factors varied
sens_scales: [0.0, 0.5, 1.0, 2.0]   # forecast error scales s (1: the synthetic forecasts; the sensitivity preset adds 1.5)
sens_controllers: ["MTR", "Switch-MTR", "MTR-no-Obs", "Floating"]   # controllers flown at every level
sens_short_horizon_h: 150.0  # the other mission length [h] (Wiggert et al., CDC 2022)
sens_short_ttr_h: [20.0, 120.0]   # its time-to-reach window [h]
sens_shore_min_deg: 1.0     # the other shore distance: targets at least this far from obstacles [deg]
sens_skill_n_forecasts: 4   # forecasts pooled per scale for the skill (whole region)
sens_skill_n_forecasts_71h: 60   # forecasts pooled per scale for the correlation at 71 h (that lead only)
sens_refine: 2              # grid refinement of the perfect-forecast check
sens_n_explained: 6         # perfect-forecast strandings flown again and shown
