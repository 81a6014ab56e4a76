"""Engine benchmarks: modal analysis, the paper case, and how the cost grows.

Writes ``benchmarks/results.json`` and the table in ``docs/benchmarks.md``. Run with
``make bench`` (or ``python benchmarks/run.py``). Times are medians of repeated runs in one process
(the machines are shared and noisy: compare ratios within one run, not across runs).
"""
from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from core.bridge.cache import clear_memory_cache, modal_model  # noqa: E402
from core.cases.presets import paper_slab  # noqa: E402
from core.vehicles.roughness import RoughnessSpec  # noqa: E402
from core.simulation.solver import SolverSettings, Station, simulate  # noqa: E402
from core.vehicles.vehicle import DEFAULT_TRUCK, RigidBodyVehicle, SDOFVehicle  # noqa: E402

PAPER_VEHICLE = dict(mass_kg=5000.0, stiffness_n_m=1.0e6, damping_ns_m=500.0, speed_m_s=10.0,
                     lateral_position_m=2.0)
STATIONS = [Station("S5", 6.0, 4.0)]
ROAD = RoughnessSpec(phi0_m3=20e-6, seed=1)


def median_time(fn, repeats: int) -> float:
    """Median CPU time (s) of ``fn()``: on a shared machine the wall time also counts the waits
    for a core, which have nothing to do with the cost being measured."""
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return statistics.median(times)


def growth_exponent(sizes, times) -> float:
    """Slope of log(time) against log(size): 1 means linear growth."""
    return float(np.polyfit(np.log(sizes), np.log(times), 1)[0])


def bench_modal_analysis(repeats=5):
    spec = paper_slab(n_modes=20, nx=48, ny=32)
    return median_time(lambda: spec.build(), repeats)


def bench_paper_case(bridge, repeats=30):
    vehicle = SDOFVehicle(**PAPER_VEHICLE)
    simulate(bridge, [vehicle], ROAD, STATIONS, SolverSettings())  # compile / warm up
    return median_time(lambda: simulate(bridge, [vehicle], ROAD, STATIONS, SolverSettings()), repeats)


def bench_steps(bridge, repeats=10):
    vehicle = SDOFVehicle(**PAPER_VEHICLE)
    rows = []
    for tail in (0.0, 1.2, 3.6, 8.4):  # 1x, 2x, 4x, 8x the crossing's 1.2 s
        settings = SolverSettings(free_vibration_s=tail)
        t = median_time(lambda: simulate(bridge, [vehicle], ROAD, STATIONS, settings), repeats)
        rows.append({"steps": int(round((1.2 + tail) / 0.001)) + 1, "time_s": t})
    return rows


def bench_modes(repeats=10):
    vehicle = SDOFVehicle(**PAPER_VEHICLE)
    rows = []
    settings = SolverSettings(time_step_s=2e-4)  # keeps RK4 stable up to 80 modes of the slab (ω·dt ≈ 1.3)
    for n in (10, 20, 40, 80):
        bridge = modal_model(paper_slab(n_modes=n, nx=48, ny=32))
        simulate(bridge, [vehicle], ROAD, STATIONS, settings)
        t = median_time(lambda: simulate(bridge, [vehicle], ROAD, STATIONS, settings), repeats)
        rows.append({"modes": n, "time_s": t})
    return rows


def bench_modes_newmark(repeats=10):
    """The validation set's sprung-mass beam (1001 Newmark steps) with more and more modes."""
    from core.bridge.beam import BeamSpec

    vehicle = SDOFVehicle(mass_kg=5750.0, stiffness_n_m=1.595e6, damping_ns_m=0.0, speed_m_s=25.0)
    settings = SolverSettings(time_step_s=0.001, integrator="newmark")
    rows = []
    for n in (100, 200, 400, 800, 1600):
        beam = BeamSpec(length_m=25.0, flexural_rigidity_nm2=3.5e10 * 1.3901, mass_per_length_kg_m=18358.0,
                        n_modes=n).build()
        simulate(beam, [vehicle], None, [Station("mid", 12.5)], settings)
        t = median_time(lambda: simulate(beam, [vehicle], None, [Station("mid", 12.5)], settings), repeats)
        rows.append({"modes": n, "time_s": t})
    return rows


