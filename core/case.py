"""A case: one crossing, as the engine's frozen dataclasses, and the one entry point that runs it."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from .bridge.cache import modal_model
from .results import SimulationResult
from .solver import SolverSettings, Station, simulate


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
    """

    bridge: object
    vehicles: tuple
    road: object = None
    stations: tuple[Station, ...] = ()
    settings: SolverSettings = SolverSettings()


def run_case(case: Case, progress: Callable[[float], None] | None = None,
             cache_dir: str | Path | None | bool = None) -> SimulationResult:
    """Build (or fetch from the cache) the bridge's modes and simulate the crossing."""
    bridge = modal_model(case.bridge, cache_dir=cache_dir)
    return simulate(bridge, case.vehicles, case.road, case.stations, case.settings, progress=progress)
