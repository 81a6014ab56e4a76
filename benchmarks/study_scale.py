"""How the accuracy study scales over workers (issue 18): a study of N trucks run in chunks on a
process pool of 1 and of 2 workers and on a 2-worker Dask LocalCluster (the CLI's ``--workers 1``,
``--workers 2`` and ``--dask``), each result checked identical to the others.

Writes ``benchmarks/study_scale_results.json`` and its section of ``docs/benchmarks.md``. Run with
``python benchmarks/study_scale.py [N]`` (default 80 trucks: the machine this was written on has 2
cores shared with others; the issue's target is for 1000). Wall times include starting the workers
and their first modes (from the disk cache); the efficiency of the split is the 1-worker wall time
over twice the 2-worker one, both measured in the same run.
"""
from __future__ import annotations

import json
import os
import platform
import resource
import statistics
import sys
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

OUT = ROOT / "benchmarks" / "study_scale_results.json"
DOC = ROOT / "docs" / "benchmarks.md"
BEGIN, END = "<!-- study_scale: written by benchmarks/study_scale.py -->", "<!-- /study_scale -->"
SEED = 1


def timed(runner_of, n_trucks: int) -> tuple[dict, float, dict]:
    """The study on a new runner: its result, the whole wall time (the runner's start included) and the
    wall times of its preparation (calibration, while the other workers start) and of its trucks."""
    from app.jobs.study import run_study_chunked
    from app.runner import ProcessRunner
    from core import baseline_setting

    started, parts = time.perf_counter(), {}
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    runner = runner_of()
    try:
        study = run_study_chunked(runner, baseline_setting(), n_trucks, SEED, timings=parts)
    finally:
        runner.shutdown()
    wall = time.perf_counter() - started
    if isinstance(runner, ProcessRunner):  # its workers are reaped by shutdown(): their CPU time is counted
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        parts["workers_cpu_s"] = (after.ru_utime + after.ru_stime) - (children.ru_utime + children.ru_stime)
    return study, wall, {k: round(v, 2) for k, v in parts.items()}


def run(n_trucks: int, repeats: int = 3) -> dict:
    """Each executor ``repeats`` times, interleaved (1 worker, 2 workers, Dask, then again): medians, and
    the efficiency of each round."""
    from distributed import LocalCluster

    from app.runner import DaskRunner, ProcessRunner
    from core import baseline_setting, modal_model

    modal_model(baseline_setting().bridge)  # the truth's modes in the disk cache before any timing
    load_before = os.getloadavg()[0]
    executors = (("process pool", 1, lambda: ProcessRunner(1)), ("process pool", 2, lambda: ProcessRunner(2)),
                 ("Dask LocalCluster", 2, None))
    times: list[list[dict]] = [[] for _ in executors]
    studies = []
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    try:
        for _round in range(repeats):
            for k, (_label, _workers, runner_of) in enumerate(executors):
                study, wall, parts = timed(runner_of or (lambda: DaskRunner(cluster.scheduler_address)), n_trucks)
                studies.append(study)
                times[k].append({"wall_s": round(wall, 2), **parts})
    finally:
        cluster.close()
    same = all(json.dumps(s, sort_keys=True) == json.dumps(studies[0], sort_keys=True) for s in studies)
    runs = [{"executor": label, "workers": workers,
             **{key: round(statistics.median(t[key] for t in times[k]), 2)
                for key in ("wall_s", "prepare_s", "trucks_s", "workers_cpu_s") if key in times[k][0]},
             "each": times[k]} for k, (label, workers, _r) in enumerate(executors)]
    runs[2]["note"] = "cluster started before the timing (its workers' CPU time is not measured)"
    rounds = [round(times[0][i]["wall_s"] / (2.0 * times[1][i]["wall_s"]), 3) for i in range(repeats)]
    one, two = runs[0]["wall_s"], runs[1]["wall_s"]
    return {"trucks": n_trucks, "seed": SEED, "repeats": repeats, "runs": runs, "identical_results": same,
            "efficiency_2_workers": round(one / (2.0 * two), 3), "efficiency_each_round": rounds,
            "efficiency_2_workers_trucks": round(runs[0]["trucks_s"] / (2.0 * runs[1]["trucks_s"]), 3),
            "dask_over_pool": round(runs[2]["wall_s"] / two, 3),
            "per_truck_s_1_worker": round(runs[0]["trucks_s"] / n_trucks, 3),
            "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                        "load_average_before": round(load_before, 2), "load_average_after": round(os.getloadavg()[0], 2)},
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "command": f"python benchmarks/study_scale.py {n_trucks} {repeats}"}


