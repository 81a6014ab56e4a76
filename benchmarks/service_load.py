"""Load held by the service: concurrent submissions and fast status polling on a real server.

Starts ``axleload serve`` (uvicorn, process pool of 2 workers, SQLite) on a free loopback port
in a temporary data directory, runs one job to warm it up, then for a bounded time:

- ``--clients`` threads each submit ``--jobs`` small cases (the paper's baseline on a coarse mesh)
  as fast as the server answers;
- one thread polls ``GET /api/jobs/{id}`` at ``--poll-hz`` (and ``GET /api/jobs`` every tenth time)
  from the first submission until every job has finished, and records every response time;
- a sampler reads the server process's resident memory and thread count every 0.2 s;

and reports: jobs submitted / refused (429, 507) / successful / failed, status-read p50 and p99 (ms)
while the submissions went on and overall, the server's memory growth over the run (from after the
warm-up job) and its most threads, 5xx count, the worker processes left once the server has
stopped. Every request comes from 127.0.0.1, one client to the per-client limit, so
``AXLELOAD_MAX_QUEUED_PER_CLIENT`` is set to the number of submissions. Every request goes to
127.0.0.1 only; the run stops by itself. ``--doc`` writes the figures into docs/benchmarks.md.

    .venv/bin/python benchmarks/service_load.py --clients 20 --jobs 50 --poll-hz 100 --doc
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from app.runner import process_alive as _alive  # noqa: E402
from core import presets  # noqa: E402


def _case() -> dict:
    case = presets.preset("baseline")
    case["bridge"].update(mesh={"nx": 12, "ny": 8}, n_modes=8)
    return case


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], check=False, capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def _proc_status(pid: int) -> tuple[int, int] | None:
    """(resident bytes, threads) of a process, from /proc."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    fields = dict(line.split(":", 1) for line in text.splitlines() if ":" in line)
    return int(fields["VmRSS"].split()[0]) * 1024, int(fields["Threads"])


def _pct(values: list[float], q: float) -> float:
    values = sorted(values)
    return round(values[int(q * (len(values) - 1))], 1) if values else float("nan")


def _wait_job(client: httpx.Client, job_id: str, timeout: float = 300.0) -> str:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        status = client.get(f"/api/jobs/{job_id}").json()["status"]
        if status in ("successful", "failed", "dismissed"):
            return status
        time.sleep(0.1)
    return "unfinished"


