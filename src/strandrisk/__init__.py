"""strandrisk: stranding risk for underactuated vessels in ocean currents.

HJ multi-time reachability with obstacles (Doering et al.), a synthetic ocean
calibrated to the paper's forecast errors, a JAX particle/vessel simulator and the
closed-loop controller benchmark.
"""

__version__ = "0.1.0"

from .fields import paths as _paths  # noqa: E402

_paths.use_compilation_cache()  # shared by the kernels and workers this starts (issue 23)
