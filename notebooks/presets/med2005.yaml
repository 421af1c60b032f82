# Preset 'med2005': the whole study on 91 days of REAL currents, the Mediterranean in
# spring 2005 (CMEMS DUACS delayed-time L4 sea-surface height, embedded in data/, turned
# into surface geostrophic currents: no Ekman drift, no tides), with persistence
# forecasts (no real forecast archive is reachable). Products: figures/med2005/.
# One flat mapping; each key goes to every notebook that declares it.
# the pipeline
figures_subdir: med2005     # products go to figures/med2005/, never over the paper region's
notebooks: ["01", "02", "04", "05", "06", "08"]   # notebooks run (00 and 03 are about the synthetic ocean and an analytic jet)
# the case study: region, period and data (shared by 01, 02, 04-06)
region: [-5.75, 36.75, 30.25, 45.75]   # study region [lon_min, lon_max, lat_min, lat_max] deg, 2 cells inside the data
ssh_paths: data/cmems_med_adt_2005.nc  # the embedded real ADT (relative to the repository root)
period_start: "2005-04-01"  # missions end in this period, cut to the data (final times 04-11 .. 06-25)
period_end: "2005-06-30"
# 02_obstacles
resolution_deg: 0.125       # obstacle grid of the maps [deg]: the data's 1/8
study_resolution_deg: 0.125  # obstacle grid of the study and missions [deg]: the data's 1/8 (the HJ solves run on it; 1/12 would only interpolate the 1/8 currents)
threshold_m: -150.0         # obstacle = shallower than this [m] (the paper's)
switch_distance_km: 20.0    # distance of the safety switch [km] (the paper's)
dpi: 150                    # figure resolution [dots per inch]
# 04-06 missions, benchmark, statistics
mission_seed: 0             # mission generator seed
n_missions: 300             # missions (paper: 1146)
box_half_deg: 2.0           # half side of the mission box [deg]: 10 days at 0.1 m/s thrust plus Med drift (median 0.1 m/s) stay within ~1.7 deg
horizon_h: 240.0            # mission horizon T_max [h] (the paper's: fits 91 days with room for 75 days of final times)
ttr_min_h: 120.0            # true time-to-reach window at the start [h] (the paper's 5-9 days)
ttr_max_h: 216.0
skill_n_forecasts: 86       # persistence forecasts pooled for the skill by lead (all 86 whose 5 days the data cover)
n_workers: 2                # Dask LocalCluster workers (127.0.0.1)
scheduler: ""               # Dask scheduler address ("" = LocalCluster)
# 01_stranding_study
floater_seed: 0             # seed of the floaters' starts
n_floaters: 1000            # free floaters per duration (paper: 10,000)
durations_days: [10, 90]    # drift durations [days]: 10 (the paper's) and 90, the longest the 91 days allow
study_start: "2005-04-01T00:00"   # first start time
study_end: "2005-06-30T00:00"     # last time of the data: 10-day drifts start over 80 days, 90-day drifts on 04-01
start_span_days: 90.0       # upper bound of the start span [days] (cut per duration to fit study_end)
field_step_h: 24.0          # (files are read at their own daily step)
traj_step_h: 12.0           # saved trajectory step [h]
rate_bin_deg: 2.0           # bin of the stranding-rate map [deg]
n_examples: 12              # stranded trajectories shown
# 08_sensitivity: the forecast error over persistence and the feasibility of the starts
sens_n_missions: 300         # missions per mission set
sens_factors: ["forecast_error", "feasibility"]   # factors varied (no tides in the data)
sens_scales: [0.0, 1.0, 2.0, 4.0]   # forecast error scales s over persistence (1: persistence)
sens_controllers: ["MTR", "Switch-MTR", "SmallDist-MTR", "MTR-no-Obs", "Floating"]   # controllers flown at every level
sens_skill_n_forecasts: 20   # persistence forecasts pooled per scale for the skill
sens_skill_n_forecasts_71h: 80   # forecasts pooled per scale for the correlation at 71 h (that lead only)
sens_refine: 2              # grid refinement of the perfect-forecast check
sens_n_explained: 6         # perfect-forecast strandings flown again and shown
