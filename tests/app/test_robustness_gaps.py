"""Robustness gaps of the service closed after issue 20: unreadable JSON bodies, shutdown on every executor,
disk estimates per kind, the budget during writes, the per-client table's bound."""
from __future__ import annotations

import json

import pytest

from .test_api_lifecycle import _records

GOOD_CSV = b"time [s],S5.deflection [m]\n0,0\n0.001,1e-5\n0.002,2e-5\n0.003,1e-5\n"
BIG = "7" * 5000


def _json_bodies(small_case) -> list[tuple[str, str]]:
    text = json.dumps(small_case()).replace('"mass": 5000.0', '"mass": ' + BIG)
    assert BIG in text
    return [("/api/jobs", text), ("/api/sweeps", '{"base": ' + text + ', "grid": {"vehicles.0.speed": [5.0]}}'),
            ("/api/calibrations", text), ("/api/cases/resolve", text), ("/api/studies", '{"case": ' + text + '}'),
            ("/api/bridges/modes", '{"bridge": {"kind": "beam", "length": ' + BIG + '}}')]


def test_a_5000_digit_integer_in_a_json_body_is_a_422_naming_the_body_and_the_limit(api, small_case):
    with api() as client:
        for path, body in _json_bodies(small_case):
            resp = client.post(path, content=body.encode(), headers={"content-type": "application/json"})
            assert resp.status_code == 422, (path, resp.status_code, resp.text[:300])
            detail = resp.json()["detail"]
            assert detail[0]["loc"] == ["body"] and "too many digits" in detail[0]["msg"], detail
            assert "4300" in detail[0]["msg"] and "set_int_max_str_digits" not in resp.text
        assert client.get("/api/jobs").json()["total"] == 0


@pytest.mark.parametrize("path", ["/api/identify", "/api/calibrations/records"])
def test_a_5000_digit_integer_in_the_case_text_names_the_limit(api, small_case, path):
    case = small_case()
    case["identification"]["inertia"] = "none"
    text = json.dumps(case).replace('"mass": 5000.0', '"mass": ' + BIG)
    with api() as client:
        resp = client.post(path, data={"case": text}, files={"measurements": ("m.csv", GOOD_CSV, "text/csv")})
        assert resp.status_code == 422, resp.text[:300]
        detail = resp.json()["detail"]
        assert detail[0]["loc"] == ["body", "case"] and "at most 4300 digits" in detail[0]["msg"], detail
        assert "set_int_max_str_digits" not in resp.text


def test_a_json_body_nested_100000_deep_is_a_422(api):
    with api() as client:
        resp = client.post("/api/jobs", content=b"[" * 100_000 + b"]" * 100_000,
                           headers={"content-type": "application/json"})
        assert resp.status_code == 422, resp.text[:300]
        assert "nested too deeply" in resp.json()["detail"][0]["msg"]


def test_other_framework_errors_are_unchanged(api):
    with api() as client:
        resp = client.post("/api/jobs", content=b"{", headers={"content-type": "application/json"})
        assert resp.status_code == 422  # the framework's own JSON decode error
        assert client.get("/api/jobs/nope").status_code == 404


# -- shutdown on every executor ---------------------------------------------------------------------
def _job_threads() -> list[str]:
    import threading

    return [t.name for t in threading.enumerate() if t.is_alive() and t.name.startswith(("axleload-job",
                                                                                          "axleload-sweep"))]


def test_an_inline_shutdown_stops_running_jobs_and_sweeps_and_fails_them_saying_so(api, small_case, long_case,
                                                                                  wait_job, tmp_path):
    from app.store import SHUTDOWN_MESSAGE

    assert _job_threads() == []
    with api(max_workers=1) as client:  # the inline executor: threads of the service's process
        running = client.post("/api/jobs", json=long_case(small_case())).json()["id"]
        wait_job(client, running, until=lambda j: j["status"] == "running", timeout=60)
        queued = client.post("/api/jobs", json=small_case()).json()["id"]
        sweep = client.post("/api/sweeps", json={"base": long_case(small_case()),
                                                 "grid": {"vehicles.0.speed": [1.0, 1.1]}}).json()["id"]
        assert _job_threads()
    # The lifespan ended as on SIGTERM: no job's thread runs on (was: the running job until its next progress
    # report, the sweep's driver thread for ever), and every unfinished job says it was shut down.
    assert _job_threads() == []
    records = _records(tmp_path)
    for job_id in (running, queued, sweep):
        assert records[job_id].status == "failed" and records[job_id].message == SHUTDOWN_MESSAGE, records[job_id]
    assert not (tmp_path / "jobs" / running / "result.json").exists()
    with api(requeue_interrupted=True, max_workers=1) as client:
        new = client.get(f"/api/jobs/{queued}").json()["message"].rsplit(" ", 1)[1]
        assert wait_job(client, new)["status"] == "successful"
        for job_id in (running, sweep):
            client.delete("/api/jobs/" + client.get(f"/api/jobs/{job_id}").json()["message"].rsplit(" ", 1)[1])