def section(res: dict) -> list[str]:
    rows = [f"| {r['executor']} | {r['workers']} | {r['wall_s']:.1f} | {r['prepare_s']:.1f} | {r['trucks_s']:.1f} |"
            f" {r['trucks_s'] / res['trucks']:.3f} | {_cpu(r)} |" for r in res["runs"]]
    m = res["machine"]
    return [
        BEGIN,
        "## The accuracy study over workers (issue 18)",
        "",
        (f"`{res['command']}` ({res['date']}): the baseline realistic study, {res['trucks']} trucks, seed {res['seed']},"
         " in chunks of trucks (`axleload study accuracy --workers N` / `--dask ADDRESS`), medians of"
         f" {res['repeats']} rounds (the three executors in turn), wall times including the workers' start and their"
         f" first modes; {m['cpus']} CPUs shared with other users (load average"
         f" {m['load_average_before']:.1f} before, {m['load_average_after']:.1f} after)"
         + ("." if res["trucks"] >= 1000 else f", so {res['trucks']} trucks rather than the issue's 1000.")),
        "",
        ("| Executor | Workers | Wall (s) | of which: workers' start and calibration (s) | trucks (s) | trucks per"
         " truck (s) | workers' CPU (s) |"),
        "|---|---|---|---|---|---|---|",
        *rows,
        "",
        "Each round's wall times (s), in the order they ran:",
        "",
        "| Round | " + " | ".join(f"{r['executor']}, {r['workers']}" for r in res["runs"]) + " |",
        "|---|" + "---|" * len(res["runs"]),
        *[f"| {i + 1} | " + " | ".join(f"{r['each'][i]['wall_s']:.1f}" for r in res["runs"]) + " |"
          for i in range(res["repeats"])],
        "",
        (f"Efficiency of the split, 2 workers against 1 (wall 1 / (2 × wall 2), medians of one run):"
         f" {res['efficiency_2_workers']:.2f} for the whole run (each round:"
         f" {', '.join(f'{e:.2f}' for e in res['efficiency_each_round'])}), {res['efficiency_2_workers_trucks']:.2f} for the trucks"
         " (after the calibration, during which the other worker starts; target ≥ 0.80); the Dask cluster took"
         f" {res['dask_over_pool']:.2f}× the 2-worker pool's time. The three results are"
         f" {'identical' if res['identical_results'] else 'NOT identical'} (accuracy.json compared as text). The"
         " other users' load changes from one second to the next, so the ratio of one round may be off either way"
         " (above 1: the 1-worker run was slowed more than the 2-worker one). The workers' CPU time (user + system,"
         " the pool's processes) says what the split costs in work: about the same on 1 and 2 workers means little"
         " is spent on the split itself, and a wall time that does not halve means the second core was not free."),
        END,
    ]


def _cpu(row: dict) -> str:
    return f"{row['workers_cpu_s']:.1f}" if "workers_cpu_s" in row else "–"


def write_doc(lines: list[str]) -> None:
    """Replace this script's section of docs/benchmarks.md (or append it)."""
    import re

    text = DOC.read_text(encoding="utf-8") if DOC.exists() else "# Benchmarks\n"
    block = "\n".join(lines)
    kept = re.compile(re.escape(BEGIN) + ".*?" + re.escape(END), flags=re.DOTALL)
    text = kept.sub(lambda _m: block, text) if kept.search(text) else text.rstrip("\n") + "\n\n" + block + "\n"
    DOC.write_text(text, encoding="utf-8")


def main() -> None:
    if sys.argv[1:] == ["--doc"]:  # the section again from the last results (no new measurement)
        write_doc(section(json.loads(OUT.read_text())))
        return
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 80
    res = run(n, int(sys.argv[2]) if len(sys.argv) > 2 else 3)
    OUT.write_text(json.dumps(res, indent=1) + "\n")
    write_doc(section(res))
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
