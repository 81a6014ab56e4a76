"""Schemathesis over every operation of the OpenAPI schema, at a CI-sized profile.

A real uvicorn server on a loopback port (small work limits, so the jobs that generated cases
start stay short) and the schemathesis command line against it: no 5xx, status codes, content
types, headers and bodies as the OpenAPI schema documents them, the stateful phase following the
links from a created job to its status, result, parameters, rerun and deletion.

One check is left out: ``positive_data_acceptance`` (a schema-valid request must be accepted).
The case schema has rules JSON Schema cannot state: a station must lie on the deck, the stations
must outnumber the axles on the span, numbers may not be subnormal, and every request is costed
against the work limits, so schema-valid requests are rightly refused with a (documented) 422.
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

#: Examples per operation in the fuzzing phase (CI-sized: the whole run takes a minute or two here).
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
         "--generation-deterministic", "--report", "junit", "--report-dir", str(report), "--no-color"],
        capture_output=True, text=True, timeout=1200, cwd=tmp_path)
    summary = proc.stdout[-6000:]
    assert proc.returncode == 0, summary
    # A 5xx shows as a "Server error" failure and as "[5xx] curl ..." lines under it; plain digits
    # elsewhere are not one (the report's file name carries a timestamp such as 20261218T135007Z).
    assert "Server error" not in proc.stdout, summary
    status_5xx = [line for line in proc.stdout.splitlines() if re.search(r"\[5\d\d\]", line)]
    assert not status_5xx, status_5xx
    assert "15 selected" in proc.stdout or "selected / " in proc.stdout
