"""The job store and the API on a real PostgreSQL server (AXLELOAD_DATABASE_URL).

A throw-away cluster is created with the server's own tools (installed by ``make test``), run on
a private Unix socket and removed afterwards.
"""
import glob
import os
import shutil
import socket
import subprocess
import tempfile
import time

import pytest

from app.store import JobStore


def _tools() -> str:
    found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
    assert found, "PostgreSQL server tools are missing: `make test` installs the Debian package postgresql"
    return os.path.dirname(found[-1])


def _as_postgres(args: list[str]) -> list[str]:
    # The server refuses to run as root; run it as the package's own user then.
    return ["runuser", "-u", "postgres", "--", *args] if os.geteuid() == 0 else args


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def pg_url():
    bin_dir = _tools()
    base = tempfile.mkdtemp(prefix="axleload-pg-", dir="/tmp")
    os.chmod(base, 0o755)
    data, sock = os.path.join(base, "data"), os.path.join(base, "sock")
    os.makedirs(sock)
    if os.geteuid() == 0:
        shutil.chown(base, "postgres")
        shutil.chown(sock, "postgres")
    port = _free_port()
    run = lambda *a: subprocess.run(_as_postgres(list(a)), check=True, capture_output=True, text=True)  # noqa: E731
    run(f"{bin_dir}/initdb", "-D", data, "-U", "postgres", "--auth=trust", "-E", "UTF8")
    run(f"{bin_dir}/pg_ctl", "-D", data, "-l", os.path.join(base, "log"), "-w", "start",
        "-o", f"-p {port} -k {sock} -c listen_addresses=''")
    try:
        run(f"{bin_dir}/createdb", "-h", sock, "-p", str(port), "-U", "postgres", "axleload")
        yield f"postgresql+psycopg://postgres@/axleload?host={sock}&port={port}"
    finally:
        subprocess.run(_as_postgres([f"{bin_dir}/pg_ctl", "-D", data, "-m", "fast", "stop"]), capture_output=True)
        shutil.rmtree(base, ignore_errors=True)


def test_store_on_postgresql(pg_url):
    store = JobStore(pg_url)
    try:
        assert store.revision == "0003"  # the Alembic migrations ran on PostgreSQL
        job = store.create("simulate", {"case": {"x": 1}})
        assert store.mark_running(job.id) and store.set_progress(job.id, 40.0)
        assert store.finish(job.id, "successful", "done", summary={"n": 3})
        got = store.get(job.id)
        assert got.status == "successful" and got.progress == 100.0 and got.summary == {"n": 3}
        assert got.created_at.tzinfo is not None and got.finished_at >= got.created_at
        items, total = store.list(limit=5)
        assert total >= 1 and any(j.id == job.id for j in items)
    finally:
        store.dispose()


def test_api_job_on_postgresql(pg_url, tmp_path):
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings
    from core import presets

    case = presets.preset("baseline")
    case["bridge"].update(n_modes=8, mesh={"nx": 12, "ny": 8})
    settings = Settings(data_dir=tmp_path, database_url=pg_url, executor="process", max_workers=1)
    with TestClient(create_app(settings), base_url="http://127.0.0.1") as client:
        job = client.post("/api/jobs", json=case).json()
        deadline = time.monotonic() + 120
        while (rec := client.get(f"/api/jobs/{job['id']}").json())["status"] not in ("successful", "failed"):
            assert time.monotonic() < deadline
            time.sleep(0.05)
        assert rec["status"] == "successful", rec
        result = client.get(f"/api/jobs/{job['id']}/result").json()
        assert result["axles"][0]["error_percent"] < 5
    assert not (tmp_path / "axleload.db").exists()  # nothing went to SQLite
