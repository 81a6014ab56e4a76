"""Issue 7's speed targets, each measured now and, where the code of an earlier revision can run the
same measurement, for that revision in the same run (interleaved, so both see the same load).

Called by ``benchmarks/run.py`` (``make bench``). ``BENCH_BEFORE`` (a git revision, e.g. the commit
before the speed work) adds the "before" column; unset or unknown to git, that column stays empty.
Every in-process figure is the median of repeated runs inside one fresh interpreter; every process
figure is the median of whole processes.
"""
from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: The measurements as code that runs on any revision of the engine with this public API; each
#: prints one JSON object of medians (s).
SNIPPET_SPRUNG_BEAM = """
import json, statistics, time
from core import BeamSpec, SDOFVehicle, Station, SolverSettings, simulate
beam = BeamSpec(length_m=25.0, flexural_rigidity_nm2=3.5e10 * 1.3901, mass_per_length_kg_m=18358.0,
                damping_ratio=0.0, n_modes=100).build()
vehicle = SDOFVehicle(mass_kg=5750.0, stiffness_n_m=1.595e6, damping_ns_m=0.0, speed_m_s=25.0)
settings = SolverSettings(time_step_s=0.001, integrator="newmark")
run = lambda: simulate(beam, [vehicle], None, [Station("mid", 12.5)], settings)
res = run()
assert res.time_s.size == 1001
times, cpu = [], []
for _ in range(REPEATS):
    t0, c0 = time.perf_counter(), time.process_time(); run()
    times.append(time.perf_counter() - t0); cpu.append(time.process_time() - c0)
print(json.dumps({"time_s": statistics.median(times), "cpu_s": statistics.median(cpu),
                  "max_deflection_mm": float(res.stations["mid"].deflection_m.max() * 1e3)}))
"""

SNIPPET_BASELINE = """
import json, statistics, time
try:
    from app.schemas import CaseSchema as Case
except ImportError:  # revisions before the schema classes were renamed
    from app.schemas import Case
from core import presets
from core.cases.case import run_case
out = {}
for method in ("paper", "crossing"):
    data = presets.preset("baseline")
    data["identification"]["method"] = method
    case = Case.model_validate(data).to_core()
    res = run_case(case)  # modes into the cache, kernels loaded
    assert res.time_s.size == 2201
    times, cpu = [], []
    for _ in range(REPEATS):
        t0, c0 = time.perf_counter(), time.process_time(); run_case(case)
        times.append(time.perf_counter() - t0); cpu.append(time.process_time() - c0)
    out[method] = statistics.median(times)
    out[method + "_cpu"] = statistics.median(cpu)
print(json.dumps(out))
"""


def export_revision(rev: str, into: Path) -> Path | None:
    """The tree of a git revision, unpacked under ``into`` (None when git does not know it)."""
    try:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev], check=True, capture_output=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    into.mkdir(parents=True, exist_ok=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into


def _timed(cmd, **kwargs) -> tuple[float, float]:
    """Run a command; its wall time and the CPU time (user + system) of it and its children (s).

    On a shared machine the wall time includes waiting for a core; the CPU time does not.
    """
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, **kwargs)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _env(root: Path, **extra) -> dict:
    env = dict(os.environ, PYTHONPATH=str(root), **extra)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(var, "1")
    return env