def test_an_inline_runner_shut_down_refuses_work_and_stops_tasks_without_a_progress_callback():
    import time

    from app.runner import InlineRunner, JobCancelled

    def spin(progress=None):
        while True:
            time.sleep(0.01)
            progress(0.5)

    runner = InlineRunner(max_workers=1)
    task = runner.submit(spin)  # no on_progress: the runner still gives it one, so that a shutdown stops it
    time.sleep(0.1)
    t0 = time.monotonic()
    runner.shutdown()
    assert time.monotonic() - t0 < 1.0 and task.done()
    with pytest.raises(JobCancelled):
        task.result()
    with pytest.raises(RuntimeError, match="shut down"):
        runner.submit(spin)


def test_a_dask_shutdown_stops_the_service_s_tasks_on_the_cluster(api, small_case, long_case, wait_job, tmp_path,
                                                                  dask_cluster):
    import time

    from distributed import Client

    from app.store import SHUTDOWN_MESSAGE

    case = long_case(small_case())
    case["vehicles"][0]["speed"] = 0.5  # several seconds on a worker
    with api(dask_address=dask_cluster.scheduler_address, max_time_steps=300_000) as client:
        job = client.post("/api/jobs", json=case).json()["id"]
        wait_job(client, job, until=lambda j: j["progress"] > 0, timeout=120)
    assert _records(tmp_path)[job].message == SHUTDOWN_MESSAGE
    with Client(dask_cluster.scheduler_address, set_as_default=False) as watcher:
        # The cluster outlives the service; its task stopped at its next report (was: its thread ran on to the
        # end on the worker, the scheduler having forgotten it).
        deadline = time.monotonic() + 3
        while sum(watcher.run(_busy_threads).values()):
            assert time.monotonic() < deadline, watcher.run(_busy_threads)
            time.sleep(0.1)


def _busy_threads(dask_worker) -> int:
    """Tasks a Dask worker's threads are executing, those the scheduler released (cancelled) included."""
    return sum(ts.state in ("executing", "cancelled", "long-running") for ts in dask_worker.state.tasks.values())


# -- the per-client table is bounded ----------------------------------------------------------------
def test_client_queues_stay_bounded_under_a_stream_of_new_addresses_and_keep_the_waiting_clients(tmp_path):
    import tracemalloc

    from app.errors import TooManyQueued
    from app.quotas import ClientQueues
    from app.settings import Settings
    from app.store import JobStore

    (tmp_path / "jobs").mkdir()
    store = JobStore(Settings(data_dir=tmp_path).resolved_database_url)
    try:
        queues = ClientQueues(store, limit=3, max_clients=200)
        heavy = [store.create("simulate", {"case": {}}).id for _ in range(3)]  # accepted: they wait
        for job_id in heavy:
            queues.check("10.0.0.1")
            queues.add("10.0.0.1", job_id)
        finished = store.create("simulate", {"case": {}})
        store.finish(finished.id, "successful", "done")
        tracemalloc.start()
        for n in range(20_000):  # one finished job from each of 20 000 new addresses
            address = f"2001:db8::{n:x}"
            queues.check(address)
            queues.add(address, finished.id)
            if n == 999:
                base = tracemalloc.get_traced_memory()[0]
        grown = tracemalloc.get_traced_memory()[0] - base
        tracemalloc.stop()
        assert len(queues) <= 200  # (was: one entry per address ever seen, 20 001)
        assert grown < 200_000, grown  # the table's memory does not grow with the addresses seen
        with pytest.raises(TooManyQueued):  # the client whose jobs wait is still counted
            queues.check("10.0.0.1")
        store.finish(heavy[0], "dismissed", "dismissed by the user")
        queues.check("10.0.0.1")
    finally:
        store.dispose()


