"""Faults over HTTP on a real process pool: a job's failure is its own, and DELETE stops the worker.

The issue's reproductions: a field-named engine error in a worker, a worker killed by a signal,
a deleted (cancelled) queued job around a failure, a sweep with no successful case.
"""
from __future__ import annotations

import os
import signal
import time

from app.runner import process_alive as _alive


def _submit(client, case) -> str:
    resp = client.post("/api/jobs", json=case)
    assert resp.status_code == 201, resp.text
    return resp.json()["id"]


def _running(client, job_id, wait_job) -> dict:
    return wait_job(client, job_id, timeout=60,
                    until=lambda j: j["status"] != "accepted" and (j["progress"] > 0 or j["status"] != "running"))


#: A work limit under which a plate's RK4 run at 0.05 s fails when it runs, not at submission: 45 steps × 8 modes
#: pass the costing, the 12 sub-steps per step the plate's modes need (known once they are solved) do not.
TIGHT_WORK = 2000


def _coarse(case: dict, integrator: str = "rk4") -> dict:
    case["solver"].update(time_step=0.05, integrator=integrator)
    return case


def test_engine_error_in_a_worker_fails_that_job_naming_the_field(api, small_case, wait_job):
    # Crossings the schema or the submission can refuse (wheels off the deck, a start beyond the bridge) are
    # 422s now (tests/app/test_schema_crossing.py); what is left to the worker is what needs the modes.
    with api(executor="process", max_workers=1, max_solver_work=TIGHT_WORK) as client:
        queued_then_deleted = []
        ids = [_submit(client, _coarse(small_case()))]
        queued_then_deleted.append(_submit(client, _coarse(small_case(), "newmark")))
        ids.append(_submit(client, _coarse(small_case("road-good"))))
        good = _submit(client, _coarse(small_case(), "newmark"))  # Newmark needs no sub-steps
        assert client.delete(f"/api/jobs/{queued_then_deleted[0]}").json()["status"] == "dismissed"
        for job in (wait_job(client, i) for i in ids):
            assert job["status"] == "failed" and job["error"].startswith("solver.time_step: "), job["error"]
            assert "Error" not in job["error"] and "Traceback" not in job["error"]
        assert wait_job(client, good)["status"] == "successful"  # the pool lives on
        assert client.get(f"/api/jobs/{queued_then_deleted[0]}").json()["status"] == "dismissed"


def test_a_killed_worker_fails_only_its_job(api, small_case, long_case, wait_job):
    with api(executor="process", max_workers=2) as client:
        service = client.app.state.service
        victim = _submit(client, long_case(small_case()))
        assert _running(client, victim, wait_job)["status"] == "running"
        other = _submit(client, small_case())
        assert _running(client, other, wait_job)["status"] in ("running", "successful")
        # Kill the victim's worker, as the out-of-memory killer would.
        os.kill(service.runner.worker_pid(service._futures[victim]), signal.SIGKILL)
        killed = wait_job(client, victim, timeout=10)
        assert killed["status"] == "failed" and "died" in killed["error"] and "signal 9" in killed["error"]
        assert "other jobs were not affected" in killed["error"]
        assert wait_job(client, other)["status"] == "successful"
        assert wait_job(client, _submit(client, small_case()))["status"] == "successful"


def test_delete_stops_the_running_worker_within_a_second(api, small_case, long_case, wait_job, tmp_path):
    with api(executor="process", max_workers=1) as client:
        runner = client.app.state.service.runner
        job = _submit(client, long_case(small_case()))
        assert _running(client, job, wait_job)["status"] == "running"
        (pid,) = runner.worker_pids()
        t0 = time.monotonic()
        resp = client.delete(f"/api/jobs/{job}")
        assert resp.status_code == 200 and resp.json()["status"] == "dismissed"
        while _alive(pid):
            assert time.monotonic() - t0 < 1.0, "the worker still computes a second after DELETE"
            time.sleep(0.01)
        record = client.get(f"/api/jobs/{job}").json()
        assert record["status"] == "dismissed" and record["progress"] < 100
        assert not (tmp_path / "jobs" / job / "result.json").exists()
        assert wait_job(client, _submit(client, small_case()))["status"] == "successful"


def test_a_sweep_with_no_successful_case_is_failed(api, small_case, wait_job):
    base = small_case()
    base["identification"] = None
    with api(executor="process", max_workers=2, max_solver_work=TIGHT_WORK) as client:
        resp = client.post("/api/sweeps", json={"base": base, "grid": {  # RK4's sub-steps over the work limit
            "solver.time_step": [0.03, 0.04, 0.05, 0.06, 0.08, 0.1]}})
        assert resp.status_code == 201, resp.text
        done = wait_job(client, resp.json()["id"], timeout=120)
        assert done["status"] == "failed" and done["message"] == "0/6 cases successful"
        assert done["error"].startswith("6 of 6 cases failed") and "solver.time_step" in done["error"]
        rows = client.get(f"/api/jobs/{done['id']}/result").json()["rows"]
        assert [r["status"] for r in rows] == ["failed"] * 6