def bench_axles(bridge, repeats=10):
    rows = []
    for n_axles in (2, 4, 8, 16):
        spec = dict(DEFAULT_TRUCK)
        spec.update(axle_spacings_m=(1.3,) * (n_axles - 1), cg_from_front_m=0.65 * (n_axles - 1),
                    unsprung_masses_kg=(1000.0,) * n_axles, suspension_stiffness_n_m=(1e6,) * n_axles,
                    suspension_damping_ns_m=(1.5e4,) * n_axles, tyre_stiffness_n_m=(3.5e6,) * n_axles,
                    tyre_damping_ns_m=(2e3,) * n_axles)
        truck = RigidBodyVehicle(kind="truck", speed_m_s=10.0, lateral_position_m=2.0,
                                 start_position_m=1.3 * (n_axles - 1), **spec)
        # Same duration for every size: the front axle starts so that the crossing lasts 1.2 s.
        settings = SolverSettings()
        simulate(bridge, [truck], ROAD, STATIONS, settings)
        t = median_time(lambda: simulate(bridge, [truck], ROAD, STATIONS, settings), repeats)
        rows.append({"axles": n_axles, "time_s": t})
    return rows


def bench_identification(bridge, repeats=20):
    """Identification alone on the paper case (deflection at S5, inertia full), per method."""
    from core.identification import IdentificationSettings, identify, measurements_from_simulation
    from core.vehicles.kinematics import axle_paths

    vehicle = SDOFVehicle(**PAPER_VEHICLE, start_position_m=-10.0)
    res = simulate(bridge, [vehicle], ROAD, STATIONS, SolverSettings())
    out = {}
    for method in ("paper", "moses", "crossing"):
        s = IdentificationSettings(stations=("S5",), method=method)
        meas = measurements_from_simulation(res, s)
        paths = axle_paths([vehicle], res.time_s)
        identify(bridge, STATIONS, meas, paths, s)
        out[method] = median_time(lambda: identify(bridge, STATIONS, meas, paths, s), repeats)
    return out


def main() -> int:
    clear_memory_cache()
    modal_s = bench_modal_analysis()
    bridge = modal_model(paper_slab(n_modes=20, nx=48, ny=32))
    paper_s = bench_paper_case(bridge)
    steps = bench_steps(bridge)
    modes = bench_modes()
    axles = bench_axles(bridge)
    modes_newmark = bench_modes_newmark()
    ident = bench_identification(bridge)
    from api import run as api_run  # benchmarks/api.py, next to this file
    from speed import run as speed_run

    targets = speed_run(os.environ.get("BENCH_BEFORE") or None, int(os.environ.get("BENCH_SWEEP_CASES", "1000")))
    api = api_run()
    results = {
        "targets": targets,
        "api": api,
        "identification_s": ident,
        "reproduce_table2_cold_wall_s": targets["reproduce_table2_cold_s"]["now"]["wall_s"],
        "reproduce_table2_runtime_s": targets["reproduce_table2_cold_s"]["now"]["table_s"],
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "platform": platform.platform()},
        "modal_analysis_48x32_20_modes_s": modal_s,
        "paper_case_simulation_s": paper_s,
        "growth": {
            "steps": {"rows": steps, "exponent": growth_exponent([r["steps"] for r in steps], [r["time_s"] for r in steps])},
            "modes": {"rows": modes, "exponent": growth_exponent([r["modes"] for r in modes], [r["time_s"] for r in modes])},
            "modes_newmark": {"rows": modes_newmark,
                              "exponent": growth_exponent([r["modes"] for r in modes_newmark],
                                                          [r["time_s"] for r in modes_newmark])},
            "axles": {"rows": axles, "exponent": growth_exponent([r["axles"] for r in axles], [r["time_s"] for r in axles])},
        },
    }
    out = ROOT / "benchmarks" / "results.json"
    out.write_text(json.dumps(results, indent=2) + "\n")
    write_table(results)
    print(json.dumps({k: v for k, v in results.items() if k != "growth"}, indent=2))
    for name, g in results["growth"].items():
        print(f"growth with {name}: exponent {g['exponent']:.2f}")
    return 0


