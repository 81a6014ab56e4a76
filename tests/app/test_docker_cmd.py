"""The Docker image's command and health check, run locally (no Docker engine here)."""
import json
import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCKERFILE = (ROOT / "Dockerfile").read_text()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_image_command_serves_health(tmp_path):
    cmd = json.loads(re.search(r"^CMD (\[.*\])$", DOCKERFILE, flags=re.M).group(1))
    assert cmd[:2] == ["axleload", "serve"] and "0.0.0.0" in cmd
    port = free_port()
    args = [sys.executable, "-m", "app.cli", *cmd[1:], "--port", str(port)]  # the last --port wins
    env = dict(os.environ, AXLELOAD_DATA_DIR=str(tmp_path / "data"))
    proc = subprocess.Popen(args, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        health = re.search(r'CMD python -c "(.*)"$', DOCKERFILE, flags=re.M).group(1).replace("8000", str(port))
        deadline = time.monotonic() + 60
        while True:
            check = subprocess.run([sys.executable, "-c", health], capture_output=True)
            if check.returncode == 0:
                break
            assert proc.poll() is None, proc.stdout.read()
            assert time.monotonic() < deadline, "the service did not become healthy"
            time.sleep(0.3)
        assert (tmp_path / "data" / "axleload.db").exists()
    finally:
        proc.terminate()
        proc.wait(timeout=20)
    assert "axleload serving at http://127.0.0.1:" in proc.stdout.read()


def test_dockerfile_basics():
    # The real base stays the default; a machine without a registry names a local one (--build-arg).
    lines = [line.strip() for line in DOCKERFILE.splitlines() if line.strip() and not line.startswith("#")]
    assert DOCKERFILE.startswith("#") and lines[0] == "ARG BASE_IMAGE=python:3.11-slim"
    assert all(line.startswith("FROM ${BASE_IMAGE}") for line in lines if line.startswith("FROM"))
    assert re.search(r"^USER axleload$", DOCKERFILE, flags=re.M)
    assert 'VOLUME ["/data"]' in DOCKERFILE and "AXLELOAD_DATA_DIR=/data" in DOCKERFILE
    ignored = (ROOT / ".dockerignore").read_text().split()
    assert ".venv" in ignored and ".git" in ignored
