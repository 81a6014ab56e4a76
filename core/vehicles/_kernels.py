"""The vehicles' compiled kernels, the road's cubic cells and the tyre patch's element integrals
(:mod:`core.vehicles._jit`): their ahead-of-time build when it is current, else numba's (see
:mod:`core._compiled`)."""
from __future__ import annotations

from .. import _compiled


def _source():
    from . import _jit  # numba: only when a kernel is not in a current build

    return _jit


__getattr__ = _compiled.install(globals(), _source)