#: Issue 7's figures before the speed work (its own measurements on this 2-core machine).
ISSUE_BEFORE = {"sprung": "110 ms", "paper": "13.6 ms", "crossing": "–", "cli": "1.9 s", "reproduce": "5.9 s",
                "sweep": "–"}


def _tail_exponent(rows: list, key: str) -> float:
    """Exponent between the two largest sizes, where fixed costs weigh least."""
    return growth_exponent([r[key] for r in rows[-2:]], [r["time_s"] for r in rows[-2:]])


def _target_rows(t: dict) -> list[str]:
    def pair(block, fmt):
        now = fmt(block["now"])
        before = fmt(block["before"]) if "before" in block else "–"
        return before, now

    ms = lambda v: f"{v * 1e3:.1f} ms"  # noqa: E731
    b_s, n_s = pair(t["sprung_mass_beam"], lambda v: f"{ms(v['time_s'])} (CPU {ms(v['cpu_s'])})")
    b_p, n_p = pair(t["baseline_simulate_identify_s"], lambda v: f"{ms(v['paper'])} (CPU {ms(v['paper_cpu'])})")
    b_c, n_c = pair(t["baseline_simulate_identify_s"],
                    lambda v: f"{ms(v['crossing'])} (CPU {ms(v['crossing_cpu'])})")
    b_r, n_r = pair(t["cli_run_baseline_s"], lambda v: f"{v['wall_s']:.2f} s (CPU {v['cpu_s']:.2f} s)")
    b_t, n_t = pair(t["reproduce_table2_cold_s"],
                    lambda v: f"{v['wall_s']:.2f} s (CPU {v['cpu_s']:.2f} s; table {v['table_s']:.2f} s)")
    sw = t["sweep"] if "now" in t["sweep"] else {"now": t["sweep"]}  # (results of before the sweep had 2 columns)
    b_w, n_w = pair(sw, lambda v: f"{v['wall_s']:.1f} s (CPU of all processes {v['cpu_s']:.1f} s; "
                                  f"{v['n_cases'] / v['wall_s']:.1f} cases/s; a {2 * v['workers']}-case sweep: "
                                  f"{v['small_sweep_s']:.1f} s)")
    sw = sw["now"]

    rev = t.get("before_revision") or "–"
    return [
        f"| What | Target | Before (issue 7) | Before (`{rev}`, this run) | Now (this run) |",
        "|---|---|---|---|---|",
        f"| Sprung-mass beam of the validation set (25 m, 100 modes, Newmark, 1001 steps) | ≤ 5 ms | "
        f"{ISSUE_BEFORE['sprung']} | {b_s} | {n_s} |",
        f"| Baseline preset, simulate + identify ('paper'), 2201 steps, modes cached | ≤ 3 ms | {ISSUE_BEFORE['paper']} | "
        f"{b_p} | {n_p} |",
        f"| Baseline preset, simulate + identify ('crossing') | ≤ 5 ms | {ISSUE_BEFORE['crossing']} | {b_c} | {n_c} |",
        f"| `axleload run` of the baseline preset, whole process, modes cached | ≤ 0.8 s | {ISSUE_BEFORE['cli']} | "
        f"{b_r} | {n_r} |",
        f"| `axleload reproduce table2`, new process, empty modes cache | ≤ 3 s | {ISSUE_BEFORE['reproduce']} | {b_t} | "
        f"{n_t} |",
        f"| `axleload sweep`, {sw['n_cases']} cases (baseline × road/noise seeds), {sw['workers']} workers, whole process"
        f" | ≤ 20 s | {ISSUE_BEFORE['sweep']} | {b_w} | {n_w} |",
        "",
        "Wall time includes waiting for a core on the shared machine; CPU time (user + system of the",
        "process and its children) does not. The machine's load during the run shows in the 'before'",
        "column against issue 7's own figures (measured on a quieter machine).",
        *_separate_run_lines(t),
    ]


