"""Identification strategies: one small interface, registered by name.

A strategy turns the linear problem ``R = H F`` of a crossing (:class:`~core.identification.problem.Problem`)
into axle-load histories. Adding a method is one module that subclasses :class:`Strategy` and
decorates it with :func:`register`; the case-file schema's method list, the API's description of it
and the dashboard's choices all read :func:`strategy_names` / :func:`describe_strategies`, so no
other file changes.

>>> from core.identification import strategy_names
>>> strategy_names()
('paper', 'moses', 'crossing')
"""
from __future__ import annotations

import abc
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..errors import CaseError

if TYPE_CHECKING:  # only for annotations: the problem module imports this one
    from .inputs import IdentificationSettings, Problem

__all__ = ["REGULARIZATION_RULES", "Regularization", "Solution", "Strategy", "describe_strategies",
           "get_strategy", "register", "strategy_names", "unregister"]

#: Rules that choose a regularisation weight from the data ("auto" = "gcv").
REGULARIZATION_RULES = ("auto", "gcv", "lcurve")


@dataclass(frozen=True)
class Regularization:
    """The regularisation a strategy applied, with how it was chosen and what the number weighs.

    Attributes
    ----------
    value : float
        The dimensionless weight used (0 when the strategy uses none).
    rule : {"given", "gcv", "lcurve", "none"}
        "given": the number in the settings; "gcv" / "lcurve": chosen from the data by generalised
        cross-validation or the L-curve's corner ("auto" is reported as "gcv"); "none": the strategy
        is not regularised.
    meaning : str
        What ``value`` multiplies, in words (the strategy's :attr:`Strategy.regularization_meaning`).
    """

    value: float
    rule: str
    meaning: str

    def to_dict(self) -> dict:
        return {"value": float(self.value), "rule": self.rule, "meaning": self.meaning}


def applied_rule(requested) -> str:
    """The rule name reported for a requested ``regularization`` setting (a number is "given")."""
    if isinstance(requested, str):
        return "gcv" if requested == "auto" else requested
    return "given"


@dataclass(frozen=True)
class Solution:
    """What a strategy returns.

    Attributes
    ----------
    forces_n : ndarray (n_t, n_axles)
        Axle loads (N); NaN where an axle is not on the span.
    static_weights_n : ndarray (n_axles,) or None
        One constant weight per axle (N), for the strategies that estimate one.
    regularization : Regularization
    """

    forces_n: np.ndarray
    static_weights_n: np.ndarray | None
    regularization: Regularization


class Strategy(abc.ABC):
    """An identification method: the linear problem in, axle loads out.

    Class attributes
    ----------------
    name : str
        The case file's ``identification.method`` value.
    summary : str
        One line for the schema and the dashboard.
    needs_determined : bool
        The method needs at least as many stations as axles on the span at once (checked before
        :meth:`solve`).
    solves_each_step : bool
        The method solves each time step on its own, so the conditioning of each step's matrix is
        what its errors depend on (:mod:`core.identification.conditioning`).
    gives_static_weights : bool
        :attr:`Solution.static_weights_n` is filled (gross weights, COST 323 classes).
    regularized : bool
        The method takes a regularisation weight or rule (``identification.regularization``).
    regularization_meaning : str
        What the regularisation weight multiplies (reported with every result).
    """

    name: ClassVar[str]
    summary: ClassVar[str]
    needs_determined: ClassVar[bool] = True
    solves_each_step: ClassVar[bool] = False
    gives_static_weights: ClassVar[bool] = False
    regularized: ClassVar[bool] = True
    regularization_meaning: ClassVar[str] = ""

    def default_damping(self, settings: IdentificationSettings) -> bool:
        """Whether the bridge's damping-force response is subtracted when the settings leave it open.

        Default: whenever an inertia term is used.
        """
        return settings.inertia != "none"

    @abc.abstractmethod
    def solve(self, problem: Problem, settings: IdentificationSettings) -> Solution:
        """Axle loads of ``problem`` (scaled so that ``F`` is in newtons, see ``Problem``)."""

    def regularization(self, value: float, requested) -> Regularization:
        """The :class:`Regularization` record of a solve that used ``value`` for ``requested``."""
        if not self.regularized:
            return Regularization(0.0, "none", self.regularization_meaning)
        return Regularization(float(value), applied_rule(requested), self.regularization_meaning)


_REGISTRY: dict[str, Strategy] = {}


def register(cls: type[Strategy]) -> type[Strategy]:
    """Class decorator: make a strategy available under its ``name`` (registration order is kept)."""
    if not (isinstance(cls, type) and issubclass(cls, Strategy)):
        raise TypeError(f"register() takes a Strategy subclass, got {cls!r}")
    name = cls.name
    if name in _REGISTRY and type(_REGISTRY[name]) is not cls:
        raise ValueError(f"an identification strategy named {name!r} is already registered")
    _REGISTRY[name] = cls()
    return cls


def unregister(name: str) -> None:
    """Remove a registered strategy (a plug-in's, in its tests)."""
    _REGISTRY.pop(name, None)


def strategy_names() -> tuple[str, ...]:
    """Names of the registered strategies, in registration order."""
    return tuple(_REGISTRY)


def get_strategy(name: str) -> Strategy:
    """The registered strategy called ``name``; a :class:`CaseError` naming the known ones otherwise."""
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise CaseError("identification.method", f"must be one of {tuple(_REGISTRY)}, got {name!r}") from None


def describe_strategies() -> list[dict]:
    """Every strategy's name, summary and capabilities, as JSON-ready data (for the schema and UI)."""
    return [{"name": s.name, "summary": s.summary, "needs_determined": s.needs_determined,
             "gives_static_weights": s.gives_static_weights, "regularized": s.regularized,
             "regularization_meaning": s.regularization_meaning} for s in _REGISTRY.values()]
