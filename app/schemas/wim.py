"""A weigh-in-motion installation's case file: the bridge, its sensors and lanes, how axles are found,
and (for a simulated stream) the traffic and the sensors' noise.

``axleload stream simulate`` reads it (``axleload presets show wim`` prints the default one). The
bridge, station and solver blocks are the case file's own (:mod:`.bridge`, :mod:`.crossing`); the
engine's objects come from :meth:`WimCaseSchema.to_installation`, :meth:`TrafficSchema.to_core`
and :meth:`WimNoiseSchema.to_core`.
"""
from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from core import (
    CaseError,
    Installation,
    Lane,
    SensorNoise,
    TemperatureSpec,
    TrafficSpec,
    roughness_coefficient,
)

from .base import _Model
from .bridge import BridgeSchema
from .case import _deck_extent, check_stations
from .crossing import SolverSchema, StationSchema

Flow = Annotated[float, Field(ge=0, le=5000, allow_inf_nan=False)]


class LaneSchema(_Model):
    __qualname__ = "Lane"  # the name the API and error messages use
    y: float = Field(description="Lane centre line across the deck (m); every lane runs in +x")


class WimKinematicsSchema(_Model):
    """Where each vehicle's axles, speed and spacings come from."""
    __qualname__ = "WimKinematics"  # the name the API and error messages use

    source: Literal["detectors", "records"] = Field(
        "detectors", description="'detectors': axle detectors in every lane report hit times; 'records': the axles "
                                 "are found from the bridge's own sensors (no detector on the road)")
    positions: list[Annotated[float, Field(ge=-1000, le=1000, allow_inf_nan=False)]] | None = Field(
        None, min_length=2, max_length=20, description="'detectors': x of each detector (m), before or on the "
                                                       "bridge, the same in every lane; at least 2")
    resolution: float = Field(0.001, ge=0, le=0.1, description="'detectors': time resolution of the hits (s)")
    jitter: float = Field(0.0, ge=0, le=0.1, description="'detectors': standard deviation of a timing error (s)")
    stations: list[str] | None = Field(
        None, min_length=1, max_length=50, description="'records': the stations whose records show each axle (strain "
        "gauges near the entry support); default: the stations within a quarter span of x = 0 that are neither "
        "weighing stations nor accelerometers")

    @model_validator(mode="after")
    def _source(self):
        if self.source == "detectors" and not self.positions:
            raise ValueError("positions: detectors need at least two positions along the road")
        if self.source == "detectors" and len(set(self.positions)) != len(self.positions):
            raise ValueError("positions: detector positions must be distinct")
        if self.source == "records" and self.positions:
            raise ValueError("positions: 'records' uses no detectors; leave positions out")
        return self


class WimIdentificationSchema(_Model):
    """The stations the loads are identified from."""
    __qualname__ = "WimIdentification"  # the name the API and error messages use

    response: Literal["strain", "deflection"] = Field("strain", description="What the weighing stations record")
    stations: list[str] = Field(min_length=1, max_length=50, description="The weighing stations (a line of gauges "
                                "across the span: also gives each vehicle's lateral position)")
    accelerometers: list[str] = Field(default_factory=list, max_length=50,
                                      description="Stations with accelerometers (the bridge's inertia term)")


class SpeedSchema(_Model):
    __qualname__ = "Speed"  # the name the API and error messages use
    mean: float = Field(gt=0, le=60, description="Mean speed (m/s)")
    std: float = Field(ge=0, le=20, description="Standard deviation (m/s)")


def _lanes_text(what: str) -> str:
    return f"{what}, one value per lane (in the order of 'lanes') or one for every lane"


