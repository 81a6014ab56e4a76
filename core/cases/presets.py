"""The paper's case studies (Deng & Cai 2010, Table 2) as named case files.

Every preset is a plain case-file dictionary (the JSON users write, :func:`preset`), so it runs
through exactly the same validation and engine as a user's own case; :func:`case` gives the same
preset as the engine's :class:`~core.cases.case.Case` (a test checks that it equals what the case-file
schema makes of the dictionary). All four stations of the paper's Table 1 are
always simulated; the preset's ``identification.stations`` says which ones are used, so presets that
differ only in the station (or in noise, or in inertia handling) share one simulation.

Case data (the paper's section 4): a simply supported slab 12 m × 8 m × 0.3 m, 2300 kg/m³,
E = 210 GPa as printed, ν = 0.15, supported along the two 8 m edges; damping 2 % (not given by
the paper); SDOF vehicle 5000 kg, 1.0e6 N/m, 500 N·s/m; 10 m/s; dt = 0.001 s (RK4). Stations S1
(3.2, 2.0), S2 (6.0, 2.0), S4 (3.2, 4.0), S5 (6.0, 4.0); routes R1..R4 at y = 1, 2, 4, 6 m.
Vehicles start 10 m before the bridge (:data:`APPROACH_M`).
"""
from __future__ import annotations

import copy

#: Vehicles start 10 m before the bridge, at rest on the road: they arrive with the bounce the
#: approach's roughness has built up, as real traffic does (the paper does not say where they start).
APPROACH_M = -10.0
ROUTES_Y_M = {"R1": 1.0, "R2": 2.0, "R3": 4.0, "R4": 6.0}
STATIONS = {"S1": (3.2, 2.0), "S2": (6.0, 2.0), "S4": (3.2, 4.0), "S5": (6.0, 4.0)}

_BASELINE = {
    "bridge": {"kind": "plate", "length": 12.0, "width": 8.0, "thickness": 0.3, "density": 2300.0,
               "elastic_modulus": 2.1e11, "poisson_ratio": 0.15, "damping_ratio": 0.02,
               "n_modes": 20, "mesh": {"nx": 48, "ny": 32}},
    "vehicles": [{"kind": "sdof", "mass": 5000.0, "stiffness": 1.0e6, "damping": 500.0,
                  "speed": 10.0, "lateral_position": ROUTES_Y_M["R2"], "start_position": APPROACH_M}],
    "road": {"roughness": "average", "seed": 1},
    "stations": [{"name": n, "x": x, "y": y} for n, (x, y) in STATIONS.items()],
    "solver": {"time_step": 0.001, "integrator": "rk4"},
    "identification": {"response": "deflection", "stations": ["S5"], "method": "paper",
                       "inertia": "full", "regularization": "auto",
                       "noise": {"level": 0.0, "model": "std", "seed": 1}},
}


def _second_vehicle(route: str) -> dict:
    v = copy.deepcopy(_BASELINE["vehicles"][0])
    v.update(lateral_position=ROUTES_Y_M[route], start_position=APPROACH_M - 4.0)  # 4 m behind the first
    return v


#: name → (description, dotted-path overrides of the baseline)
_VARIANTS: dict[str, tuple[str, dict]] = {
    "baseline": ("S5, route R2, 10 m/s, average road, no noise, inertia considered", {}),
    "inertia-no": ("baseline, bridge inertia not considered (conventional B-WIM)",
                   {"identification.inertia": "none"}),
    "station-S4": ("baseline measured at S4", {"identification.stations": ["S4"]}),
    "station-S2": ("baseline measured at S2", {"identification.stations": ["S2"]}),
    "station-S1": ("baseline measured at S1", {"identification.stations": ["S1"]}),
    "speed-5": ("baseline at 5 m/s", {"vehicles.0.speed": 5.0}),
    "speed-20": ("baseline at 20 m/s", {"vehicles.0.speed": 20.0}),
    "route-R1": ("baseline on route R1 (y = 1 m)", {"vehicles.0.lateral_position": ROUTES_Y_M["R1"]}),
    "route-R3": ("baseline on route R3 (y = 4 m)", {"vehicles.0.lateral_position": ROUTES_Y_M["R3"]}),
    "road-good": ("baseline on a good road", {"road.roughness": "good"}),
    "road-poor": ("baseline on a poor road", {"road.roughness": "poor"}),
    "noise-5": ("baseline with 5 % measurement noise", {"identification.noise.level": 0.05}),
    "noise-10": ("baseline with 10 % measurement noise", {"identification.noise.level": 0.10}),
    "two-vehicles-same-lane": (
        "two vehicles on R1, the second 4 m behind; stations S4 and S5",
        {"vehicles.0.lateral_position": ROUTES_Y_M["R1"], "vehicles.1": _second_vehicle("R1"),
         "identification.stations": ["S4", "S5"]}),
    "two-vehicles-two-lanes": (
        "first vehicle on R1, second on R4 4 m behind; stations S4 and S5",
        {"vehicles.0.lateral_position": ROUTES_Y_M["R1"], "vehicles.1": _second_vehicle("R4"),
         "identification.stations": ["S4", "S5"]}),
}

