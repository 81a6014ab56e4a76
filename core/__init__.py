"""axleload's numerical engine: vehicle–bridge interaction and axle-load identification.

A plain numpy/scipy library (no web framework): build a bridge spec, vehicles, a road and
stations, then :func:`simulate` (or :func:`run_case` for a :class:`Case`, with cached modes), and
:func:`identify` the axle loads from the records.

>>> from core import BeamSpec, SDOFVehicle, Station, SolverSettings, simulate
>>> beam = BeamSpec(length_m=25, flexural_rigidity_nm2=4.9e10, mass_per_length_kg_m=18358).build()
>>> res = simulate(beam, [SDOFVehicle(mass_kg=5750, stiffness_n_m=1.595e6, speed_m_s=25)], None,
...                [Station("mid", 12.5)], SolverSettings(integrator="newmark"))

This module is the engine's public API: the web layer (``app/``) and user scripts import from
``core`` only; the submodules are the engine's own business and may be reorganised. Names are
loaded on first use, so ``import core`` costs nothing and a command pulls in only what it needs
(see ``docs/architecture.md``).
"""
from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: The module that defines each public name.
_MODULES: dict[str, tuple[str, ...]] = {
    "core.bridge.beam": ("BeamSpec",),
    "core.bridge.plate": ("PlateSpec",),
    "core.bridge.restraint": ("SoftenedZone",),
    "core.bridge.modal_file": ("ModalFileSpec", "read_modes", "write_modes"),
    "core.bridge.base": ("ModalModel",),
    "core.bridge.gridded": ("ModalFileModel",),
    "core.bridge.cache": ("modal_model", "cache_key"),
    "core.bridge.perturb": ("ModelError",),
    "core.bridge.deck": ("on_deck", "off_deck_message"),
    "core.vehicles.vehicle": ("Vehicle", "MovingForce", "SDOFVehicle", "QuarterCar", "RigidBodyVehicle",
                              "DEFAULT_HALF_CAR", "DEFAULT_TRUCK"),
    "core.vehicles.roughness": ("RoughnessSpec", "roughness_coefficient"),
    "core.vehicles.road": ("RoadProfile", "profile_from_samples"),
    "core.vehicles.contact": ("ContactPatch", "DEFAULT_PATCH"),
    "core.vehicles.kinematics": ("AxlePath", "axle_paths", "crossing_duration_s", "max_axles_on_span"),
    "core.responses.stations": ("Station", "check_layout"),
    "core.responses.influence": ("InfluenceSurface", "influence_surface"),
    "core.responses.rows": ("inertia_response", "damping_response"),
    "core.simulation.solver": ("SolverSettings", "simulate"),
    "core.simulation.results": ("SimulationResult", "SUMMARY_SCORES", "result_arrays", "csv_rows",
                                "write_npz_atomic", "read_npz"),
    "core.simulation.metrics": ("axle_errors", "error_percent", "cost323_class"),
    "core.identification": ("IdentificationSettings", "NoiseSpec", "Measurements", "IdentificationResult",
                            "identify", "measurements_from_simulation", "build_problem", "strategy_names",
                            "describe_strategies", "get_strategy"),
    "core.identification.inputs": ("LOAD_PRIOR_RANGE",),
    "core.field.model": ("CalibrationSpec", "IdentificationModel", "KinematicsSpec", "calibrate_case",
                         "lines_from_dict", "lines_to_dict", "simulated_paths"),
    "core.field.detectors": ("DetectorSpec",),
    "core.cases.case": ("Case", "run_case", "identify_simulated", "check_case_layout"),
    "core.cases.measurements": ("Records", "read_records", "write_records", "records_from_simulation",
                                "identify_case"),
    "core.wim.installation": ("Installation", "Lane", "default_installation"),
    "core.wim.record": ("StreamRecord", "HIT_DTYPE"),
    "core.wim.traffic": ("TrafficSpec",),
    "core.wim.stream": ("SensorNoise", "StreamTruth", "simulate_stream", "write_forces"),
    "core.wim.temperature": ("TemperatureSpec",),
    "core.wim.formats": ("installation_channels", "read_stream", "write_stream", "iter_windows"),
    "core.wim.pipeline": ("weigh_record", "weigh_file", "weigh_windows", "merge_windows"),
    "core.wim.report": ("LegalLimits", "WIM_SCHEMA", "write_wim_outputs"),
    "core.studies.stream": ("StreamSetting", "IDEALISED_STREAM", "run_stream_study", "stream_accuracy",
                             "stream_markdown"),
    "core.studies.accuracy": ("run_study", "baseline_setting", "setting_from_case", "study_csv", "study_markdown"),
    "core.errors": ("CaseError",),
    "core.fileio": ("atomic_write", "write_json_atomic"),
    "core.warm": ("warm_up",),
}
#: Public name → the module that defines it.
_EXPORTS = {name: module for module, names in _MODULES.items() for name in names}

#: Public namespaces → the module each one is: the paper's presets, and the studies (Table 2,
#: accuracy over traffic).
_NAMESPACES = {"presets": "core.cases.presets", "table2": "core.studies.table2", "study": "core.studies.accuracy"}

__all__ = ["__version__", *_EXPORTS, *_NAMESPACES]


def __getattr__(name: str):
    if name in _NAMESPACES:
        value = importlib.import_module(_NAMESPACES[name])
    elif name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
    else:
        raise AttributeError(f"module 'core' has no attribute {name!r}")
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
