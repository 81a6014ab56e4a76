"""Jobs over HTTP: the life cycle, result formats, listing, delete and cancel, failure, restart."""
from __future__ import annotations

import csv
import io
import time
from datetime import datetime

import numpy as np
import pytest

from app.settings import Settings
from app.store import JobStore


def _series(values) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def _submit(client, case) -> dict:
    resp = client.post("/api/jobs", json=case)
    assert resp.status_code == 201, resp.text
    job = resp.json()
    assert resp.headers["location"] == f"/api/jobs/{job['id']}"
    assert {"id", "status", "kind", "progress", "message", "created", "links"} <= set(job)
    assert job["kind"] == "simulate" and job["status"] in ("accepted", "running")
    return job


def _life_cycle(client, case, wait_job) -> dict:
    """Submit, poll to success, then check the JSON, CSV and NPZ results against each other."""
    job = _submit(client, case)
    history = []
    done = wait_job(client, job["id"], history=history)
    assert done["status"] == "successful", done
    assert done["progress"] == 100.0 and done["error"] is None and done["message"]
    order = ["accepted", "running", "successful"]
    seen = [order.index(j["status"]) for j in history]
    assert seen == sorted(seen), "status went backwards"
    progress = [j["progress"] for j in history]
    assert progress == sorted(progress), "progress went backwards"
    created, started, finished = (datetime.fromisoformat(done[k]) for k in ("created", "started", "finished"))
    assert created.tzinfo is not None and created <= started <= finished
    assert done["links"]["result"] == f"/api/jobs/{job['id']}/result"

    result = client.get(done["links"]["result"])
    assert result.status_code == 200 and result.headers["content-type"].startswith("application/json")
    res = result.json()
    assert res["schema"] == "axleload.result/1"
    n = len(res["time"])
    assert n == done["summary"]["n_steps"] > 100
    (axle,) = res["axles"]
    assert len(axle["identified_force"]) == n and len(axle["true_force"]) == n
    assert axle["identified_force"][0] is None  # on the approach: nothing identified
    assert 0 < axle["error_percent"] < 5
    assert done["summary"]["axles"][0]["error_percent"] == axle["error_percent"]
    assert res["identification"]["stations"] == case["identification"]["stations"]

    # CSV: a header with units, one row per time step, the same numbers as the JSON.
    resp = client.get(done["links"]["csv"])
    assert resp.status_code == 200 and resp.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(resp.text)))
    header, body = rows[0], rows[1:]
    assert len(body) == n
    for column in ("time [s]", "v0.a0.position_x [m]", "v0.a0.true_force [N]", "v0.a0.identified_force [N]",
                   "S5.deflection [m]", "S5.strain [-]", "S5.acceleration [m/s2]"):
        assert column in header, header
    col = {name: np.array([float(r[j]) if r[j] else np.nan for r in body]) for j, name in enumerate(header)}
    np.testing.assert_array_equal(col["time [s]"], res["time"])
    np.testing.assert_array_equal(col["S5.deflection [m]"], res["stations"]["S5"]["deflection"])
    np.testing.assert_array_equal(col["v0.a0.identified_force [N]"], _series(axle["identified_force"]))

    # NPZ: the same arrays again.
    resp = client.get(done["links"]["npz"])
    assert resp.status_code == 200
    with np.load(io.BytesIO(resp.content)) as npz:
        arrays = {k: npz[k] for k in npz.files}
    assert {f"{name.split(' [')[0]}" for name in header} == set(arrays)
    np.testing.assert_array_equal(arrays["time"], res["time"])
    np.testing.assert_array_equal(arrays["v0.a0.true_force"], axle["true_force"])
    np.testing.assert_array_equal(arrays["v0.a0.identified_force"], _series(axle["identified_force"]))
    np.testing.assert_array_equal(arrays["S4.strain"], res["stations"]["S4"]["strain"])

    listing = client.get("/api/jobs").json()
    assert job["id"] in [j["id"] for j in listing["items"]]
    return done


