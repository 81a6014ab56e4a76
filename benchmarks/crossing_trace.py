"""The whole-crossing method's GCV trace: α, load error and speed, for this revision and an earlier one.

``python benchmarks/crossing_trace.py --before REV`` runs the same measurements on this tree and on
the tree of git revision ``REV`` (unpacked to a temporary directory, each in its own interpreter)
and prints, per case, α and the time-varying load error (eq. 28, ``error_percent``, %) of both, then
the CPU-time medians. Without ``--before`` only this tree is measured. ``--json PATH`` also writes
the raw figures. Only public entry points are used (the case file, :func:`core.cases.case.run_case`), so
any revision with the same case-file format can be compared.

Cases, all identified with ``"method": "crossing"`` and α by GCV (``"regularization": "auto"``):

* **idealised** (records made by the identifying model, exact axle paths, inertia from the
  simulation): every preset of :mod:`core.cases.presets`, deflection and strain, road/noise seeds 1–5
  (the "best" columns of ``docs/accuracy.md``'s Table 2), and the baseline at 2 % noise (both responses);
* **realistic** (``benchmarks/field_accuracy.py``'s setting: a perturbed, coarser model, axle
  detectors, three accelerometers, calibrated with one crawl run): baseline, 5 % noise, the two
  vehicles in one lane and the documented 3-axle truck, seeds 6–10.

Where the tree has the exact trace, also the error the former estimate (Hutchinson's, six fixed ±1
probes from ``default_rng(12345)``, recomputed here with scipy's banded solver) makes at every α the
search scored, on a few of those cases.

Speed: the median CPU time (``time.process_time``) of one ``_Normal.scores`` call (each α the
baseline's search scored, repeated) and of the baseline's whole identification (simulation outside),
in ``--rounds`` fresh interpreters per tree, the trees interleaved; the median over rounds.
"""
from __future__ import annotations

import argparse
import copy
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

HERE = Path(__file__).resolve()
ROOT = HERE.parent.parent

IDEALISED_SEEDS = (1, 2, 3, 4, 5)
REALISTIC_SEEDS = (6, 7, 8, 9, 10)


def _cases():
    """(label, setting, seeds, case dictionary) of every case measured."""
    from core import presets

    sys.path.insert(0, str(Path.cwd() / "benchmarks"))  # the realistic setting of the tree measured
    import field_accuracy

    out = []
    for name in presets.names():
        for response in ("deflection", "strain"):
            case = presets.preset(name)
            case["identification"].update(method="crossing", response=response)
            out.append((f"{name}, {response}", "idealised", IDEALISED_SEEDS, case))
    for response in ("deflection", "strain"):
        case = presets.preset("baseline")
        case["identification"].update(method="crossing", response=response)
        case["identification"]["noise"]["level"] = 0.02
        out.append((f"baseline 2 % noise, {response}", "idealised", IDEALISED_SEEDS, case))
    realistic = [("baseline", presets.preset("baseline")), ("noise-5", presets.preset("noise-5")),
                 ("two-vehicles-same-lane", presets.preset("two-vehicles-same-lane"))]
    truck = presets.preset("baseline")
    truck["vehicles"] = [{"kind": "truck", "speed": 10.0, "lateral_position": 2.0, "start_position": -10.0}]
    truck["identification"]["stations"] = ["S1", "S2", "S4", "S5"]
    realistic.append(("3-axle truck, S1 S2 S4 S5", truck))
    for name, case in realistic:
        case["identification"]["method"] = "crossing"
        out.append((f"{name}, deflection", "realistic, after calibration", REALISTIC_SEEDS,
                    field_accuracy.realistic(case, calibrated=True)))
    return out


def _case_class():
    try:
        from app.schemas import CaseSchema as Case
    except ImportError:  # revisions before the schema classes were renamed
        from app.schemas import Case
    return Case


def _accuracy() -> list[dict]:
    from core.cases.case import run_case

    Case = _case_class()
    rows = []
    for label, setting, seeds, case in _cases():
        alphas, errors = [], []
        for seed in seeds:
            c = copy.deepcopy(case)
            c["road"]["seed"] = seed
            c["identification"]["noise"]["seed"] = seed
            result = run_case(Case.model_validate(c).to_core()).to_dict()
            alphas.append(float(result["identification"]["regularization"]))
            errors.append([float(ax["error_percent"]) for ax in result["axles"]])
        rows.append({"case": label, "setting": setting, "seeds": list(seeds), "alpha": alphas, "error_percent": errors})
        print(label, setting, [f"{a:.3g}" for a in alphas], flush=True, file=sys.stderr)
    return rows


