"""Vehicles of the case file: a moving force, the paper's SDOF vehicle, a quarter car, rigid bodies."""
from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field, model_validator

from core import DEFAULT_HALF_CAR, DEFAULT_TRUCK, MovingForce, QuarterCar, RigidBodyVehicle, SDOFVehicle

from ..budget import MAX_AXLES
from .base import _Model
from .limits import bounded, each


class _Placement(_Model):
    speed: float = bounded("speed", description="Speed at t = 0 (m/s)")
    lateral_position: float = bounded("position", 0.0, description="y of the vehicle's centre line (m)")
    start_position: float = bounded(
        "position", 0.0, description="x of the front axle at t = 0 (m); negative = on the approach")
    acceleration: float = Field(0.0, ge=-10, le=10, description="Constant acceleration (m/s²), |a| ≤ 10")
    track: float | None = bounded("track", None, description="Wheel spacing across each axle (m)")

    def _placement(self) -> dict:
        return dict(speed_m_s=self.speed, lateral_position_m=self.lateral_position,
                    start_position_m=self.start_position, acceleration_m_s2=self.acceleration,
                    track_m=self.track)


class ForceVehicleSchema(_Placement):
    """A constant moving force (for validation)."""
    __qualname__ = "ForceVehicle"  # the name the API and error messages use

    kind: Literal["force"]
    load: float = bounded("load", description="Force (N, downward)")

    def to_core(self) -> MovingForce:
        return MovingForce(load_n=self.load, **self._placement())


class SDOFVehicleSchema(_Placement):
    """The paper's single-degree-of-freedom vehicle."""
    __qualname__ = "SDOFVehicle"  # the name the API and error messages use

    kind: Literal["sdof"]
    mass: float = bounded("vehicle_mass", description="Mass (kg)")
    stiffness: float = bounded("vehicle_stiffness", description="Spring (N/m)")
    damping: float = bounded("vehicle_damping", 0.0, description="Damper (N·s/m)")

    def to_core(self) -> SDOFVehicle:
        return SDOFVehicle(mass_kg=self.mass, stiffness_n_m=self.stiffness, damping_ns_m=self.damping,
                           **self._placement())


class QuarterCarVehicleSchema(_Placement):
    """Sprung and unsprung masses with suspension and tyre springs/dampers."""
    __qualname__ = "QuarterCarVehicle"  # the name the API and error messages use

    kind: Literal["quarter_car"]
    sprung_mass: float = bounded("vehicle_mass", 4500.0, description="Sprung mass (kg)")
    unsprung_mass: float = bounded("unsprung_mass", 500.0, description="Unsprung (axle) mass (kg)")
    suspension_stiffness: float = bounded("vehicle_stiffness", 1.0e6, description="Suspension spring (N/m)")
    suspension_damping: float = bounded("vehicle_damping", 1.0e4, description="Suspension damper (N·s/m)")
    tyre_stiffness: float = bounded("vehicle_stiffness", 3.5e6, description="Tyre spring (N/m)")
    tyre_damping: float = bounded("vehicle_damping", 2.0e3, description="Tyre damper (N·s/m)")

    def to_core(self) -> QuarterCar:
        return QuarterCar(sprung_mass_kg=self.sprung_mass, unsprung_mass_kg=self.unsprung_mass,
                          suspension_stiffness_n_m=self.suspension_stiffness,
                          suspension_damping_ns_m=self.suspension_damping,
                          tyre_stiffness_n_m=self.tyre_stiffness, tyre_damping_ns_m=self.tyre_damping,
                          **self._placement())


PerAxle = list[Annotated[float, Field(gt=0, allow_inf_nan=False)]]
PerAxleDamping = list[Annotated[float, Field(ge=0, allow_inf_nan=False)]]
# The same, bounded (docs/case-file.md, "Bounds"): per-axle masses, springs, dampers and spacings.
Unsprung = list[each("unsprung_mass")]
Springs = list[each("vehicle_stiffness")]
Dampers = list[each("vehicle_damping")]
Spacings = list[each("axle_spacing")]


class _RigidBody(_Placement):
    body_mass: float = bounded("vehicle_mass", description="Body (sprung) mass (kg)")
    pitch_inertia: float = bounded("pitch_inertia", description="Body pitch inertia about its centre of gravity (kg·m²)")
    cg_from_front: float = bounded("cg_from_front", description="Centre of gravity behind the front axle (m)")
    unsprung_masses: Unsprung = Field(description="One per axle (kg)")
    suspension_stiffness: Springs = Field(description="One per axle (N/m)")
    suspension_damping: Dampers = Field(description="One per axle (N·s/m)")
    tyre_stiffness: Springs = Field(description="One per axle (N/m)")
    tyre_damping: Dampers = Field(description="One per axle (N·s/m)")

    # Each kind defines ``_spacings()``: the axle spacings front to rear (m).

    @model_validator(mode="after")
    def _per_axle_lengths(self):
        n_axles = len(self._spacings()) + 1
        for name in ("unsprung_masses", "suspension_stiffness", "suspension_damping", "tyre_stiffness",
                     "tyre_damping"):
            if len(getattr(self, name)) != n_axles:
                raise ValueError(f"{name}: needs one value per axle ({n_axles}), got {len(getattr(self, name))}")
        if self.cg_from_front > sum(self._spacings()):
            raise ValueError("cg_from_front: the centre of gravity must lie between the first and last axle")
        return self

    def to_core(self) -> RigidBodyVehicle:
        return RigidBodyVehicle(
            body_mass_kg=self.body_mass, pitch_inertia_kgm2=self.pitch_inertia,
            axle_spacings_m=tuple(self._spacings()), cg_from_front_m=self.cg_from_front,
            unsprung_masses_kg=tuple(self.unsprung_masses),
            suspension_stiffness_n_m=tuple(self.suspension_stiffness),
            suspension_damping_ns_m=tuple(self.suspension_damping),
            tyre_stiffness_n_m=tuple(self.tyre_stiffness), tyre_damping_ns_m=tuple(self.tyre_damping),
            kind=self.kind, **self._placement())


