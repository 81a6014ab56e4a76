"""What a weigh-in-motion installation is: the bridge, its sensors, its lanes and how axles are found.

The lanes all run in the direction of increasing ``x`` (vehicles enter at ``x = 0``); a lane is
known by its centre line ``y`` across the deck and by its index in :attr:`Installation.lanes`
(from 0), the index detector hits and the vehicle table use.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import CaseError
from ..responses.stations import Station

#: Where a vehicle's axles, speed and spacings come from.
KINEMATICS_SOURCES = ("detectors", "records")


@dataclass(frozen=True)
class Lane:
    """A traffic lane: its centre line across the deck (m)."""

    y_m: float


@dataclass(frozen=True)
class Installation:
    """A bridge weigh-in-motion installation.

    Parameters
    ----------
    bridge : BeamSpec | PlateSpec | ModalFileSpec
        The identification model's bridge (the nominal or calibrated model, not the truth).
    stations : tuple of Station
        Every sensor position (strain gauges, accelerometers).
    lanes : tuple of Lane
        Lane index = position in this tuple.
    weigh_stations : tuple of str
        The strain (or deflection) stations the loads are identified from; usually a line of gauges
        across mid-span, which also gives each vehicle's lateral position.
    response : {"strain", "deflection"}
    accelerometers : tuple of str
        Stations whose accelerations give the bridge's inertia term (empty: none).
    kinematics : {"detectors", "records"}
        Axles, speed and spacings from axle detectors (``detector_positions_m``, the same in every
        lane), or from the bridge's own sensors (``axle_stations``).
    detector_positions_m : tuple of float
        x of the axle detectors (m), before or on the bridge.
    axle_stations : tuple of str
        Stations whose records show each axle as a sharp feature (strain gauges near the entry
        support), used when ``kinematics == "records"``.
    """

    bridge: object
    stations: tuple[Station, ...]
    lanes: tuple[Lane, ...]
    weigh_stations: tuple[str, ...]
    response: str = "strain"
    accelerometers: tuple[str, ...] = ()
    kinematics: str = "detectors"
    detector_positions_m: tuple[float, ...] = ()
    axle_stations: tuple[str, ...] = ()

    def __post_init__(self):
        names = [s.name for s in self.stations]
        if len(set(names)) != len(names):
            raise CaseError("stations", "station names must be unique")
        if not self.lanes:
            raise CaseError("lanes", "an installation needs at least one lane")
        for field_name in ("weigh_stations", "accelerometers", "axle_stations"):
            for name in getattr(self, field_name):
                if name not in names:
                    raise CaseError(field_name, f"no station named {name!r}")
        if not self.weigh_stations:
            raise CaseError("weigh_stations", "name the stations the loads are identified from")
        if self.kinematics not in KINEMATICS_SOURCES:
            raise CaseError("kinematics.source", f"must be one of {KINEMATICS_SOURCES}, got {self.kinematics!r}")
        if self.kinematics == "detectors" and len(self.detector_positions_m) < 2:
            raise CaseError("kinematics.positions", "axle detectors need at least two positions along the road")
        if self.kinematics == "records" and not self.axle_stations:
            raise CaseError("kinematics.stations", "finding axles from the records needs stations to find them with")

    def station(self, name: str) -> Station:
        return next(s for s in self.stations if s.name == name)

    def lane_of(self, y_m: float) -> int:
        """The index of the lane whose centre is nearest ``y_m``."""
        return min(range(len(self.lanes)), key=lambda i: abs(self.lanes[i].y_m - y_m))


def default_installation(kinematics: str = "detectors"):
    """The default installation of the traffic targets (the ``wim`` preset): the paper's 12 m × 8 m
    slab, two lanes (y = 2 m and 6 m), seven strain gauges across mid-span (G1..G7 at x = 6 m,
    y = 1..7 m), two near the entry support (E1, E2 at x = 0.5 m under each lane), three
    accelerometers not on one line (A1 (3, 2), A2 (6, 6), A3 (9, 3.5)); axle detectors 4 m and 1 m
    before the bridge in every lane, or axles from E1, E2."""
    from ..cases.presets import paper_slab

    gauges = tuple(Station(f"G{i}", 6.0, float(i)) for i in range(1, 8))
    entry = (Station("E1", 0.5, 2.0), Station("E2", 0.5, 6.0))
    accel = (Station("A1", 3.0, 2.0), Station("A2", 6.0, 6.0), Station("A3", 9.0, 3.5))
    return Installation(bridge=paper_slab(), stations=gauges + entry + accel, lanes=(Lane(2.0), Lane(6.0)),
                        weigh_stations=tuple(s.name for s in gauges), response="strain",
                        accelerometers=tuple(s.name for s in accel), kinematics=kinematics,
                        detector_positions_m=(-4.0, -1.0) if kinematics == "detectors" else (),
                        axle_stations=("E1", "E2") if kinematics == "records" else ())
