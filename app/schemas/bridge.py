"""Bridges of the case file: a beam, a plate, or the user's own modes from a file."""
from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field, model_validator

from core import BeamSpec, ModalFileSpec, PlateSpec, SoftenedZone

from .base import FILE_NAME_WORDS, DampingRatio, _Model
from .limits import LIMITS, bounded, check_ratio

Stiffness = Annotated[float, Field(**LIMITS["rotational_stiffness"].field_kwargs())]
Bearing = Annotated[float, Field(**LIMITS["bearing_stiffness"].field_kwargs())]


class SoftenedZoneSchema(_Model):
    """A stretch of the span whose bending stiffness is ``factor`` times the rest's (a cracked or
    stiffened part of the deck: a truth the identification model does not know)."""
    __qualname__ = "SoftenedZone"  # the name the API and error messages use
    start: float = bounded("zone_position", description="Where the zone starts along x (m)")
    end: float = bounded("zone_position", description="Where it ends (m), after start and at most the span")
    factor: float = bounded("zone_factor", description="Bending stiffness in the zone over that outside it")

    @model_validator(mode="after")
    def _order(self):
        if self.end <= self.start:
            raise ValueError("end: must be after start")
        return self

    def to_core(self) -> SoftenedZone:
        return SoftenedZone(start_m=self.start, end_m=self.end, factor=self.factor)


def _values(value) -> list[float]:
    """The values of a one-or-pair field (none for null)."""
    return [] if value is None else list(value) if isinstance(value, (list, tuple)) else [value]


def _pair(value):
    return tuple(value) if isinstance(value, list) else value


class BeamBridgeSchema(_Model):
    """Euler–Bernoulli beam on two supports: simply supported (closed-form modes), or with rotational
    restraint, bearings or a softened zone (Hermite finite elements); stations and vehicles ignore y."""
    __qualname__ = "BeamBridge"  # the name the API and error messages use

    kind: Literal["beam"]
    length: float = bounded("span", description="Span (m)")
    flexural_rigidity: float = bounded("flexural_rigidity", description="EI (N·m²)")
    mass_per_length: float = bounded("mass_per_length", description="μ (kg/m)")
    damping_ratio: DampingRatio = 0.02
    n_modes: int = Field(10, ge=1, le=500, description="Modes kept, 1..500")
    bottom_fibre_distance: float | None = bounded(
        "bottom_fibre_distance", None, description="Neutral axis to bottom fibre (m); needed for strain (else strain is "
        "null)")
    support_rotational_stiffness: Stiffness | Annotated[list[Stiffness], Field(min_length=2, max_length=2)] = Field(
        0.0, description="Rotational restraint at each end (N·m/rad): one value for both or [at x = 0, at x = length]; "
                         "0 pinned (closed-form modes), about 1e6·EI/length or more fixed; any restraint, bearing "
                         "or softened zone switches to Hermite finite elements")
    bearing_stiffness: Bearing | Annotated[list[Bearing], Field(min_length=2, max_length=2)] | None = Field(
        None, description="Vertical stiffness of each end's bearing (N/m): one value or a pair; null rigid")
    softened_zone: SoftenedZoneSchema | None = Field(None, description="A zone of the span with another EI")

    @model_validator(mode="after")
    def _options(self):
        for k in _values(self.bearing_stiffness):
            check_ratio("beam_bearing", k * self.length ** 3 / self.flexural_rigidity, "bearing_stiffness",
                        "the bearing's stiffness relative to the beam's, k·L³/EI,")
        if self.softened_zone is not None and self.softened_zone.end > self.length:
            raise ValueError("softened_zone.end: must be at most the span (length)")
        if self.has_options and self.n_modes > 100:
            raise ValueError("n_modes: at most 100 with support options or a softened zone (finite elements)")
        return self

    @property
    def has_options(self) -> bool:
        return bool(self.support_rotational_stiffness) or self.bearing_stiffness is not None or \
            self.softened_zone is not None

    def to_core(self) -> BeamSpec:
        return BeamSpec(length_m=self.length, flexural_rigidity_nm2=self.flexural_rigidity,
                        mass_per_length_kg_m=self.mass_per_length, damping_ratio=self.damping_ratio,
                        n_modes=self.n_modes, bottom_fibre_m=self.bottom_fibre_distance,
                        **_options(self))


class MeshSchema(_Model):
    __qualname__ = "Mesh"  # the name the API and error messages use
    nx: int = Field(48, ge=2, le=400, description="Elements along the span, 2..400")
    ny: int = Field(32, ge=1, le=400, description="Elements across the width, 1..400")


