"""Schemathesis over every operation of the OpenAPI schema, at a CI-sized profile.

A real uvicorn server on a loopback port (small work limits, so the jobs that generated cases
start stay short) and the schemathesis command line against it: no 5xx, status codes, content
types, headers and bodies as the OpenAPI schema documents them, the stateful phase following the
links from a created job to its status, result, parameters, rerun and deletion.

One check is left out: ``positive_data_acceptance`` (a schema-valid request must be accepted).
The case schema has rules JSON Schema cannot state: a station must lie on the deck, the stations
must outnumber the axles on the span, a truck's per-axle lists follow its spacings, and every request
is costed against the work limits, so schema-valid requests are rightly refused with a (documented)
422 (subnormal numbers, refused too, are stated in the schema). The run prints how many generated
``POST /api/jobs`` bodies were accepted and what became of those jobs.
And ``use_after_free``: DELETE of a job that has not finished cancels it (200, ``dismissed``, the
record kept, as documented) instead of deleting it, so the job is rightly still there afterwards
(a second DELETE removes it; ``test_api_jobs.py`` covers both). Every response must come within 30 s (the machine is shared with other work).
"""
from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import uvicorn

from app.main import create_app
from app.settings import Settings

#: Examples per operation in the fuzzing phase (CI-sized: the whole run takes a few minutes here; 60 gives
#: about 20 000 requests, and the command's timeout grows with it).
MAX_EXAMPLES = int(os.environ.get("AXLELOAD_FUZZ_EXAMPLES", "12"))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _st() -> str:
    found = shutil.which("st", path=str(Path(sys.executable).parent))
    assert found, "the schemathesis command line ('st') is missing: it is a test dependency in pyproject.toml"
    return found


@pytest.fixture
def fuzz_server(tmp_path):
    port = _free_port()
    settings = Settings(data_dir=tmp_path, executor="inline", max_workers=1, max_time_steps=5000,
                        max_solver_work=2_000_000, max_plate_dof_modes=100_000, max_grid_values=20_000,
                        max_sweep_cases=4, max_body_bytes=1_000_000, max_upload_bytes=1_000_000)
    server = uvicorn.Server(uvicorn.Config(create_app(settings), host="127.0.0.1", port=port, log_level="error"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        assert time.monotonic() < deadline, "the server did not start"
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(timeout=30)


def test_every_operation_conforms_to_its_openapi_schema(fuzz_server, tmp_path):
    report = tmp_path / "report"
    proc = subprocess.run(
        [_st(), "run", f"{fuzz_server}/openapi.json", "--checks", "all", "--exclude-checks",
         "positive_data_acceptance,use_after_free", "--max-examples", str(MAX_EXAMPLES), "--workers", "1", "--seed", "9",
         "--phases", "examples,coverage,fuzzing,stateful", "--request-timeout", "60", "--max-response-time", "30",
         "--generation-deterministic", "--report", "junit,har", "--report-dir", str(report), "--no-color"],
        capture_output=True, text=True, timeout=max(1200, 100 * MAX_EXAMPLES), cwd=tmp_path)
    summary = proc.stdout[-6000:]
    assert proc.returncode == 0, summary
    # A 5xx shows as a "Server error" failure and as "[5xx] curl ..." lines under it; plain digits
    # elsewhere are not one (the report's file name carries a timestamp such as 20261218T135007Z).
    assert "Server error" not in proc.stdout, summary
    status_5xx = [line for line in proc.stdout.splitlines() if re.search(r"\[5\d\d\]", line)]
    assert not status_5xx, status_5xx
    assert "15 selected" in proc.stdout or "selected / " in proc.stdout
    _report_generated_jobs(report, fuzz_server)


#: Fewest generated ``POST /api/jobs`` bodies the CI profile must see accepted (201): at this profile
#: (seed 9, 12 examples, all phases and modes) 6 of 3 200 were on 2026-12-18, and all 6 ran to ``successful``
#: (45 of 3 182 were accepted before, 41 of them to fail: RK4's
#: stability limit, a vehicle stopping on the deck, wheels off its width; those are sub-stepped or 422s
#: now). The run prints its count.
MIN_ACCEPTED_JOBS = 5


def _report_generated_jobs(report: Path, base: str) -> None:
    """How many generated job bodies the service accepted and how many of those jobs ran: printed
    (``pytest -s``), and at least ``MIN_ACCEPTED_JOBS`` accepted."""
    import collections
    import json
    import urllib.request

    hars = sorted(report.glob("har-*.json")) + sorted(report.glob("*.har"))  # its name: har-<timestamp>.json
    assert hars, f"schemathesis wrote no HAR report in {report}: {sorted(p.name for p in report.iterdir())}"
    statuses, created = collections.Counter(), set()
    for entry in json.loads(hars[-1].read_text(encoding="utf-8"))["log"]["entries"]:
        request, response = entry["request"], entry["response"]
        if request["method"] == "POST" and request["url"].split("?")[0].endswith("/api/jobs"):
            statuses[response["status"]] += 1
            if response["status"] == 201:
                created.add(json.loads(response["content"]["text"])["id"])
    with urllib.request.urlopen(f"{base}/api/jobs?limit=1000", timeout=60) as r:
        jobs = {j["id"]: j["status"] for j in json.loads(r.read())["items"]}
    ran = collections.Counter(jobs.get(job_id, "deleted") for job_id in created)
    print(f"POST /api/jobs: {sum(statuses.values())} generated bodies, statuses {dict(sorted(statuses.items()))}; "
          f"accepted jobs now {dict(sorted(ran.items()))}")
    assert statuses[201] >= MIN_ACCEPTED_JOBS, (dict(statuses), dict(ran))
    # What can be known at submission is a 422 there: none of the accepted jobs failed.
    assert not ran["failed"], (dict(statuses), dict(ran))
