"""The service's own life (issue 20 d, e; issue 18): uploads created exclusively, temporary files of
unfinished writes swept, a shutdown that says so (and requeues at the next start if asked), and jobs
of a service that is gone (a replaced container: another host name) failed once its lease runs out."""
from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import sqlalchemy as sa

from app.settings import Settings
from app.store import LEASE_S, SHUTDOWN_MESSAGE, JobStore, jobs

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "modes_example.json"


def _modes(k: int) -> bytes:
    """A valid modes file; ``k`` changes its bytes (trailing blank lines), not its meaning."""
    return EXAMPLE.read_bytes() + b"\n" * k


def test_two_uploads_of_one_name_at_once_store_one(api, tmp_path, monkeypatch):
    from app.routers import files

    checked = files._inspect

    def slow(path, suffix):  # both uploads pass the name check before either is placed
        time.sleep(0.5)
        return checked(path, suffix)

    monkeypatch.setattr(files, "_inspect", slow)
    with api() as client:
        statuses: dict[int, int] = {}

        def upload(k: int) -> None:
            statuses[k] = client.post("/api/modes", files={"file": ("m.json", _modes(k))}).status_code

        threads = [threading.Thread(target=upload, args=(k,)) for k in (0, 1)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert sorted(statuses.values()) == [201, 409], statuses
        winner = next(k for k, code in statuses.items() if code == 201)
        assert (tmp_path / "modes" / "m.json").read_bytes() == _modes(winner)
        assert sorted(p.name for p in (tmp_path / "modes").iterdir()) == ["m.json"]  # no temporary file left
        # The same content again is no conflict.
        again = client.post("/api/modes", files={"file": ("m.json", _modes(winner))})
        assert again.status_code == 201


def test_temporary_files_of_unfinished_writes_are_swept_at_start_up(api, tmp_path):
    leftovers = [tmp_path / "jobs" / "abc" / ".result.json.k2j3.tmp", tmp_path / "jobs" / ".upload-x1.csv",
                 tmp_path / "modes" / ".upload-q.npz", tmp_path / "models" / ".m.json.zz.tmp",
                 tmp_path / "cache" / "modes" / ".ab12.npz.r.tmp"]
    kept = [tmp_path / "modes" / "m.tmp.json", tmp_path / "jobs" / "abc" / "result.tmp"]
    for path in leftovers + kept:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"partial")
    with api() as client:
        assert [p for p in leftovers if p.exists()] == []
        assert all(p.exists() for p in kept)
        service = client.app.state.service
        fresh = tmp_path / "jobs" / ".result.json.new.tmp"
        fresh.write_bytes(b"being written")
        assert service.sweep_temporary(3600.0) == 0 and fresh.exists()  # upkeep: only old ones
        os.utime(fresh, (time.time() - 7200, time.time() - 7200))
        assert service.sweep_temporary(3600.0) == 1 and not fresh.exists()


def _records(tmp_path) -> dict:
    store = JobStore(Settings(data_dir=tmp_path).resolved_database_url)
    try:
        return {j.id: j for j in store.list(limit=100)[0]}
    finally:
        store.dispose()


