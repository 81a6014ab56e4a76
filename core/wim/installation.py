"""What a weigh-in-motion installation is: the bridge, its sensors, its lanes and how axles are found.

The lanes all run in the direction of increasing ``x`` (vehicles enter at ``x = 0``); a lane is
known by its centre line ``y`` across the deck and by its index in :attr:`Installation.lanes`
(from 0), the index detector hits and the vehicle table use.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import CaseError
from ..responses.stations import Station

#: Where a vehicle's axles, speed and spacings come from.
KINEMATICS_SOURCES = ("detectors", "records")
#: Deck temperatures accepted by the temperature compensation (°C), and the largest change of
#: stiffness it may apply (a share: beyond it the coefficient or the readings are wrong).
TEMPERATURE_RANGE_C, MAX_STIFFNESS_CHANGE = (-60.0, 80.0), 0.5
#: The field the temperature compensation's errors name (the case file's block).
COMPENSATION_FIELD = "temperature_compensation"


def check_compensation(stiffness_per_kelvin: float, reference_c: float, readings) -> None:
    """The temperature compensation's inputs (:class:`Installation`), checked; errors name the case
    file's field (``temperature_compensation.…``) and the limit."""
    f = COMPENSATION_FIELD
    lo, hi = TEMPERATURE_RANGE_C
    k = stiffness_per_kelvin
    if not (math.isfinite(k) and abs(k) <= 0.05):
        raise CaseError(f"{f}.stiffness_per_kelvin", f"must be within -0.05 and 0.05 per kelvin, got {k!r}")
    if not (math.isfinite(reference_c) and lo <= reference_c <= hi):
        raise CaseError(f"{f}.reference", f"must be within {lo:g} and {hi:g} °C, got {reference_c!r}")
    if k == 0.0:
        return
    if not readings:
        raise CaseError(f"{f}.readings", "compensating the temperature needs the deck's measured temperature: "
                        "one reading or (time, °C) readings over the record")
    previous = -math.inf
    for i, reading in enumerate(readings):
        if len(reading) != 2:
            raise CaseError(f"{f}.readings.{i}", f"a reading is (time s, temperature °C), got {reading!r}")
        t, temp = (float(v) for v in reading)
        if not (math.isfinite(t) and t > previous):
            raise CaseError(f"{f}.readings.{i}", f"times must be finite and increasing, got {t!r} after {previous!r}")
        if not (math.isfinite(temp) and lo <= temp <= hi):
            raise CaseError(f"{f}.readings.{i}", f"the deck's temperature must be within {lo:g} and {hi:g} °C, "
                            f"got {temp!r}")
        change = abs(k * (temp - reference_c))
        if change > MAX_STIFFNESS_CHANGE:
            raise CaseError(f"{f}.readings.{i}", f"{temp:g} °C changes the stiffness by {100 * change:.3g} % from the "
                            f"reference {reference_c:g} °C; at most {100 * MAX_STIFFNESS_CHANGE:g} % is accepted "
                            "(|stiffness_per_kelvin · (T − reference)| ≤ 0.5)")
        previous = t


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
    stiffness_per_kelvin : float
        Temperature compensation: the relative change of the deck's stiffness per kelvin (1/K,
        negative when it softens as it warms); 0 (the default): no compensation.
    reference_temperature_c : float
        The deck's temperature when the model was calibrated (°C).
    deck_temperature_c : tuple of (float, float)
        The deck's measured temperature over the record: ``(time_s, °C)`` readings on the record's
        clock, times increasing, interpolated linearly and held beyond the first and last; a single
        reading holds for the whole record. Needed when ``stiffness_per_kelvin`` is not 0.
    reference_frequency_hz : float
        Stiffness tracking instead: the deck's first frequency when the model was calibrated (Hz,
        as the accelerometers' free vibration shows it); the weights of each window of the record
        are multiplied by ``(f/f_ref)²``, ``f`` from its events' free vibration
        (:mod:`core.wim.stiffness_tracking`). 0 (the default): no tracking.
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
    stiffness_per_kelvin: float = 0.0
    reference_temperature_c: float = 20.0
    deck_temperature_c: tuple[tuple[float, float], ...] = ()
    reference_frequency_hz: float = 0.0

    def __post_init__(self):
        self._check_compensation()
        f = self.reference_frequency_hz
        if not (math.isfinite(f) and 0.0 <= f <= 1000.0):
            raise CaseError("stiffness_tracking.reference_frequency", f"must be within 0 and 1000 Hz, got {f!r}")
        if f > 0.0 and not self.accelerometers:
            raise CaseError("stiffness_tracking.reference_frequency", "tracking the stiffness needs accelerometers "
                            "(identification.accelerometers)")
        if f > 0.0 and self.stiffness_per_kelvin != 0.0:
            raise CaseError("stiffness_tracking", "give either temperature_compensation or stiffness_tracking, "
                            "not both")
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

    def _check_compensation(self) -> None:
        check_compensation(self.stiffness_per_kelvin, self.reference_temperature_c, self.deck_temperature_c)

    #: :func:`check_compensation`, for those who hold only the class (the case file's schema).
    check_compensation = staticmethod(check_compensation)

    @property
    def compensates_temperature(self) -> bool:
        """Whether the weights are compensated for the deck's temperature."""
        return self.stiffness_per_kelvin != 0.0

    @property
    def tracks_stiffness(self) -> bool:
        """Whether the weights follow the stiffness the deck's first frequency shows."""
        return self.reference_frequency_hz > 0.0

    def deck_temperature_at(self, time_s: float) -> float:
        """The deck's temperature at ``time_s`` (°C, record clock): the readings interpolated."""
        t, temp = np.asarray(self.deck_temperature_c, dtype=float).T
        return float(np.interp(float(time_s), t, temp))

    def stiffness_factor(self, time_s: float) -> float:
        """The deck's stiffness at ``time_s`` over its stiffness at the calibration,
        ``1 + stiffness_per_kelvin · (T(t) − T_ref)`` (1 without compensation)."""
        if not self.compensates_temperature:
            return 1.0
        return 1.0 + self.stiffness_per_kelvin * (self.deck_temperature_at(time_s) - self.reference_temperature_c)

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
