"""Moving particles and vessels through currents (the paper's Eq. 1).

`simulate` advances free floaters and controlled vessels through a currents Dataset
(JAX, or a numba engine for floaters), marking arrival, stranding and leaving the
region per particle. Imports only `strandrisk.fields`.
"""

from .simulation import Controller, Floating, simulate

__all__ = ["Controller", "Floating", "simulate"]
