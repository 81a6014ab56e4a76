"""The bridge models' compiled kernels, the beam's sine series and the Hermite fields along lines
(:mod:`core.bridge._jit`): their ahead-of-time build when it is current, else numba's (see
:mod:`core._compiled`)."""
from __future__ import annotations

from .. import _compiled


def _source():
    from . import _jit  # numba: only when a kernel is not in a current build

    return _jit


__getattr__ = _compiled.install(globals(), _source)
