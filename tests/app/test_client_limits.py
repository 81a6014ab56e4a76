"""Per-client limits and the web process's threads under many sweeps (issue 20, scope 5)."""
from __future__ import annotations

import threading

from fastapi.testclient import TestClient

from .conftest import BASE_URL


def test_one_client_cannot_fill_the_queue_for_the_others(api, small_case, long_case, wait_job):
    slow = long_case(small_case())
    with api(max_workers=1, max_queued_per_client=2) as client:
        other = TestClient(client.app, base_url=BASE_URL, client=("192.0.2.7", 40000))  # another address
        ids, refused = [], None
        for _ in range(6):
            resp = client.post("/api/jobs", json=slow)
            if resp.status_code == 429:
                refused = resp
                break
            assert resp.status_code == 201, resp.text
            ids.append(resp.json()["id"])
        assert refused is not None, ids
        assert refused.headers["retry-after"] == "30"
        assert "AXLELOAD_MAX_QUEUED_PER_CLIENT" in refused.json()["detail"] and "is 2" in refused.json()["detail"]
        waiting = [j for j in ids if client.get(f"/api/jobs/{j}").json()["status"] == "accepted"]
        assert len(waiting) == 2, [client.get(f"/api/jobs/{j}").json()["status"] for j in ids]
        # Another client is not held back by the first one's queue.
        theirs = other.post("/api/jobs", json=slow)
        assert theirs.status_code == 201, theirs.text
        # A place of the first client's, freed, is taken again.
        assert client.delete(f"/api/jobs/{waiting[0]}").status_code == 200
        again = client.post("/api/jobs", json=slow)
        assert again.status_code == 201, again.text
        for job in [*ids, theirs.json()["id"], again.json()["id"]]:
            client.delete(f"/api/jobs/{job}")


def _sweep(case: dict, speed: float, n: int = 1) -> dict:
    return {"base": case, "grid": {"vehicles.0.speed": [speed + k * 1e-4 for k in range(n)]}}


def test_200_sweeps_do_not_take_a_web_thread_each(api, small_case, long_case):
    slow = long_case(small_case())
    before = threading.active_count()
    with api(max_workers=2, max_queued_per_client=1000) as client:
        ids = []
        for i in range(200):
            # Three cases of about a second each: the 2 workers finish fewer sweeps than are submitted
            # meanwhile (a submission is checked on the plot worker first), so that most still wait.
            resp = client.post("/api/sweeps", json=_sweep(slow, 1.0 + i * 1e-3, 3))
            assert resp.status_code == 201, resp.text
            ids.append(resp.json()["id"])
        threads = threading.active_count() - before
        names = sorted(t.name for t in threading.enumerate())
        statuses = [client.get(f"/api/jobs/{j}").json()["status"] for j in ids]
        for job in ids:  # (dismissed: the queued ones never start)
            assert client.delete(f"/api/jobs/{job}").status_code in (200, 204)
    print(f"threads besides the test's own: {threads}; sweeps still accepted: {statuses.count('accepted')}")
    # 2 workers (inline: threads), 2 sweep drivers, the service's upkeep and the test client's own.
    assert threads <= 2 * 2 + 10, (threads, names)
    assert statuses.count("accepted") >= 100, statuses  # (counted while most sweeps were still waiting)


def test_a_burst_of_submissions_is_costed_a_few_at_a_time_and_threads_are_bounded(api, small_case, monkeypatch):
    import time

    import anyio.to_thread

    with api(submission_slots=2, web_threads=4) as client:
        kind = client.app.state.service.kinds["simulate"]
        submit, state, lock = kind.submit, {"now": 0, "most": 0}, threading.Lock()

        def counted(*request):
            with lock:
                state["now"] += 1
                state["most"] = max(state["most"], state["now"])
            try:
                time.sleep(0.2)  # (costing a large case takes a while)
                return submit(*request)
            finally:
                with lock:
                    state["now"] -= 1

        monkeypatch.setattr(kind, "submit", counted)
        results, reads = [], []

        def post():
            results.append(client.post("/api/jobs", json=small_case()).status_code)

        threads = [threading.Thread(target=post) for _ in range(8)]
        for t in threads:
            t.start()
        time.sleep(0.1)
        for _ in range(5):  # status reads meanwhile are not queued behind the burst
            t0 = time.monotonic()
            assert client.get("/api/health").status_code == 200
            reads.append(time.monotonic() - t0)
        for t in threads:
            t.join()
        tokens = client.portal.call(lambda: anyio.to_thread.current_default_thread_limiter().total_tokens)
    assert results == [201] * 8
    assert state["most"] == 2, state  # at most submission_slots at once (8 would run together without the gate)
    assert max(reads) < 0.5, reads  # (the burst takes 0.8 s: 8 × 0.2 s over 2 places)
    assert tokens == 4


def test_a_large_sweep_is_expanded_on_a_worker_not_in_the_web_process(api, small_case, monkeypatch):
    """The grid's cases are validated and costed on the plot worker: the web process never runs the
    expansion (counted in this process; the worker is another one). The CPU times are printed for the
    record only: in a full test run other tests' threads share this process's CPU clock."""
    import time

    from app.jobs import sweep as sweep_module
    from app.schemas import SweepSchema

    base = small_case()
    base["stations"] = [{"name": f"P{i}", "x": 0.5 + 0.055 * i, "y": 2.0 + (i % 4)} for i in range(200)]
    base["identification"]["stations"] = ["P0"]
    sweep = {"base": base, "grid": {"vehicles.0.speed": [5.0 + 0.01 * i for i in range(300)]}}
    expand_grid = sweep_module.expand_grid
    with api(executor="process", max_workers=1) as client:
        service = client.app.state.service
        parsed = SweepSchema.model_validate(sweep)
        t0 = time.process_time()
        expand_grid(parsed.base.model_dump(mode="json"), ["vehicles.0.speed"], [parsed.grid["vehicles.0.speed"]],
                    [None], service)
        in_process = time.process_time() - t0
        here = []
        monkeypatch.setattr(sweep_module, "expand_grid", lambda *a, **k: here.append(1) or expand_grid(*a, **k))
        t0 = time.process_time()
        resp = client.post("/api/sweeps", json=sweep)
        request_cpu = time.process_time() - t0
        assert resp.status_code == 201, resp.text
        assert client.get(f"/api/jobs/{resp.json()['id']}").json()["status"] in ("accepted", "running")
        # An invalid case is still a 422 naming its grid entry (the worker's error comes back as it was).
        bad = client.post("/api/sweeps", json={**sweep, "grid": {"vehicles.0.speed": [5.0, -1.0]}})
        assert bad.status_code == 422 and bad.json()["detail"][0]["loc"][:2] == ["body", "grid"], bad.text
        client.delete(f"/api/jobs/{resp.json()['id']}")
    print(f"expanding 300 cases of 200 stations: {in_process:.2f} s of CPU in process; the request took "
          f"{request_cpu:.2f} s of this process's CPU")
    assert here == [], "the sweep's grid was expanded in the web process"
