"""Speed of ``axleload stream simulate``: the issue's target is one hour of two-lane traffic at
300 trucks/h plus cars, 12 channels at 500 Hz, simulated in at most 5 minutes on two cores.

The setting is the ``wim`` preset as it is (the paper's slab, 20 modes; RK4 at 1 ms; 300 trucks/h
and 800 cars/h; default noise). Runs ten simulated minutes (``--minutes``, scaled to an hour) and,
with ``--hour``, one full hour; writes ``benchmarks/stream_speed_results.json``. The simulation runs
on one core (its clusters follow one another: each starts from the state the last left); wall and
CPU times are both reported, with the machine's load average, since a busy machine stretches the
wall time. Modes are built (or read from the cache) before timing.

    python benchmarks/stream_speed.py            # 10 minutes, scaled
    python benchmarks/stream_speed.py --hour     # and a full hour
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import sys
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from app.schemas.wim import WimCaseSchema  # noqa: E402
from core import modal_model, presets, simulate_stream  # noqa: E402

TARGET_S = 300.0
OUT = ROOT / "benchmarks" / "stream_speed_results.json"


def run(case: WimCaseSchema, duration_s: float) -> dict:
    installation = case.to_installation()
    bridge = modal_model(installation.bridge)
    seed = case.traffic.seed
    # Compile the kernels and fill the caches outside the timing.
    simulate_stream(bridge, installation, case.traffic.to_core(seed), 20.0, settings=case.solver.to_core())
    load = os.getloadavg()
    wall, cpu = time.perf_counter(), time.process_time()
    record, truth = simulate_stream(bridge, installation, case.traffic.to_core(seed), duration_s,
                                    sample_rate_hz=case.sample_rate, settings=case.solver.to_core(),
                                    noise=case.noise.to_core(seed, case.kinematics))
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    doc = truth.to_dict()
    return {"duration_s": duration_s, "wall_s": round(wall, 2), "cpu_s": round(cpu, 2),
            "wall_per_hour_s": round(wall * 3600.0 / duration_s, 1),
            "cpu_per_hour_s": round(cpu * 3600.0 / duration_s, 1),
            "trucks": doc["trucks"], "cars": doc["cars"], "clusters": doc["clusters"], "segments": doc["segments"],
            "channels": len(record.channels), "samples": record.n_samples, "hits": int(record.hits.size),
            "load_average_1min_before": round(load[0], 2), "load_average_1min_after": round(os.getloadavg()[0], 2),
            "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0, help="simulated minutes scaled to an hour (10)")
    parser.add_argument("--hour", action="store_true", help="also simulate one full hour")
    args = parser.parse_args()
    case = WimCaseSchema.model_validate(presets.preset("wim"))
    out = {"setting": "the wim preset as it is: paper slab (20 modes), RK4 1 ms, 210 + 90 trucks/h, 300 + 500 "
                      "cars/h, 12 channels at 500 Hz, default noise, traffic seed 1",
           "target_s_per_hour": TARGET_S, "cores_used": 1, "machine": {"cpus": os.cpu_count(),
                                                                       "python": platform.python_version()},
           "runs": []}
    runs = [60.0 * args.minutes] + ([3600.0] if args.hour else [])
    for duration in runs:
        row = run(case, duration)
        out["runs"].append(row)
        print(json.dumps(row))
    OUT.write_text(json.dumps(out, indent=2) + "\n")
    print(f"written {OUT}")


if __name__ == "__main__":
    main()