def _separate_run_lines(t: dict) -> list[str]:
    """A note naming the rows measured in a run of their own (``run.py --targets``)."""
    runs = t.get("separate_runs") or {}
    if not runs:
        return []
    by_stamp: dict[str, list[str]] = {}
    for key, stamp in runs.items():
        by_stamp.setdefault(stamp, []).append(key)
    notes = "; ".join(f"`{' '.join(keys)}` at {stamp}" for stamp, keys in sorted(by_stamp.items()))
    return ["", f"Rows measured in a run of their own (`python benchmarks/run.py --targets KEY...`, both "
                f"columns again side by side): {notes}."]


def write_table(res: dict) -> None:
    g = res["growth"]
    t = res.get("targets")
    lines = [
        "# Benchmarks",
        "",
        "Measured by `make bench` (`benchmarks/run.py`, `benchmarks/speed.py`, `benchmarks/api.py`), which writes",
        "`benchmarks/results.json`; medians of repeated runs, BLAS threads capped to 1,",
        f"on {res['machine']['cpus']} CPUs, Python {res['machine']['python']}. The machine is shared: absolute times",
        "move with its load, so compare the columns of one run (the 'before' column runs the code of an",
        "earlier revision, interleaved with the current one).",
        "",
    ]
    if t:
        lines += ["## Issue 7's speed targets", "", *_target_rows(t), ""]
    lines += [
        "## Engine",
        "",
        "CPU time of the process (median), in-process calls with modes cached.",
        "",
        "| What | Target | Measured |",
        "|---|---|---|",
        f"| Slab modal analysis (48×32 BFS plate elements, 20 modes) | ≤ 1 s | {res['modal_analysis_48x32_20_modes_s']:.3f} s |",
        f"| Paper case simulation (SDOF, 10 m/s, 1201 RK4 steps, modes cached, road generated) | ≤ 5 ms | {res['paper_case_simulation_s'] * 1e3:.2f} ms |",
        f"| Growth with steps (RK4, paper case; exponent of time ∝ size^k) | k ≤ 1.05 | k = {g['steps']['exponent']:.2f} "
        f"(largest two sizes: {_tail_exponent(g['steps']['rows'], 'steps'):.2f}) |",
        f"| Growth with modes (RK4 on the slab, dt = 0.2 ms) | k ≤ 1.05 | k = {g['modes']['exponent']:.2f} "
        f"(largest two: {_tail_exponent(g['modes']['rows'], 'modes'):.2f}) |",
        f"| Growth with modes (Newmark, sprung-mass beam, 1001 steps) | k ≤ 1.05 | k = {g['modes_newmark']['exponent']:.2f} "
        f"(largest two: {_tail_exponent(g['modes_newmark']['rows'], 'modes'):.2f}) |",
        f"| Growth with axles (one truck, 1.2 s crossing, RK4) | k ≤ 1.05 | k = {g['axles']['exponent']:.2f} "
        f"(largest two: {_tail_exponent(g['axles']['rows'], 'axles'):.2f}) |",
        *[f"| Identification alone, paper case, method '{m}' (2201 steps) | – | {v * 1e3:.1f} ms |"
          for m, v in res["identification_s"].items()],
        "",
        "## Web service (wall time)",
        "",
        "| What | Target | Measured |",
        "|---|---|---|",
        f"| Web API: POST /api/jobs (baseline preset) → successful → result JSON, modes cached, process pool | ≤ 1 s | {res['api']['round_trip_s'] * 1e3:.0f} ms |",
        f"| Web API: 100-case sweep (baseline, 100 road/noise seeds), 1 worker | – | {res['api']['sweep_cases_per_s']['1']:.1f} cases/s |",
        f"| Web API: the same sweep, 2 workers | – | {res['api']['sweep_cases_per_s']['2']:.1f} cases/s "
        f"({res['api']['sweep_cases_per_s']['2'] / res['api']['sweep_cases_per_s']['1']:.2f}×) |",
        "",
        "The compiled step loops are built once at install time (`make` runs `core.warm_up()`)",
        "and cached on disk by numba; 'cold' above means a new process and an empty modes cache, with",
        "that compilation already done.",
        "",
        "Fixed costs (mode-shape evaluation, road generation, result assembly) pull the exponents",
        "below 1 at small sizes; the rows show the raw times.",
        "",
        "| Steps | CPU time (ms) |", "|---|---|",
        *[f"| {r['steps']} | {r['time_s'] * 1e3:.2f} |" for r in g["steps"]["rows"]],
        "",
        "| Modes (RK4, slab) | CPU time (ms) |", "|---|---|",
        *[f"| {r['modes']} | {r['time_s'] * 1e3:.2f} |" for r in g["modes"]["rows"]],
        "",
        "| Modes (Newmark, beam) | CPU time (ms) |", "|---|---|",
        *[f"| {r['modes']} | {r['time_s'] * 1e3:.2f} |" for r in g["modes_newmark"]["rows"]],
        "",
        "| Axles | CPU time (ms) |", "|---|---|",
        *[f"| {r['axles']} | {r['time_s'] * 1e3:.2f} |" for r in g["axles"]["rows"]],
        "",
    ]
    doc = ROOT / "docs" / "benchmarks.md"
    doc.write_text("\n".join(lines) + kept_sections(doc.read_text() if doc.exists() else ""))