#: Crossings in a field-realistic setting, beside the paper's (not rows of Table 2): name →
#: (description, dotted-path overrides of the baseline).
_FIELD_VARIANTS: dict[str, tuple[str, dict]] = {
    "field-realistic": (
        "baseline in the accuracy study's realistic setting (docs/accuracy.md): the bridge has 3 % damping, the "
        "model E x 0.95, density x 1.03, 2 % damping, 24x16 mesh, 10 modes, calibrated with a 3-axle truck at 5 m/s; "
        "axle detectors at -7, -3.5, 1 m; inertia from accelerometers at S1, S2, S4; all four stations; 2 % noise",
        {"bridge.damping_ratio": 0.03, "identification.method": "crossing", "identification.inertia": "sensors",
         "identification.stations": list(STATIONS), "identification.accelerometers": ["S1", "S2", "S4"],
         "identification.noise.level": 0.02,
         "identification.model": {"stiffness_factor": 0.95, "mass_factor": 1.03, "damping_ratio": 0.02,
                                  "n_modes": 10, "mesh": {"nx": 24, "ny": 16},
                                  "calibration": {"vehicles": [{"kind": "truck", "speed": 5.0,
                                                                "lateral_position": ROUTES_Y_M["R2"],
                                                                "start_position": APPROACH_M, "track": 1.8}]}},
         "identification.kinematics": {"source": "detectors", "positions": [-7.0, -3.5, 1.0], "resolution": 0.001}}),
}

#: The paper's Table 2 (identification error, %): preset → (deflection, strain). The paper gives one
#: pair of two-vehicle numbers per vehicle without saying which case; both presets carry them.
PAPER_TABLE2 = {
    "inertia-no": (29.69, 32.51), "baseline": (0.78, 10.36), "station-S4": (1.40, 13.26),
    "station-S2": (8.53, 18.07), "station-S1": (13.95, 27.37), "speed-5": (0.90, 10.55),
    "speed-20": (0.93, 10.92), "route-R1": (0.24, 10.78), "route-R3": (0.78, 10.87),
    "road-good": (0.76, 10.42), "road-poor": (1.24, 10.27), "noise-5": (2.72, 10.63),
    "noise-10": (5.37, 12.22),
}
PAPER_TWO_VEHICLES = {0: (5.15, 20.62), 1: (3.62, 17.09)}


def paper_slab(n_modes: int = 20, nx: int = 48, ny: int = 32):
    """The paper's slab as an engine :class:`~core.bridge.plate.PlateSpec` (from the baseline preset)."""
    from ..bridge.plate import PlateSpec

    b = _BASELINE["bridge"]
    return PlateSpec(length_m=b["length"], width_m=b["width"], thickness_m=b["thickness"],
                     density_kg_m3=b["density"], elastic_modulus_pa=b["elastic_modulus"],
                     poisson_ratio=b["poisson_ratio"], damping_ratio=b["damping_ratio"],
                     n_modes=n_modes, nx=nx, ny=ny)


def set_path(case: dict, path: str, value, strict: bool = False) -> None:
    """Set a dotted path (``"vehicles.0.speed"``) in a case dictionary; list indices are numbers.

    An index one past the end of a list appends (so a variant can add a vehicle). With ``strict``
    every key must already exist (a sweep over a full case): otherwise ``KeyError``; a path
    through a number or text raises ``TypeError``.
    """
    parts = path.split(".")
    node = case
    for key in parts[:-1]:
        if isinstance(node, list):
            node = node[int(key)]
        elif isinstance(node, dict):
            if strict and key not in node:
                raise KeyError(key)
            node = node.setdefault(key, {})
        else:
            raise TypeError(f"{key!r}: the path runs through a value, not a block")
    last = parts[-1]
    if not isinstance(node, (list, dict)):
        raise TypeError(f"{last!r}: the path runs through a value, not a block")
    if strict and isinstance(node, dict) and last not in node:
        raise KeyError(last)
    if isinstance(node, list):
        idx = int(last)
        if idx == len(node):
            node.append(copy.deepcopy(value))
        else:
            node[idx] = copy.deepcopy(value)
    else:
        node[last] = copy.deepcopy(value)


