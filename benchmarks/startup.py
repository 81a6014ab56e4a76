"""Start-up of a one-case command-line run, ``axleload run examples/paper_baseline.json -o r.json`` as a
whole process, for the current tree and an earlier revision in the same run.

    python benchmarks/startup.py                       # against 80e3dd9, before the ahead-of-time kernels
    python benchmarks/startup.py --before REV --repeats 9

The revision is checked out in a temporary ``git worktree``; both trees run with this interpreter
(the project's virtual environment) and ``PYTHONPATH`` set to the tree. Each is first installed as
``make install`` does (``core.warm_up()``: numba's cache and, in a tree that has them, the
ahead-of-time kernels) and run once to fill its modes cache; then the runs are timed in turns
(interleaved, the order alternating, so that both see the same load). Reported: medians of the
wall time and of the CPU time (user + system) of the process, and where each tree's start-up goes:
runs under ``python -X importtime``, the imports' self times summed by top-level package.

Writes ``benchmarks/startup_results.json`` and the start-up section of ``docs/benchmarks.md``
(between its markers; appended when the page has none).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

from _doc import write_section  # noqa: E402
from speed import _env, _timed  # noqa: E402

#: The revision before the ahead-of-time kernels (issue 16 item 5 measures against it).
DEFAULT_BEFORE = "80e3dd9"
#: Issue 16 item 5: the run's time at most this share of the 'before' revision's.
TARGET_RATIO = 0.60
CASE = Path("examples") / "paper_baseline.json"
RESULTS = ROOT / "benchmarks" / "startup_results.json"
DOC = ROOT / "docs" / "benchmarks.md"
BEGIN, END = "<!-- startup: written by benchmarks/startup.py -->", "<!-- /startup -->"
#: Import groups shown in the table, in this order (the rest is summed as 'other').
GROUPS = ("numba", "llvmlite", "scipy", "numpy", "pydantic", "pydantic_core", "app", "core")
#: Runs under ``-X importtime`` per tree (interleaved), of which the table shows medians.
PROFILE_RUNS = 5


def _git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(ROOT), *args], check=True, capture_output=True, text=True).stdout.strip()


def _command(tree: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "app.cli", "run", str(tree / CASE), "-o", str(out)]


def prepare(tree: Path, env: dict, out: Path) -> float:
    """Install the tree's kernels (``core.warm_up()``) and fill its modes cache with one run; the
    seconds the installation took."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import core; core.warm_up()"], cwd=tree, env=env, check=True,
                   capture_output=True)
    installed = time.perf_counter() - t0
    subprocess.run(_command(tree, out), cwd=tree, env=env, check=True, capture_output=True)
    return installed


def import_profile(tree: Path, env: dict, out: Path) -> dict:
    """One run under ``-X importtime``: its wall time, the imports' self times (ms) by top-level
    package and whether numba was imported."""
    cmd = _command(tree, out)
    t0 = time.perf_counter()
    proc = subprocess.run([cmd[0], "-X", "importtime", *cmd[1:]], cwd=tree, env=env, check=True,
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    by_group: dict[str, float] = {}
    for line in proc.stderr.splitlines():
        m = re.match(r"import time:\s+(\d+) \|\s+\d+ \|\s+(\S+)", line)
        if m:
            top = m.group(2).split(".")[0]
            group = top if top in GROUPS else "other"
            by_group[group] = by_group.get(group, 0.0) + int(m.group(1)) / 1e3
    return {"wall_s": wall, "imports_ms": by_group, "numba_imported": "numba" in by_group}


def median_profile(profiles: list[dict]) -> dict:
    """Per package the median of several :func:`import_profile` runs (a group a run lacks counts 0)."""
    groups = {g for p in profiles for g in p["imports_ms"]}
    return {"runs": len(profiles), "wall_s": statistics.median(p["wall_s"] for p in profiles),
            "imports_ms": {g: statistics.median(p["imports_ms"].get(g, 0.0) for p in profiles) for g in groups},
            "all_imports_ms": statistics.median(sum(p["imports_ms"].values()) for p in profiles),
            "numba_imported": any(p["numba_imported"] for p in profiles)}


def measure(before: str, repeats: int) -> dict:
    """Both trees, ``repeats`` timed runs each, interleaved."""
    with tempfile.TemporaryDirectory(prefix="startup-") as tmp:
        tmp = Path(tmp)
        worktree = tmp / "before"
        _git("worktree", "add", "--detach", str(worktree), before)
        try:
            trees = {"before": worktree, "now": ROOT}
            envs = {label: _env(tree, AXLELOAD_CACHE_DIR=str(tmp / f"cache-{label}")) for label, tree in trees.items()}
            outs = {label: tmp / f"{label}.json" for label in trees}
            installed = {label: prepare(tree, envs[label], outs[label]) for label, tree in trees.items()}
            runs: dict[str, dict[str, list[float]]] = {label: {"wall_s": [], "cpu_s": []} for label in trees}
            load_start = os.getloadavg()[0]
            for i in range(repeats):
                for label in (("before", "now") if i % 2 == 0 else ("now", "before")):
                    wall, cpu = _timed(_command(trees[label], outs[label]), cwd=trees[label], env=envs[label])
                    runs[label]["wall_s"].append(wall)
                    runs[label]["cpu_s"].append(cpu)
            load_end = os.getloadavg()[0]
            found: dict[str, list] = {label: [] for label in trees}
            for _ in range(PROFILE_RUNS):
                for label, tree in trees.items():
                    found[label].append(import_profile(tree, envs[label], outs[label]))
            profiles = {label: median_profile(p) for label, p in found.items()}
        finally:
            _git("worktree", "remove", "--force", str(worktree))
    median = {label: {k: statistics.median(v) for k, v in r.items()} for label, r in runs.items()}
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {
        "command": "axleload run examples/paper_baseline.json -o r.json (python -m app.cli, modes cached)",
        "before_revision": before, "before_commit": _git("rev-parse", before),
        "now_commit": _git("rev-parse", "HEAD"), "now_has_uncommitted_changes": bool(status),
        "repeats": repeats, "runs": runs, "median": median,
        "ratio": {k: median["now"][k] / median["before"][k] for k in ("wall_s", "cpu_s")},
        "target_ratio": TARGET_RATIO, "install_s": installed, "import_profile": profiles,
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                    "load_average": [load_start, load_end]},
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }


