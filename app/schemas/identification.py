"""The identification block: records, stations, method, noise, kinematics and the model used."""
from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from core import LOAD_PRIOR_RANGE, IdentificationSettings, NoiseSpec, describe_strategies, strategy_names

from .base import _Model
from .limits import each
from .crossing import _PATCH_TEXT, ContactPatchSchema, _patch
from .field import IdentificationModelSchema


class NoiseSchema(_Model):
    __qualname__ = "Noise"  # the name the API and error messages use
    level: float = Field(0.0, ge=0, le=1, description="Noise level E (0.05 = 5 %), 0 ≤ E ≤ 1")
    model: Literal["std", "proportional"] = Field(
        "std", description="'std': R + E·σ(R)·N(0,1); 'proportional': R·(1 + E·N(0,1))")
    seed: int | None = Field(1, ge=0, description="Random seed of the noise")

    def to_core(self) -> NoiseSpec:
        return NoiseSpec(level=self.level, model=self.model, seed=self.seed)


_UNLIMITED = " or ".join(f"'{d['name']}'" for d in describe_strategies() if not d["needs_determined"])
_METHODS_TEXT = "; ".join(f"'{d['name']}': {d['summary']}" for d in describe_strategies())


class DetectorsSchema(_Model):
    """Axle detectors: where the axle paths come from in the field."""
    __qualname__ = "Detectors"  # the name the API and error messages use

    source: Literal["exact", "detectors"] = Field(
        "exact", description="'exact': the simulation's own axle paths (the idealised setting); 'detectors': "
                             "speed, acceleration and spacings estimated from axle-detector hit times")
    positions: list[Annotated[float, Field(ge=-1000, le=1000, allow_inf_nan=False)]] | None = Field(
        None, min_length=2, max_length=20, description="x of each detector (m), before or on the bridge; ≥ 2 "
                                                       "(3 or more also estimate the acceleration)")
    resolution: float = Field(0.001, ge=0, le=0.1, description="Time resolution of the hit times (s)")
    jitter: float = Field(0.0, ge=0, le=0.1, description="Standard deviation of a Gaussian timing error (s)")
    seed: int | None = Field(0, ge=0, description="Seed of the jitter")

    @model_validator(mode="after")
    def _positions(self):
        if self.source == "detectors" and not self.positions:
            raise ValueError("positions: detector kinematics need at least two detector positions")
        return self

    def to_core(self):
        from core import DetectorSpec
        from core import KinematicsSpec

        if self.source == "exact":
            return KinematicsSpec()
        return KinematicsSpec(source="detectors", detectors=DetectorSpec(
            positions_m=tuple(self.positions), resolution_s=self.resolution, jitter_s=self.jitter, seed=self.seed))


class IdentificationSchema(_Model):
    """Identify the axle loads from station records (the paper's method and others)."""
    __qualname__ = "Identification"  # the name the API and error messages use

    response: Literal["deflection", "strain"] = Field("deflection", description="Which records are used")
    stations: list[str] = Field(min_length=1, max_length=50, description="Names of the stations used")
    method: Literal[strategy_names()] = Field(  # type: ignore[valid-type]  (the registry's names)
        "paper", description=_METHODS_TEXT, json_schema_extra={"x-strategies": describe_strategies()})
    inertia: Literal["none", "full", "sensors"] = Field(
        "full", description="Bridge inertia term: 'none' (conventional B-WIM), 'full' (whole-bridge accelerations "
                            "of the simulation: the paper's idealisation), 'sensors' (from accelerometers)")
    accelerometers: list[str] = Field(default_factory=list, description="Stations with accelerometers ('sensors')")
    regularization: each("regularization") | Literal["auto", "gcv", "lcurve"] = Field(
        "auto", description="Dimensionless weight ≥ 0, or 'gcv' / 'lcurve' / 'auto' (= GCV)")
    noise: NoiseSchema = NoiseSchema()
    influence: Literal["auto", "static", "modal"] = Field(
        "auto", description="Influence surfaces from the static stiffness (the paper's) or the truncated modes; "
                            "'auto': static for plate and beam, modal for imported modes")
    include_damping: bool | None = Field(
        None, description="Also subtract the bridge's damping-force response (default: no for 'paper', "
                          "yes for the other methods when an inertia term is used)")
    trim_fraction: float = Field(0.1, ge=0, lt=0.5, description="Span share excluded at each end (trimmed error)")
    load_prior: float | None = Field(
        None, ge=LOAD_PRIOR_RANGE[0], le=LOAD_PRIOR_RANGE[1],
        description="Method 'crossing' only: a vehicle-dynamics prior on the time-varying loads, the standard "
                    "deviation of each axle's load about its static weight as a share of the mean static axle "
                    "weight (e.g. 0.3, the field setting's); omitted: a weak prior")
    contact_patch: ContactPatchSchema | None = Field(
        default_factory=ContactPatchSchema, description="The tyre contact patch the identification model assumes. "
        + _PATCH_TEXT)
    model: IdentificationModelSchema | None = Field(
        None, description="The model identification uses; omitted: the simulating model itself (no model error, "
                          "the idealised inverse problem)")
    kinematics: DetectorsSchema = Field(DetectorsSchema(), description="Where the axle paths come from (exact or detectors)")

    @model_validator(mode="after")
    def _sensors(self):
        if self.inertia == "sensors" and not self.accelerometers:
            raise ValueError("accelerometers: inertia 'sensors' needs at least one accelerometer station")
        if self.load_prior is not None and self.method != "crossing":
            raise ValueError(f"load_prior: applies to method 'crossing' only, not {self.method!r}")
        return self

    def to_core(self) -> IdentificationSettings:
        return IdentificationSettings(
            response=self.response, stations=tuple(self.stations), method=self.method, inertia=self.inertia,
            accelerometers=tuple(self.accelerometers), regularization=self.regularization, noise=self.noise.to_core(),
            influence=self.influence, include_damping=self.include_damping, trim_fraction=self.trim_fraction,
            contact_patch=_patch(self.contact_patch), load_prior=self.load_prior)
