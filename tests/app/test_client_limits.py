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


def _sweep(case: dict, speed: float) -> dict:
    return {"base": case, "grid": {"vehicles.0.speed": [speed]}}


def test_200_sweeps_do_not_take_a_web_thread_each(api, small_case, long_case):
    slow = long_case(small_case())
    before = threading.active_count()
    with api(max_workers=2, max_queued_per_client=1000) as client:
        ids = []
        for i in range(200):
            resp = client.post("/api/sweeps", json=_sweep(slow, 1.0 + i * 1e-3))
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
