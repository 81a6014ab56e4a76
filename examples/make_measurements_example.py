"""Regenerate ``examples/measurements_example.csv`` and ``examples/identify_example.json``.

The CSV plays the part of a field installation's records: a short simulated crossing of a small
slab (12 m × 8 m × 0.3 m, a coarse 12 × 8 mesh, 8 modes) by the paper's SDOF vehicle at 20 m/s,
recorded every 0.002 s (Newmark) at two deflection stations, S4 and S5, and one accelerometer, A1,
with 5 % noise ("std" model) on every channel. The JSON is the case file that
``axleload identify`` needs for these records: the same bridge and stations, the vehicle's speed,
lane and entry point, and the identification settings. It holds no vehicle mass or stiffness that
identification could use: the ``sdof`` kind requires the two fields, so they are set to 1.0, and
identification never reads them. See ``docs/measurements-format.md``.

Run from the repository root::

    .venv/bin/python examples/make_measurements_example.py

The script then runs ``axleload identify`` on the two files and prints how far the identified
force is from the simulated (true) one.
"""
from __future__ import annotations

import copy
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # run as a script without installing the package

from app.cli import main as cli_main  # noqa: E402
from app.schemas import CaseSchema  # noqa: E402
from core.cases.case import run_case  # noqa: E402
from core.cases.measurements import records_from_simulation, write_records  # noqa: E402
from core.simulation.metrics import axle_errors  # noqa: E402

CSV_OUT = ROOT / "examples" / "measurements_example.csv"
CASE_OUT = ROOT / "examples" / "identify_example.json"

BRIDGE = {"kind": "plate", "length": 12.0, "width": 8.0, "thickness": 0.3, "density": 2300.0,
          "elastic_modulus": 2.1e11, "poisson_ratio": 0.15, "damping_ratio": 0.02,
          "n_modes": 8, "mesh": {"nx": 12, "ny": 8}}
# Where the vehicle is: known to a weigh-in-motion site (speed, lane, entry time and position).
PLACEMENT = {"speed": 20.0, "lateral_position": 2.0, "start_position": -1.0}
STATIONS = [{"name": "S4", "x": 3.2, "y": 4.0}, {"name": "S5", "x": 6.0, "y": 4.0},
            {"name": "A1", "x": 6.0, "y": 2.0}]
IDENTIFICATION = {"response": "deflection", "stations": ["S4", "S5"], "method": "crossing",
                  "inertia": "sensors", "accelerometers": ["A1"], "regularization": "auto"}

#: The simulated crossing (the "truth"); the noise block only shapes the recorded channels.
SIMULATION = {
    "bridge": BRIDGE,
    "vehicles": [{"kind": "sdof", "mass": 5000.0, "stiffness": 1.0e6, "damping": 500.0, **PLACEMENT}],
    "road": {"roughness": "average", "seed": 1},
    "stations": STATIONS,
    "solver": {"time_step": 0.002, "integrator": "newmark"},
    "identification": {**IDENTIFICATION, "noise": {"level": 0.05, "model": "std", "seed": 1}},
}

#: The case for ``axleload identify``: no road, no solver, no noise (the records are what they are).
IDENTIFY_CASE = {
    "bridge": BRIDGE,
    "vehicles": [{"kind": "sdof", "mass": 1.0, "stiffness": 1.0, **PLACEMENT}],
    "stations": STATIONS,
    "identification": IDENTIFICATION,
}


def _write_case(case: dict, path: Path) -> None:
    """One top-level block per line, like ``examples/paper_baseline.json``."""
    blocks = [f'  "{key}": {json.dumps(value)}' for key, value in case.items()]
    path.write_text("{\n" + ",\n".join(blocks) + "\n}\n")


def main() -> int:
    case = CaseSchema.model_validate(copy.deepcopy(SIMULATION)).to_core()
    result = run_case(case)
    records = records_from_simulation(result, case.identification)
    write_records(records, CSV_OUT)
    CaseSchema.model_validate(IDENTIFY_CASE)  # the example must be a valid case file
    _write_case(IDENTIFY_CASE, CASE_OUT)
    print(f"wrote {CSV_OUT.relative_to(ROOT)}: {records.time_s.size} rows, dt = "
          f"{records.time_s[1] - records.time_s[0]:g} s, columns "
          + ", ".join(f"{s}.{c}" for s, c in records.channels))
    print(f"wrote {CASE_OUT.relative_to(ROOT)}")

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "identified.json"
        status = cli_main(["identify", str(CASE_OUT), "--measurements", str(CSV_OUT), "-o", str(out)])
        if status != 0:
            return status
        identified = json.loads(out.read_text())
    truth = result.axles[0]
    force = np.array([np.nan if f is None else f for f in identified["axles"][0]["identified_force"]])
    full, trimmed = axle_errors(truth.position_x_m, force, truth.true_force_n, result.bridge_length_m,
                                IDENTIFICATION.get("trim_fraction", 0.1))
    print(f"against the simulated force: error {full:.2f} % on the bridge, {trimmed:.2f} % with 10 % of "
          f"the span trimmed at each end; true static load {truth.static_load_n / 1e3:.2f} kN")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
