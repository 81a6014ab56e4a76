"""Field work: calibration runs, the identification's own model, and the calibrated model file."""
from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import Field, model_validator

from .base import FILE_NAME_WORDS, _Model
from .bridge import BridgeSchema, MeshSchema
from .vehicles import VehicleSchema

if TYPE_CHECKING:
    from .case import CaseSchema


class CalibrationSchema(_Model):
    """Calibration runs: each vehicle crosses the simulated bridge alone; its static loads are taken as weighed."""
    __qualname__ = "Calibration"  # the name the API and error messages use

    vehicles: list[VehicleSchema] = Field(min_length=1, max_length=10, description="The weighed calibration trucks")
    free_vibration: float = Field(1.0, ge=0, le=30, description="Free vibration recorded after each run (s), "
                                                                "for the bridge's frequencies")


#: Schema name of the calibrated model file written by ``axleload calibrate``.
CALIBRATED_MODEL_SCHEMA = "axleload.calibrated-model/1"


class IdentificationModelSchema(_Model):
    """The model the identification uses, when it is not the simulating model itself."""
    __qualname__ = "IdentificationModel"  # the name the API and error messages use

    bridge: BridgeSchema | None = Field(None, description="Another bridge specification (mesh, modes file); default: "
                                                    "the simulated bridge's")
    stiffness_factor: float = Field(1.0, gt=0, le=10, description="Model stiffness / the bridge's (E or EI)")
    mass_factor: float = Field(1.0, gt=0, le=10, description="Model mass / the bridge's (density)")
    damping_ratio: float | None = Field(None, ge=0, lt=1, description="The model's damping ratio (every mode)")
    n_modes: int | None = Field(None, ge=1, le=500, description="Modes in the model")
    mesh: MeshSchema | None = Field(None, description="The model's mesh (plate)")
    calibration: CalibrationSchema | None = Field(None, description="Calibrate the model with known trucks first")
    file: str | None = Field(None, description="A calibrated model file written by 'axleload calibrate'; its "
                                               "bridge and factors replace the fields above",
                             json_schema_extra=FILE_NAME_WORDS)
    use: Literal["model", "influence_lines"] = Field(
        "model", description="With 'file': identify through the calibrated model (modes), or through its "
                             "calibrated influence lines alone (no modes; inertia 'none')")

    @model_validator(mode="after")
    def _file_alone(self):
        if self.file is not None and (self.bridge is not None or self.calibration is not None or self.mesh is not None
                                      or self.n_modes is not None or self.damping_ratio is not None
                                      or self.stiffness_factor != 1.0 or self.mass_factor != 1.0):
            raise ValueError("file: a calibrated model file already holds the bridge and its factors; give it alone")
        if self.use == "influence_lines" and self.file is None:
            raise ValueError("use: 'influence_lines' needs a calibrated model file ('file')")
        return self

    def to_core(self):
        from core import ModelError
        from core import CalibrationSpec, IdentificationModel

        if self.file is not None:
            return load_calibrated_model(self.file, use=self.use)
        error = ModelError(stiffness_factor=self.stiffness_factor, mass_factor=self.mass_factor,
                           damping_ratio=self.damping_ratio, n_modes=self.n_modes,
                           mesh=None if self.mesh is None else (self.mesh.nx, self.mesh.ny))
        calibration = None if self.calibration is None else CalibrationSpec(
            vehicles=tuple(v.to_core() for v in self.calibration.vehicles),
            free_vibration_s=self.calibration.free_vibration)
        return IdentificationModel(bridge=None if self.bridge is None else self.bridge.to_core(), error=error,
                                   calibration=calibration)


def load_calibrated_model(path: str, use: str = "model"):
    """Read a calibrated model file (``axleload calibrate``) into the engine's IdentificationModel.

    Raises a ValueError naming the problem (reported against ``identification.model.file``).
    """
    import json
    from pathlib import Path

    from pydantic import TypeAdapter

    from core import ModelError
    from core import CaseError
    from core import IdentificationModel, lines_from_dict

    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"cannot read {path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path} is not JSON ({exc.msg}, line {exc.lineno})") from None
    if not isinstance(data, dict) or data.get("schema") != CALIBRATED_MODEL_SCHEMA:
        raise ValueError(f"{path} is not a calibrated model file (schema {CALIBRATED_MODEL_SCHEMA!r})")
    name = Path(path).name
    try:
        if use == "influence_lines":
            return IdentificationModel(influence_lines=lines_from_dict(data["influence_lines"]), source=name)
        bridge = TypeAdapter(BridgeSchema).validate_python(data["bridge"]).to_core()
        f = data["model"]
        mesh = f.get("mesh")
        error = ModelError(stiffness_factor=float(f["stiffness_factor"]), mass_factor=float(f["mass_factor"]),
                           damping_ratio=f.get("damping_ratio"), n_modes=f.get("n_modes"),
                           mesh=None if mesh is None else (int(mesh[0]), int(mesh[1])))
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{path}: missing or malformed entry {exc}") from None
    except CaseError as exc:
        raise ValueError(f"{path}: {exc}") from None
    return IdentificationModel(bridge=bridge, error=error, source=name)


def calibrated_model_document(case: "CaseSchema", calib) -> dict:
    """The calibrated model file (``axleload calibrate``): the model's bridge, its factors, the lines found."""
    from dataclasses import asdict

    from core import lines_to_dict

    ident = case.identification
    spec = ident.model if ident is not None else None
    bridge = spec.bridge if spec is not None and spec.bridge is not None else case.bridge
    error = asdict(calib.error)
    return {"schema": CALIBRATED_MODEL_SCHEMA, "bridge": bridge.model_dump(mode="json"), "model": error,
            "response": ident.response, "stations": [s.model_dump(mode="json") for s in case.stations
                                                     if s.name in ident.stations],
            "calibration": calib.to_dict(), "influence_lines": lines_to_dict(calib.influence_lines)}
