# Preset 'paper': full scale (10,000 floaters, 1146 missions); fans out over Dask.
# One flat mapping; each key goes to every notebook that declares it.
# the pipeline
notebooks: ["00", "01", "02", "03", "04", "05", "06", "07"]   # the paper's figures; the sensitivity study (08) is the `sensitivity` preset
# 02_obstacles
resolution_deg: 0.0833333333333333  # obstacle grid [deg]
threshold_m: -150.0         # obstacle = shallower than this [m]
switch_distance_km: 20.0    # distance of the safety switch [km]
dpi: 200                    # figure resolution [dots per inch]
# 04-06 missions, benchmark, statistics
ocean_seed: 0               # synthetic ocean seed
mission_seed: 0             # mission generator seed
n_missions: 1146            # missions (paper: 1146)
box_half_deg: 3.0           # half side of the mission box [deg]
horizon_h: 240.0            # mission horizon T_max [h]
ttr_min_h: 120.0            # true time-to-reach window at the start [h]
ttr_max_h: 216.0
n_workers: 2                # Dask LocalCluster workers; or set scheduler
scheduler: ""               # e.g. tcp://127.0.0.1:8786 for a running cluster
# 03_hj_analytical_demo
hj_resolution_deg: 0.0125       # grid of the analytical demo [deg]
hj_n_starts: 100              # random starts per controller [-]
hj_jet_speed_mps: 0.5       # jet speed (5x the thrust) [m/s]
u_max_mps: 0.1              # vessel thrust [m/s]
hj_horizon_h: 72.0          # demo horizon [h]
hj_seed: 0                  # seed of the demo's starts
# 00_ocean
ocean_region: [-160.0, -105.0, 15.0, 40.0]   # box of the calibration [lon_min, lon_max, lat_min, lat_max] deg
ocean_n_forecasts: 52          # whole forecasts pooled for the skill by lead (RMSE)
ocean_n_forecasts_71h: 360   # forecasts at 71 h pooled for the correlations and scales
ocean_n_shelf_forecasts: 12    # forecasts for the shelf tidal share
ocean_max_speed_days: 365       # days searched for the maximum speed
ocean_max_speed_step_h: 1.0     # sampling step of that search [h]
ocean_spectrum_days: 60        # length of the tidal spectrum series [days]
ocean_n_drifters: 1000           # drifters for the separation by lead
# 01_stranding_study
floater_seed: 0             # seed of the floaters' starts
n_floaters: 10000             # free floaters (paper: 10,000)
durations_days: [10, 90]        # drift durations [days] (paper: 10 and 90)
start_span_days: 365.0       # start times uniform over this span of 2022 [days]
field_step_h: 1.0           # hindcast sampling step fed to the simulator [h]
traj_step_h: 12.0            # saved trajectory step [h]
rate_bin_deg: 2.5           # bin of the stranding-rate map [deg]
n_examples: 12             # stranded trajectories shown
# real archives for notebooks 04-05 and `strandrisk benchmark` ("" = synthetic ocean)
hindcast_paths: ""          # glob of hindcast files (truth), e.g. Copernicus
forecast_dir: ""            # folder of one-file-per-run forecasts, e.g. HYCOM FMRC
# 07_hazard_zones
hz_map_resolution_deg: 0.083333333333   # grid of the region-wide hazard maps [deg]
hz_lane_half_width_km: 10.0   # half width of the lane band [km]
hz_box: [-123.0, -118.0, 31.5, 35.5]   # demo box [lon_min, lon_max, lat_min, lat_max] deg
hz_start: "2022-03-01T00"   # start of the demo horizon (UTC)
hz_horizon_h: 120.0   # demo horizon [h]
hz_target: [-121.3, 33.3, 0.1]   # demo target [lon, lat, radius deg]: just north of a lane, so the crossing starts must meet it
hz_weights: [0.0, 0.5, 1.0, 2.0, 5.0]   # hazard weights flown in the demo [-]
hz_n_starts: 50   # starts flown per weight [-]
hz_ttr_min_h: 24.0   # starts: shortest plain time-to-reach [h]
hz_ttr_max_h: 110.0   # starts: longest plain time-to-reach [h]
hz_seed: 0   # seed of the starts [-]
hz_starts_meet_hazard: true   # demo starts only where the straight route to the target meets a lane [-]
hz_ship_radius_km: 15.0   # radius of the ship's exclusion zone [km]
hz_bench_missions: 300   # hazard missions kept [-]
hz_bench_max_draws: 1146   # missions drawn at most to find them [-]
hz_bench_controllers: ["Floating", "MTR-no-Obs", "Switch-MTR-no-Obs", "MTR", "Switch-MTR", "SmallDist-MTR", "Hazard-MTR-w0.5", "Hazard-MTR-w1", "Hazard-MTR-w2", "Hazard-MTR-w5"]   # controllers flown [-]