class TrafficSchema(_Model):
    """A simulated traffic stream (docs/measurements-format.md, 'Simulated streams')."""
    __qualname__ = "Traffic"  # the name the API and error messages use

    trucks_per_h: list[Flow] | Flow = Field([210.0, 90.0], description=_lanes_text("Trucks per hour"))
    cars_per_h: list[Flow] | Flow = Field([300.0, 500.0], description=_lanes_text("Light cars per hour (counted, not "
                                                                                 "weighed)"))
    truck_speed: SpeedSchema = Field(SpeedSchema(mean=20.0, std=2.5), description="Trucks' speeds (m/s)")
    car_speed: SpeedSchema = Field(SpeedSchema(mean=24.0, std=3.0), description="Cars' speeds (m/s)")
    speed_range: tuple[Annotated[float, Field(gt=0, le=60)], Annotated[float, Field(gt=0, le=60)]] = Field(
        (12.0, 33.0), description="Speeds are clipped to [low, high] (m/s)")
    min_headway: list[Annotated[float, Field(ge=0, le=60)]] | Annotated[float, Field(ge=0, le=60)] = Field(
        1.0, description=_lanes_text("Least time between two front axles in a lane (s)"))
    wander: float = Field(0.15, ge=0, le=1, description="Standard deviation of the lateral position about the lane "
                                                        "centre (m)")
    road: str | float = Field("good", description="Road class: 'smooth', ISO 8608 'A'..'H', 'good' | 'average' | "
                                                  "'poor', or Φ(n0) in m³/cycle")
    platoon_share: float = Field(0.05, ge=0, le=1, description="Share of trucks placed side by side with, or close "
                                 "behind, another truck: raises the share of multiple presence")
    run_up: float = Field(30.0, ge=5, le=500, description="Rough road each vehicle crosses before the bridge (m)")
    seed: int = Field(1, ge=0, description="Seed of the traffic (and, unless the noise block has its own, of the "
                                           "noise); --seed overrides it")
    duration: float = Field(600.0, gt=0, le=14400, description="Length of the record (s); --duration overrides it")

    @model_validator(mode="after")
    def _check(self):
        lo, hi = self.speed_range
        if lo > hi:
            raise ValueError("speed_range: the lower bound exceeds the upper")
        try:
            roughness_coefficient(self.road)
        except ValueError as exc:
            raise ValueError(f"road: {exc}") from None
        return self

    def to_core(self, seed: int | None = None) -> TrafficSpec:
        return TrafficSpec(trucks_per_h=_tuple(self.trucks_per_h), cars_per_h=_tuple(self.cars_per_h),
                           truck_speed_m_s=(self.truck_speed.mean, self.truck_speed.std),
                           car_speed_m_s=(self.car_speed.mean, self.car_speed.std),
                           speed_range_m_s=tuple(self.speed_range), min_headway_s=_tuple(self.min_headway),
                           wander_std_m=self.wander, road=self.road, platoon_share=self.platoon_share,
                           run_up_m=self.run_up, seed=self.seed if seed is None else seed)


def _tuple(v):
    return tuple(v) if isinstance(v, list) else v


class OffsetsSchema(_Model):
    __qualname__ = "Offsets"  # the name the API and error messages use
    strain: float = Field(30e-6, ge=0, le=0.01, description="Standard deviation of each strain channel's constant "
                                                            "offset (−; 30e-6 = 30 µε)")
    deflection: float = Field(1e-4, ge=0, le=1, description="Standard deviation of each deflection offset (m)")
    acceleration: float = Field(0.005, ge=0, le=10, description="Standard deviation of each acceleration offset (m/s²)")


class DriftSchema(_Model):
    __qualname__ = "Drift"  # the name the API and error messages use
    strain_per_hour: float = Field(3e-6, ge=0, le=0.01, description="Temperature drift rate of the strain gauges "
                                                                    "(− per hour; 3e-6 = 3 µε/h)")
    period: float = Field(86400.0, gt=0, le=1e7, description="Period of the temperature cycle (s)")


class WimNoiseSchema(_Model):
    """The sensors' noise, offsets and drift, in absolute units."""
    __qualname__ = "WimNoise"  # the name the API and error messages use

    strain_rms: float = Field(0.2e-6, ge=0, le=1e-3, description="White noise RMS of strain (−; 0.2e-6 = 0.2 µε)")
    deflection_rms: float = Field(2e-6, ge=0, le=0.1, description="White noise RMS of deflection (m)")
    acceleration_rms: float = Field(0.002, ge=0, le=10, description="White noise RMS of acceleration (m/s²)")
    offsets: OffsetsSchema = OffsetsSchema()
    drift: DriftSchema = DriftSchema()
    seed: int | None = Field(None, ge=0, description="Seed of the noise; null: the traffic's seed")

    def to_core(self, seed: int, kinematics: WimKinematicsSchema) -> SensorNoise:
        return SensorNoise(strain_rms=self.strain_rms, deflection_rms=self.deflection_rms,
                           acceleration_rms=self.acceleration_rms, strain_offset_std=self.offsets.strain,
                           deflection_offset_std=self.offsets.deflection,
                           acceleration_offset_std=self.offsets.acceleration,
                           strain_drift_per_h=self.drift.strain_per_hour, drift_period_s=self.drift.period,
                           hit_resolution_s=kinematics.resolution, hit_jitter_s=kinematics.jitter,
                           seed=seed if self.seed is None else self.seed)


