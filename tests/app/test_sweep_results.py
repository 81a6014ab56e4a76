"""A sweep's per-case results: kept as summaries, recomputed on demand, equal to a single run of the case.

A sweep keeps each case's summary (its table row); the full result of a case (time histories, NPZ,
record views) is computed again, on a worker, the first time it is fetched, unless the sweep ran
with ``case_results: "stored"``. Either way a user who opens one case gets what a single job of
that case gives, number for number. Cases go to the workers in chunks; a chunk whose worker dies
is rerun case by case, so only the case that kills its worker fails.
"""
from __future__ import annotations

import copy
import io
import json
import os
import signal
import time

import numpy as np
import pytest

from app.cli import main
from app.jobs.sweep_run import sweep_chunks

SPEEDS = [8.0, 12.0]
SEEDS = [3, 4]


def _done(client, body, wait_job, timeout=120):
    resp = client.post("/api/sweeps", json=body)
    assert resp.status_code == 201, resp.text
    return wait_job(client, resp.json()["id"], timeout=timeout)


def _arrays(content: bytes) -> dict:
    with np.load(io.BytesIO(content)) as data:
        return {k: data[k] for k in data.files}


def _single(client, case, wait_job) -> dict:
    resp = client.post("/api/jobs", json=case)
    assert resp.status_code == 201, resp.text
    job = wait_job(client, resp.json()["id"], timeout=60)
    assert job["status"] == "successful", job
    return job


def test_a_case_fetched_on_demand_equals_a_single_run_of_it(api, small_case, wait_job, tmp_path):
    base = small_case()
    with api(executor="process", max_workers=2) as client:
        done = _done(client, {"base": base, "grid": {"vehicles.0.speed": SPEEDS}, "seeds": SEEDS}, wait_job)
        assert done["status"] == "successful", done
        sweep = done["id"]
        cases_dir = tmp_path / "jobs" / sweep / "cases"
        # On demand (the default): the sweep wrote summaries only, no per-case time histories.
        assert not cases_dir.exists() or not any(cases_dir.iterdir())
        table = client.get(f"/api/jobs/{sweep}/result").json()
        row = table["rows"][3]
        assert row["values"] == {"vehicles.0.speed": 12.0, "seed": 4}

        case = client.get(f"/api/jobs/{sweep}/cases/3")
        assert case.status_code == 200, case.text
        from_sweep = case.json()
        npz = _arrays(client.get(f"/api/jobs/{sweep}/cases/3", params={"format": "npz"}).content)
        views = client.get(f"/api/jobs/{sweep}/cases/3/views")
        assert views.status_code == 200, views.text
        assert sorted(p.name for p in cases_dir.iterdir()) == ["00003.json", "00003.npz", "00003.views.json"]
        kept = (cases_dir / "00003.json").stat().st_mtime_ns
        assert client.get(f"/api/jobs/{sweep}/cases/3").json() == from_sweep
        assert (cases_dir / "00003.json").stat().st_mtime_ns == kept  # served from disk, not run again

        # The same case as a job of its own: the same result, every number.
        alone = copy.deepcopy(base)
        alone["vehicles"][0]["speed"] = 12.0
        alone["road"]["seed"] = 4
        alone["identification"].setdefault("noise", {})["seed"] = 4
        single = _single(client, alone, wait_job)
        assert single["summary"]["axles"] == row["axles"] and single["summary"]["n_steps"] == row["n_steps"]
        assert client.get(f"/api/jobs/{single['id']}/result").json() == from_sweep
        single_npz = _arrays(client.get(f"/api/jobs/{single['id']}/result", params={"format": "npz"}).content)
        assert set(single_npz) == set(npz)
        for name in npz:
            np.testing.assert_array_equal(npz[name], single_npz[name], err_msg=name)
        assert client.get(f"/api/jobs/{single['id']}/views").json() == views.json()
        # A different seed is a different case.
        assert client.get(f"/api/jobs/{sweep}/cases/2").json()["axles"][0]["true_force"] != \
            from_sweep["axles"][0]["true_force"]


