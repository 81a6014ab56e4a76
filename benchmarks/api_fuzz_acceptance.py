"""How many schemathesis-generated ``POST /api/jobs`` bodies the service accepts and runs.

Starts the app on a loopback port (inline executor, small work limits, as ``tests/app/test_api_fuzz.py``
does), runs the schemathesis command line on the one operation ``submit_job`` only (positive data:
bodies the OpenAPI schema says are valid), and counts the responses by status from its HAR report,
the most common 422 reasons (the first error's field and message, numbers masked) and, from the job
list afterwards, how many of the accepted jobs ran to ``successful``.

    .venv/bin/python benchmarks/api_fuzz_acceptance.py --examples 200 --seeds 1,2,3,4,5 [--doc]

One seed's run explores around a few base bodies, so its share is nearly all or nothing (whether
those bases run): several seeds are summed.

``--doc`` writes the section of docs/benchmarks.md between the markers below.
"""
from __future__ import annotations

import argparse
import collections
import json
import os
import re
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

BEGIN = "<!-- api_fuzz_acceptance: benchmarks/api_fuzz_acceptance.py -->"
END = "<!-- /api_fuzz_acceptance -->"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(data_dir: Path):
    """The app on a free loopback port, in a thread: (base url, stop function)."""
    import uvicorn

    from app.main import create_app
    from app.settings import Settings

    settings = Settings(data_dir=data_dir, executor="inline", max_workers=1, max_time_steps=5000,
                        max_solver_work=2_000_000, max_plate_dof_modes=100_000, max_grid_values=20_000,
                        max_sweep_cases=4, max_body_bytes=1_000_000, max_upload_bytes=1_000_000,
                        max_queued_per_client=100_000, max_queued_jobs=100_000)
    port = _free_port()
    server = uvicorn.Server(uvicorn.Config(create_app(settings), host="127.0.0.1", port=port, log_level="error"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        if time.monotonic() > deadline:
            raise RuntimeError("the server did not start")
        time.sleep(0.05)

    def stop():
        server.should_exit = True
        thread.join(timeout=30)

    return f"http://127.0.0.1:{port}", stop


def run_schemathesis(base: str, out: Path, examples: int, seed: int) -> Path:
    """``st run`` on ``submit_job`` alone (positive mode, fuzzing phase); the HAR file it wrote."""
    st = shutil.which("st", path=str(Path(sys.executable).parent))
    if st is None:
        raise SystemExit("the schemathesis command line ('st') is missing")
    har = out / "submit_job.har"
    subprocess.run(
        [st, "run", f"{base}/openapi.json", "--include-operation-id", "submit_job", "--mode", "positive",
         "--phases", "fuzzing", "--max-examples", str(examples), "--workers", "1", "--seed", str(seed),
         "--checks", "not_a_server_error", "--request-timeout", "60", "--report", "har",
         "--report-har-path", str(har), "--no-color"],
        check=False, capture_output=True, text=True, timeout=3600, cwd=out)
    if not har.exists():
        raise SystemExit(f"schemathesis wrote no HAR file at {har}")
    return har


def _reason(body: str) -> str:
    """The first validation error of a 422 as 'field: message', with numbers masked."""
    try:
        detail = json.loads(body).get("detail")
    except (ValueError, AttributeError):
        return body[:80]
    if isinstance(detail, list) and detail:
        first = detail[0]
        loc = ".".join(str(p) for p in first.get("loc", [])[1:] if not isinstance(p, int))
        text = f"{loc}: {first.get('msg', '')}"
    else:
        text = str(detail)
    return _masked(text)[:140]


def _masked(text: str) -> str:
    text = re.sub(r"-?\d+(\.\d+)?(e[-+]?\d+)?", "#", text)
    return re.sub(r"'[^']*'", "'…'", text)


def count(har: Path) -> tuple[collections.Counter, collections.Counter, set]:
    """Statuses of the POST /api/jobs responses, the 422 reasons, and the other operations seen."""
    entries = json.loads(har.read_text(encoding="utf-8"))["log"]["entries"]
    statuses, reasons, others = collections.Counter(), collections.Counter(), set()
    for entry in entries:
        request, response = entry["request"], entry["response"]
        path = request["url"].split("://", 1)[-1].split("/", 1)[-1].split("?")[0]
        if request["method"] != "POST" or path != "api/jobs":
            others.add(f"{request['method']} /{path}")
            continue
        statuses[response["status"]] += 1
        if response["status"] == 422:
            reasons[_reason(response.get("content", {}).get("text", ""))] += 1
    return statuses, reasons, others


def job_statuses(base: str, wait_s: float = 120.0) -> tuple[collections.Counter, collections.Counter]:
    """Statuses of every job the service holds, once none is waiting or running (or after wait_s), and
    the failed jobs' errors (numbers masked)."""
    deadline = time.monotonic() + wait_s
    while True:
        with urllib.request.urlopen(f"{base}/api/jobs?limit=1000", timeout=60) as r:
            page = json.loads(r.read())
        found = collections.Counter(j["status"] for j in page["items"])
        if not (found["accepted"] or found["running"]) or time.monotonic() > deadline:
            errors = collections.Counter(_masked(j.get("error") or "")[:140] for j in page["items"]
                                         if j["status"] == "failed")
            return found, errors
        time.sleep(1.0)


def measure(examples: int, seed: int, keep: Path | None = None) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        data, out = Path(tmp) / "data", Path(tmp) / "out"
        data.mkdir()
        out.mkdir()
        base, stop = start_server(data)
        try:
            cpu0, wall0 = time.process_time(), time.monotonic()
            har = run_schemathesis(base, out, examples, seed)
            statuses, reasons, others = count(har)
            jobs, errors = job_statuses(base)
            if keep is not None:
                keep.mkdir(parents=True, exist_ok=True)
                shutil.copy(har, keep / har.name)
                with urllib.request.urlopen(f"{base}/api/jobs?limit=1000", timeout=60) as r:
                    (keep / "jobs.json").write_bytes(r.read())
            cpu, wall = time.process_time() - cpu0, time.monotonic() - wall0
        finally:
            stop()
    total = sum(statuses.values())
    return {"examples": examples, "seed": seed, "requests": total, "statuses": dict(sorted(statuses.items())),
            "accepted_share": statuses[201] / total if total else 0.0, "jobs": dict(jobs),
            "ran_share": jobs["successful"] / total if total else 0.0,
            "reasons_422": reasons.most_common(12), "job_errors": errors.most_common(8), "other_operations": sorted(others),
            "server_cpu_s": round(cpu, 1), "wall_s": round(wall, 1)}


def combine(results: list[dict]) -> dict:
    """The runs of several seeds summed (statuses, jobs, reasons), with each seed's own shares."""
    statuses, jobs, reasons, errors = (collections.Counter() for _ in range(4))
    for r in results:
        statuses.update({int(k): v for k, v in r["statuses"].items()})
        jobs.update(r["jobs"])
        reasons.update(dict(r["reasons_422"]))
        errors.update(dict(r["job_errors"]))
    total = sum(statuses.values())
    return {"examples": results[0]["examples"], "seeds": [r["seed"] for r in results], "requests": total,
            "statuses": dict(sorted(statuses.items())), "accepted_share": statuses[201] / total if total else 0.0,
            "jobs": dict(jobs), "ran_share": jobs["successful"] / total if total else 0.0,
            "per_seed": [(r["seed"], round(r["accepted_share"], 3), round(r["ran_share"], 3)) for r in results],
            "reasons_422": reasons.most_common(12), "job_errors": errors.most_common(8),
            "other_operations": sorted(set().union(*(r["other_operations"] for r in results))),
            "wall_s": round(sum(r["wall_s"] for r in results), 1)}


def section(result: dict, label: str) -> list[str]:
    s = result["statuses"]
    seeds = ",".join(str(x) for x in result["seeds"])
    lines = [BEGIN, "", "## Generated job bodies accepted (schemathesis on `POST /api/jobs`)", "",
             (f"`.venv/bin/python benchmarks/api_fuzz_acceptance.py --examples {result['examples']} --seeds "
              f"{seeds} --doc` ({label}): schemathesis, positive mode, fuzzing phase, on the `submit_job` "
              "operation only (no other operation was called), against the app on a loopback port "
              "(inline executor, the CI profile's work limits), once per seed."), "",
             f"- {result['requests']} requests: " + ", ".join(f"{n} × {code}" for code, n in s.items()),
             f"- accepted (201): {100 * result['accepted_share']:.1f} %; jobs afterwards: "
             + ", ".join(f"{n} {k}" for k, n in sorted(result["jobs"].items()))
             + f" ({100 * result['ran_share']:.1f} % of the requests ran to `successful`)",
             "- per seed (accepted, ran): " + "; ".join(f"{sd}: {100 * a:.0f} %, {100 * r:.0f} %"
                                                         for sd, a, r in result["per_seed"]),
             f"- wall time {result['wall_s']} s in all", "",
             "Most common 422 reasons (first error of each body):", ""]
    lines += [f"- {n} × `{text}`" for text, n in result["reasons_422"][:8]] or ["- none"]
    lines += ["", "Why accepted jobs failed:", ""]
    lines += [f"- {n} × `{text}`" for text, n in result["job_errors"][:5]] or ["- none failed"]
    return lines + ["", END]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--examples", type=int, default=200)
    parser.add_argument("--seeds", default="1,2,3,4,5", help="comma-separated schemathesis seeds, one run each")
    parser.add_argument("--doc", action="store_true", help="write the docs/benchmarks.md section")
    parser.add_argument("--keep", type=Path, help="copy each run's HAR file and job list under this directory")
    parser.add_argument("--label", default=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
    args = parser.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    seeds = [int(x) for x in args.seeds.split(",")]
    results = [measure(args.examples, seed, None if args.keep is None else args.keep / f"seed{seed}")
               for seed in seeds]
    result = combine(results)
    print(json.dumps(result, indent=1, ensure_ascii=False))
    if args.doc:
        from benchmarks._doc import write_section

        write_section(BEGIN, END, section(result, args.label))
    return 0


if __name__ == "__main__":
    sys.exit(main())
