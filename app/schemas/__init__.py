"""The case file (JSON) as pydantic models: the one schema the CLI and the web API validate with.

Field names are the user-facing contract; every field says its unit and bounds. ``CaseSchema.to_core()``
turns a validated case into the engine's frozen dataclasses (:mod:`core`), which know nothing of
pydantic. One module per part of the case: :mod:`.bridge`, :mod:`.vehicles`, :mod:`.crossing` (road,
stations, contact patch, solver), :mod:`.identification`, :mod:`.field` (calibration and the
identification's model), :mod:`.case`, and :mod:`.requests` (sweeps, studies); every name is
imported from here (``from app.schemas import CaseSchema``).
"""
from __future__ import annotations

from .base import DampingRatio, Positive
from .bridge import BeamBridgeSchema, BridgeSchema, MeshSchema, ModalFileBridgeSchema, PlateBridgeSchema
from .case import CaseSchema
from .crossing import ContactPatchSchema, RoadProfileSchema, RoadSchema, SolverSchema, StationSchema
from .field import (CALIBRATED_MODEL_SCHEMA, CalibrationSchema, IdentificationModelSchema, calibrated_model_document,
                    load_calibrated_model)
from .identification import DetectorsSchema, IdentificationSchema, NoiseSchema
from .requests import StudyRequestSchema, SweepSchema
from .vehicles import (ForceVehicleSchema, HalfCarVehicleSchema, PerAxle, PerAxleDamping, QuarterCarVehicleSchema,
                       SDOFVehicleSchema, TruckVehicleSchema, VehicleSchema)

__all__ = ["BeamBridgeSchema", "BridgeSchema", "CALIBRATED_MODEL_SCHEMA", "CalibrationSchema", "CaseSchema",
           "ContactPatchSchema", "DampingRatio", "DetectorsSchema", "ForceVehicleSchema", "HalfCarVehicleSchema",
           "IdentificationModelSchema", "IdentificationSchema", "MeshSchema", "ModalFileBridgeSchema", "NoiseSchema",
           "PerAxle", "PerAxleDamping", "PlateBridgeSchema", "Positive", "QuarterCarVehicleSchema",
           "RoadProfileSchema", "RoadSchema", "SDOFVehicleSchema", "SolverSchema", "StationSchema",
           "StudyRequestSchema", "SweepSchema", "TruckVehicleSchema", "UNION_TAGS", "VehicleSchema",
           "calibrated_model_document", "clean_loc", "load_calibrated_model"]


def _kinds(union) -> set[str]:
    from typing import get_args

    members = get_args(get_args(union)[0])  # Annotated[Union[...], Field] → the union's members
    return {get_args(m.model_fields["kind"].annotation)[0] for m in members}


#: Discriminator tags pydantic puts into error locations of the bridge and vehicle unions.
UNION_TAGS = _kinds(BridgeSchema) | _kinds(VehicleSchema)


def clean_loc(loc) -> tuple:
    """An error location without pydantic's union tags: ``vehicles.0.sdof.mass`` → ``vehicles.0.mass``."""
    out = []
    for i, part in enumerate(loc):
        after_union = i > 0 and (loc[i - 1] == "bridge" or isinstance(loc[i - 1], int))
        if isinstance(part, str) and (part in UNION_TAGS and after_union or part.startswith("function-")):
            continue
        out.append(part)
    return tuple(out)