#: The weigh-in-motion installation of the traffic targets (issue 17), as a case file of
#: ``axleload stream simulate`` (app/schemas/wim.py): the paper's slab, two lanes (y = 2 and 6 m),
#: seven strain gauges across mid-span, two near the entry support, three accelerometers not on one
#: line, axle detectors 4 m and 1 m before the bridge; an hour at 300 trucks/h plus 800 cars/h.
#: Equal to :func:`core.wim.installation.default_installation` (a test keeps them equal).
_WIM = {
    "bridge": copy.deepcopy(_BASELINE["bridge"]),
    "stations": ([{"name": f"G{i}", "x": 6.0, "y": float(i)} for i in range(1, 8)]
                 + [{"name": "E1", "x": 0.5, "y": 2.0}, {"name": "E2", "x": 0.5, "y": 6.0},
                    {"name": "A1", "x": 3.0, "y": 2.0}, {"name": "A2", "x": 6.0, "y": 6.0},
                    {"name": "A3", "x": 9.0, "y": 3.5}]),
    "lanes": [{"y": 2.0}, {"y": 6.0}],
    "kinematics": {"source": "detectors", "positions": [-4.0, -1.0], "resolution": 0.001, "jitter": 0.0},
    "identification": {"response": "strain", "stations": [f"G{i}" for i in range(1, 8)],
                       "accelerometers": ["A1", "A2", "A3"]},
    "traffic": {"trucks_per_h": [210.0, 90.0], "cars_per_h": [300.0, 500.0],
                "truck_speed": {"mean": 20.0, "std": 2.5}, "car_speed": {"mean": 24.0, "std": 3.0},
                "speed_range": [12.0, 33.0], "min_headway": 1.0, "wander": 0.15, "road": "good",
                "platoon_share": 0.05, "run_up": 30.0, "seed": 1, "duration": 3600.0},
    "noise": {"strain_rms": 0.2e-6, "deflection_rms": 2e-6, "acceleration_rms": 0.002,
              "offsets": {"strain": 30e-6, "deflection": 1e-4, "acceleration": 0.005},
              "drift": {"strain_per_hour": 3e-6, "period": 86400.0}, "seed": None},
    "solver": {"time_step": 0.001, "integrator": "rk4"},
    "sample_rate": 500.0,
}
#: Installation presets (not crossings: no vehicles; ``axleload stream simulate`` reads them).
_INSTALLATIONS = {"wim": ("weigh-in-motion installation of the traffic targets: paper slab, two lanes, 7 mid-span "
                          "and 2 entry strain gauges, 3 accelerometers, detectors; an hour at 300 trucks/h + cars",
                          _WIM)}


def names() -> list[str]:
    """Preset names, in the order of the paper's Table 2."""
    return list(_VARIANTS)


def field_names() -> list[str]:
    """Names of the field-realistic crossings (:data:`_FIELD_VARIANTS`), listed after the paper's."""
    return list(_FIELD_VARIANTS)


def installation_names() -> list[str]:
    """Names of the installation presets (:data:`_INSTALLATIONS`): case files of ``stream simulate``."""
    return list(_INSTALLATIONS)


def all_names() -> list[str]:
    """Every preset: the paper's crossings, the field-realistic ones, then the installations."""
    return names() + field_names() + installation_names()


def describe(name: str) -> str:
    if name in _INSTALLATIONS:
        return _INSTALLATIONS[name][0]
    return (_FIELD_VARIANTS if name in _FIELD_VARIANTS else _VARIANTS)[name][0]


def preset(name: str) -> dict:
    """The case file of a preset (a fresh copy)."""
    if name in _INSTALLATIONS:
        return copy.deepcopy(_INSTALLATIONS[name][1])
    variants = _FIELD_VARIANTS if name in _FIELD_VARIANTS else _VARIANTS
    if name not in variants:
        raise KeyError(f"unknown preset {name!r}; known: {', '.join(all_names())}")
    case = copy.deepcopy(_BASELINE)
    for path, value in variants[name][1].items():
        set_path(case, path, value)
    return case


