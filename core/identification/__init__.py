"""Identification of axle loads from bridge responses (Deng & Cai's method, B-WIM, and better).

The package is split by concept:

:mod:`~core.identification.inputs`
    What an identification is given: the settings, the measurements and the linear problem
    ``R = H F`` a strategy solves (plain data).
:mod:`~core.identification.problem`
    Noise on simulated records and building ``R = H F`` with the bridge's own inertia and damping
    response subtracted.
:mod:`~core.identification.registry`
    The :class:`Strategy` interface and the registry of methods by name.
:mod:`~core.identification.per_step`, :mod:`~core.identification.moses`, :mod:`~core.identification.crossing`
    The built-in strategies: ``"paper"`` (per-step Tikhonov, the paper's eqs. 25–27), ``"moses"``
    (static axle weights, conventional B-WIM) and ``"crossing"`` (the whole crossing at once,
    smoothed in time; this project's method).
:mod:`~core.identification.conditioning`, :mod:`~core.identification.residual`
    How well posed the problem is, and how well the identified loads explain the records.
:mod:`~core.identification.solve`
    :func:`identify`, the one entry point.

The package needs no integrator: it imports the foundation, ``core.vehicles`` (where the axles are
over time: :class:`~core.vehicles.kinematics.AxlePath`), ``core.bridge`` and ``core.responses``
(influence surfaces, modal responses), never ``core.simulation`` (a test checks). Its compiled
kernels are in :mod:`core.identification._kernels`.
"""
# The built-in strategies register themselves on import, in this order (the order of the method list).
from . import per_step, moses, crossing  # noqa: E402,F401  isort: skip
from .inputs import INERTIA, RESPONSES, IdentificationSettings, Measurements, NoiseSpec, Problem
from .problem import add_noise, build_problem, estimate_modal_acceleration, measurements_from_simulation
from .registry import (REGULARIZATION_RULES, Regularization, Solution, Strategy, describe_strategies, get_strategy,
    register, strategy_names)
from .solve import AxleIdentification, IdentificationResult, identify

__all__ = [
    "AxleIdentification", "IdentificationResult", "IdentificationSettings", "INERTIA", "Measurements",
    "NoiseSpec", "Problem", "REGULARIZATION_RULES", "RESPONSES", "Regularization", "Solution", "Strategy",
    "add_noise", "build_problem", "describe_strategies", "estimate_modal_acceleration",
    "get_strategy", "identify", "measurements_from_simulation", "register", "strategy_names",
]
