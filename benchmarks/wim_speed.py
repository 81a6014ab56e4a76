"""Speed of ``axleload wim``: the issue's target is one hour of two-lane traffic at 300 trucks/h plus
cars, 12 channels at 500 Hz, weighed in at most 60 s on one core and 1 GB of memory.

The record: the ``wim`` preset's installation and traffic (seed 1), ``--minutes`` simulated minutes
(default 10) written as HDF5, then weighed as the command does (``core.weigh_file``: 300 s windows,
30 s overlap, the installation's own bridge as the model, detector kinematics and, with
``--records``, axles from the records too). CPU time of the weighing (one process, one core) is the
figure; the wall time and the load average are reported beside it since a busy machine stretches
the wall time. Writes ``benchmarks/wim_speed_results.json``.

    python benchmarks/wim_speed.py              # 10 minutes, scaled to an hour
    python benchmarks/wim_speed.py --minutes 60 # a full hour
    python benchmarks/wim_speed.py --compare REV --repeats 3
    python benchmarks/wim_speed.py --compare REV --repeats 3 --records   # axles from the records

``--compare REV`` weighs the same record (detectors) with the tree at git revision ``REV`` (its
``core`` and ``app``, extracted to a temporary folder; the engine's compiled kernels copied over
where their source is the same) and with this tree, alternately, ``--repeats`` times each, every
run in a fresh process after a warm-up weighing; it reports each side's median CPU time, the ratio
of the medians and the median of the paired ratios, the load average around each run, and whether
the two trees' ``vehicles.json`` content is the same (the largest differences otherwise). With
``--records`` the compared weighing finds the axles from the records (no detectors) and the result
goes to ``benchmarks/wim_speed_compare_records.json``; either kind of comparison rewrites the
section of docs/benchmarks.md from the last full run's ``wim_speed_results.json`` and both
comparisons' files.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parent.parent
#: ``--child ROOT RECORD WARM OUT KINEMATICS`` (a run of :func:`compare`): the engine is imported from that tree
_CHILD = len(sys.argv) == 7 and sys.argv[1] == "--child"
sys.path.insert(0, sys.argv[2] if _CHILD else str(ROOT))

sys.path.insert(0, str(ROOT / "benchmarks"))
from _doc import write_section  # noqa: E402
from app.schemas.wim import WimCaseSchema  # noqa: E402
from core import modal_model, presets, simulate_stream, weigh_file, write_stream  # noqa: E402

TARGET_S = 60.0
OUT = ROOT / "benchmarks" / "wim_speed_results.json"
COMPARE_OUT = ROOT / "benchmarks" / "wim_speed_compare.json"
COMPARE_RECORDS_OUT = ROOT / "benchmarks" / "wim_speed_compare_records.json"
BEGIN, END = "<!-- wim_speed: written by benchmarks/wim_speed.py -->", "<!-- /wim_speed -->"


def doc_lines(doc: dict, commit: str) -> list[str]:
    """The section of docs/benchmarks.md: CPU and wall time per hour of record, by kinematics."""
    rows = [f"| {r['kinematics']} | {r['record_s']:g} s | {r['cpu_s']:.1f} s | **{r['cpu_per_hour_s']:.0f} s** |"
            f" {r['wall_per_hour_s']:.0f} s | {r['load_average_1min_before']:.1f} | {r['trucks_weighed']} |"
            f" {'met' if r['cpu_per_hour_s'] <= doc['target_cpu_per_hour_s'] else 'not met'} |" for r in doc["runs"]]
    return [BEGIN, "## Weighing a traffic record (issue 17)", "",
            "`axleload wim` on the `wim` preset's traffic (seed 1, two lanes, 300 trucks/h plus cars, 12 channels at"
            f" 500 Hz) written as HDF5, weighed by `core.weigh_file` (300 s windows, the installation's own bridge as the"
            f" model) in one process; written by `benchmarks/wim_speed.py` ({doc['date']}, tree `{commit}`). CPU time is"
            " the figure (the target: an hour in at most 60 s of one core); the wall time includes waiting for a core"
            " on this shared machine, whose load average is given.", "",
            "| kinematics | record | CPU | CPU per hour of record | wall per hour | load | trucks weighed | 60 s target |",
            "|---|---|---|---|---|---|---|---|", *rows, "",
            f"Peak memory {doc['peak_rss_mb']:.0f} MB ({doc['note']}).", *compare_lines(),
            *compare_lines(COMPARE_RECORDS_OUT), END]


def compare_lines(path: Path = COMPARE_OUT) -> list[str]:
    """The section's paragraph on the last ``--compare`` run, if there is one."""
    if not path.exists():
        return []
    c = json.loads(path.read_text())
    before, after = c["median_cpu_s"]["before"], c["median_cpu_s"]["after"]
    diffs = ", ".join(f"{k} {v if isinstance(v, str) else f'{v:.2g}'}" for k, v in sorted(c["largest_differences"].items()))
    records = c.get("kinematics") == "records"
    return ["", f"Before and after (`python benchmarks/wim_speed.py --compare {c['revision']} --repeats {c['repeats']}"
            f"{' --records' if records else ''}`, {c['date']}): the same {c['record_s']:g} s record weighed"
            f" {'from the records (no detectors)' if records else 'with detectors'} by tree `{c['revision']}` and by this"
            f" one, alternately, {c['repeats']} runs each in fresh processes: median CPU {before:.2f} s before and"
            f" {after:.2f} s after ({c['median_cpu_per_hour_s']['before']:.0f} and {c['median_cpu_per_hour_s']['after']:.0f} s"
            f" per hour of record), ratio of the medians {c['ratio_of_medians']:.2f} (median of the paired ratios"
            f" {c['median_paired_ratio']:.2f}), load average {c['load_range'][0]:.1f}–{c['load_range'][1]:.1f} (other users'"
            " work on two cores: the CPU time of a run grows with the load as well, so compare within a run, not across"
            " runs). The results: " + ("identical." if c["identical"] else f"largest differences (N or m): {diffs}.")
            + (f" {c['note']}" if c.get("note") else "")]