class TemperatureSchema(_Model):
    """The true bridge's stiffness following the deck's temperature over a simulated stream."""
    __qualname__ = "StreamTemperature"  # the name the API and error messages use

    stiffness_per_kelvin: float = Field(0.0, ge=-0.05, le=0.05, description="Relative change of the deck's "
                                        "stiffness per kelvin (1/K; -0.003: 0.3 % softer per kelvin warmer); 0: the "
                                        "stiffness stays as calibrated")
    amplitude: float = Field(0.0, ge=0, le=40, description="Half the daily swing of the deck's temperature (K), on "
                                                           "the gauges' drift cycle (noise.drift.period)")
    offset: float = Field(0.0, ge=-60, le=60, description="The deck's temperature at the record's start minus its "
                                                          "temperature at the calibration (K)")

    @model_validator(mode="after")
    def _bounded(self):
        try:
            self.to_core()
        except CaseError as exc:
            raise ValueError(f"{exc.field.removeprefix('temperature.')}: {exc.message}") from None
        return self

    def to_core(self) -> TemperatureSpec | None:
        if self.stiffness_per_kelvin == 0.0:
            return None
        return TemperatureSpec(stiffness_per_kelvin=self.stiffness_per_kelvin, amplitude_k=self.amplitude,
                               offset_k=self.offset)


class TemperatureCompensationSchema(_Model):
    """The weighing compensated for the deck's temperature: its measured temperature over the record
    and how its stiffness follows it (the weights times ``1 + stiffness_per_kelvin · (T − reference)``)."""
    __qualname__ = "TemperatureCompensation"  # the name the API and error messages use

    stiffness_per_kelvin: float = Field(ge=-0.05, le=0.05, allow_inf_nan=False, description="Relative change of "
                                        "the deck's stiffness per kelvin (1/K; -0.003: 0.3 % softer per kelvin "
                                        "warmer), e.g. from calibrations at several temperatures")
    reference: float = Field(ge=-60, le=80, allow_inf_nan=False, description="The deck's temperature when the "
                             "model was calibrated (°C)")
    deck: float | None = Field(None, ge=-60, le=80, allow_inf_nan=False, description="The deck's temperature "
                               "over the whole record (°C); or give readings")
    readings: list[tuple[Annotated[float, Field(allow_inf_nan=False)],
                         Annotated[float, Field(ge=-60, le=80, allow_inf_nan=False)]]] | None = Field(
        None, min_length=1, max_length=100_000, description="The deck's measured temperature as (time s on the "
        "record's clock, °C) readings, times increasing; interpolated linearly, held beyond the first and last")

    @model_validator(mode="after")
    def _one_source(self):
        if (self.deck is None) == (self.readings is None):
            raise ValueError("give the deck's temperature either as deck (one value) or as readings, not "
                             f"{'both' if self.deck is not None else 'neither'}")
        core = self.to_core()
        try:
            Installation.check_compensation(core["stiffness_per_kelvin"], core["reference_temperature_c"], core["deck_temperature_c"])
        except CaseError as exc:
            raise ValueError(f"{exc.field.removeprefix('temperature_compensation.')}: {exc.message}") from None
        return self

    def to_core(self) -> dict:
        """The :class:`~core.wim.installation.Installation`'s compensation fields."""
        readings = ((0.0, self.deck),) if self.deck is not None else tuple((t, c) for t, c in self.readings)
        return {"stiffness_per_kelvin": self.stiffness_per_kelvin, "reference_temperature_c": self.reference,
                "deck_temperature_c": readings}


class StiffnessTrackingSchema(_Model):
    """The weighing following the deck's stiffness from its own first frequency in the free
    vibration after events (accelerometers; the weights times (f/reference_frequency)²)."""
    __qualname__ = "StiffnessTracking"  # the name the API and error messages use

    reference_frequency: float = Field(gt=0, le=1000, allow_inf_nan=False, description="The deck's first "
                                       "frequency when the model was calibrated (Hz), as its accelerometers show it "
                                       "in the free vibration after vehicles")