def test_a_shutdown_fails_queued_and_running_jobs_saying_so_and_can_requeue_them(api, small_case, long_case,
                                                                                 wait_job, tmp_path):
    with api(executor="process", max_workers=1) as client:
        running = client.post("/api/jobs", json=long_case(small_case())).json()["id"]
        wait_job(client, running, until=lambda j: j["status"] == "running", timeout=60)
        queued = client.post("/api/jobs", json=small_case()).json()["id"]
    records = _records(tmp_path)  # the lifespan ended as on SIGTERM
    for job_id in (running, queued):
        job = records[job_id]
        assert job.status == "failed" and job.message == SHUTDOWN_MESSAGE, job
        assert "shut down" in job.error and "user" not in job.error and "unexpected" not in job.error
    with api() as client:  # default: not requeued, they stay failed saying why
        assert client.get("/api/jobs").json()["total"] == 2
        assert client.get(f"/api/jobs/{queued}").json()["message"] == SHUTDOWN_MESSAGE
    with api(requeue_interrupted=True) as client:
        listing = client.get("/api/jobs").json()
        assert listing["total"] == 4
        for job_id in (running, queued):
            old = client.get(f"/api/jobs/{job_id}").json()
            assert old["status"] == "failed" and old["message"].startswith("interrupted; requeued as job ")
            new_id = old["message"].rsplit(" ", 1)[1]
            assert client.get(f"/api/jobs/{new_id}/case").json() == client.get(f"/api/jobs/{job_id}/case").json()
        new_queued = client.get(f"/api/jobs/{queued}").json()["message"].rsplit(" ", 1)[1]
        assert wait_job(client, new_queued)["status"] == "successful"
        new_running = client.get(f"/api/jobs/{running}").json()["message"].rsplit(" ", 1)[1]
        assert client.delete(f"/api/jobs/{new_running}").json()["status"] == "dismissed"  # (else shut down again)
    with api(requeue_interrupted=True) as client:  # requeued once only
        assert client.get("/api/jobs").json()["total"] == 4


def test_a_sweep_stopped_by_a_shutdown_says_so_in_its_table(api, small_case, long_case, wait_job, tmp_path):
    import json

    base = long_case(small_case())
    with api(executor="process", max_workers=1) as client:
        sweep = client.post("/api/sweeps", json={"base": base, "grid": {"vehicles.0.speed": [1.0, 1.1, 1.2]}}).json()
        wait_job(client, sweep["id"], until=lambda j: j["status"] == "running", timeout=60)
    assert _records(tmp_path)[sweep["id"]].message == SHUTDOWN_MESSAGE
    rows = json.loads((tmp_path / "jobs" / sweep["id"] / "result.json").read_text())["rows"]
    assert {r["status"] for r in rows} <= {"successful", "not_run"} and rows[-1]["status"] == "not_run"
    assert {r["reason"] for r in rows if r["status"] == "not_run"} == \
        {"the service was shut down before this case finished"}


def _set_owner(store: JobStore, job_id: str, owner: str) -> None:
    with store.engine.begin() as conn:
        conn.execute(jobs.update().where(jobs.c.id == job_id).values(owner=owner))


def test_jobs_of_a_replaced_container_are_failed_once_its_lease_runs_out(tmp_path):
    url = Settings(data_dir=tmp_path).resolved_database_url
    (tmp_path / "jobs").mkdir(parents=True, exist_ok=True)
    old = JobStore(url)
    try:
        stale, fresh, legacy = (old.create("simulate", {"case": {}}) for _ in range(3))
        for job in (stale, fresh, legacy):
            assert old.mark_running(job.id)
        # The old container had another host name; its process is gone, so only its lease can tell.
        _set_owner(old, stale.id, f"old-container:1:abc:{int(time.time() - LEASE_S - 5)}")
        _set_owner(old, fresh.id, f"old-container:1:abd:{int(time.time())}")
        _set_owner(old, legacy.id, "old-container:1:abe")  # written by a release without leases
        new = JobStore(url)
        try:
            assert new.interrupt_unfinished() == [stale.id]
            assert new.get(stale.id).status == "failed" and "restarted" in new.get(stale.id).error
            assert new.get(fresh.id).status == "running" and new.get(legacy.id).status == "running"
            assert new.others_unfinished()
            # A live service renews its lease: its own jobs never look stale to another host.
            mine = new.create("simulate", {"case": {}})
            with new.engine.begin() as conn:
                conn.execute(jobs.update().where(jobs.c.id == mine.id).values(owner=new.owner_prefix + ":1"))
            assert new.heartbeat() == 1
            with new.engine.connect() as conn:
                owner = conn.execute(sa.select(jobs.c.owner).where(jobs.c.id == mine.id)).scalar_one()
            assert float(owner.rsplit(":", 1)[1]) > time.time() - 5
        finally:
            new.dispose()
    finally:
        old.dispose()


