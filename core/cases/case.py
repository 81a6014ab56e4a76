"""A case: one crossing, as the engine's frozen dataclasses, and the one entry point that runs it."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from ..bridge.cache import modal_model
from ..identification import IdentificationSettings, identify, measurements_from_simulation
from ..vehicles.kinematics import axle_paths
from ..simulation.results import SimulationResult
from ..simulation.solver import SolverSettings, simulate
from ..responses.stations import Station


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
    result = simulate(bridge, case.vehicles, case.road, case.stations, case.settings, progress=progress)
    if case.identification is None:
        return result
    return replace(result, identification=identify_simulated(bridge, case, result, cache_dir=cache_dir))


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
