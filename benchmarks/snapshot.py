"""Every number the engine gives on a fixed set of runs, written to one NPZ, to compare two trees.

A restructuring must not move a number. This script goes through ``core``'s public API only (so it
runs unchanged on a tree before and after a move) and records every array of: every preset with
each identification method and both responses, the Newmark integrator, the L-curve rule, inertia
from accelerometers, a field-realistic study of a few trucks (model error, calibration, detectors),
the example measured records identified, and the paper's Table 2 (its CSV bytes).

    python benchmarks/snapshot.py -o before.npz           # on one tree
    python benchmarks/snapshot.py -o after.npz            # on the other
    python benchmarks/snapshot.py --compare before.npz after.npz   # max relative difference per array

``--compare`` exits 1 when an array differs by more than 1e-12 (relative to its largest value) or
when the two files hold different arrays.
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _flatten(prefix: str, value, out: dict) -> None:
    """Every number in a JSON-like value as arrays keyed by its path."""
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}/{k}", v, out)
    elif isinstance(value, (list, tuple)) and value and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                           for v in value):
        out[prefix] = np.asarray(value, dtype=float)
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _flatten(f"{prefix}/{i}", v, out)
    elif isinstance(value, bool) or value is None:
        return
    elif isinstance(value, (int, float)):
        out[prefix] = np.asarray([value], dtype=float)
    elif isinstance(value, np.ndarray) and value.dtype.kind in "fiub":
        out[prefix] = value.astype(float).ravel()


def collect(quick: bool = False) -> dict[str, np.ndarray]:
    import core
    from core import presets

    out: dict[str, np.ndarray] = {}
    names = presets.names()[:3] if quick else presets.names()
    for name in names:
        case = presets.case(name)
        variants = [("preset", case)]
        ident = case.identification
        if ident is not None:
            for method in core.strategy_names():
                variants.append((f"{method}-deflection", replace(case, identification=replace(ident, method=method))))
                variants.append((f"{method}-strain", replace(case, identification=replace(ident, method=method,
                                                                                         response="strain"))))
            if name == "baseline":
                variants.append(("lcurve", replace(case, identification=replace(ident, regularization="lcurve"))))
                variants.append(("sensors", replace(case, identification=replace(
                    ident, inertia="sensors", accelerometers=("S1", "S2", "S4")))))
                variants.append(("newmark", replace(case, settings=replace(case.settings, integrator="newmark"))))
        for label, c in variants:
            res = core.run_case(c)
            for k, v in res.to_arrays().items():
                out[f"{name}/{label}/{k}"] = np.asarray(v, dtype=float).ravel()
            _flatten(f"{name}/{label}/summary", res.summary(), out)
            if res.identification is not None:
                _flatten(f"{name}/{label}/identification", res.to_dict().get("identification"), out)
    # the field-realistic accuracy study (model error, calibration, detectors), a few trucks
    study = core.run_study(core.baseline_setting(), n_trucks=2 if quick else 4, seed=3)
    _flatten("study", {k: v for k, v in study.items() if k != "setting"}, out)
    # measured records from the examples, identified through the case in the example file
    example = json.loads((ROOT / "examples" / "identify_example.json").read_text())
    try:
        from app.schemas import CaseSchema

        case = CaseSchema.model_validate(example).to_core()
        records = core.read_records(ROOT / "examples" / "measurements_example.csv")
        _flatten("identify_example", core.identify_case(case, records), out)
    except Exception as exc:  # the example's format is the CLI's; report, do not hide
        print(f"identify example skipped: {exc!r}", file=sys.stderr)
    # Table 2: its CSV's bytes as numbers
    t2 = core.table2.table2(seeds=(1,) if quick else (1, 2, 3), workers=1)
    out["table2/csv_bytes"] = np.frombuffer(core.table2.table2_csv(t2).encode(), dtype=np.uint8).astype(float)
    return out


def compare(a_path: str, b_path: str, tol: float = 1e-12) -> int:
    a, b = np.load(a_path), np.load(b_path)
    only = sorted(set(a.files) ^ set(b.files))
    worst, bad = 0.0, []
    for k in sorted(set(a.files) & set(b.files)):
        x, y = a[k], b[k]
        if x.shape != y.shape:
            bad.append(f"{k}: shape {x.shape} vs {y.shape}")
            continue
        if not x.size:
            continue
        scale = max(float(np.nanmax(np.abs(x))), 1e-300)
        same_nan = np.array_equal(np.isnan(x), np.isnan(y))
        d = float(np.nanmax(np.abs(x - y))) / scale if same_nan else np.inf
        worst = max(worst, d)
        if d > tol:
            bad.append(f"{k}: relative difference {d:.3e}")
    print(f"{len(set(a.files) & set(b.files))} arrays compared; largest relative difference {worst:.3e}")
    for line in only:
        print(f"only in one file: {line}")
    for line in bad[:50]:
        print(line)
    return 1 if bad or only else 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("-o", "--output", help="NPZ to write")
    p.add_argument("--quick", action="store_true", help="three presets, two trucks, one Table 2 seed")
    p.add_argument("--compare", nargs=2, metavar=("A", "B"))
    args = p.parse_args()
    if args.compare:
        return compare(*args.compare)
    arrays = collect(args.quick)
    np.savez_compressed(args.output, **arrays)
    print(f"{len(arrays)} arrays written to {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