def test_a_sweep_that_stores_its_cases_writes_them_as_it_runs(api, small_case, wait_job, tmp_path):
    body = {"base": small_case(), "grid": {"vehicles.0.speed": SPEEDS}}
    with api() as client:
        stored = _done(client, {**body, "case_results": "stored"}, wait_job)
        lazy = _done(client, body, wait_job)
        assert stored["status"] == lazy["status"] == "successful"
        cases_dir = tmp_path / "jobs" / stored["id"] / "cases"
        assert sorted(p.name for p in cases_dir.iterdir()) == [
            f"{i:05d}.{suffix}" for i in range(len(SPEEDS)) for suffix in ("json", "npz", "views.json")]
        t_stored, t_lazy = (client.get(f"/api/jobs/{j['id']}/result").json() for j in (stored, lazy))
        assert [{k: v for k, v in r.items() if k != "result"} for r in t_stored["rows"]] == \
            [{k: v for k, v in r.items() if k != "result"} for r in t_lazy["rows"]]
        for i in range(len(SPEEDS)):
            assert client.get(f"/api/jobs/{stored['id']}/cases/{i}").json() == \
                client.get(f"/api/jobs/{lazy['id']}/cases/{i}").json()


def test_a_recomputed_case_that_disagrees_with_its_row_is_refused(api, small_case, wait_job, tmp_path):
    """If the engine no longer gives the sweep's numbers for a case, the user is told, not misled."""
    with api() as client:
        done = _done(client, {"base": small_case(), "grid": {"vehicles.0.speed": SPEEDS}}, wait_job)
        table_file = tmp_path / "jobs" / done["id"] / "result.json"
        table = json.loads(table_file.read_text())
        table["rows"][1]["axles"][0]["error_percent"] *= 1.001  # as if it had been computed by another engine
        table_file.write_text(json.dumps(table))
        resp = client.get(f"/api/jobs/{done['id']}/cases/1")
        assert resp.status_code == 409 and "rerun the sweep" in resp.json()["detail"]
        assert not (tmp_path / "jobs" / done["id"] / "cases" / "00001.json").exists()
        assert client.get(f"/api/jobs/{done['id']}/cases/1/views").status_code == 409
        assert client.get(f"/api/jobs/{done['id']}/cases/0").status_code == 200  # its row is untouched
        assert client.get(f"/api/jobs/{done['id']}/cases/2").status_code == 404