def _child(record: str, warm: str, out: str, kinematics: str = "detectors") -> None:
    """One timed weighing (``kinematics``: detectors or records) with the tree the engine was
    imported from (``--child ROOT``), after a warm-up: prints its CPU and wall time, writes the
    result's vehicles, cars and events to ``out``."""
    case = WimCaseSchema.model_validate(presets.preset("wim"))
    installation = case.to_installation()
    if kinematics == "records":
        from core.studies.stream import records_variant

        installation = records_variant(installation)
    model = modal_model(installation.bridge)
    weigh_file(warm, installation, model)
    load = os.getloadavg()[0]
    wall, cpu = time.perf_counter(), time.process_time()
    result = weigh_file(record, installation, model)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    Path(out).write_text(json.dumps({k: result[k] for k in ("vehicles", "cars", "events")}, sort_keys=True))
    print(json.dumps({"cpu_s": cpu, "wall_s": wall, "load_before": load, "load_after": os.getloadavg()[0]}))


def _largest_differences(a, b, path: str = "", out: dict | None = None) -> dict:
    """Largest absolute difference of each numeric field of two results of the same shape (a field
    whose structure or non-numeric value differs is reported as ``"differs"``)."""
    out = {} if out is None else out
    if isinstance(a, dict) and isinstance(b, dict) and a.keys() == b.keys():
        for k in a:
            _largest_differences(a[k], b[k], f"{path}.{k}" if path else k, out)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for u, v in zip(a, b):
            _largest_differences(u, v, path, out)
    elif isinstance(a, float) and isinstance(b, float):
        if a != b:
            out[path] = max(out.get(path, 0.0), abs(a - b))
    elif a != b:
        out[path] = "differs"
    return out


