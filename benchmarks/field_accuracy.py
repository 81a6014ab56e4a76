"""Identification accuracy in the field-realistic setting: Table 2 twice, and the issue's targets.

Writes ``benchmarks/field_results.json`` and prints the markdown tables of ``docs/accuracy.md``.
Run with ``python benchmarks/field_accuracy.py`` (about ten minutes on two cores). The accuracy
study over traffic is its own command: ``axleload study accuracy --trucks 100 --seed 1 -o out/study``.
Table 2 in realistic setting 2 ("field": partly fixed supports, a softened zone, the nominal pinned
model) is ``axleload reproduce table2 --setting field`` (``core/studies/table2_field.py``: the same
seeds 6–10, beside these rows in docs/accuracy.md).

Settings (docs/accuracy.md):

* **idealised**: the preset as it is (the simulating model, exact axle paths, inertia from the
  simulation's whole-bridge accelerations: the paper's idealisation);
* **realistic**: the true bridge is the preset's slab with 3 % damping; the identification model has
  E × 0.95, density × 1.03, 2 % damping, a 24×16 mesh (for 48×32) and 10 modes (for 20); axle
  detectors at x = −7, −3.5 and 1 m with 1 ms resolution; inertia from three accelerometers (S1, S2,
  S4); "before calibration" identifies through that model, "after calibration" first calibrates it
  with one crawl run (5 m/s) of the case's own first vehicle, its static loads taken as weighed.

Every row is the mean over road/noise seeds 6–10. The constants of the methods were tuned on other
seeds: the calibration speed on road seeds 1–3, the residual warning thresholds on noise seeds 11–13,
the influence-line smoothing on noise seeds 5–6 of a beam.
"""
from __future__ import annotations

import copy
import json
import os
import sys
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from app.schemas import CaseSchema as Case  # noqa: E402
from core import presets  # noqa: E402
from core.cases.case import run_case  # noqa: E402

SEEDS = (6, 7, 8, 9, 10)
ACCELEROMETERS = ["S1", "S2", "S4"]
REALISTIC_MODEL = {"stiffness_factor": 0.95, "mass_factor": 1.03, "damping_ratio": 0.02, "n_modes": 10,
                   "mesh": {"nx": 24, "ny": 16}}
DETECTORS = {"source": "detectors", "positions": [-7.0, -3.5, 1.0], "resolution": 0.001}
CALIBRATION_SPEED = 5.0


def seeded(case: dict, seed: int) -> dict:
    case = copy.deepcopy(case)
    case["road"]["seed"] = seed
    case["identification"]["noise"]["seed"] = seed
    return case


def realistic(case: dict, model: bool = True, detectors: bool = True, calibrated: bool = False) -> dict:
    """The realistic setting of the module docstring applied to a case dictionary."""
    case = copy.deepcopy(case)
    case["bridge"]["damping_ratio"] = 0.03
    ident = case["identification"]
    if ident["inertia"] != "none":
        ident["inertia"] = "sensors"
        ident["accelerometers"] = ACCELEROMETERS
    if model:
        ident["model"] = copy.deepcopy(REALISTIC_MODEL)
        if calibrated:
            truck = dict(copy.deepcopy(case["vehicles"][0]), speed=CALIBRATION_SPEED)
            ident["model"]["calibration"] = {"vehicles": [truck]}
    if detectors:
        ident["kinematics"] = copy.deepcopy(DETECTORS)
    return case


def errors(case: dict, method: str) -> list[float]:
    case = copy.deepcopy(case)
    case["identification"]["method"] = method
    result = run_case(Case.model_validate(case).to_core()).to_dict()
    return [ax["error_percent"] for ax in result["axles"]]


def mean_over_seeds(case: dict, method: str, transform=None) -> list[float]:
    rows = []
    for seed in SEEDS:
        c = seeded(case, seed)
        rows.append(errors(transform(c) if transform else c, method))
    return np.mean(np.array(rows, dtype=float), axis=0).tolist()


def table2() -> list[dict]:
    out = []
    for name in presets.names():
        base = presets.preset(name)
        row = {"preset": name,
               "idealised_paper": mean_over_seeds(base, "paper"),
               "idealised_best": mean_over_seeds(base, "crossing"),
               "realistic_before_best": mean_over_seeds(base, "crossing", realistic),
               "realistic_after_best": mean_over_seeds(base, "crossing", lambda c: realistic(c, calibrated=True)),
               "realistic_after_paper": mean_over_seeds(base, "paper", lambda c: realistic(c, calibrated=True))}
        out.append(row)
        print(name, {k: np.round(v, 2).tolist() for k, v in row.items() if k != "preset"}, flush=True)
    return out


def three_axle_truck() -> dict:
    """The documented 3-axle truck (steer + tandem) on the baseline bridge, stations S1, S2, S4, S5."""
    case = presets.preset("baseline")
    case["vehicles"] = [{"kind": "truck", "speed": 10.0, "lateral_position": 2.0, "start_position": -10.0}]
    case["identification"]["stations"] = ["S1", "S2", "S4", "S5"]
    return {"idealised_best": mean_over_seeds(case, "crossing"),
            "idealised_paper": mean_over_seeds(case, "paper"),
            "realistic_before_best": mean_over_seeds(case, "crossing", realistic),
            "realistic_after_best": mean_over_seeds(case, "crossing", lambda c: realistic(c, calibrated=True))}


def targets() -> dict:
    base = presets.preset("baseline")
    noisy = presets.preset("noise-5")
    return {
        "baseline_after_calibration": mean_over_seeds(base, "crossing", lambda c: realistic(c, calibrated=True))[0],
        "noise5_after_calibration": mean_over_seeds(noisy, "crossing", lambda c: realistic(c, calibrated=True))[0],
        "detectors_exact_model": mean_over_seeds(base, "crossing", lambda c: realistic(c, model=False))[0],
        "exact_paths_exact_model": mean_over_seeds(base, "crossing",
                                                   lambda c: realistic(c, model=False, detectors=False))[0],
        "three_axle_truck": three_axle_truck(),
    }


def markdown(rows: list[dict]) -> str:
    lines = ["| Case | Axle | Idealised: paper's method | Idealised: best | Realistic, before calibration: best | "
             "Realistic, after calibration: best | Realistic, after calibration: paper's method |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        for a in range(len(r["idealised_best"])):
            lines.append(f"| {r['preset']} | {a} | " + " | ".join(
                f"{r[k][a]:.2f}" for k in ("idealised_paper", "idealised_best", "realistic_before_best",
                                           "realistic_after_best", "realistic_after_paper")) + " |")
    return "\n".join(lines)


def main() -> None:
    t0 = time.perf_counter()
    rows = table2()
    tg = targets()
    elapsed = time.perf_counter() - t0
    out = {"seeds": list(SEEDS), "table2": rows, "targets": tg, "elapsed_s": elapsed,
           "setting": __doc__.split("Settings (docs/accuracy.md):")[1].split("Every row")[0].strip()}
    (ROOT / "benchmarks" / "field_results.json").write_text(json.dumps(out, indent=1))
    print(markdown(rows))
    print(json.dumps(tg, indent=1))
    print(f"elapsed {elapsed:.0f} s")


if __name__ == "__main__":
    main()
