"""The accuracy study and the traffic weighing split over Dask workers, each result the serial one.

Twice: on a LocalCluster whose workers cannot see the service's data directory (the blindfold of
test_dask_isolation.py: the record, the results and the progress travel through Dask), and on a real
cluster started from the command line (``dask scheduler`` and two ``dask worker`` processes, the
commands of compose.yaml) with PostgreSQL as the job store (the server of test_postgres.py). Both jobs
are compared with the same work done in this process, serially: the study's ``result.json`` with
``core.run_study``, the weighing's ``vehicles.json`` with the one-task weighing (``core.weigh_file``).
"""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from .conftest import poll
from .test_dask_isolation import blind_cluster  # noqa: F401 - a fixture: Dask workers blind to the data dir
from .test_postgres import pg_url  # noqa: F401 - a fixture: a throw-away PostgreSQL server

ROOT = Path(__file__).resolve().parents[2]
#: A study of 6 trucks (seed 2) and 60 s of the wim preset's traffic (seed 1), in windows of 20 s.
TRUCKS, SEED = 6, 2
DURATION, STREAM_SEED = 60.0, 1
WIM_OPTIONS = {"window": 20.0, "overlap": 6.0}


@pytest.fixture(scope="module")
def serial_study():
    from core import baseline_setting, run_study

    return json.loads(json.dumps(run_study(baseline_setting(), TRUCKS, SEED)))  # (as stored: tuples are lists)


def _finished(client, resp, timeout=300.0) -> dict:
    assert resp.status_code == 201, resp.text
    history: list = []
    job = poll(client, resp.json()["id"], timeout=timeout, interval=0.05, history=history)
    assert job["status"] == "successful", job
    return job | {"history": history}


def _study_and_weighing(client, data_dir: Path, serial_study: dict, tmp_path: Path) -> None:
    from app.jobs.wim import run_wim_task
    from app.jobs.wim_chunks import window_chunks

    service = client.app.state.service
    assert not service.runner.shares_disk and service.runner.workers == 2
    job = _finished(client, client.post("/api/studies", json={"trucks": TRUCKS, "seed": SEED}))
    assert any(0 < j["progress"] < 100 and "trucks" in j["message"] for j in job["history"]), "no progress by trucks"
    result = (data_dir / "jobs" / job["id"] / "result.json").read_text()
    assert json.loads(result) == serial_study  # every truck's row and every class: the serial study's
    assert "| gross vehicle weight | 6 |" in (data_dir / "jobs" / job["id"] / "accuracy.md").read_text()

    case = client.get("/api/presets/wim").json()
    stream = _finished(client, client.post("/api/streams", json={"case": case, "duration": DURATION,
                                                                  "seed": STREAM_SEED}))
    record = data_dir / "jobs" / stream["id"] / "record.csv"
    job = _finished(client, client.post("/api/wim", json={"case": case, "stream": stream["id"],
                                                           "options": WIM_OPTIONS}))
    params = service.get(job["id"], params=True).params["wim"]
    chunks = window_chunks(DURATION, WIM_OPTIONS["window"], WIM_OPTIONS["overlap"], 2)
    assert len(chunks) > 1 and any("of the record weighed" in j["message"] for j in job["history"])
    tmp_path.mkdir(parents=True, exist_ok=True)
    serial = run_wim_task(params, str(record), DURATION, str(tmp_path), False)
    assert job["summary"] == serial["summary"] and serial["summary"]["trucks"] >= 3
    mine = data_dir / "jobs" / job["id"]
    for name in ("vehicles.json", "vehicles.csv", "report.md", "timeline.json"):
        assert (mine / name).read_bytes() == (tmp_path / name).read_bytes(), name
    forces = client.get(f"/api/wim/{job['id']}/vehicles/1/forces")
    assert forces.status_code == 200 and forces.json()["forces_n"]


def test_study_and_weighing_on_workers_that_cannot_see_the_data_dir(api, blind_cluster, serial_study,  # noqa: F811
                                                                    tmp_path):
    cluster, data_dir = blind_cluster
    with api(data_dir=data_dir, dask_address=cluster.scheduler_address) as client:
        _study_and_weighing(client, data_dir, serial_study, tmp_path)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def command_line_cluster(tmp_path_factory):
    """``dask scheduler`` and two ``dask worker`` processes, as compose.yaml starts them."""
    pytest.importorskip("distributed")
    from distributed import Client

    dask = str(Path(sys.executable).with_name("dask"))
    address = f"tcp://127.0.0.1:{_free_port()}"
    logs = tmp_path_factory.mktemp("dask-logs")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    commands = [[dask, "scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1], "--no-dashboard"]]
    commands += [[dask, "worker", address, "--nworkers", "1", "--nthreads", "1", "--no-dashboard"]] * 2
    procs = []
    try:
        for i, command in enumerate(commands):
            with open(logs / f"{i}.log", "wb") as log:
                procs.append(subprocess.Popen(command, cwd=tmp_path_factory.mktemp("dask-cwd"), env=env, stdout=log,
                                              stderr=subprocess.STDOUT))
            if i == 0:
                time.sleep(1.0)
        with Client(address, set_as_default=False, timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
        yield address
    finally:
        for proc in reversed(procs):
            proc.terminate()
        for proc in procs:
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()


def test_sweep_study_and_weighing_on_a_command_line_cluster_with_postgresql(api, command_line_cluster, pg_url,  # noqa: F811
                                                                             small_case, serial_study, tmp_path):
    data_dir = tmp_path / "data"
    with api(data_dir=data_dir, dask_address=command_line_cluster, database_url=pg_url) as client:
        sweep = _finished(client, client.post("/api/sweeps", json={"base": small_case(),
                                                                   "grid": {"vehicles.0.speed": [8.0, 12.0]}}))
        table = client.get(f"/api/jobs/{sweep['id']}/result").json()
        assert [r["status"] for r in table["rows"]] == ["successful", "successful"]
        _study_and_weighing(client, data_dir, serial_study, tmp_path / "serial")
    assert not (data_dir / "axleload.db").exists()  # the jobs were kept in PostgreSQL