def compare(rev: str, repeats: int, minutes: float, kinematics: str = "detectors") -> dict:
    """Weigh one record with the tree at ``rev`` and with this one, alternately (module docstring)."""
    case = WimCaseSchema.model_validate(presets.preset("wim"))
    installation = case.to_installation()
    model = modal_model(installation.bridge)
    seed = case.traffic.seed
    duration = 60.0 * minutes
    runs = {"before": [], "after": []}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        record, _ = simulate_stream(model, installation, case.traffic.to_core(seed), duration,
                                    settings=case.solver.to_core(), noise=case.noise.to_core(seed, case.kinematics))
        path = write_stream(record, tmp / "record.h5")
        del record
        warm = write_stream(simulate_stream(model, installation, case.traffic.to_core(seed + 1), 30.0)[0], tmp / "warm.h5")
        old = tmp / "before"
        old.mkdir()
        archive = subprocess.run(["git", "archive", rev, "core", "app"], cwd=ROOT, capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", str(old)], input=archive, check=True)
        for build in ROOT.glob("core/**/__pycache__/_aot_*"):  # used only where their _jit.py is the same
            target = old / build.relative_to(ROOT)
            if target.parent.parent.is_dir():
                target.parent.mkdir(exist_ok=True)
                shutil.copy2(build, target)
        for k in range(repeats):
            for side, root in (("before", old), ("after", ROOT)):
                got = subprocess.run([sys.executable, __file__, "--child", str(root), str(path), str(warm),
                                      str(tmp / f"{side}.json"), kinematics], capture_output=True, text=True, check=True)
                runs[side].append(json.loads(got.stdout.strip().splitlines()[-1]))
        a, b = (json.loads((tmp / f"{s}.json").read_text()) for s in ("before", "after"))
    med = {s: statistics.median(r["cpu_s"] for r in runs[s]) for s in runs}
    return {"revision": rev, "kinematics": kinematics, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "record_s": duration,
            "repeats": repeats, "runs": runs,
            "median_cpu_s": med, "ratio_of_medians": med["after"] / med["before"],
            "median_paired_ratio": statistics.median(x["cpu_s"] / y["cpu_s"] for x, y in zip(runs["after"], runs["before"])),
            "median_cpu_per_hour_s": {s: med[s] * 3600.0 / duration for s in med},
            "load_range": [min(r["load_before"] for s in runs for r in runs[s]),
                           max(r["load_after"] for s in runs for r in runs[s])],
            "identical": a == b, "largest_differences": _largest_differences(a, b)}


def _commit() -> str:
    """This tree's short commit id."""
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT,
                         check=False).stdout.strip()
    return out or "unknown"


def main() -> None:
    if _CHILD:
        _child(*sys.argv[3:])
        return
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--minutes", type=float, default=10.0)
    p.add_argument("--records", action="store_true", help="also weigh without detectors (axles from the records); with --compare: compare that weighing")
    p.add_argument("--compare", metavar="REV", help="weigh with the tree at git revision REV and this one, alternately")
    p.add_argument("--repeats", type=int, default=3, help="--compare: runs of each tree (default 3)")
    p.add_argument("--note", default="", help="--compare: a sentence kept with the result (what changed between the trees)")
    args = p.parse_args()
    if args.compare:
        doc = compare(args.compare, args.repeats, args.minutes, "records" if args.records else "detectors")
        doc["note"] = args.note
        (COMPARE_RECORDS_OUT if args.records else COMPARE_OUT).write_text(json.dumps(doc, indent=1) + "\n")
        print(json.dumps(doc, indent=1))
        if OUT.exists():
            write_section(BEGIN, END, doc_lines(json.loads(OUT.read_text()), _commit()))
        return
    case = WimCaseSchema.model_validate(presets.preset("wim"))
    installation = case.to_installation()
    model = modal_model(installation.bridge)
    seed = case.traffic.seed
    duration = 60.0 * args.minutes
    record, truth = simulate_stream(model, installation, case.traffic.to_core(seed), duration,
                                    settings=case.solver.to_core(), noise=case.noise.to_core(seed, case.kinematics))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        path = write_stream(record, Path(tmp) / "record.h5")
        del record
        warm = write_stream(simulate_stream(model, installation, case.traffic.to_core(seed + 1), 30.0)[0],
                            Path(tmp) / "warm.h5")
        kinds = [("detectors", installation)]
        if args.records:
            from core.studies.stream import records_variant

            kinds.append(("records", records_variant(installation)))
        for name, inst in kinds:
            weigh_file(warm, inst, model)  # kernels, influence tables and caches outside the timing
            load = os.getloadavg()[0]
            wall, cpu = time.perf_counter(), time.process_time()
            result = weigh_file(path, inst, model)
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            rows.append({"kinematics": name, "record_s": duration, "cpu_s": round(cpu, 2), "wall_s": round(wall, 2),
                         "cpu_per_hour_s": round(cpu * 3600.0 / duration, 1),
                         "wall_per_hour_s": round(wall * 3600.0 / duration, 1),
                         "trucks_weighed": len(result["vehicles"]), "cars": result["cars"],
                         "events": len(result["events"]), "load_average_1min_before": round(load, 2)})
    doc = {"target_cpu_per_hour_s": TARGET_S, "trucks_true": sum(v.kind == "truck" for v in truth.vehicles),
           "runs": rows, "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
           "note": "peak RSS includes the simulation of the record held in memory before it is written"}
    doc["date"] = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    OUT.write_text(json.dumps(doc, indent=1) + "\n")
    write_section(BEGIN, END, doc_lines(doc, _commit()))
    print(json.dumps(doc, indent=1))


if __name__ == "__main__":
    main()