# -- the budget during writes -----------------------------------------------------------------------
@pytest.mark.parametrize("executor", ["inline", "process"])
def test_a_job_outgrowing_its_estimate_fails_saying_so_and_leaves_no_file(api, small_case, wait_job, tmp_path,
                                                                          monkeypatch, executor):
    from app import budget

    with api(executor=executor, max_workers=1, max_data_bytes=200_000_000) as client:
        fits = client.post("/api/jobs", json=small_case()).json()["id"]
        assert wait_job(client, fits, timeout=120)["status"] == "successful"  # its estimate holds what it writes
        written = sum(p.stat().st_size for p in (tmp_path / "jobs" / fits).iterdir())
        # An estimate a third of what the job writes (an estimate that is wrong, as a new kind's could be).
        monkeypatch.setattr(budget, "case_output_bytes", lambda case, limits: written // 3)
        job = client.post("/api/jobs", json=small_case()).json()["id"]
        done = wait_job(client, job, timeout=120)
        assert done["status"] == "failed", done
        assert "outgrew its estimate" in done["error"] and "AXLELOAD_MAX_DATA_BYTES" in done["error"], done["error"]
        assert "unexpected" not in done["error"]
        left = sorted(p.name for p in (tmp_path / "jobs" / job).iterdir()) if (tmp_path / "jobs" / job).exists() else []
        assert left == [], left  # no result, no record views, no temporary file
        assert client.get(f"/api/jobs/{job}/result").status_code in (404, 409)


# -- each kind's estimate follows its size ----------------------------------------------------------
def _written(tmp_path, job_id: str) -> int:
    return sum(p.stat().st_size for p in (tmp_path / "jobs" / job_id).rglob("*") if p.is_file())


def test_each_kind_s_output_estimate_follows_its_size(api, wait_job, tmp_path):
    from core import presets

    wim = presets.preset("wim")
    budget = 5_000_000  # (every kind without a case was taken to write 16 MB: all refused here)
    with api(max_workers=1, max_data_bytes=budget) as client:
        service = client.app.state.service
        held = lambda job_id: service.disk._held[job_id]
        big = client.post("/api/streams", json={"case": wim, "duration": 60.0, "seed": 1})
        assert big.status_code == 507 and "AXLELOAD_MAX_DATA_BYTES" in big.json()["detail"], big.text
        table2 = client.post("/api/reproductions/table2", json={"seeds": [1]})  # 4.7 MB measured: over, with the rest
        assert table2.status_code == 507 and "AXLELOAD_MAX_DATA_BYTES" in table2.json()["detail"], table2.text
        stream = client.post("/api/streams", json={"case": wim, "duration": 5.0, "seed": 1})
        assert stream.status_code == 201, stream.text
        stream_id = stream.json()["id"]
        estimate = held(stream_id)
        assert wait_job(client, stream_id, timeout=300)["status"] == "successful"
        print(f"stream 5 s: estimated {estimate:,} bytes, wrote {_written(tmp_path, stream_id):,}")
        assert _written(tmp_path, stream_id) <= estimate < 4 * _written(tmp_path, stream_id), estimate
        weighing = client.post("/api/wim", json={"case": wim, "stream": stream_id})
        assert weighing.status_code == 201, weighing.text
        estimate = held(weighing.json()["id"])
        assert wait_job(client, weighing.json()["id"], timeout=300)["status"] == "successful"
        print(f"wim of it: estimated {estimate:,} bytes, wrote {_written(tmp_path, weighing.json()['id']):,}")
        assert _written(tmp_path, weighing.json()["id"]) <= estimate < 2_000_000, estimate
        # A study of 4 trucks (20 kB written, measured) and a 10 s stream study: admitted, estimated by their size.
        study = client.post("/api/studies", json={"trucks": 4})
        stream_study = client.post("/api/streams/study", json={"duration": 10.0})
        assert study.status_code == 201 and stream_study.status_code == 201, (study.text, stream_study.text)
        assert held(study.json()["id"]) < held(client.post("/api/studies", json={"trucks": 40}).json()["id"]) < 1e6
        assert held(stream_study.json()["id"]) < 1e6
        for job in client.get("/api/jobs", params={"status": "accepted"}).json()["items"]:
            client.delete(f"/api/jobs/{job['id']}")


def test_an_identification_on_records_longer_than_its_crossing_fits_its_estimate(api, small_case, wait_job,
                                                                                 tmp_path):
    from app.schemas import CaseSchema
    from core.cases.case import run_case
    from core.cases.measurements import records_from_simulation, write_records

    case = small_case()
    case["identification"] = {"response": "deflection", "stations": ["S4", "S5"], "method": "crossing",
                              "inertia": "none", "accelerometers": []}
    recorded = dict(case, identification=None, solver={**case.get("solver", {}), "free_vibration_time": 15.0})
    simulation = run_case(CaseSchema.model_validate(recorded).to_core(), cache_dir=False)
    settings = CaseSchema.model_validate(case).identification.to_core()
    path = write_records(records_from_simulation(simulation, settings), tmp_path / "measured.csv")
    with api(data_dir=tmp_path / "data", max_data_bytes=500_000_000) as client:
        resp = client.post("/api/identify", data={"case": json.dumps(case)},
                           files={"measurements": ("measured.csv", path.read_bytes(), "text/csv")})
        assert resp.status_code == 201, resp.text
        job_id = resp.json()["id"]
        estimate = client.app.state.service.disk._held[job_id]
        done = wait_job(client, job_id, timeout=120)
        assert done["status"] == "successful", done  # held to an estimate over its records, not its crossing
        written = sum(p.stat().st_size for p in (tmp_path / "data" / "jobs" / job_id).iterdir())
        print(f"identify on {done['summary']['n_steps']} samples: estimated {estimate:,} bytes, wrote {written:,}")
        assert written <= estimate
