"""Presets -> scenarios -> notebooks: how `make reproduce` runs the paper.

A preset (`presets`: read and checked before any work) names a `Scenario` (which
currents, obstacles, missions and controllers), and `run_pipeline` executes the
numbered notebooks with it headlessly (papermill), recording every product in
``figures/MANIFEST.md``. Imports every wing.
"""

from ..fields.exports import lazy

#: Public name -> the module of this wing that defines it, imported on first use
#: (`strandrisk.fields.exports`): the preset checks load no JAX, so a bad preset is
#: refused in well under a second.
_EXPORTS = {
    "PipelineError": "pipeline",
    "run_pipeline": "pipeline",
    "available_presets": "presets",
    "check_preset": "presets",
    "load_preset": "presets",
    "PresetError": "preset_keys",
    "Scenario": "scenario",
    "from_preset": "scenario",
}

__all__ = sorted(_EXPORTS)


__getattr__, __dir__ = lazy(__name__, _EXPORTS)
