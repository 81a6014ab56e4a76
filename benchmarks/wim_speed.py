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
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

sys.path.insert(0, str(ROOT / "benchmarks"))
from _doc import write_section  # noqa: E402
from app.schemas.wim import WimCaseSchema  # noqa: E402
from core import modal_model, presets, simulate_stream, weigh_file, write_stream  # noqa: E402

TARGET_S = 60.0
OUT = ROOT / "benchmarks" / "wim_speed_results.json"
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
            f"Peak memory {doc['peak_rss_mb']:.0f} MB ({doc['note']}).", END]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--minutes", type=float, default=10.0)
    p.add_argument("--records", action="store_true", help="also weigh without detectors (axles from the records)")
    args = p.parse_args()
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
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
    write_section(BEGIN, END, doc_lines(doc, commit or "unknown"))
    print(json.dumps(doc, indent=1))


if __name__ == "__main__":
    main()
