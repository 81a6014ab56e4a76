"""Large downloads go out uncompressed, never gzipped per request (issue 20, scope 5)."""
from __future__ import annotations

import json


def test_downloads_over_the_gzip_limit_are_sent_uncompressed(api, small_case, wait_job):
    gz = {"Accept-Encoding": "gzip"}
    with api(gzip_max_bytes=200_000) as client:
        job = client.post("/api/jobs", json=small_case()).json()["id"]
        assert wait_job(client, job)["status"] == "successful"
        result = client.get(f"/api/jobs/{job}/result", headers=gz)  # ~0.5 MB
        assert result.status_code == 200 and "content-encoding" not in result.headers
        assert int(result.headers["content-length"]) == len(result.content) > 200_000
        assert json.loads(result.content)["schema"] == "axleload.result/1"
        views = client.get(f"/api/jobs/{job}/views", headers=gz)
        assert views.status_code == 200 and "content-encoding" not in views.headers, views.headers
        csv = client.get(f"/api/jobs/{job}/result?format=csv", headers=gz)  # streamed; its NPZ ~150 kB
        assert csv.status_code == 200 and "content-encoding" not in csv.headers
        assert "no-transform" in csv.headers["cache-control"] and csv.text.startswith("time [s],")
        assert len(csv.content) > 200_000  # (the NPZ's size × CSV_PER_NPZ_BYTE foresaw a CSV over the limit)
    with api(gzip_max_bytes=8_000_000) as client:
        job = client.post("/api/jobs", json=small_case()).json()["id"]
        assert wait_job(client, job)["status"] == "successful"
        for path in (f"/api/jobs/{job}/result", f"/api/jobs/{job}/views", f"/api/jobs/{job}/result?format=csv"):
            resp = client.get(path, headers=gz)
            assert resp.status_code == 200 and resp.headers.get("content-encoding") == "gzip", (path, resp.headers)