def snippet(root: Path, code: str, repeats: int) -> dict:
    """Run a measurement snippet in a fresh interpreter on the engine at ``root``."""
    out = subprocess.run([sys.executable, "-c", code.replace("REPEATS", str(repeats))], cwd=root, env=_env(root),
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def cli_run(root: Path, case_file: Path, cache_dir: Path, repeats: int) -> dict:
    """``axleload run <case>`` as a whole process (modes cached): median wall and CPU time (s)."""
    cmd = [sys.executable, "-m", "app.cli", "run", str(case_file), "-o", str(cache_dir.parent / "run.json")]
    env = _env(root, AXLELOAD_CACHE_DIR=str(cache_dir))
    subprocess.run(cmd, cwd=root, env=env, check=True, capture_output=True)  # fills the modes cache
    runs = [_timed(cmd, cwd=root, env=env) for _ in range(repeats)]
    return {"wall_s": statistics.median(r[0] for r in runs), "cpu_s": statistics.median(r[1] for r in runs)}


def reproduce_cold(root: Path, repeats: int) -> dict:
    """``axleload reproduce table2`` in a fresh process with an empty modes cache: median wall and CPU
    time of the process and the table's own time (s)."""
    runs, inner = [], []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            env = _env(root, AXLELOAD_CACHE_DIR=str(Path(tmp) / "cache"))
            runs.append(_timed([sys.executable, "-m", "app.cli", "reproduce", "table2", "-o", str(Path(tmp) / "out")],
                               cwd=root, env=env))
            inner.append(json.loads((Path(tmp) / "out" / "table2.json").read_text())["runtime_s"])
    return {"wall_s": statistics.median(r[0] for r in runs), "cpu_s": statistics.median(r[1] for r in runs),
            "table_s": statistics.median(inner)}


def sweep(root: Path, n_cases: int, workers: int) -> dict:
    """``axleload sweep`` of the baseline preset over ``n_cases`` road/noise seeds as one process.

    Wall time from start to the table written, modes already in the cache (one earlier small sweep
    builds them), and the time of that small sweep for the fixed costs (process and pool start-up).
    """
    sys.path.insert(0, str(ROOT))
    from core import presets

    base = presets.preset("baseline")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        env = _env(root, AXLELOAD_CACHE_DIR=str(tmp / "cache"))

        def run(n: int, name: str) -> float:
            grid = tmp / f"{name}.json"
            grid.write_text(json.dumps({"base": base, "grid": {"vehicles.0.speed": [10.0]},
                                        "seeds": list(range(1, n + 1))}))
            return _timed([sys.executable, "-m", "app.cli", "sweep", str(grid), "-o", str(tmp / f"{name}.out.json"),
                           "--workers", str(workers), "--data-dir", str(tmp / name)], cwd=root, env=env)

        small, _ = run(2 * workers, "warm")
        wall, cpu = run(n_cases, "sweep")
        table = json.loads((tmp / "sweep.out.json").read_text())
        failed = sum(r["status"] != "successful" for r in table["rows"])
    return {"n_cases": n_cases, "workers": workers, "wall_s": wall, "cpu_s": cpu, "small_sweep_s": small,
            "failed": failed}


def sweeps(trees: dict[str, Path], n_cases: int, workers: int, repeats: int) -> dict:
    """:func:`sweep` on each tree, ``repeats`` times interleaved; per tree the medians and every run."""
    runs: dict[str, list] = {label: [] for label in trees}
    for _ in range(repeats):
        for label, root in trees.items():
            runs[label].append(sweep(root, n_cases, workers))
    out = {}
    for label, found in runs.items():
        out[label] = {"n_cases": n_cases, "workers": workers, "repeats": repeats,
                      "failed": max(r["failed"] for r in found),
                      **{key: statistics.median(r[key] for r in found) for key in ("wall_s", "cpu_s", "small_sweep_s")},
                      "wall_runs_s": [r["wall_s"] for r in found]}
    return out


#: The measurements :func:`run` makes, by their key in the results.
TARGETS = ("sprung_mass_beam", "baseline_simulate_identify_s", "cli_run_baseline_s", "reproduce_table2_cold_s",
           "sweep")


def run(before_rev: str | None = None, sweep_cases: int = 1000, only: tuple[str, ...] = TARGETS) -> dict:
    """Every target of issue 7's item 7 (or those in ``only``), now and (when ``before_rev`` is given) before."""
    unknown = set(only) - set(TARGETS)
    if unknown:
        raise ValueError(f"unknown targets {sorted(unknown)}; known: {', '.join(TARGETS)}")
    sys.path.insert(0, str(ROOT))
    from core import presets

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        trees = {"now": ROOT}
        if before_rev:
            old = export_revision(before_rev, tmp / "before")
            if old is not None:
                trees["before"] = old
        case_file = tmp / "baseline.json"
        case_file.write_text(json.dumps(presets.preset("baseline")))
        out: dict = {"before_revision": before_rev if "before" in trees else None}
        for label, root in trees.items():  # compile the kernels of each tree once, outside the timings
            snippet(root, SNIPPET_SPRUNG_BEAM, 1)
        if "sprung_mass_beam" in only:
            for label, root in trees.items():
                out.setdefault("sprung_mass_beam", {})[label] = snippet(root, SNIPPET_SPRUNG_BEAM, 30)
        if "baseline_simulate_identify_s" in only:
            for label, root in trees.items():
                out.setdefault("baseline_simulate_identify_s", {})[label] = snippet(root, SNIPPET_BASELINE, 30)
        if "cli_run_baseline_s" in only:
            for label, root in trees.items():
                out.setdefault("cli_run_baseline_s", {})[label] = cli_run(root, case_file, tmp / f"cache-{label}", 7)
        if "reproduce_table2_cold_s" in only:
            for label, root in trees.items():
                out.setdefault("reproduce_table2_cold_s", {})[label] = reproduce_cold(root, 3)
        if "sweep" in only:
            out["sweep"] = sweeps(trees, sweep_cases, 2, 3)
    return out


if __name__ == "__main__":
    print(json.dumps(run(os.environ.get("BENCH_BEFORE") or None, int(os.environ.get("BENCH_SWEEP_CASES", "1000"))),
                     indent=2))
