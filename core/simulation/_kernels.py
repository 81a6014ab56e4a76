"""The solver's compiled step loops (:mod:`core.simulation._jit`): their ahead-of-time build when it
is current, else numba's (see :mod:`core._compiled`). Names are looked up here at call time, so a
test may replace one."""
from __future__ import annotations

from .. import _compiled


def _source():
    from . import _jit  # numba: only when a kernel is not in a current build

    return _jit


__getattr__ = _compiled.install(globals(), _source)