def test_life_cycle_inline(api, small_case, wait_job):
    with api() as client:
        done = _life_cycle(client, small_case(), wait_job)
        listing = client.get("/api/jobs").json()
        assert listing["total"] == 1 and listing["offset"] == 0 and listing["items"][0]["id"] == done["id"]
        assert listing["items"][0]["summary"] == done["summary"]


def test_life_cycle_process_pool(api, small_case, wait_job):
    with api(executor="process", max_workers=1) as client:
        assert client.get("/api/health").json()["executor"] == "process"
        _life_cycle(client, small_case(), wait_job)


def test_listing_is_paged_newest_first(api, small_case, wait_job):
    case = small_case()
    case["identification"] = None
    with api(page_size_limit=2) as client:
        ids = []
        for speed in (8.0, 10.0, 12.0):
            case["vehicles"][0]["speed"] = speed
            ids.append(_submit(client, case)["id"])
        for job_id in ids:
            assert wait_job(client, job_id)["status"] == "successful"
        first = client.get("/api/jobs", params={"limit": 2}).json()
        assert (first["total"], first["offset"], first["limit"]) == (3, 0, 2)
        assert [j["id"] for j in first["items"]] == ids[::-1][:2]
        rest = client.get("/api/jobs", params={"offset": 2, "limit": 2}).json()
        assert (rest["total"], rest["offset"], rest["limit"]) == (3, 2, 2)
        assert [j["id"] for j in rest["items"]] == ids[:1]
        big = client.get("/api/jobs", params={"limit": 500}).json()  # capped by page_size_limit
        assert big["limit"] == 2 and len(big["items"]) == 2
        assert client.get("/api/jobs", params={"status": "failed"}).json() == {
            "items": [], "total": 0, "offset": 0, "limit": 2}
        assert client.get("/api/jobs", params={"status": "successful"}).json()["total"] == 3
        assert client.get("/api/jobs", params={"status": "bogus"}).status_code == 422


def test_delete_finished_job(api, small_case, wait_job, tmp_path):
    with api() as client:
        job = _submit(client, small_case())
        assert wait_job(client, job["id"])["status"] == "successful"
        assert (tmp_path / "jobs" / job["id"] / "result.json").exists()
        resp = client.delete(f"/api/jobs/{job['id']}")
        assert resp.status_code == 204 and resp.content == b""
        assert client.get(f"/api/jobs/{job['id']}").status_code == 404
        assert client.get(f"/api/jobs/{job['id']}/result").status_code == 404
        assert client.delete(f"/api/jobs/{job['id']}").status_code == 404
        assert not (tmp_path / "jobs" / job["id"]).exists()
        assert client.get("/api/jobs").json()["total"] == 0


def _worker_gone(client, job_id, timeout=30.0) -> None:
    """Wait until the service no longer holds a future for the job (its worker has stopped)."""
    service = client.app.state.service
    deadline = time.monotonic() + timeout
    while job_id in service._futures:
        assert time.monotonic() < deadline, f"the worker of {job_id} did not stop"
        time.sleep(0.01)