def _pid_of(service, job_id: str, position: int, timeout: float = 60.0) -> int:
    """The worker running the sweep's ``position``-th task, once it runs."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        futures = service._futures.get(job_id) or []
        if len(futures) > position:
            pid = service.runner.worker_pid(futures[position])
            if pid is not None:
                return pid
        time.sleep(0.01)
    raise AssertionError(f"task {position} of sweep {job_id} never ran")


def test_a_worker_killed_in_a_chunk_fails_only_the_case_it_was_running(api, small_case, long_case, wait_job):
    """Eight cases on one worker go as four chunks of two; case 3 (about a second) has its worker
    killed in its chunk, and again when it is rerun alone: it fails, the seven others succeed."""
    base = small_case()
    base["identification"] = None
    base["solver"] = {**long_case(base)["solver"], "free_vibration_time": 0.0}
    tails = [0.0, 0.0, 0.0, 60.0, 0.0, 0.0, 0.0, 0.0]
    assert [list(c) for c in sweep_chunks(len(tails), 1)] == [[0, 1], [2, 3], [4, 5], [6, 7]]
    with api(executor="process", max_workers=1) as client:
        service = client.app.state.service
        resp = client.post("/api/sweeps", json={"base": base, "grid": {"solver.free_vibration_time": tails}})
        assert resp.status_code == 201, resp.text
        job = resp.json()["id"]
        os.kill(_pid_of(service, job, 1), signal.SIGKILL)  # the chunk of cases 2 and 3
        # Its cases are rerun one per task (after the chunks queued before them): 2, then 3.
        os.kill(_pid_of(service, job, 5), signal.SIGKILL)
        done = wait_job(client, job, timeout=120)
        assert done["status"] == "failed" and done["summary"] == {"n_cases": 8, "failed": 1}
        rows = client.get(f"/api/jobs/{job}/result").json()["rows"]
        assert [r["status"] for r in rows] == ["successful"] * 3 + ["failed"] + ["successful"] * 4
        assert "died" in rows[3]["error"] and "signal 9" in rows[3]["error"]
        assert client.get(f"/api/jobs/{job}/cases/2").json()["schema"] == "axleload.result/1"


@pytest.mark.parametrize("n, workers", [(1, 2), (4, 2), (7, 1), (16, 2), (1000, 2), (5000, 3)])
def test_sweep_chunks_cover_every_case_once_in_order(n, workers):
    chunks = sweep_chunks(n, workers)
    assert [i for c in chunks for i in c] == list(range(n))
    assert max(len(c) for c in chunks) <= 64
    # Enough tasks that no worker idles while another has several left.
    assert len(chunks) >= min(n, 4 * workers)


def test_cli_sweep_writes_every_case_only_when_asked(tmp_path, small_case, capsys):
    grid = tmp_path / "grid.json"
    grid.write_text(json.dumps({"base": small_case(), "grid": {"vehicles.0.speed": SPEEDS}}))
    for keep, data in ((False, tmp_path / "lazy"), (True, tmp_path / "kept")):
        out = tmp_path / f"{data.name}.json"
        assert main(["sweep", str(grid), "-o", str(out), "--workers", "1", "--data-dir", str(data)]
                    + (["--keep-results"] if keep else [])) == 0
        table = json.loads(out.read_text())
        assert [r["status"] for r in table["rows"]] == ["successful"] * len(SPEEDS)
        (job_dir,) = (data / "jobs").iterdir()
        kept = sorted(p.name for p in (job_dir / "cases").glob("*.json")) if (job_dir / "cases").exists() else []
        assert kept == (["00000.json", "00000.views.json", "00001.json", "00001.views.json"] if keep else [])
        printed = capsys.readouterr().out
        assert ("each case's result under" in printed) == keep


@pytest.mark.parametrize("method", ["paper", "moses", "crossing", None])
def test_a_runs_summary_has_the_numbers_of_its_result_document(method):
    """A sweep row (the run's summary, no time histories) says what the full result says."""
    from app.schemas import CaseSchema
    from app.tasks import _summary
    from core import presets, run_case

    data = presets.preset("baseline")
    data["road"]["seed"] = 7
    if method is None:
        data["identification"] = None
    else:
        data["identification"]["method"] = method
    sim = run_case(CaseSchema.model_validate(data).to_core())
    summary = sim.summary()
    assert summary == _summary(sim.to_dict())
    assert (method is not None) == ("error_percent" in summary["axles"][0])
    assert summary["axles"][0]["max_force"] > summary["axles"][0]["static_load"] > 0  # (a rough road)


def test_a_chunk_reports_progress_at_most_every_interval_and_its_end(small_case, tmp_path):
    """A chunk of cases reports a few times, not once per case (each report is a message to the
    service, a scheduler round trip on Dask), and always its end."""
    from app.jobs import sweep_run
    from app.schemas import CaseSchema

    data = CaseSchema.model_validate(small_case()).model_dump(mode="json")
    reports = []
    t0 = time.monotonic()
    value = sweep_run.run_sweep_cases_task([(i, data) for i in range(12)], None, str(tmp_path / "cache"),
                                           progress=reports.append)
    elapsed = time.monotonic() - t0
    assert [kind for kind, _ in value["outcomes"]] == ["ok"] * 12
    assert reports[0] == 0.0 and reports[-1] == 1.0 and reports == sorted(reports)
    assert len(reports) <= 2 + elapsed / sweep_run.SWEEP_REPORT_S


# -- a running sweep's table --------------------------------------------------------------------
# Eight cases on one worker go as four chunks of two, in order. The worker is stopped (SIGSTOP) once
# it has taken the third chunk: cases 0-3 are then finished and 4-7 cannot finish until it is
# continued, however loaded the machine is. Cases 4-7 crawl (0.15 m/s: ~10^5 steps, about half a
# second each), so that the third chunk runs long enough to be caught running. Opening a case
# recomputes it on the plot worker, a process of its own, which the stopped one does not hold up.
LIVE_SPEEDS = [6.0, 7.0, 8.0, 9.0, 0.15, 0.16, 0.17, 0.18]


def _stopped_sweep(client, base, **extra):
    """Submit the eight-case sweep, stop its worker in the third chunk; (job id, worker pid)."""
    assert [list(c) for c in sweep_chunks(len(LIVE_SPEEDS), 1)] == [[0, 1], [2, 3], [4, 5], [6, 7]]
    resp = client.post("/api/sweeps", json={"base": base, "grid": {"vehicles.0.speed": LIVE_SPEEDS}, **extra})
    assert resp.status_code == 201, resp.text
    job = resp.json()["id"]
    pid = _pid_of(client.app.state.service, job, 2)
    os.kill(pid, signal.SIGSTOP)
    return job, pid


def _table_when(client, job, until, timeout=60.0):
    deadline = time.monotonic() + timeout
    while True:
        resp = client.get(f"/api/jobs/{job}/result")
        if resp.status_code == 200:
            table = resp.json()  # (never half a table, though it is rewritten as the sweep goes on)
            assert table["n_done"] == sum(r["status"] in ("successful", "failed") for r in table["rows"])
            if until(table):
                return resp
        assert time.monotonic() < deadline, f"sweep {job}'s table never got there: {resp.status_code} {resp.text[:300]}"
        time.sleep(0.05)


def test_a_running_sweeps_table_shows_its_finished_cases_and_one_opens_before_the_end(api, small_case, wait_job):
    with api(executor="process", max_workers=1) as client:
        job, pid = _stopped_sweep(client, small_case())
        try:
            resp = _table_when(client, job, lambda t: t["n_done"] == 4)
            partial = resp.json()
            assert resp.headers["cache-control"] == "no-cache"  # it changes: never kept by a cache
            # ... but revalidated cheaply: unchanged (the worker is stopped), it is a 304.
            again = client.get(f"/api/jobs/{job}/result", headers={"If-None-Match": resp.headers["etag"]})
            assert again.status_code == 304 and again.content == b""
            assert partial["complete"] is False and partial["n_cases"] == 8
            assert [r["status"] for r in partial["rows"]] == ["successful"] * 4 + ["pending"] * 4
            assert [r["index"] for r in partial["rows"]] == list(range(8))
            assert [r["values"]["vehicles.0.speed"] for r in partial["rows"]] == LIVE_SPEEDS
            assert all("axles" not in r for r in partial["rows"][4:])
            assert client.get(f"/api/jobs/{job}").json()["status"] == "running"

            # A finished case opens (recomputed, checked against its row) while the sweep runs.
            row = partial["rows"][1]
            case = client.get(row["result"])
            assert case.status_code == 200, case.text
            opened = case.json()
            assert opened["schema"] == "axleload.result/1"
            assert [a["error_percent"] for a in opened["axles"]] == [a["error_percent"] for a in row["axles"]]
            assert client.get(f"/api/jobs/{job}/cases/1/views").status_code == 200

            # A case not finished yet: a 409 that says so (also for its record views).
            pending = client.get(f"/api/jobs/{job}/cases/5")
            assert pending.status_code == 409, pending.text
            assert "has not finished yet (4 of 8 cases done)" in pending.json()["detail"]
            assert pending.headers["cache-control"] == "no-store"
            assert client.get(f"/api/jobs/{job}/cases/5/views").status_code == 409
            assert client.get(f"/api/jobs/{job}/cases/8").status_code == 404
            assert client.get(f"/api/jobs/{job}").json()["status"] == "running"  # all that while
        finally:
            os.kill(pid, signal.SIGCONT)
        done = wait_job(client, job, timeout=120)
        assert done["status"] == "successful", done
        resp = client.get(f"/api/jobs/{job}/result")
        table = resp.json()
        assert table["complete"] is True and table["n_done"] == 8
        assert resp.headers["cache-control"] == "private, max-age=3600"  # final: it never changes again
        assert [r["status"] for r in table["rows"]] == ["successful"] * 8
        assert table["rows"][:4] == partial["rows"][:4]  # the rows seen early are the final ones
        assert client.get(f"/api/jobs/{job}/cases/1").json() == opened
        assert client.get(f"/api/jobs/{job}/cases/5").status_code == 200


def test_a_dismissed_sweep_keeps_the_rows_it_finished(api, small_case, wait_job, tmp_path):
    with api(executor="process", max_workers=1) as client:
        job, pid = _stopped_sweep(client, small_case(), case_results="stored")
        try:
            partial = _table_when(client, job, lambda t: t["n_done"] == 4).json()
            kept = client.get(f"/api/jobs/{job}/cases/2")
            assert kept.status_code == 200, kept.text
            resp = client.delete(f"/api/jobs/{job}")  # its stopped worker is killed (SIGKILL)
            assert resp.status_code == 200 and resp.json()["status"] == "dismissed"
        finally:
            if os.path.exists(f"/proc/{pid}"):
                os.kill(pid, signal.SIGCONT)
        resp = _table_when(client, job, lambda t: all(r["status"] != "pending" for r in t["rows"]))
        table = resp.json()
        assert resp.headers["cache-control"] == "no-cache"
        assert table["complete"] is False and table["n_done"] == 4
        assert table["rows"][:4] == partial["rows"][:4]
        assert [r["status"] for r in table["rows"][4:]] == ["not_run"] * 4
        assert all(r["reason"] == "the sweep was dismissed before this case finished" for r in table["rows"][4:])
        assert client.get(f"/api/jobs/{job}").json()["status"] == "dismissed"
        assert client.get(f"/api/jobs/{job}/cases/2").json() == kept.json()
        gone = client.get(f"/api/jobs/{job}/cases/7")
        assert gone.status_code == 404
        assert gone.json()["detail"] == f"case 7 of sweep {job} was not run: the sweep was dismissed before this case finished"
        # Deleting it now removes the table with the rest.
        assert client.delete(f"/api/jobs/{job}").status_code == 204
        assert not (tmp_path / "jobs" / job).exists()


def test_a_sweep_interrupted_by_a_restart_keeps_its_rows_and_says_why_the_others_did_not_run(api, tmp_path):
    """The table a service left behind when it died: at the next start its pending rows are closed."""
    from app.jobs.sweep_run import SWEEP_SCHEMA
    from app.store import JobStore

    store = JobStore(f"sqlite:///{(tmp_path / 'axleload.db').resolve()}")
    job = store.create("sweep", {"sweep": {"grid": {"vehicles.0.speed": [5.0, 6.0]}}, "n_cases": 2})
    assert store.mark_running(job.id)
    table = {"schema": SWEEP_SCHEMA, "parameters": ["vehicles.0.speed"], "n_cases": 2, "complete": False,
             "n_done": 1, "rows": [{"index": 0, "values": {"vehicles.0.speed": 5.0}, "status": "failed",
                                    "error": "wheels leave the deck"},
                                   {"index": 1, "values": {"vehicles.0.speed": 6.0}, "status": "pending"}]}
    (tmp_path / "jobs" / job.id).mkdir(parents=True)
    (tmp_path / "jobs" / job.id / "result.json").write_text(json.dumps(table))
    store.dispose()  # its service is gone
    with api() as client:
        assert client.get(f"/api/jobs/{job.id}").json()["status"] == "failed"
        rows = client.get(f"/api/jobs/{job.id}/result").json()["rows"]
        assert rows[0] == table["rows"][0]
        assert rows[1] == {"index": 1, "values": {"vehicles.0.speed": 6.0}, "status": "not_run",
                           "reason": "the service restarted before this case finished"}
        assert client.get(f"/api/jobs/{job.id}/cases/0").json()["detail"] == \
            f"case 0 of sweep {job.id} failed: wheels leave the deck"
        assert client.get(f"/api/jobs/{job.id}/cases/1").status_code == 404