def kept_sections(text: str) -> str:
    """The sections other benchmark scripts write into docs/benchmarks.md (between ``<!-- NAME: … -->``
    and ``<!-- /NAME -->``), kept when this script rewrites the rest."""
    import re

    blocks = re.findall(r"\n?(<!-- (\w+): .*?<!-- /\2 -->\n?)", text, flags=re.S)
    return "".join("\n" + block for block, _ in blocks)


def update_targets(keys: list[str]) -> int:
    """Measure only some of issue 7's targets and merge them into ``benchmarks/results.json`` and the
    table (``python benchmarks/run.py --targets KEY...``); the table says which rows came from such a
    run and when."""
    from speed import run as speed_run

    out = ROOT / "benchmarks" / "results.json"
    results = json.loads(out.read_text())
    before = os.environ.get("BENCH_BEFORE") or results["targets"].get("before_revision")
    fresh = speed_run(before, int(os.environ.get("BENCH_SWEEP_CASES", "1000")), only=tuple(keys))
    if fresh["before_revision"] != results["targets"].get("before_revision"):
        raise SystemExit(f"the 'before' revision {fresh['before_revision']} differs from the table's "
                         f"{results['targets'].get('before_revision')}: run the whole of make bench")
    stamp = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    for key in keys:
        results["targets"][key] = fresh[key]
        results["targets"].setdefault("separate_runs", {})[key] = stamp
    if "reproduce_table2_cold_s" in keys:
        results["reproduce_table2_cold_wall_s"] = fresh["reproduce_table2_cold_s"]["now"]["wall_s"]
        results["reproduce_table2_runtime_s"] = fresh["reproduce_table2_cold_s"]["now"]["table_s"]
    out.write_text(json.dumps(results, indent=2) + "\n")
    write_table(results)
    print(json.dumps({k: fresh[k] for k in keys}, indent=2))
    return 0


if __name__ == "__main__":
    if sys.argv[1:2] == ["--targets"]:
        sys.exit(update_targets(sys.argv[2:]))
    sys.exit(main())