def test_dismiss_running_and_queued_jobs(api, small_case, long_case, wait_job, tmp_path):
    with api(max_workers=1) as client:
        long_job = _submit(client, long_case(small_case()))
        queued = _submit(client, small_case())  # one worker: waits behind the long job
        history = []
        running = wait_job(client, long_job["id"], history=history, timeout=30,
                           until=lambda j: (j["status"] == "running" and 0 < j["progress"] < 100)
                           or j["status"] in ("successful", "failed", "dismissed"))
        assert running["status"] == "running", running
        assert 0 < running["progress"] < 100  # progress seen part way
        assert [j["progress"] for j in history] == sorted(j["progress"] for j in history)
        assert client.get(f"/api/jobs/{queued['id']}").json()["status"] == "accepted"

        resp = client.delete(f"/api/jobs/{queued['id']}")
        assert resp.status_code == 200 and resp.json()["status"] == "dismissed"
        resp = client.delete(f"/api/jobs/{long_job['id']}")
        assert resp.status_code == 200, resp.text
        dismissed = resp.json()
        assert dismissed["status"] == "dismissed" and dismissed["finished"] and "dismissed" in dismissed["message"]

        _worker_gone(client, long_job["id"])
        _worker_gone(client, queued["id"])
        for _ in range(5):  # it stays dismissed once its worker has stopped
            job = client.get(f"/api/jobs/{long_job['id']}").json()
            assert job["status"] == "dismissed" and job["progress"] < 100
        assert client.get(f"/api/jobs/{long_job['id']}/result").status_code == 409
        assert not (tmp_path / "jobs" / long_job["id"] / "result.json").exists()  # stopped before the end
        never_ran = client.get(f"/api/jobs/{queued['id']}").json()
        assert never_ran["status"] == "dismissed" and never_ran["started"] is None
        assert client.get("/api/jobs", params={"status": "dismissed"}).json()["total"] == 2

        # A dismissed job is finished: DELETE now removes it.
        assert client.delete(f"/api/jobs/{long_job['id']}").status_code == 204
        assert client.get(f"/api/jobs/{long_job['id']}").status_code == 404


def test_failed_job_keeps_its_error(api, small_case, wait_job):
    case = small_case()
    # Valid for the schema and the costing before submission (45 steps × 8 modes); RK4 needs 12 sub-steps per step for
    # the plate's modes, which the run counts against the solver's work limit and fails on.
    case["solver"]["time_step"] = 0.05
    with api(max_solver_work=2000) as client:
        job = _submit(client, case)
        done = wait_job(client, job["id"])
        assert done["status"] == "failed"
        assert done["error"] and "solver.time_step" in done["error"] and "RK4" in done["error"]
        assert "Traceback" not in done["error"]
        assert done["summary"] is None and "result" not in done["links"] and done["finished"]
        for fmt in ("json", "csv", "npz"):
            resp = client.get(f"/api/jobs/{job['id']}/result", params={"format": fmt})
            assert resp.status_code == 409 and "solver.time_step" in resp.json()["detail"]
        assert client.get("/api/jobs", params={"status": "failed"}).json()["items"][0]["error"] == done["error"]


def test_restart_keeps_jobs_and_fails_interrupted_ones(api, small_case, wait_job, tmp_path):
    with api() as client:
        job = _submit(client, small_case())
        done = wait_job(client, job["id"])
        assert done["status"] == "successful"
        before = client.get(f"/api/jobs/{job['id']}/result").json()

    # A job a dead process left running, and one it left queued: written to the store directly.
    store = JobStore(Settings(data_dir=tmp_path).resolved_database_url)
    try:
        orphan = store.create("simulate", {"case": small_case()})
        assert store.mark_running(orphan.id) and store.set_progress(orphan.id, 40.0)
        queued = store.create("simulate", {"case": small_case()})
    finally:
        store.dispose()

    with api() as client:  # a new app, a new service, the same data dir
        listing = client.get("/api/jobs").json()
        assert listing["total"] == 3
        again = client.get(f"/api/jobs/{job['id']}").json()
        assert again["status"] == "successful" and again["summary"] == done["summary"]
        assert client.get(f"/api/jobs/{job['id']}/result").json() == before
        assert client.get(f"/api/jobs/{job['id']}/result", params={"format": "csv"}).status_code == 200
        for stale in (orphan, queued):
            rec = client.get(f"/api/jobs/{stale.id}").json()
            assert rec["status"] == "failed" and "restart" in rec["error"] and rec["finished"]
            assert client.get(f"/api/jobs/{stale.id}/result").status_code == 409
        assert client.get(f"/api/jobs/{orphan.id}").json()["progress"] == pytest.approx(40.0)

        # Its parameters were kept: it can be run again.
        resp = client.post(f"/api/jobs/{orphan.id}/rerun")
        assert resp.status_code == 201 and resp.headers["location"] == f"/api/jobs/{resp.json()['id']}"
        assert wait_job(client, resp.json()["id"])["status"] == "successful"