def test_the_upkeep_fails_jobs_whose_service_went_away_meanwhile(api, tmp_path):
    with api() as client:
        service = client.app.state.service
        job = service.store.create("simulate", {"case": {}})
        assert service.store.mark_running(job.id)
        _set_owner(service.store, job.id, f"gone-host:7:fff:{int(time.time() - LEASE_S - 1)}")
        service.maintain()
        record = client.get(f"/api/jobs/{job.id}").json()
        assert record["status"] == "failed" and "restarted" in record["error"]


def test_operator_placed_links_loops_and_fifos_in_modes(api, small_case, tmp_path):
    modes = tmp_path / "modes"
    modes.mkdir()
    (modes / "real.json").write_bytes(_modes(0))
    secret = tmp_path / "elsewhere.json"
    secret.write_bytes(_modes(1))
    (modes / "link.json").symlink_to(secret)
    (modes / "loop.json").symlink_to(modes / "loop.json")
    os.mkfifo(modes / "pipe.json")
    with api() as client:
        listing = client.get("/api/modes")
        assert listing.status_code == 200 and [r["name"] for r in listing.json()] == ["real.json"]
        case = small_case()
        case["identification"] = None
        case["stations"] = [{"name": "S", "x": 5.0, "y": 4.0}]
        for name in ("loop.json", "link.json", "pipe.json"):
            resp = client.post("/api/jobs", json=dict(case, bridge={"kind": "modal", "file": name}))
            assert resp.status_code == 422 and resp.json()["detail"][0]["loc"] == ["body", "bridge", "file"], resp.text
        # An upload named like the FIFO is refused at once (it was read, and hung for ever).
        resp = client.post("/api/modes", files={"file": ("pipe.json", _modes(0))})
        assert resp.status_code == 409


def test_a_full_queue_is_a_429_with_retry_after(api, small_case, long_case, wait_job):
    with api(executor="process", max_workers=1, max_queued_jobs=2) as client:
        running = client.post("/api/jobs", json=long_case(small_case())).json()["id"]
        wait_job(client, running, until=lambda j: j["status"] == "running", timeout=60)
        queued = [client.post("/api/jobs", json=small_case()).json()["id"] for _ in range(2)]
        for path, body in (("/api/jobs", small_case()), ("/api/sweeps", {"base": small_case(), "grid": {
                "vehicles.0.speed": [5.0]}}), ("/api/reproductions/table2", {"seeds": [1]})):
            full = client.post(path, json=body)
            assert full.status_code == 429 and int(full.headers["retry-after"]) > 0, full.text
            assert "AXLELOAD_MAX_QUEUED_JOBS" in full.json()["detail"]
        assert client.post(f"/api/jobs/{running}/rerun").status_code == 429
        assert client.get("/api/jobs").json()["total"] == 3
        client.delete(f"/api/jobs/{queued[0]}")  # room again
        assert client.post("/api/jobs", json=small_case()).status_code == 201
        client.delete(f"/api/jobs/{running}")


def test_an_npz_bomb_is_refused_from_its_headers(api, tmp_path):
    import io
    import resource

    import numpy as np

    buf = io.BytesIO()  # 2 × 2000 × 4000 zeros: 128 MB of arrays in a few hundred kB (built in chunks)
    np.savez_compressed(buf, shapes=np.broadcast_to(np.float64(0.0), (2, 2000, 4000)), frequencies_hz=[1.0, 2.0])
    bomb = buf.getvalue()
    assert len(bomb) < 300_000
    with api() as client:
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        t0 = time.monotonic()
        resp = client.post("/api/modes", files={"file": ("bomb.npz", bomb)})
        elapsed = time.monotonic() - t0
        grown_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before
        assert resp.status_code == 422 and "AXLELOAD_MAX_MODES_VALUES" in resp.json()["detail"][0]["msg"], resp.text
        print(f"bomb refused in {elapsed:.3f} s, peak memory +{grown_kb / 1000:.1f} MB")
        assert elapsed < 1.0 and grown_kb < 50_000, (elapsed, grown_kb)
        text = b"x,y,mode_1\n" + b"0,0,0\n" * 5_000_000  # 15 M numbers of CSV in 30 MB
        resp = client.post("/api/modes", files={"file": ("big.csv", text)})
        assert resp.status_code == 422 and "AXLELOAD_MAX_MODES_VALUES" in resp.text
        assert not any((tmp_path / "modes").iterdir())
        ok = client.post("/api/modes", files={"file": ("m.json", _modes(0))})
        assert ok.status_code == 201, ok.text


