"""Presets -> scenarios -> notebooks: how `make reproduce` runs the paper.

A preset (`presets`: read and checked before any work) names a `Scenario` (which
currents, obstacles, missions and controllers), and `run_pipeline` executes the
numbered notebooks with it headlessly (papermill), recording every product in
``figures/MANIFEST.md``. Imports every wing.
"""

import importlib

#: Public name -> the module of this wing that defines it. Imported on first use:
#: the preset checks (`presets`, `preset_keys`) load no JAX, so a bad preset is refused in well
#: under a second.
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


def __getattr__(name):
    if name in _EXPORTS:
        value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