class WimCaseSchema(_Model):
    """A weigh-in-motion installation, and the traffic and noise of a simulated stream over it."""
    __qualname__ = "WimCase"  # the name the API and error messages use

    bridge: BridgeSchema
    stations: list[StationSchema] = Field(min_length=1, max_length=200)
    lanes: list[LaneSchema] = Field(min_length=1, max_length=10, description="Lane index = position in this list")
    kinematics: WimKinematicsSchema = WimKinematicsSchema(positions=[-4.0, -1.0])
    identification: WimIdentificationSchema
    traffic: TrafficSchema = TrafficSchema()
    noise: WimNoiseSchema = WimNoiseSchema()
    temperature: TemperatureSchema = Field(TemperatureSchema(), description="A simulated stream's bridge "
                                           "stiffness following the deck's temperature (off by default)")
    temperature_compensation: TemperatureCompensationSchema | None = Field(
        None, description="The weighing compensated for the deck's measured temperature (none by default)")
    stiffness_tracking: StiffnessTrackingSchema | None = Field(
        None, description="The weighing following the deck's stiffness from its first frequency (none by default; "
        "not with temperature_compensation)")
    solver: SolverSchema = SolverSchema()
    sample_rate: float = Field(500.0, gt=0, le=20000, description="The record's sampling rate (Hz); 1/sample_rate "
                                                                  "must be a whole number of solver time steps")

    @model_validator(mode="after")
    def _installation(self):
        names = check_stations(self.stations, self.bridge)
        extent = _deck_extent(self.bridge)
        if extent is not None:
            length, width = extent
            for i, lane in enumerate(self.lanes):
                if width > 0 and not 0.0 < lane.y < width:
                    raise ValueError(f"lanes.{i}.y: the lane centre must lie on the deck (0 < y < {width:g} m), "
                                     f"got {lane.y:g}")
        for field_name, used in (("identification.stations", self.identification.stations),
                                 ("identification.accelerometers", self.identification.accelerometers),
                                 ("kinematics.stations", self.kinematics.stations or [])):
            unknown = [n for n in used if n not in names]
            if unknown:
                raise ValueError(f"{field_name}: {unknown} are not among the stations {names}")
        for key in ("trucks_per_h", "cars_per_h", "min_headway"):
            value = getattr(self.traffic, key)
            if isinstance(value, list) and len(value) != len(self.lanes):
                raise ValueError(f"traffic.{key}: one value per lane: {len(self.lanes)} lane(s), got {len(value)}")
        if self.stiffness_tracking is not None and self.temperature_compensation is not None:
            raise ValueError("stiffness_tracking: give either temperature_compensation or stiffness_tracking, not both")
        if self.stiffness_tracking is not None and not self.identification.accelerometers:
            raise ValueError("stiffness_tracking: tracking the stiffness needs accelerometers "
                             "(identification.accelerometers)")
        if self.kinematics.source == "records" and not self._axle_stations():
            raise ValueError("kinematics.stations: no station lies within a quarter span of the entry support "
                             "besides the weighing stations and accelerometers; name the stations to find axles with")
        return self

    def _axle_stations(self) -> list[str]:
        if self.kinematics.stations:
            return list(self.kinematics.stations)
        extent = _deck_extent(self.bridge)
        reach = extent[0] / 4 if extent is not None else float("inf")
        used = set(self.identification.stations) | set(self.identification.accelerometers)
        return [s.name for s in self.stations if s.name not in used and s.x <= reach]

    def to_installation(self) -> Installation:
        """The engine's :class:`~core.wim.installation.Installation` (its bridge: this case's)."""
        detectors = self.kinematics.source == "detectors"
        return Installation(bridge=self.bridge.to_core(), stations=tuple(s.to_core() for s in self.stations),
                            lanes=tuple(Lane(lane.y) for lane in self.lanes),
                            weigh_stations=tuple(self.identification.stations), response=self.identification.response,
                            accelerometers=tuple(self.identification.accelerometers), kinematics=self.kinematics.source,
                            detector_positions_m=tuple(self.kinematics.positions) if detectors else (),
                            axle_stations=() if detectors else tuple(self._axle_stations()),
                            **(self.temperature_compensation.to_core() if self.temperature_compensation else {}),
                            reference_frequency_hz=self.stiffness_tracking.reference_frequency
                            if self.stiffness_tracking else 0.0)