def section(res: dict) -> list[str]:
    """The start-up section of docs/benchmarks.md."""
    rev = res["before_revision"]
    med, ratio = res["median"], res["ratio"]
    prof = res["import_profile"]

    def ms(label, group):
        v = prof[label]["imports_ms"].get(group)
        return f"{v:.0f}" if v else "–"

    imports = {label: p["all_imports_ms"] for label, p in prof.items()}
    rows = [f"| {g} | {ms('before', g)} | {ms('now', g)} |" for g in (*GROUPS, "other")
            if prof["before"]["imports_ms"].get(g) or prof["now"]["imports_ms"].get(g)]
    ok = ratio["wall_s"] <= TARGET_RATIO and ratio["cpu_s"] <= TARGET_RATIO
    return [
        BEGIN,
        "## Start-up of a one-case run (issue 16)",
        "",
        f"`axleload run examples/paper_baseline.json -o r.json` as a whole process, modes cached, after"
        f" `core.warm_up()`; medians of {res['repeats']} runs of each tree, interleaved, written by"
        f" `benchmarks/startup.py` ({res['date']}; load average {res['machine']['load_average'][0]:.1f} →"
        f" {res['machine']['load_average'][1]:.1f} on {res['machine']['cpus']} CPUs: on a shared machine the"
        f" wall time includes waiting for a core, the CPU time does not). 'Before' is revision `{rev}`, run"
        f" from a temporary git worktree with the same interpreter; 'now' the working tree at"
        f" `{res['now_commit'][:7]}`{' with uncommitted changes' if res['now_has_uncommitted_changes'] else ''}.",
        "",
        f"| What | Target | Before (`{rev}`) | Now | Now / before |",
        "|---|---|---|---|---|",
        f"| Wall time | ≤ {TARGET_RATIO:.0%} of before | {med['before']['wall_s']:.2f} s | {med['now']['wall_s']:.2f} s"
        f" | {ratio['wall_s']:.0%} |",
        f"| CPU time (user + system) | ≤ {TARGET_RATIO:.0%} of before | {med['before']['cpu_s']:.2f} s |"
        f" {med['now']['cpu_s']:.2f} s | {ratio['cpu_s']:.0%} |",
        "",
        f"Target {'met' if ok else 'not met'}. The kernels now load from their ahead-of-time build"
        " (`core/_compiled.py`), so the run no longer imports numba"
        f"{'' if not prof['now']['numba_imported'] else ' (this run still did: see the JSON)'}.",
        "",
        f"Where the start-up goes: {prof['now']['runs']} runs of each under `python -X importtime` (which"
        " slows imports a little), the imports' self times summed by top-level package, medians (ms):",
        "",
        f"| Package | Before (`{rev}`) | Now |",
        "|---|---|---|",
        *rows,
        f"| all imports | {imports['before']:.0f} | {imports['now']:.0f} |",
        f"| the rest of the process (wall − imports) | {prof['before']['wall_s'] * 1e3 - imports['before']:.0f} |"
        f" {prof['now']['wall_s'] * 1e3 - imports['now']:.0f} |",
        "",
        "'The rest' is the interpreter's own start, loading the compiled kernels (numba's cache before,"
        " the ahead-of-time modules now), numba's first dispatch before, and the run itself.",
        END,
    ]


def write_doc(lines: list[str]) -> None:
    """Replace the start-up section of docs/benchmarks.md (or append it)."""
    write_section(BEGIN, END, lines, DOC)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--before", default=DEFAULT_BEFORE, help=f"git revision to compare with (default {DEFAULT_BEFORE})")
    p.add_argument("--repeats", type=int, default=9, help="timed runs of each tree (default 9; at least 7)")
    p.add_argument("--no-doc", action="store_true", help="write the JSON only, not docs/benchmarks.md")
    p.add_argument("--doc-only", action="store_true", help="rewrite the section from the JSON, measure nothing")
    args = p.parse_args()
    if args.repeats < 7:
        p.error("--repeats must be at least 7")
    if args.doc_only:
        write_doc(section(json.loads(RESULTS.read_text(encoding="utf-8"))))
        return 0
    res = measure(args.before, args.repeats)
    RESULTS.write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    if not args.no_doc:
        write_doc(section(res))
    print(json.dumps({"median": res["median"], "ratio": res["ratio"]}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
