"""A wing's public names, imported on first use (PEP 562).

`strandrisk.fields` and `strandrisk.repro` export their names this way, so that
importing the wing (as the command line does) loads no xarray or JAX until a name is
used: a bad preset is refused in well under a second.
"""

from __future__ import annotations

import importlib


def lazy(package: str, exports: dict[str, str]):
    """``(__getattr__, __dir__)`` for ``package``, whose public names load on first use.

    ``exports`` maps each public name to the module of the package that defines it.
    """

    def getattr_(name):
        if name in exports:
            value = getattr(importlib.import_module(f".{exports[name]}", package), name)
            globals_ = importlib.import_module(package).__dict__
            globals_[name] = value
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def dir_():
        return sorted(set(importlib.import_module(package).__dict__) | set(exports))

    return getattr_, dir_