def _doc(report: dict, command: str) -> None:
    from _doc import write_section

    load = os.getloadavg()[0]
    write_section("<!-- service_load: written by benchmarks/service_load.py -->", "<!-- /service_load -->", [
        "<!-- service_load: written by benchmarks/service_load.py -->",
        "## Quick submissions to one service (issue 20)",
        "",
        f"`{command}` (measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average "
        f"{load:.1f} on {os.cpu_count()} cores shared with other work): {report['clients']} clients submitting "
        f"{report['submissions']} small jobs (the paper's baseline on a 12 × 8 mesh) as fast as answered, one "
        f"client polling status at up to {report['poll_hz']:g} requests/s meanwhile, process pool of 2 workers, "
        "SQLite, default settings but `AXLELOAD_MAX_QUEUED_PER_CLIENT` (set to the number of submissions: every "
        "request comes from 127.0.0.1, one client to that limit).",
        "",
        "| Figure | Target | Measured |",
        "|---|---|---|",
        f"| jobs accepted / refused (429) / successful / failed / unfinished | – | {report['jobs_submitted']} / "
        f"{report['refused_429']} / {report['successful']} / {report['failed']} / {report['unfinished']} |",
        f"| submissions took (s); all finished after (s) | – | {report['submit_s']} ; {report['wall_s']} |",
        f"| server memory growth (MB, RSS after the warm-up job → peak) | ≤ 100 | {report['rss_growth_mb']} "
        f"({report['rss_start_mb']} → {report['rss_peak_mb']}) |",
        f"| server threads, most | ≤ 2 × workers + 10 = 14 | {report['threads_max']} |",
        f"| status reads p99 while submitting (ms; p50, reads): one job's and listings, every tenth | ≤ 100 | "
        f"{report['status_p99_submitting_ms']} ({report['status_p50_submitting_ms']}, "
        f"{report['status_reads_submitting']}) |",
        f"| of which `GET /api/jobs/{{id}}` p99 (ms; p50, reads) | ≤ 100 | {report['job_p99_submitting_ms']} "
        f"({report['job_p50_submitting_ms']}, {report['job_reads_submitting']}) |",
        f"| of which `GET /api/jobs` (a page of 50 and the count) p99 (ms; p50) | – | "
        f"{report['listing_p99_submitting_ms']} ({report['listing_p50_submitting_ms']}) |",
        f"| status reads p99 over the run (ms; p50, reads); `GET /api/jobs/{{id}}` p99; listings p99 | – | "
        f"{report['status_p99_ms']} ({report['status_p50_ms']}, {report['status_reads']}); {report['job_p99_ms']}; "
        f"{report['listing_p99_ms']} |",
        f"| responses 5xx; worker processes left after SIGTERM | 0 ; 0 | {report['http_5xx']} ; "
        f"{report['worker_processes_left']} |",
        "<!-- /service_load -->",
    ])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--jobs", type=int, default=1, help="jobs per client")
    ap.add_argument("--poll-hz", type=float, default=100.0)
    ap.add_argument("--timeout", type=float, default=900.0, help="stop after this many seconds (s)")
    ap.add_argument("--doc", action="store_true", help="write the figures into docs/benchmarks.md")
    args = ap.parse_args(argv)
    n_submissions = args.clients * args.jobs

    with tempfile.TemporaryDirectory(prefix="axleload-load-") as tmp:
        port = _free_port()
        env = dict(os.environ, AXLELOAD_DATA_DIR=tmp, AXLELOAD_MAX_WORKERS="2",
                   AXLELOAD_MAX_QUEUED_PER_CLIENT=str(max(1, n_submissions)))
        server = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--host", "127.0.0.1", "--port",
                                   str(port)], cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
        base = f"http://127.0.0.1:{port}"
        samples, stop = [], threading.Event()

        def sample():
            while not stop.wait(0.2):
                got = _proc_status(server.pid)
                if got is not None:
                    samples.append((time.monotonic(), *got))

        try:
            with httpx.Client(base_url=base, timeout=30) as client:
                deadline = time.monotonic() + 120
                while True:
                    try:
                        if client.get("/api/health").status_code == 200:
                            break
                    except httpx.TransportError:
                        pass
                    if time.monotonic() > deadline:
                        raise SystemExit("the server did not start")
                    time.sleep(0.2)
                warm = client.post("/api/jobs", json=_case()).json()["id"]
                if _wait_job(client, warm) != "successful":
                    raise SystemExit("the warm-up job did not succeed")
                rss_start = _proc_status(server.pid)[0]
                sampler = threading.Thread(target=sample, daemon=True)
                sampler.start()

                ids, counts, lock = [], {"5xx": 0, "429": 0, "other": 0}, threading.Lock()
                submitting = threading.Event()
                submitting.set()

                def submit():
                    with httpx.Client(base_url=base, timeout=60) as c:
                        for _ in range(args.jobs):
                            r = c.post("/api/jobs", json=_case())
                            with lock:
                                if r.status_code >= 500:
                                    counts["5xx"] += 1
                                elif r.status_code == 201:
                                    ids.append(r.json()["id"])
                                elif r.status_code == 429:
                                    counts["429"] += 1
                                else:
                                    counts["other"] += 1

                t0 = time.monotonic()
                threads = [threading.Thread(target=submit) for _ in range(args.clients)]
                for t in threads:
                    t.start()

                def joined():
                    for t in threads:
                        t.join()
                    submitting.clear()

                joiner = threading.Thread(target=joined)
                joiner.start()
                times, during, finished, n = [], [], {}, 0
                reads, reads_during, lists, lists_during = [], [], [], []  # GET /api/jobs/{id}; GET /api/jobs
                end = t0 + args.timeout
                submit_s = None
                while time.monotonic() < end and (submitting.is_set() or len(finished) < len(ids)):
                    if not ids:
                        time.sleep(0.01)
                        continue
                    n += 1
                    listing = n % 10 == 0
                    with lock:
                        job_id = ids[(n - n // 10) % len(ids)]  # every job in turn, listings in between
                    was_submitting = submitting.is_set()
                    start = time.perf_counter()
                    r = client.get("/api/jobs" if listing else f"/api/jobs/{job_id}")
                    times.append(1000 * (time.perf_counter() - start))
                    (lists if listing else reads).append(times[-1])
                    if was_submitting:
                        during.append(times[-1])
                        (lists_during if listing else reads_during).append(times[-1])
                    elif submit_s is None:
                        submit_s = time.monotonic() - t0
                    if r.status_code >= 500:
                        counts["5xx"] += 1
                    elif not listing and r.json()["status"] in ("successful", "failed", "dismissed"):
                        finished[job_id] = r.json()["status"]
                    time.sleep(max(0.0, 1.0 / args.poll_hz - times[-1] / 1000))
                joiner.join()
                wall = time.monotonic() - t0
                submit_s = submit_s if submit_s is not None else wall
        finally:
            stop.set()
            workers = _children(server.pid)
            server.send_signal(signal.SIGTERM)
            server.wait(timeout=60)
        time.sleep(1.0)
        leaked = [p for p in workers if _alive(p)]

    rss_peak = max([rss_start] + [r for _, r, _ in samples])
    report = {
        "clients": args.clients, "submissions": n_submissions, "poll_hz": args.poll_hz,
        "jobs_submitted": len(ids), "refused_429": counts["429"], "refused_other": counts["other"],
        "successful": sum(s == "successful" for s in finished.values()),
        "failed": sum(s == "failed" for s in finished.values()), "unfinished": len(ids) - len(finished),
        "status_reads": len(times), "status_p50_ms": _pct(times, 0.5), "status_p99_ms": _pct(times, 0.99),
        "status_reads_submitting": len(during), "status_p50_submitting_ms": _pct(during, 0.5),
        "status_p99_submitting_ms": _pct(during, 0.99),
        "job_reads_submitting": len(reads_during), "job_p50_submitting_ms": _pct(reads_during, 0.5),
        "job_p99_submitting_ms": _pct(reads_during, 0.99), "job_p99_ms": _pct(reads, 0.99),
        "listing_p50_submitting_ms": _pct(lists_during, 0.5), "listing_p99_submitting_ms": _pct(lists_during, 0.99),
        "listing_p99_ms": _pct(lists, 0.99),
        "rss_start_mb": round(rss_start / 1e6, 1), "rss_peak_mb": round(rss_peak / 1e6, 1),
        "rss_growth_mb": round((rss_peak - rss_start) / 1e6, 1),
        "threads_max": max([t for _, _, t in samples] or [0]), "http_5xx": counts["5xx"],
        "submit_s": round(submit_s, 1), "wall_s": round(wall, 1), "worker_processes_left": len(leaked),
    }
    print(json.dumps(report, indent=2))
    if args.doc:
        _doc(report, "benchmarks/service_load.py " + " ".join(argv if argv is not None else sys.argv[1:]))
    return 0 if not counts["5xx"] and not leaked and report["unfinished"] == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
