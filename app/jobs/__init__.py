"""The kinds of job the service runs, one module each, registered by name (:mod:`.base`).

A new kind is one module here (a :class:`JobKind` subclass decorated with :func:`register`, and
its work as a top-level function) and one import line below: the import registers it.
"""
from __future__ import annotations

from .base import JobKind, register, registered
from . import simulation, identify, sweep, calibration, study, table2  # noqa: E402,F401 - each registers its kind
from . import stream, stream_study, wim  # noqa: E402,F401 - each registers its kind

__all__ = ["JobKind", "register", "registered"]
