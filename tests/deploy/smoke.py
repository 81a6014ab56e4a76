"""Checks of an installed axleload, as its user would make them: start ``axleload serve``, ask it for
its health, its dashboard, every JavaScript module the dashboard loads and the Plotly bundle, and run
the baseline preset to ``successful``.

Standard library only: it runs with the Python of a fresh virtual environment (the wheel test) and
inside an image build step (the image test), where no test dependency is installed.

    python smoke.py first --data DIR --record FILE [--user NAME] [--healthcheck FILE]
    python smoke.py again --data DIR --record FILE

``first`` checks a new data directory and writes what it ran to ``--record``; ``again`` starts the
service anew on the same data directory (a second container on the same volume) and checks that the
job recorded by ``first`` is still there with the same result.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import pwd
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path
from urllib.parse import urljoin

START_TIMEOUT_S = 120.0
JOB_TIMEOUT_S = 300.0
#: The smallest Plotly bundle taken for the real one (plotly.min.js is several MB).
MIN_PLOTLY_BYTES = 1_000_000
_T0 = time.monotonic()


class CheckFailed(Exception):
    pass


def say(text: str) -> None:
    print(f"[{time.monotonic() - _T0:6.1f} s] {text}", flush=True)


def check(cond: bool, text: str) -> None:
    if not cond:
        raise CheckFailed(text)


def get(url: str, timeout: float = 30.0) -> tuple[int, str, bytes]:
    """(status, content type, body) of a GET; HTTP errors are answers, not exceptions."""
    try:
        with urllib.request.urlopen(url, timeout=timeout) as resp:
            return resp.status, resp.headers.get("Content-Type", ""), resp.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.headers.get("Content-Type", ""), exc.read()


def post_json(url: str, doc) -> tuple[int, dict]:
    req = urllib.request.Request(url, data=json.dumps(doc).encode(), method="POST",
                                 headers={"Content-Type": "application/json"})
    try:
        with urllib.request.urlopen(req, timeout=30) as resp:
            return resp.status, json.loads(resp.read())
    except urllib.error.HTTPError as exc:
        return exc.code, {"detail": exc.read().decode(errors="replace")[:2000]}


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def axleload_command() -> str:
    """The ``axleload`` script beside this Python (a virtual environment's), else the one on the PATH."""
    beside = Path(sys.executable).with_name("axleload")
    found = str(beside) if beside.exists() else shutil.which("axleload")
    check(found is not None, "no axleload command beside this Python nor on the PATH")
    return found


class Service:
    """``axleload serve`` on a free port of 127.0.0.1, with the data directory given."""

    def __init__(self, data: Path):
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        env = dict(os.environ, AXLELOAD_DATA_DIR=str(data))
        self.proc = subprocess.Popen([axleload_command(), "serve", "--host", "127.0.0.1", "--port", str(self.port)],
                                     env=env, stdout=sys.stdout, stderr=sys.stderr, start_new_session=True)

    def wait_healthy(self) -> dict:
        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            check(self.proc.poll() is None, f"axleload serve exited with status {self.proc.returncode}")
            try:
                status, _, body = get(f"{self.base}/api/health", timeout=2)
                if status == 200:
                    return json.loads(body)
            except OSError:
                pass
            check(time.monotonic() < deadline, f"no answer from /api/health within {START_TIMEOUT_S:.0f} s")
            time.sleep(0.2)

    def stop(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)  # the server and its worker processes
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()


def server_user(pid: int) -> tuple[int, str]:
    """The real uid of a process and its user name."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("Uid:"):
            uid = int(line.split()[1])
            return uid, pwd.getpwuid(uid).pw_name
    raise CheckFailed(f"no Uid line for process {pid}")


_SCRIPT_SRC = re.compile(r'<script\b[^>]*\bsrc="([^"]+)"[^>]*>', re.I)
_STYLESHEET = re.compile(r'<link\b[^>]*\bhref="([^"]+\.css)"', re.I)
#: A module's static imports and re-exports (``import {a} from "./a.js"``, ``export * from``) and dynamic ones.
_IMPORT = re.compile(r'''(?:\b(?:import|export)\s*(?:[\w*{}\s,$]+?\s*from\s*)?|\bimport\s*\(\s*)["'](\.{0,2}/[^"']+)["']''')


def check_dashboard(base: str) -> dict:
    """The page at ``/``, its stylesheets and scripts, and every module reachable from its module scripts."""
    status, ctype, body = get(f"{base}/")
    check(status == 200 and ctype.startswith("text/html"), f"GET / gave {status} {ctype}")
    html = body.decode()
    check("<title>" in html and "axleload" in html.lower(), "GET / is not the dashboard's page")
    for href in _STYLESHEET.findall(html):
        status, ctype, _ = get(urljoin(f"{base}/", href))
        check(status == 200 and ctype.startswith("text/css"), f"GET {href} gave {status} {ctype}")
    scripts = _SCRIPT_SRC.findall(html)
    modules = [s for s in scripts if "vendor/" not in s]
    check(modules, "the dashboard's page names no script of its own")
    seen: dict[str, int] = {}
    todo = [urljoin(f"{base}/", m) for m in modules]
    while todo:
        url = todo.pop()
        if url in seen:
            continue
        status, ctype, body = get(url)
        check(status == 200 and "javascript" in ctype, f"GET {url} gave {status} {ctype}")
        seen[url] = len(body)
        todo += [urljoin(url, rel) for rel in _IMPORT.findall(body.decode())]
    plotly = [s for s in scripts if "plotly" in s]
    check(plotly, "the dashboard's page loads no Plotly bundle")
    status, ctype, body = get(urljoin(f"{base}/", plotly[0]))
    check(status == 200 and "javascript" in ctype and len(body) >= MIN_PLOTLY_BYTES,
          f"GET {plotly[0]} gave {status} {ctype}, {len(body)} bytes")
    return {"modules": len(seen), "plotly_bytes": len(body)}


def run_baseline(base: str) -> tuple[str, str]:
    """The baseline preset (as ``axleload presets show baseline`` prints it) run as a job: its id and
    the SHA-256 of its result."""
    case = json.loads(subprocess.run([axleload_command(), "presets", "show", "baseline"], check=True,
                                     capture_output=True, text=True).stdout)
    status, job = post_json(f"{base}/api/jobs", case)
    check(status == 201, f"POST /api/jobs gave {status}: {job}")
    deadline = time.monotonic() + JOB_TIMEOUT_S
    while job["status"] not in ("successful", "failed", "dismissed"):
        check(time.monotonic() < deadline, f"job {job['id']} still {job['status']} after {JOB_TIMEOUT_S:.0f} s")
        time.sleep(0.5)
        status, _, body = get(f"{base}/api/jobs/{job['id']}")
        check(status == 200, f"GET /api/jobs/{job['id']} gave {status}")
        job = json.loads(body)
    check(job["status"] == "successful", f"job {job['id']} {job['status']}: {job.get('error')}")
    return job["id"], result_sha(base, job["id"])


def result_sha(base: str, job_id: str) -> str:
    status, _, body = get(f"{base}/api/jobs/{job_id}/result")
    check(status == 200, f"GET /api/jobs/{job_id}/result gave {status}")
    check(json.loads(body).get("schema") == "axleload.result/1", "the result is not an axleload.result/1")
    return hashlib.sha256(body).hexdigest()


def run_healthcheck(command_file: Path, port: int) -> None:
    """The image's HEALTHCHECK command (its port moved to the one served here) must succeed."""
    command = command_file.read_text().strip()
    check(":8000/" in command, f"the HEALTHCHECK does not ask port 8000: {command}")
    done = subprocess.run(["/bin/sh", "-c", command.replace(":8000/", f":{port}/")], timeout=30)
    check(done.returncode == 0, f"the HEALTHCHECK command exited with {done.returncode}")


def first(args) -> dict:
    data: Path = args.data
    marker = data / "smoke-marker"
    marker.write_text("written by the first service\n")  # the data directory is writable
    say(f"{data} is writable")
    service = Service(data)
    try:
        health = service.wait_healthy()
        check(health.get("status") == "ok", f"/api/health: {health}")
        say(f"/api/health: {health}")
        uid, name = server_user(service.proc.pid)
        say(f"the service runs as {name} (uid {uid})")
        if args.user:
            check(uid != 0 and name == args.user, f"the service runs as {name} (uid {uid}), not {args.user}")
        dashboard = check_dashboard(service.base)
        say(f"dashboard: {dashboard['modules']} JavaScript modules, Plotly {dashboard['plotly_bytes']} bytes")
        t = time.monotonic()
        job_id, sha = run_baseline(service.base)
        say(f"baseline job {job_id} successful in {time.monotonic() - t:.1f} s")
        if args.healthcheck:
            run_healthcheck(args.healthcheck, service.port)
            say("the image's HEALTHCHECK command succeeds")
    finally:
        service.stop()
    check((data / "axleload.db").is_file() and (data / "jobs" / job_id).is_dir(),
          f"the job store and the job's files are not in {data}")
    record = {"job": job_id, "result_sha256": sha, "version": health.get("version"), **dashboard}
    args.record.write_text(json.dumps(record))
    return record


def again(args) -> dict:
    data: Path = args.data
    record = json.loads(args.record.read_text())
    check((data / "smoke-marker").is_file(), f"{data}/smoke-marker, written by the first service, is gone")
    service = Service(data)
    try:
        service.wait_healthy()
        status, _, body = get(f"{service.base}/api/jobs/{record['job']}")
        check(status == 200, f"job {record['job']} of the first service: GET gave {status}")
        check(json.loads(body)["status"] == "successful", f"job {record['job']}: {body[:300]!r}")
        check(result_sha(service.base, record["job"]) == record["result_sha256"],
              f"job {record['job']}: its result changed")
        say(f"job {record['job']} of the first service is there, successful, its result unchanged")
    finally:
        service.stop()
    return record


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("phase", choices=["first", "again"])
    parser.add_argument("--data", type=Path, required=True, help="the service's data directory")
    parser.add_argument("--record", type=Path, required=True, help="what the first phase ran (JSON)")
    parser.add_argument("--user", help="the user the service must run as (not root)")
    parser.add_argument("--healthcheck", type=Path, help="a file holding the image's HEALTHCHECK command")
    args = parser.parse_args(argv)
    try:
        (first if args.phase == "first" else again)(args)
    except CheckFailed as exc:
        say(f"FAILED: {exc}")
        return 1
    say(f"{args.phase}: every check passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
