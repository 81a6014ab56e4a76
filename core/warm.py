"""Compile every kernel of the engine once (at install time), so that no run pays numba's compilation.

Each package keeps its compiled kernels beside the code that calls them (``core/<package>/_kernels.py``
and the field kernels of :mod:`core.bridge.hermite` and :mod:`core.vehicles.contact`), with a
``warm_up()`` that runs them on a tiny problem; numba then caches the machine code on disk.
"""
from __future__ import annotations

import importlib

#: The modules whose ``warm_up()`` compiles the engine's kernels, lowest package first.
KERNEL_MODULES = ("core.vehicles._kernels", "core.bridge._kernels", "core.simulation._kernels",
                  "core.identification._kernels")


def warm_up() -> None:
    """Compile (and cache on disk) every compiled kernel of the engine."""
    for name in KERNEL_MODULES:
        importlib.import_module(name).warm_up()
