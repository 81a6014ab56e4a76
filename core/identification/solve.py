"""The identification entry point: settings in, one registered strategy, axle loads out."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ..bridge.base import ModalModel
from ..errors import CaseError
from ..vehicles.kinematics import AxlePath
from ..responses.stations import Station
from .conditioning import Conditioning, measure, warnings_for
from .inputs import IdentificationSettings, Measurements
from .layout import accelerometer_warning
from .problem import build_problem, check_determined, check_settings, resolved_influence
from .registry import Regularization, get_strategy
from .residual import Residual, residual_of, residual_warning
from .uncertainty import LazyCovariance, band_std, bias_scale, groups_of

__all__ = ["AUTO_MARGIN", "AxleIdentification", "IdentificationResult", "identify"]

#: ``influence="auto"`` leaves the static surface only for the modal one when that leaves a residual at
#: least this share smaller (records made by few modes without their static part, for instance).
AUTO_MARGIN = 0.2


@dataclass(frozen=True)
class AxleIdentification:
    """One axle's identified load history and, for strategies that give one, its static weight."""

    vehicle: int
    axle: int
    identified_force_n: np.ndarray  # NaN where the axle is off the span
    static_weight_n: float | None = None


@dataclass(frozen=True)
class IdentificationResult:
    """The identified loads of a crossing.

    Attributes
    ----------
    axles : list of AxleIdentification
        In the order of the axle paths given to :func:`identify`.
    method : str
        The strategy's name.
    regularization : Regularization
        The weight used, the rule that chose it and what it weighs.
    settings : IdentificationSettings
    warnings : list of str
        Sentences on what makes these loads doubtful (e.g. a near-singular problem, with its
        condition number and the instants concerned; a residual well above the noise level);
        empty when nothing was found.
    conditioning : Conditioning or None
        The problem's condition numbers (:mod:`core.identification.conditioning`).
    residual : Residual or None
        Records minus the response the identified loads predict through the model.
    influence : str or None
        The influence model used ("static", "modal", or "given" for supplied surfaces).
    influence_residuals : dict
        Relative residual (%) of each influence model solved (``influence="auto"`` on redundant
        records tries every one the model offers and keeps the one the records support best).
    extra : dict
        Further blocks for the result's identification block (the model used, the kinematics).
    problem : Problem or None
        The problem that was solved (``R = H F``, the inertia term removed), for a caller that needs
        more of it (the weighing's intervals); not part of the result's document.
    """

    axles: list[AxleIdentification]
    method: str
    regularization: Regularization
    settings: IdentificationSettings
    warnings: list[str] = field(default_factory=list)
    conditioning: Conditioning | None = None
    residual: Residual | None = None
    influence: str | None = None
    influence_residuals: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    problem: object = field(default=None, repr=False, compare=False)
    #: The identified forces' covariance, computed when first asked (:mod:`core.identification.uncertainty`).
    covariance: object = field(default=None, repr=False, compare=False)

    @property
    def groups(self) -> list[list[int]]:
        """The axle groups of more than one axle (indices into :attr:`axles`): tandems, tridems."""
        return [] if self.problem is None else groups_of(self.problem)

    def force_bands(self, model_uncertainty: float = 0.0, bias: bool = True):
        """Standard deviations (N) of each axle's identified force, (n_t, n_a), and of each group's total
        (``[(axles, (n_t,)), ...]``, groups of more than one axle), with the relative model uncertainty
        and (``bias``) the method's regularisation-bias term added; None when the method identifies no
        time-varying force (:mod:`core.identification.uncertainty`)."""
        C = None if self.covariance is None else self.covariance()
        if C is None:
            return None
        groups = self.groups
        F = np.stack([ax.identified_force_n for ax in self.axles], axis=1)
        axle, totals = band_std(C, F, groups, model_uncertainty, bias_scale(self.method) if bias else (0.0, 0.0))
        return axle, list(zip(groups, totals))

    @property
    def gross_weight_n(self) -> dict[int, float]:
        """Static gross weight per vehicle (strategies that give static weights), N."""
        out: dict[int, float] = {}
        for ax in self.axles:
            if ax.static_weight_n is not None:
                out[ax.vehicle] = out.get(ax.vehicle, 0.0) + ax.static_weight_n
        return out


