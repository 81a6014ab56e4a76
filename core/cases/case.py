"""A case: one crossing, as the engine's frozen dataclasses, and the one entry point that runs it."""
from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..bridge.cache import modal_model
from ..errors import CaseError
from ..identification import IdentificationSettings, identify, measurements_from_simulation
from ..identification.layout import check_before_run
from ..vehicles.kinematics import axle_paths, crossing_duration_s
from ..simulation.results import SimulationResult
from ..simulation.solver import SolverSettings, simulate
from ..responses.stations import Station, check_layout

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Case:
    """Everything needed to simulate one crossing.

    Attributes
    ----------
    bridge : BeamSpec | PlateSpec | ModalFileSpec
        A bridge specification with ``build()``; its modes are cached by content.
    vehicles : tuple of Vehicle
    road : RoughnessSpec | RoadProfile | None
    stations : tuple of Station
    settings : SolverSettings
    identification : IdentificationSettings or None
        When given, the axle loads are identified from the simulated records (with noise).
    identification_model : core.field.model.IdentificationModel or None
        The model the identification uses; None: the simulating model itself (no model error).
    kinematics : core.field.model.KinematicsSpec or None
        Where the axle paths come from; None: the simulation's exact paths.
    """

    bridge: object
    vehicles: tuple
    road: object = None
    stations: tuple[Station, ...] = ()
    settings: SolverSettings = SolverSettings()
    identification: IdentificationSettings | None = None
    identification_model: object = None
    kinematics: object = None


def run_case(case: Case, progress: Callable[[float], None] | None = None,
             cache_dir: str | Path | None | bool = None) -> SimulationResult:
    """Build (or fetch from the cache) the bridge's modes, simulate, and identify if asked."""
    bridge = modal_model(case.bridge, cache_dir=cache_dir)
    for text in check_case_layout(bridge, case):  # (a command line shows them on stderr before the run)
        log.warning("layout, before the run: %s", text)
    result = simulate(bridge, case.vehicles, case.road, case.stations, case.settings, progress=progress)
    if case.identification is None:
        return result
    return replace(result, identification=identify_simulated(bridge, case, result, cache_dir=cache_dir))


def check_case_layout(bridge, case: Case, measured: bool = False) -> list[str]:
    """The layout checks of a case with an identification, before anything is simulated.

    Returns the warnings (the identification repeats them in its result) and raises
    :class:`~core.errors.CaseError` for a layout that cannot work: a per-step method with more axles
    on the span at once than stations, detectors some axle does not pass, accelerometers that see no
    mode (:func:`core.identification.layout.check_before_run`). A case the simulation itself refuses
    (a vehicle that never crosses, a bad time step) is left to it, so its message stays the one given.
    """
    if case.identification is None:
        return []
    check_layout(bridge, case.vehicles, case.stations)
    dt = float(case.settings.time_step_s)
    try:
        duration = crossing_duration_s(case.vehicles, bridge.length_m) + float(case.settings.free_vibration_s)
    except (CaseError, ValueError, ArithmeticError):
        return []
    if not (math.isfinite(dt) and dt > 0.0 and math.isfinite(duration) and duration >= 0.0
            and duration / dt < 1e8):
        return []
    time_s = np.arange(math.ceil(duration / dt - 1e-9) + 1) * dt  # the simulation's own axis
    kin = case.kinematics
    detectors = None
    if kin is not None and getattr(kin, "source", "exact") == "detectors" and kin.detectors is not None:
        detectors = kin.detectors.positions_m
    return check_before_run(bridge, case.stations, case.vehicles, case.identification, time_s, detectors)


def identify_simulated(bridge, case: Case, result: SimulationResult, cache_dir=None):
    """Identify the axle loads of a simulated run from its (noisy) station records.

    ``bridge`` is the simulated (true) bridge; the identification uses the case's
    ``identification_model`` (default: that same bridge) and ``kinematics`` (default: exact paths).
    """
    if case.identification_model is None and case.kinematics is None:
        settings = replace(case.identification, strain_formula=case.settings.strain_formula)
        measurements = measurements_from_simulation(result, settings)
        return identify(bridge, case.stations, measurements, axle_paths(case.vehicles, result.time_s), settings)
    from ..field.model import identify_case_simulated, with_report

    return with_report(identify_case_simulated(bridge, case, result, cache_dir=cache_dir))