class PlateBridgeSchema(_Model):
    """Rectangular slab, thin-plate (Kirchhoff) finite elements."""
    __qualname__ = "PlateBridge"  # the name the API and error messages use

    kind: Literal["plate"]
    length: float = bounded("span", description="Span along x (m)")
    width: float = bounded("deck_width", description="Width along y (m)")
    thickness: float = bounded("thickness", description="Slab thickness (m)")
    density: float = bounded("density", description="Mass density (kg/m³)")
    elastic_modulus: float = bounded("elastic_modulus", description="Young's modulus E (Pa)")
    poisson_ratio: float = Field(0.15, ge=0, lt=0.5, description="Poisson's ratio, 0 ≤ ν < 0.5")
    damping_ratio: DampingRatio = 0.02
    n_modes: int = Field(20, ge=1, le=300, description="Modes kept, 1..300")
    mesh: MeshSchema = MeshSchema()
    supports: Literal["ss-free", "ss-all"] = Field(
        "ss-free", description="'ss-free': simply supported at x = 0 and x = length, long edges free; "
                               "'ss-all': all four edges simply supported")
    support_rotational_stiffness: Stiffness | Annotated[list[Stiffness], Field(min_length=2, max_length=2)] = Field(
        0.0, description="Rotational restraint along the supported edges x = 0 and x = length (N·m/rad per metre of "
                         "edge): one value for both or a pair; 0 pinned")
    bearing_stiffness: Bearing | Annotated[list[Bearing], Field(min_length=2, max_length=2)] | None = Field(
        None, description="Vertical bearing stiffness along those edges (N/m per metre of edge); null rigid")
    softened_zone: SoftenedZoneSchema | None = Field(
        None, description="A zone of the span with another D; start and end at multiples of length / mesh.nx keep "
                          "the elements' accuracy")

    @model_validator(mode="after")
    def _spec(self):
        check_ratio("plate_aspect", self.length / self.width, "width", "the slab's length over its width")
        aspect = (self.length / self.mesh.nx) / (self.width / self.mesh.ny)
        check_ratio("element_aspect", aspect, "mesh", "an element's length over its width, (length / nx) / "
                    "(width / ny),")
        rigidity = self.elastic_modulus * self.thickness ** 3 / (12 * (1 - self.poisson_ratio ** 2))
        for k in _values(self.bearing_stiffness):
            check_ratio("plate_bearing", k * self.length ** 3 / rigidity, "bearing_stiffness",
                        "the bearing's stiffness relative to the slab's, k·L³/D,")
        for k in _values(self.support_rotational_stiffness):
            check_ratio("plate_restraint", k * self.length / rigidity, "support_rotational_stiffness",
                        "the edges' restraint relative to the slab's stiffness, k·L/D,")
        self.to_core()  # the engine's own checks (e.g. enough elements for the modes asked): a ValueError
        return self

    def to_core(self) -> PlateSpec:
        return PlateSpec(length_m=self.length, width_m=self.width, thickness_m=self.thickness,
                         density_kg_m3=self.density, elastic_modulus_pa=self.elastic_modulus,
                         poisson_ratio=self.poisson_ratio, damping_ratio=self.damping_ratio,
                         n_modes=self.n_modes, nx=self.mesh.nx, ny=self.mesh.ny, supports=self.supports,
                         **_options(self))


def _options(bridge) -> dict:
    """The support options a bridge schema sets, for its spec (none given: the spec's defaults, so the
    modes cache keys a plain bridge as before)."""
    out = {}
    if bridge.support_rotational_stiffness:
        out["support_rotational_stiffness"] = _pair(bridge.support_rotational_stiffness)
    if bridge.bearing_stiffness is not None:
        out["bearing_stiffness"] = _pair(bridge.bearing_stiffness)
    if bridge.softened_zone is not None:
        out["softened_zone"] = bridge.softened_zone.to_core()
    return out


class ModalFileBridgeSchema(_Model):
    """The user's own FE modes, read from a file (NPZ, JSON or CSV; see docs/modal-format.md)."""
    __qualname__ = "ModalFileBridge"  # the name the API and error messages use

    kind: Literal["modal"]
    file: str = Field(description="Path to the modes file (.npz, .json or .csv)", json_schema_extra=FILE_NAME_WORDS)
    damping_ratio: DampingRatio = Field(0.02, description="Used for modes the file gives no damping for")
    n_modes: int | None = Field(None, ge=1, le=LIMITS["modes_from_file"].hi, description="Use only the first n modes")

    def to_core(self) -> ModalFileSpec:
        return ModalFileSpec(file=self.file, damping_ratio=self.damping_ratio, n_modes=self.n_modes)


BridgeSchema = Annotated[Union[BeamBridgeSchema, PlateBridgeSchema, ModalFileBridgeSchema],
                         Field(discriminator="kind")]
