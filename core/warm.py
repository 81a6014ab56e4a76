"""Compile every kernel of the engine once (at install time), so that no run pays numba's compilation,
and most runs not even numba's import.

Each package keeps the numba source of its kernels beside the code that calls them
(``core/<package>/_jit.py``, used through the package's ``_kernels`` façade), with a ``warm_up()``
that runs them on a tiny problem: numba then caches the machine code on disk. :func:`warm_up` also
builds each package's ahead-of-time module (:mod:`core._compiled`), which a run loads without
importing numba (~0.7 s of a one-case run's start-up).
"""
from __future__ import annotations

import importlib
import logging

from . import _compiled

#: The numba sources of the engine's kernels, lowest package first.
JIT_MODULES = ("core.vehicles._jit", "core.bridge._jit", "core.simulation._jit", "core.identification._jit")

logger = logging.getLogger(__name__)


def warm_up(ahead_of_time: bool = True) -> None:
    """Compile (and cache on disk) every compiled kernel of the engine and, with ``ahead_of_time``,
    build the packages' ahead-of-time modules that are not current (~1–2 min the first time; none
    is rebuilt while its source is unchanged).

    A build that cannot be made (no C compiler, ``numba.pycc`` gone from numba) logs one warning
    and leaves that package on numba's cache: the same numbers, ~0.7 s more start-up per process.
    """
    modules = [importlib.import_module(name) for name in JIT_MODULES]
    for module in modules:
        module.warm_up()
    if not ahead_of_time:
        return
    stale = [module for module in modules if not _compiled.is_current(module)]
    if not stale:
        return
    failed = []
    missing = _compiled.missing_toolchain()
    if missing:
        failed.append(missing)
    else:
        for module in stale:
            try:
                _compiled.build(module)
            except Exception as exc:  # noqa: BLE001 - any failure only means the JIT path
                failed.append(f"{module.__name__}: {type(exc).__name__}: {exc}")
    if failed:
        logger.warning("ahead-of-time kernels not built, numba's cache serves them instead (the same "
                       "numbers, ~0.7 s more start-up per process): %s", "; ".join(failed))
