"""The paper's case studies (Deng & Cai 2010, Table 2) as named case files.

Every preset is a plain case-file dictionary (the JSON users write), so it runs through exactly the
same validation and engine as a user's own case. All four stations of the paper's Table 1 are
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
    from .bridge.plate import PlateSpec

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


def names() -> list[str]:
    """Preset names, in the order of the paper's Table 2."""
    return list(_VARIANTS)


def describe(name: str) -> str:
    return _VARIANTS[name][0]


def preset(name: str) -> dict:
    """The case file of a preset (a fresh copy)."""
    if name not in _VARIANTS:
        raise KeyError(f"unknown preset {name!r}; known: {', '.join(_VARIANTS)}")
    case = copy.deepcopy(_BASELINE)
    for path, value in _VARIANTS[name][1].items():
        set_path(case, path, value)
    return case


def paper_value(name: str, response: str, axle_row: int = 0) -> float | None:
    """The paper's Table 2 error (%) for a preset, response and (two-vehicle) vehicle index."""
    col = 0 if response == "deflection" else 1
    if name.startswith("two-vehicles"):
        return PAPER_TWO_VEHICLES[axle_row][col]
    pair = PAPER_TABLE2.get(name)
    return None if pair is None else pair[col]
