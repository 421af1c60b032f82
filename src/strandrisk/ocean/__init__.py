"""The synthetic and analytic oceans, and how their forecasts err.

No real North-East Pacific archive can be had offline, so `SyntheticOcean` builds a
truth over the paper's region and year (mean flow, mesoscale eddies, wind drift, tides)
and forecasts whose errors are calibrated to the paper's (Sec. IV-A: RMSE, vector
correlation, separation by lead time; `calibration`). `analytic` holds the flows with
closed-form trajectories, `jet_scenario` a jet past an island chain. Imports
`strandrisk.fields` and `strandrisk.sim`.
"""

from .jet_scenario import JetScenario
from .synthetic import OceanSettings, SyntheticOcean

__all__ = ["JetScenario", "OceanSettings", "SyntheticOcean"]
