"""The rest of a crossing: the road, the measuring stations, the tyre contact patch and the solver."""
from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from core import (DEFAULT_PATCH, ContactPatch, RoughnessSpec, SolverSettings, Station, profile_from_samples,
                  roughness_coefficient)

from .base import _Model
from .limits import bounded, each


class RoadProfileSchema(_Model):
    __qualname__ = "RoadProfile"  # the name the API and error messages use
    x: list[each("profile_x")] = Field(min_length=2, description="Positions along the road (m), strictly increasing")
    elevation: list[each("profile_elevation")] = Field(min_length=2, description="Elevation (m, upward positive)")


class RoadSchema(_Model):
    __qualname__ = "Road"  # the name the API and error messages use
    roughness: str | float = Field(
        "smooth", description="'smooth', ISO 8608 class 'A'..'H', 'good' | 'average' | 'poor', or "
                              "Φ(n0) in m³/cycle at n0 = 1/(2π) cycle/m")
    n_min: float = Field(0.01, ge=0.005, le=1.0, description="Lowest spatial frequency (cycle/m), 0.005..1")
    n_max: float = Field(3.0, gt=0, le=10, description="Highest spatial frequency (cycle/m), ≤ 10")
    seed: int | None = Field(None, ge=0, description="Random seed (same seed → same road)")
    profile: RoadProfileSchema | None = Field(None, description="A measured profile instead of a random one")
    tracks: Literal["same", "independent"] = Field(
        "same", description="'same': one profile under every wheel path; 'independent': each lateral wheel "
                            "path gets its own random profile (same spectrum, seed derived from its position)")

    @model_validator(mode="after")
    def _check(self):
        if self.n_min >= self.n_max:
            raise ValueError("n_min: must be below n_max")
        if self.profile is not None and self.tracks == "independent":
            raise ValueError("tracks: 'independent' needs a random road; a given profile lies under every wheel")
        if self.profile is None:
            try:
                roughness_coefficient(self.roughness)
            except ValueError as exc:
                raise ValueError(f"roughness: {exc}") from None
            try:
                self.to_core()  # the band against the spectral resolution, checked by the engine
            except ValueError as exc:
                raise ValueError(f"n_min: {exc}") from None
        return self

    def to_core(self):
        if self.profile is not None:
            return profile_from_samples(self.profile.x, self.profile.elevation)
        return RoughnessSpec(phi0_m3=roughness_coefficient(self.roughness), n_min=self.n_min,
                             n_max=self.n_max, seed=self.seed, independent_tracks=self.tracks == "independent")


class StationSchema(_Model):
    __qualname__ = "Station"  # the name the API and error messages use
    name: str = Field(min_length=1, max_length=64, description="Station name, unique in the case")
    x: float = Field(description="x on the deck (m), 0..length")
    y: float = Field(0.0, description="y on the deck (m), 0..width (ignored by beams)")

    def to_core(self) -> Station:
        return Station(name=self.name, x_m=self.x, y_m=self.y)


class ContactPatchSchema(_Model):
    """A wheel's tyre contact rectangle (default: the AASHTO LRFD design tyre, 0.25 m × 0.50 m)."""
    __qualname__ = "ContactPatch"  # the name the API and error messages use

    length: float = bounded("patch_size", DEFAULT_PATCH.length_m, description="Along the travel direction (m)")
    width: float = bounded("patch_size", DEFAULT_PATCH.width_m, description="Across the deck (m)")

    def to_core(self) -> ContactPatch:
        return ContactPatch(length_m=self.length, width_m=self.width)


_PATCH_TEXT = ("Tyre contact patch of every wheel: a plate's strain under a point load is singular (it grows "
               "with the mesh), so the strain influence is averaged over the patch; null: point loads")


def _patch(spec: "ContactPatchSchema | None") -> ContactPatch | None:
    return None if spec is None else spec.to_core()


class SolverSchema(_Model):
    __qualname__ = "Solver"  # the name the API and error messages use
    time_step: float = bounded("time_step", 0.001, description="Time step (s)")
    integrator: Literal["rk4", "newmark"] = Field(
        "rk4", description="'rk4' (the paper's; conditionally stable) or 'newmark' (average acceleration)")
    free_vibration_time: float = Field(0.0, ge=0, le=60, description="Time simulated after the last axle leaves (s)")
    strain_formula: Literal["exact", "three_node"] = Field(
        "exact", description="'exact': from the model's curvature; 'three_node': the paper's eq. 22")
    loss_of_contact: bool = Field(True, description="Release a wheel whose force would turn negative")
    static_correction: bool = Field(
        True, description="Add the static response of the truncated modes to station records (plate, beam)")
    contact_patch: ContactPatchSchema | None = Field(default_factory=ContactPatchSchema, description=_PATCH_TEXT)

    def to_core(self) -> SolverSettings:
        return SolverSettings(time_step_s=self.time_step, integrator=self.integrator,
                              free_vibration_s=self.free_vibration_time, strain_formula=self.strain_formula,
                              loss_of_contact=self.loss_of_contact, static_correction=self.static_correction,
                              contact_patch=_patch(self.contact_patch))
