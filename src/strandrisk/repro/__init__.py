"""Presets -> scenarios -> notebooks: how `make reproduce` runs the paper.

A preset (`presets`: read and checked before any work) names a `Scenario` (which
currents, obstacles, missions and controllers), and `run_pipeline` executes the
numbered notebooks with it headlessly (papermill), recording every product in
``figures/MANIFEST.md``. Imports every wing.
"""

from .pipeline import PipelineError, run_pipeline
from .presets import available_presets, check_preset, load_preset
from .scenario import Scenario, from_preset

__all__ = [
    "PipelineError", "Scenario", "available_presets", "check_preset", "from_preset",
    "load_preset", "run_pipeline",
]
