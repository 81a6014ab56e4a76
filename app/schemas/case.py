"""The case: one crossing, and the checks that span its parts (stations on the deck, enough stations)."""
from __future__ import annotations

from pydantic import Field, model_validator

from core import Case, get_strategy, off_deck_message, on_deck

from .base import _Model
from .bridge import BeamBridgeSchema, BridgeSchema, PlateBridgeSchema
from .crossing import RoadSchema, SolverSchema, StationSchema
from .identification import _UNLIMITED, IdentificationSchema
from .vehicles import VehicleSchema


def _deck_extent(bridge) -> tuple[float, float] | None:
    """(length, width) of the deck when the case file states it (beam, plate); None for modal files."""
    if isinstance(bridge, PlateBridgeSchema):
        return bridge.length, bridge.width
    if isinstance(bridge, BeamBridgeSchema):
        return bridge.length, 0.0
    return None


def check_stations(stations, bridge) -> list[str]:
    """The stations' names, checked unique, and each station on the deck where the case states it."""
    names = [s.name for s in stations]
    if len(set(names)) != len(names):
        raise ValueError("stations: station names must be unique")
    extent = _deck_extent(bridge)
    if extent is not None:
        length, width = extent
        for i, st in enumerate(stations):
            if not on_deck(st.x, st.y, length, width):
                raise ValueError(f"stations.{i}: {off_deck_message(st.name, st.x, st.y, length, width)}")
    return names


def check_wheels(vehicles, length: float, width: float) -> None:
    """Every vehicle's wheels within the width of a deck the case states (a plate's; a beam has none), as the
    engine checks them before a run or an identification, so that such a case is a 422, not a failed job."""
    from types import SimpleNamespace

    from core import CaseError, check_layout

    try:
        check_layout(SimpleNamespace(length_m=length, width_m=width), [v.to_core() for v in vehicles], ())
    except CaseError as exc:
        raise ValueError(f"{exc.field}: {exc.message}") from None


class CaseSchema(_Model):
    """One crossing: a bridge, vehicles, the road, where to measure, and how to solve."""
    __qualname__ = "Case"  # the name the API and error messages use

    bridge: BridgeSchema
    vehicles: list[VehicleSchema] = Field(min_length=1, max_length=50)
    road: RoadSchema = RoadSchema()
    stations: list[StationSchema] = Field(default_factory=list, max_length=200)
    solver: SolverSchema = SolverSchema()
    identification: IdentificationSchema | None = None

    @model_validator(mode="after")
    def _station_names(self):
        names = check_stations(self.stations, self.bridge)
        extent = _deck_extent(self.bridge)
        if extent is not None:
            check_wheels(self.vehicles, *extent)
        if self.identification is not None:
            for field_name in ("stations", "accelerometers"):
                unknown = [n for n in getattr(self.identification, field_name) if n not in names]
                if unknown:
                    raise ValueError(f"identification.{field_name}: {unknown} are not among the case's "
                                     f"stations {names}")
            if extent is not None and get_strategy(self.identification.method).needs_determined:
                from core import max_axles_on_span

                most = max_axles_on_span([v.to_core() for v in self.vehicles], extent[0])
                if most > len(self.identification.stations):
                    raise ValueError(f"identification.stations: under-determined: up to {most} axles are on the "
                                     f"bridge at once but only {len(self.identification.stations)} station(s) "
                                     f"measure; use at least as many stations, or method {_UNLIMITED}")
        return self

    def to_core(self) -> Case:
        return Case(bridge=self.bridge.to_core(), vehicles=tuple(v.to_core() for v in self.vehicles),
                    road=self.road.to_core(), stations=tuple(s.to_core() for s in self.stations),
                    settings=self.solver.to_core(),
                    identification=None if self.identification is None else self.identification.to_core(),
                    identification_model=self._model_core(),
                    kinematics=None if self.identification is None or self.identification.kinematics.source
                    == "exact" else self.identification.kinematics.to_core())

    def _model_core(self):
        if self.identification is None or self.identification.model is None:
            return None
        return self.identification.model.to_core()