def identify(bridge: ModalModel, stations: Sequence[Station], measurements: Measurements,
             paths: Sequence[AxlePath], settings: IdentificationSettings,
             surfaces: Sequence | None = None) -> IdentificationResult:
    """Identify the axle loads of a crossing.

    Parameters
    ----------
    bridge : ModalModel
        The bridge model (its influence surfaces and modes).
    stations : sequence of Station
        The measuring stations used, in the order of ``settings.stations``, plus any accelerometer
        stations (looked up by name).
    measurements : Measurements
    paths : sequence of AxlePath
        Every axle's position over time (:func:`core.vehicles.kinematics.axle_paths`).
    settings : IdentificationSettings
        ``settings.method`` names a registered strategy (:func:`~core.identification.strategy_names`).
    surfaces : sequence of callables, optional
        One influence function ``(x, y) → response per N`` per station used (calibrated influence
        lines), instead of the model's surfaces; the bridge then only gives the span (and the
        modes, if an inertia term is asked for).

    Returns
    -------
    IdentificationResult
        Forces in N (NaN where an axle is off the span) and static weights where the strategy gives them.
    """
    check_settings(settings)
    strategy = get_strategy(settings.method)
    by_name = {s.name: s for s in stations}
    used = [by_name[n] for n in settings.stations]
    records = np.stack([np.asarray(measurements.responses[n], dtype=float) for n in settings.stations], axis=1)
    if surfaces is not None:
        candidates = ["given"]
    elif settings.influence == "auto" and bridge.has_static_stiffness:
        # Let the records choose between the static surface (the model's stiffness) and the
        # truncated modal flexibility, where they can: only records with more stations than axles
        # on the span at once constrain the influence shape (otherwise any shape fits them exactly).
        candidates = ["static", "modal"]
    else:
        candidates = [resolved_influence(bridge, settings.influence)]
    tried, solved = {}, {}
    labels = [f"vehicle {p.vehicle} axle {p.axle}" for p in paths]

    def run(problem, s):
        try:
            return strategy.solve(problem, s)
        except np.linalg.LinAlgError as exc:
            # A singular system (e.g. two vehicles on top of each other): the conditioning check
            # says which axles and stations; it raises for a singular problem. Otherwise the records
            # themselves broke the solve (non-finite values, a subtracted part of absurd size): say so.
            warnings_for(measure(problem.H, problem.on), measurements.time_s, labels, settings.stations,
                         strategy.solves_each_step)
            raise CaseError("identification", f"method '{strategy.name}' could not solve these records ({exc}); "
                            "the records net of the bridge's own part are "
                            f"{'not finite' if not np.all(np.isfinite(problem.R)) else 'out of scale'}: check "
                            "the records and, with inertia 'sensors', the accelerometers") from None

    built = {}

    def solve_with(name):
        if name not in built:  # the default influence may be built to check redundancy, then solved
            s = settings if name == "given" else replace(settings, influence=name)
            problem = build_problem(bridge, used, measurements, paths, s, all_stations=stations, surfaces=surfaces)
            if strategy.needs_determined:
                check_determined(problem, len(used), measurements.time_s)
            built[name] = problem, s
        return built[name]

    for name in candidates:
        problem, s = solve_with(name)
        if len(candidates) > 1 and int(problem.on.sum(axis=1).max()) >= len(used):
            break  # not redundant: keep the default (static) without solving the alternative
        solution = run(problem, s)
        res = residual_of(problem, solution.forces_n, records, settings.stations)
        tried[name], solved[name] = res.relative_percent, (solution, res, problem)
    name = candidates[0]
    if len(tried) > 1:
        challenger = min(tried, key=tried.get)
        if tried[challenger] < (1.0 - AUTO_MARGIN) * tried[name]:
            name = challenger
    if name not in solved:  # the default was not solved (no redundancy)
        problem, s = solve_with(name)
        solution = run(problem, s)
        solved[name] = (solution, residual_of(problem, solution.forces_n, records, settings.stations), problem)
    solution, res, problem = solved[name]
    conditioning = measure(problem.H, problem.on)
    warnings = warnings_for(conditioning, measurements.time_s, labels, settings.stations, strategy.solves_each_step)
    static = solution.static_weights_n
    axles = [AxleIdentification(vehicle=p.vehicle, axle=p.axle, identified_force_n=solution.forces_n[:, a],
                                static_weight_n=None if static is None else float(static[a]))
             for a, p in enumerate(paths)]
    if settings.inertia == "sensors" and bridge.n_modes:
        accel = accelerometer_warning(bridge, [by_name[n] for n in settings.accelerometers])
        warnings = ([accel] if accel else []) + warnings
    warning = residual_warning(res, settings.inertia)
    return IdentificationResult(axles=axles, method=strategy.name, regularization=solution.regularization,
                                settings=settings, warnings=warnings + ([warning] if warning else []),
                                conditioning=conditioning, residual=res, influence=name, influence_residuals=tried,
                                problem=problem, covariance=LazyCovariance(strategy.name, problem, solution))