def _cpu_median(fn, repeats: int, inner: int) -> float:
    """Median over ``repeats`` of the CPU time of ``inner`` calls of ``fn``, per call (s)."""
    times = []
    for _ in range(repeats):
        c0 = time.process_time()
        for _ in range(inner):
            fn()
        times.append((time.process_time() - c0) / inner)
    return statistics.median(times)


def _speed() -> dict:
    from core import presets
    from core.bridge.cache import modal_model
    from core.cases.case import identify_simulated, run_case
    from core.identification import crossing

    Case = _case_class()
    data = presets.preset("baseline")
    data["identification"]["method"] = "crossing"
    case = Case.model_validate(data).to_core()
    result = run_case(case)  # modes cached, kernels compiled
    bridge = modal_model(case.bridge)
    calls = []
    original = crossing._Normal.scores

    def recording(self, *args, **kwargs):
        calls.append((self, args, kwargs))
        return original(self, *args, **kwargs)

    crossing._Normal.scores = recording
    try:
        identify_simulated(bridge, case, result)
    finally:
        crossing._Normal.scores = original
    per_alpha = [_cpu_median(lambda c=c: original(c[0], *c[1], **c[2]), 21, 50) for c in calls]
    whole = _cpu_median(lambda: identify_simulated(bridge, case, result), 21, 3)
    return {"scores_calls": len(calls), "scores_cpu_s_median": statistics.median(per_alpha),
            "identification_cpu_s_median": whole, "n_unknowns": int(calls[0][0].n), "band": int(calls[0][0].band)}


def _estimate_error() -> list[dict]:
    """The former six-probe trace estimate against the exact trace, at every α scored, on a few cases."""
    import numpy as np
    import scipy.linalg

    from core.identification import _kernels
    from core.cases.case import run_case
    from core.identification import crossing

    if not hasattr(_kernels, "banded_inverse_band"):
        return []
    Case = _case_class()
    picked = {"baseline, deflection", "noise-10, deflection", "two-vehicles-two-lanes, strain",
              "3-axle truck, S1 S2 S4 S5, deflection"}
    rows = []
    original = crossing._Normal.scores
    for label, setting, seeds, case in _cases():
        if label not in picked:
            continue
        c = copy.deepcopy(case)
        c["road"]["seed"] = c["identification"]["noise"]["seed"] = seeds[0]
        calls = []

        def recording(self, alpha, beta, want_trace=False):
            out = original(self, alpha, beta, want_trace)
            calls.append((self, alpha, beta, out[2]))
            return out

        crossing._Normal.scores = recording
        try:
            result = run_case(Case.model_validate(c).to_core()).to_dict()
        finally:
            crossing._Normal.scores = original
        normals = list(dict.fromkeys(e[0] for e in calls))  # one per influence model tried: static, then modal
        normal = normals[-1] if result["identification"]["influence_used"] == "modal" else normals[0]
        m = normal.sys.A.indptr.size - 1
        probes = np.random.default_rng(12345).choice([-1.0, 1.0], size=(m, 6))
        Atz = normal.sys.A.transpose_times(probes)
        points = []
        for nm, alpha, beta, exact in calls:
            if nm is not normal:
                continue
            ab = normal._ab_data + alpha * normal._ab_smooth
            ab[-1] += beta
            x = scipy.linalg.cho_solve_banded((scipy.linalg.cholesky_banded(ab), False), Atz)
            points.append({"alpha": alpha, "exact": exact, "estimate": float(np.mean(np.sum(Atz * x, axis=0)))})
        rows.append({"case": label, "setting": setting, "seed": seeds[0], "m": m,
                     "alpha": float(result["identification"]["regularization"]), "points": points})
    return rows


def measure() -> dict:
    return {"accuracy": _accuracy(), "estimate_error": _estimate_error()}


def _run_tree(root: Path, what: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(root))
    out = subprocess.run([sys.executable, str(HERE), what], cwd=root, env=env, check=True, stdout=subprocess.PIPE)
    return json.loads(out.stdout)