def paper_value(name: str, response: str, axle_row: int = 0) -> float | None:
    """The paper's Table 2 error (%) for a preset, response and (two-vehicle) vehicle index."""
    col = 0 if response == "deflection" else 1
    if name.startswith("two-vehicles"):
        return PAPER_TWO_VEHICLES[axle_row][col]
    pair = PAPER_TABLE2.get(name)
    return None if pair is None else pair[col]


# ------------------------------------------------------------------------------------------------
# Presets as engine cases (no schema needed: the studies in core run them)

# Case-file keys the presets use, per block: a preset using any other key is refused rather than
# converted with that key silently dropped.
_PRESET_KEYS = {
    "case": {"bridge", "vehicles", "road", "stations", "solver", "identification"},
    "bridge": {"kind", "length", "width", "thickness", "density", "elastic_modulus", "poisson_ratio",
               "damping_ratio", "n_modes", "mesh"},
    "vehicle": {"kind", "mass", "stiffness", "damping", "speed", "lateral_position", "start_position"},
    "road": {"roughness", "seed"},
    "solver": {"time_step", "integrator"},
    "identification": {"response", "stations", "method", "inertia", "accelerometers", "regularization", "noise"},
}


def _keys(block: dict, kind: str) -> dict:
    unknown = set(block) - _PRESET_KEYS[kind]
    if unknown:
        raise ValueError(f"{kind}: keys {sorted(unknown)} are not converted by core.cases.presets.case_from_dict")
    return block


def case_from_dict(data: dict):
    """A preset-style case dictionary (:func:`preset`, possibly with :func:`set_path` overrides) as a
    :class:`~core.cases.case.Case`: a plate bridge, SDOF vehicles, a named roughness, the paper's stations,
    solver and identification blocks. Anything else is refused (``ValueError``): general case files
    go through the case-file schema."""
    from ..bridge.plate import PlateSpec
    from .case import Case
    from ..identification import IdentificationSettings, NoiseSpec
    from ..vehicles.roughness import RoughnessSpec, roughness_coefficient
    from ..simulation.solver import SolverSettings
    from ..responses.stations import Station
    from ..vehicles.vehicle import SDOFVehicle

    _keys(data, "case")
    b = _keys(data["bridge"], "bridge")
    if b["kind"] != "plate":
        raise ValueError(f"bridge.kind: only plate presets are converted, got {b['kind']!r}")
    bridge = PlateSpec(length_m=b["length"], width_m=b["width"], thickness_m=b["thickness"], density_kg_m3=b["density"],
                       elastic_modulus_pa=b["elastic_modulus"], poisson_ratio=b["poisson_ratio"],
                       damping_ratio=b["damping_ratio"], n_modes=b["n_modes"], nx=b["mesh"]["nx"], ny=b["mesh"]["ny"])
    vehicles = []
    for v in data["vehicles"]:
        _keys(v, "vehicle")
        if v["kind"] != "sdof":
            raise ValueError(f"vehicles: only SDOF presets are converted, got {v['kind']!r}")
        vehicles.append(SDOFVehicle(mass_kg=v["mass"], stiffness_n_m=v["stiffness"], damping_ns_m=v.get("damping", 0.0),
                                    speed_m_s=v["speed"], lateral_position_m=v.get("lateral_position", 0.0),
                                    start_position_m=v.get("start_position", 0.0)))
    r = _keys(data.get("road", {}), "road")
    road = RoughnessSpec(phi0_m3=roughness_coefficient(r.get("roughness", "smooth")), seed=r.get("seed"))
    stations = tuple(Station(st["name"], st["x"], st.get("y", 0.0)) for st in data.get("stations", ()))
    sv = _keys(data.get("solver", {}), "solver")
    settings = SolverSettings(time_step_s=sv.get("time_step", 0.001), integrator=sv.get("integrator", "rk4"))
    ident = None
    if data.get("identification") is not None:
        i = _keys(data["identification"], "identification")
        n = i.get("noise", {})
        ident = IdentificationSettings(
            response=i.get("response", "deflection"), stations=tuple(i["stations"]), method=i.get("method", "paper"),
            inertia=i.get("inertia", "full"), accelerometers=tuple(i.get("accelerometers", ())),
            regularization=i.get("regularization", "auto"),
            noise=NoiseSpec(level=n.get("level", 0.0), model=n.get("model", "std"), seed=n.get("seed", 1)))
    return Case(bridge=bridge, vehicles=tuple(vehicles), road=road, stations=stations, settings=settings,
                identification=ident)


def case(name: str):
    """A preset as an engine :class:`~core.cases.case.Case` (see :func:`case_from_dict`)."""
    return case_from_dict(preset(name))