def _defaults(table: dict, **renames) -> dict:
    """Schema defaults taken from a core default-vehicle table (one source of the numbers)."""
    out = {}
    for core_name, value in table.items():
        out[renames.get(core_name, core_name)] = list(value) if isinstance(value, tuple) else value
    return out


_HALF = _defaults(DEFAULT_HALF_CAR)
#: A half car's per-axle lists: front and rear (stated in the schema; a truck's length follows its spacings).
_TWO = {"min_length": 2, "max_length": 2}
_AXLES = {"min_length": 2, "max_length": MAX_AXLES}
_TRUCK = _defaults(DEFAULT_TRUCK)


class HalfCarVehicleSchema(_RigidBody):
    """Two-axle rigid body in bounce and pitch with two unsprung masses."""
    __qualname__ = "HalfCarVehicle"  # the name the API and error messages use

    kind: Literal["half_car"]
    axle_spacing: float = bounded("axle_spacing", _HALF["axle_spacings_m"][0], description="Front to rear axle (m)")
    body_mass: float = bounded("vehicle_mass", _HALF["body_mass_kg"], description="Body (sprung) mass (kg)")
    pitch_inertia: float = bounded("pitch_inertia", _HALF["pitch_inertia_kgm2"], description="Pitch inertia about the CG (kg·m²)")
    cg_from_front: float = bounded("cg_from_front", _HALF["cg_from_front_m"], description="CG behind the front axle (m)")
    unsprung_masses: Unsprung = Field(_HALF["unsprung_masses_kg"], description="Front, rear (kg)", **_TWO)
    suspension_stiffness: Springs = Field(_HALF["suspension_stiffness_n_m"], description="Front, rear (N/m)", **_TWO)
    suspension_damping: Dampers = Field(_HALF["suspension_damping_ns_m"], description="Front, rear (N·s/m)", **_TWO)
    tyre_stiffness: Springs = Field(_HALF["tyre_stiffness_n_m"], description="Front, rear (N/m)", **_TWO)
    tyre_damping: Dampers = Field(_HALF["tyre_damping_ns_m"], description="Front, rear (N·s/m)", **_TWO)

    def _spacings(self) -> list[float]:
        return [self.axle_spacing]


class TruckVehicleSchema(_RigidBody):
    """N-axle rigid body in bounce and pitch; the defaults are a representative three-axle truck."""
    __qualname__ = "TruckVehicle"  # the name the API and error messages use

    kind: Literal["truck"]
    axle_spacings: Spacings = Field(_TRUCK["axle_spacings_m"], min_length=1, max_length=MAX_AXLES - 1,
                                   description=f"Distances between consecutive axles, front to rear (m); at most "
                                               f"{MAX_AXLES} axles")
    body_mass: float = bounded("vehicle_mass", _TRUCK["body_mass_kg"], description="Body (sprung) mass (kg)")
    pitch_inertia: float = bounded("pitch_inertia", _TRUCK["pitch_inertia_kgm2"], description="Pitch inertia about the CG (kg·m²)")
    cg_from_front: float = bounded("cg_from_front", _TRUCK["cg_from_front_m"], description="CG behind the front axle (m)")
    unsprung_masses: Unsprung = Field(_TRUCK["unsprung_masses_kg"], description="One per axle (kg)", **_AXLES)
    suspension_stiffness: Springs = Field(_TRUCK["suspension_stiffness_n_m"], description="One per axle (N/m)", **_AXLES)
    suspension_damping: Dampers = Field(_TRUCK["suspension_damping_ns_m"], description="One per axle (N·s/m)", **_AXLES)
    tyre_stiffness: Springs = Field(_TRUCK["tyre_stiffness_n_m"], description="One per axle (N/m)", **_AXLES)
    tyre_damping: Dampers = Field(_TRUCK["tyre_damping_ns_m"], description="One per axle (N·s/m)", **_AXLES)

    def _spacings(self) -> list[float]:
        return list(self.axle_spacings)


VehicleSchema = Annotated[Union[ForceVehicleSchema, SDOFVehicleSchema, QuarterCarVehicleSchema, HalfCarVehicleSchema,
                                TruckVehicleSchema],
                        Field(discriminator="kind")]