def _speeds(trees: dict, rounds: int) -> dict:
    """:func:`_speed` in a fresh interpreter per tree and round, the trees interleaved (both see the
    same load); per tree the median over rounds of each figure, and every round."""
    runs = {label: [] for label in trees}
    for _ in range(rounds):
        for label, root in trees.items():
            runs[label].append(_run_tree(root, "--speed-only"))
    out = {}
    for label, rows in runs.items():
        med = dict(rows[0])
        for key in ("scores_cpu_s_median", "identification_cpu_s_median"):
            med[key] = statistics.median(r[key] for r in rows)
        med["rounds"] = rows
        out[label] = med
    return out


def _mean(rows):
    return [statistics.fmean(col) for col in zip(*rows)]


def report(now: dict, before: dict | None) -> str:
    lines = []
    sp = now["speed"]
    head = (f"baseline: {sp['n_unknowns']} unknowns, band {sp['band']}, {sp['scores_calls']} α scored; CPU time, "
            f"median of {len(sp['rounds'])} interleaved rounds (before → now)")
    lines.append(head)
    for key, unit, scale in (("scores_cpu_s_median", "µs", 1e6), ("identification_cpu_s_median", "ms", 1e3)):
        b = f"{before['speed'][key] * scale:.1f} {unit} → " if before else ""
        lines.append(f"  {key}: {b}{sp[key] * scale:.1f} {unit}")
    lines.append("")
    lines.append("| Case | Setting | seeds | α before (median) | α after (median) | α changed (seeds) | "
                 "error before, % | error after, % |")
    lines.append("|---|---|---|---|---|---|---|---|")
    old = {(r["case"], r["setting"]): r for r in (before["accuracy"] if before else [])}
    for r in now["accuracy"]:
        o = old.get((r["case"], r["setting"]))
        err = "/".join(f"{e:.2f}" for e in _mean(r["error_percent"]))
        seeds = f"{r['seeds'][0]}–{r['seeds'][-1]}"
        if o:
            changed = sum(a != b for a, b in zip(o["alpha"], r["alpha"]))
            old_err = "/".join(f"{e:.2f}" for e in _mean(o["error_percent"]))
            lines.append(f"| {r['case']} | {r['setting']} | {seeds} | {statistics.median(o['alpha']):.3g} | "
                         f"{statistics.median(r['alpha']):.3g} | {changed} of {len(r['alpha'])} | {old_err} | {err} |")
        else:
            lines.append(f"| {r['case']} | {r['setting']} | {seeds} | – | {statistics.median(r['alpha']):.3g} | – | – "
                         f"| {err} |")
    if now.get("estimate_error"):
        lines += ["", "Former six-probe estimate against the exact trace (relative error of the estimate, %):", "",
                  "| Case | Setting | seed | m | α chosen | at α chosen | at the α scored within 100× of it |",
                  "|---|---|---|---|---|---|---|"]
        for r in now["estimate_error"]:
            rel = {p["alpha"]: 100.0 * (p["estimate"] - p["exact"]) / p["exact"] for p in r["points"]}
            fine = [v for a, v in rel.items() if 1e-2 * r["alpha"] <= a <= 1e2 * r["alpha"]]
            lines.append(f"| {r['case']} | {r['setting']} | {r['seed']} | {r['m']} | {r['alpha']:.3g} | "
                         f"{rel[r['alpha']]:+.1f} | {min(fine):+.1f} to {max(fine):+.1f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", help="git revision to compare with")
    parser.add_argument("--json", help="write the raw figures here")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved speed runs per tree (default 5)")
    parser.add_argument("--measure-only", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--speed-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure_only or args.speed_only:  # in a child interpreter, on the tree PYTHONPATH names
        print(json.dumps(measure() if args.measure_only else _speed()))
        return
    with tempfile.TemporaryDirectory() as tmp:
        before = None
        if args.before:
            archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.before], check=True,
                                     capture_output=True).stdout
            tree = Path(tmp) / "before"
            tree.mkdir()
            subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
            before = _run_tree(tree, "--measure-only")
        now = _run_tree(ROOT, "--measure-only")
        speeds = _speeds({"now": ROOT, **({"before": tree} if args.before else {})}, args.rounds)
        now["speed"] = speeds["now"]
        if before is not None:
            before["speed"] = speeds["before"]
    if args.json:
        Path(args.json).write_text(json.dumps({"before_revision": args.before, "before": before, "now": now},
                                              indent=1) + "\n")
    print(report(now, before))


if __name__ == "__main__":
    main()
