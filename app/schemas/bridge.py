"""Bridges of the case file: a beam, a plate, or the user's own modes from a file."""
from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field, model_validator

from core import BeamSpec, ModalFileSpec, PlateSpec

from .base import DampingRatio, _Model


class BeamBridgeSchema(_Model):
    """Simply supported Euler–Bernoulli beam (closed-form modes); stations and vehicles ignore y."""
    __qualname__ = "BeamBridge"  # the name the API and error messages use

    kind: Literal["beam"]
    length: float = Field(gt=0, le=500, description="Span (m), 0 < length ≤ 500")
    flexural_rigidity: float = Field(gt=0, allow_inf_nan=False, description="EI (N·m²), > 0")
    mass_per_length: float = Field(gt=0, allow_inf_nan=False, description="μ (kg/m), > 0")
    damping_ratio: DampingRatio = 0.02
    n_modes: int = Field(10, ge=1, le=500, description="Modes kept, 1..500")
    bottom_fibre_distance: float | None = Field(
        None, gt=0, description="Neutral axis to bottom fibre (m); needed for strain (else strain is null)")

    def to_core(self) -> BeamSpec:
        return BeamSpec(length_m=self.length, flexural_rigidity_nm2=self.flexural_rigidity,
                        mass_per_length_kg_m=self.mass_per_length, damping_ratio=self.damping_ratio,
                        n_modes=self.n_modes, bottom_fibre_m=self.bottom_fibre_distance)


class MeshSchema(_Model):
    __qualname__ = "Mesh"  # the name the API and error messages use
    nx: int = Field(48, ge=2, le=400, description="Elements along the span, 2..400")
    ny: int = Field(32, ge=1, le=400, description="Elements across the width, 1..400")


class PlateBridgeSchema(_Model):
    """Rectangular slab, thin-plate (Kirchhoff) finite elements."""
    __qualname__ = "PlateBridge"  # the name the API and error messages use

    kind: Literal["plate"]
    length: float = Field(gt=0, le=500, description="Span along x (m), 0 < length ≤ 500")
    width: float = Field(gt=0, le=100, description="Width along y (m), 0 < width ≤ 100")
    thickness: float = Field(gt=0, le=10, description="Slab thickness (m), 0 < thickness ≤ 10")
    density: float = Field(gt=0, le=1e5, description="Mass density (kg/m³)")
    elastic_modulus: float = Field(gt=0, allow_inf_nan=False, description="Young's modulus E (Pa)")
    poisson_ratio: float = Field(0.15, ge=0, lt=0.5, description="Poisson's ratio, 0 ≤ ν < 0.5")
    damping_ratio: DampingRatio = 0.02
    n_modes: int = Field(20, ge=1, le=300, description="Modes kept, 1..300")
    mesh: MeshSchema = MeshSchema()
    supports: Literal["ss-free", "ss-all"] = Field(
        "ss-free", description="'ss-free': simply supported at x = 0 and x = length, long edges free; "
                               "'ss-all': all four edges simply supported")

    @model_validator(mode="after")
    def _spec(self):
        self.to_core()  # the engine's own checks (e.g. enough elements for the modes asked): a ValueError
        return self

    def to_core(self) -> PlateSpec:
        return PlateSpec(length_m=self.length, width_m=self.width, thickness_m=self.thickness,
                         density_kg_m3=self.density, elastic_modulus_pa=self.elastic_modulus,
                         poisson_ratio=self.poisson_ratio, damping_ratio=self.damping_ratio,
                         n_modes=self.n_modes, nx=self.mesh.nx, ny=self.mesh.ny, supports=self.supports)


class ModalFileBridgeSchema(_Model):
    """The user's own FE modes, read from a file (NPZ, JSON or CSV; see docs/modal-format.md)."""
    __qualname__ = "ModalFileBridge"  # the name the API and error messages use

    kind: Literal["modal"]
    file: str = Field(description="Path to the modes file (.npz, .json or .csv)")
    damping_ratio: DampingRatio = Field(0.02, description="Used for modes the file gives no damping for")
    n_modes: int | None = Field(None, ge=1, description="Use only the first n modes")

    def to_core(self) -> ModalFileSpec:
        return ModalFileSpec(file=self.file, damping_ratio=self.damping_ratio, n_modes=self.n_modes)


BridgeSchema = Annotated[Union[BeamBridgeSchema, PlateBridgeSchema, ModalFileBridgeSchema],
                         Field(discriminator="kind")]
