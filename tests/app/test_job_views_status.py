"""``GET /api/jobs/{id}/views`` of a job that has not finished: 409 (ask again), not 404.

Schemathesis's stateful phase follows the link from ``POST /api/jobs`` to the job's views at once; a
404 there says "the resource just created does not exist" (its check ST302). A finished job without
views (failed, or measured data) stays a 404.
"""
from __future__ import annotations


def test_views_of_a_queued_job_are_a_409_then_its_views(api, small_case, long_case, wait_job):
    with api(max_workers=1) as client:
        slow = client.post("/api/jobs", json=long_case(small_case())).json()  # holds the only worker
        queued = client.post("/api/jobs", json=small_case()).json()
        resp = client.get(f"/api/jobs/{queued['id']}/views")  # waiting behind the slow one
        assert resp.status_code == 409, resp.text
        assert "accepted" in resp.json()["detail"] and "views" in resp.json()["detail"]
        assert client.get(f"/api/jobs/{slow['id']}/views").status_code == 409  # running (about a second)
        assert client.delete(f"/api/jobs/{slow['id']}").status_code in (200, 204)  # dismiss it
        done = wait_job(client, queued["id"])
        assert done["status"] == "successful"
        assert client.get(f"/api/jobs/{queued['id']}/views").status_code == 200
        assert client.get("/api/jobs/nosuchjob/views").status_code == 404