def _store_error(text: str):
    import sqlite3

    from sqlalchemy.exc import OperationalError

    def fail(*_args, **_kwargs):
        raise OperationalError("INSERT INTO jobs ...", {}, sqlite3.OperationalError(text))

    return fail


def test_a_full_disk_and_a_locked_store_are_507_and_503_not_500(api, small_case, wait_job, tmp_path, monkeypatch):
    import errno

    with api() as client:
        service = client.app.state.service
        done = client.post("/api/jobs", json=small_case()).json()["id"]
        assert wait_job(client, done)["status"] == "successful"
        create = service.store.create
        with monkeypatch.context() as patch:
            patch.setattr(service.store, "create", _store_error("database is locked"))
            busy = client.post("/api/jobs", json=small_case())
            assert busy.status_code == 503 and busy.headers["retry-after"] == "10", busy.text
            patch.setattr(service.store, "create", _store_error("database or disk is full"))
            full = client.post("/api/jobs", json=small_case())
            assert full.status_code == 507 and "DELETE /api/jobs" in full.json()["detail"], full.text
            # A DELETE frees the job's files first: on a full disk the space comes back even if the
            # store cannot write its own change yet.
            patch.setattr(service.store, "delete", _store_error("database or disk is full"))
            assert client.delete(f"/api/jobs/{done}").status_code == 507
            assert not (tmp_path / "jobs" / done).exists()

            def no_space(*_args):
                raise OSError(errno.ENOSPC, "No space left on device")

            patch.setattr(service.store, "create", create)
            patch.setattr(service.kinds["simulate"], "store_result", no_space)
            job = client.post("/api/jobs", json=small_case()).json()["id"]
            failed = wait_job(client, job)
            assert failed["status"] == "failed" and failed["error"].startswith("no space left"), failed
        assert client.delete(f"/api/jobs/{done}").status_code == 204


def test_results_of_cases_whose_rows_say_not_run_are_removed(api, tmp_path):
    import json

    from app.jobs.sweep_run import SWEEP_SCHEMA

    store = JobStore(Settings(data_dir=tmp_path).resolved_database_url)
    job = store.create("sweep", {"sweep": {"grid": {"vehicles.0.speed": [5.0, 6.0]}}, "n_cases": 2})
    assert store.mark_running(job.id)
    rows = [{"index": 0, "values": {"vehicles.0.speed": 5.0}, "status": "successful"},
            {"index": 1, "values": {"vehicles.0.speed": 6.0}, "status": "pending"}]
    directory = tmp_path / "jobs" / job.id
    (directory / "cases").mkdir(parents=True)
    (directory / "result.json").write_text(json.dumps({"schema": SWEEP_SCHEMA, "parameters": ["vehicles.0.speed"],
                                                       "n_cases": 2, "complete": False, "n_done": 1, "rows": rows}))
    for name in ("00000.json", "00000.npz", "00001.json", "00001.npz", "00001.views.json"):
        (directory / "cases" / name).write_text("{}")  # case 1 was written as the service died
    store.dispose()
    with api() as client:
        assert client.get(f"/api/jobs/{job.id}/result").json()["rows"][1]["status"] == "not_run"
        assert sorted(p.name for p in (directory / "cases").iterdir()) == ["00000.json", "00000.npz"]
