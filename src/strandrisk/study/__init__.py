"""The paper's experiments: floaters, controllers, missions, benchmark and statistics.

Sec. IV: the free-floater stranding study (`stranding`), the six controllers plus
Hazard-MTR (`controllers`), the mission generator (`missions`), the resumable Dask
benchmark (`benchmark`, `cluster`), Table I and its one-sided tests (`stats`, `tables`)
and the hazard-zone trade-off (`hazard_study`). Imports every wing above `plotting`.
"""

from .benchmark import BenchmarkSettings, load_results, run_benchmark
from .controllers import CONTROLLERS, make_controller
from .missions import MissionSettings, generate_missions, load_missions
from .stats import outcome_table, paper_orderings, stranding_z_test, wilson_interval
from .stranding import StudySettings, run_study
from .tables import write_table_one

__all__ = [
    "CONTROLLERS", "BenchmarkSettings", "MissionSettings", "StudySettings",
    "generate_missions", "load_missions", "load_results", "make_controller",
    "outcome_table", "paper_orderings", "run_benchmark", "run_study", "stranding_z_test",
    "wilson_interval", "write_table_one",
]
