"""The front door: allowed hosts, the optional bearer token, same-origin writes, the body limit while
reading, local API docs, security headers. Over real HTTP (uvicorn) where the transport matters."""
from __future__ import annotations

import http.client
import json
import socket
import threading
import time

import pytest
import uvicorn

from app.main import create_app
from app.settings import Settings

GOOD_CSV = b"time [s],S5.deflection [m]\n0,0\n0.001,1e-5\n0.002,2e-5\n0.003,1e-5\n"


def test_only_allowed_hosts_are_served(api):
    with api() as client:
        assert client.get("/api/health").status_code == 200  # 127.0.0.1
        for host in ("localhost", "localhost:8000", "127.0.0.1:8000", "[::1]:8000"):
            assert client.get("/api/health", headers={"host": host}).status_code == 200, host
        for host in ("evil.example", "evil.example:8000", "127.0.0.1.evil.example", ""):
            resp = client.get("/api/jobs", headers={"host": host})
            assert resp.status_code == 400 and "AXLELOAD_ALLOWED_HOSTS" in resp.json()["detail"], host
    with api(allowed_hosts="bridges.example.org") as client:
        assert client.get("/api/health", headers={"host": "bridges.example.org"}).status_code == 200
        assert client.get("/api/health").status_code == 400
    with api(allowed_hosts="*") as client:
        assert client.get("/api/health", headers={"host": "anything.example"}).status_code == 200


def test_bearer_token_guards_every_job_and_compute_endpoint(api, small_case, wait_job):
    with api(api_token="s3cret-token") as client:
        for method, path in [("get", "/api/jobs"), ("get", "/api/jobs/x"), ("delete", "/api/jobs/x"),
                             ("post", "/api/jobs"), ("post", "/api/sweeps"), ("post", "/api/identify"),
                             ("post", "/api/bridges/modes"), ("get", "/api/jobs/x/result")]:
            resp = client.request(method, path)
            assert resp.status_code == 401, (method, path)
            assert resp.headers["www-authenticate"].startswith("Bearer")
            assert client.request(method, path, headers={"authorization": "Bearer wrong"}).status_code == 401
        assert client.get("/api/health").status_code == 200 and client.get("/api/presets").status_code == 200
        auth = {"authorization": "Bearer s3cret-token"}
        job = client.post("/api/jobs", json=small_case(), headers=auth)
        assert job.status_code == 201
        client.headers.update(auth)
        assert wait_job(client, job.json()["id"])["status"] == "successful"
        assert client.get("/api/jobs").json()["total"] == 1


def test_cross_origin_writes_are_refused(api, small_case):
    case = json.dumps(small_case() | {"identification": small_case()["identification"] | {"inertia": "none"}})
    with api() as client:
        form = {"data": {"case": case}, "files": {"measurements": ("m.csv", GOOD_CSV, "text/csv")}}
        for headers in ({"origin": "https://evil.example"}, {"origin": "null"}, {"sec-fetch-site": "cross-site"},
                        {"origin": "http://127.0.0.1:9999"}):
            resp = client.post("/api/identify", headers=headers, **form)
            assert resp.status_code == 403, headers
            assert client.post("/api/jobs", json=small_case(), headers=headers).status_code == 403
        assert client.get("/api/jobs").json()["total"] == 0
        # The dashboard's own page (same origin) may write.
        assert client.post("/api/identify", headers={"origin": "http://127.0.0.1"}, **form).status_code == 201
        assert client.get("/api/jobs", headers={"origin": "https://evil.example"}).status_code == 200  # reads: CORS


def test_docs_are_served_locally_with_security_headers(api):
    with api() as client:
        for page, assets in (("/docs", ("swagger-ui-bundle.js", "swagger-ui.css")), ("/redoc", ("redoc.standalone.js",))):
            resp = client.get(page)
            assert resp.status_code == 200
            assert "cdn" not in resp.text.lower() and "https://" not in resp.text.replace("https://fastapi", "")
            for asset in assets:
                assert f"/vendor/docs/{asset}" in resp.text
                got = client.get(f"/vendor/docs/{asset}")
                assert got.status_code == 200 and len(got.content) > 10_000
        for path in ("/api/health", "/docs", "/api/jobs/nope"):
            headers = client.get(path).headers
            assert headers["x-content-type-options"] == "nosniff" and headers["x-frame-options"] == "DENY"
            assert "frame-ancestors 'none'" in headers["content-security-policy"]
            assert headers["referrer-policy"] == "no-referrer"


def test_a_declared_body_over_the_limit_is_413_before_reading(api, small_case):
    with api(max_body_bytes=10_000, max_upload_bytes=5_000) as client:
        resp = client.post("/api/jobs", content=b"x" * 20_000, headers={"content-type": "application/json"})
        assert resp.status_code == 413 and "10000" in resp.json()["detail"]
        assert client.post("/api/jobs", json=small_case()).status_code == 201  # a normal case fits
        big = GOOD_CSV + b"0.004,0\n" * 200_000
        resp = client.post("/api/identify", data={"case": "{}"}, files={"measurements": ("m.csv", big, "text/csv")})
        assert resp.status_code == 413


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def live(tmp_path):
    """A real uvicorn server on a loopback port (the body limit matters on a real socket)."""
    port = _free_port()
    settings = Settings(data_dir=tmp_path, executor="inline", max_body_bytes=100_000, max_upload_bytes=200_000)
    server = uvicorn.Server(uvicorn.Config(create_app(settings), host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    try:
        yield port, tmp_path
    finally:
        server.should_exit = True
        thread.join(timeout=10)


def _chunked_post(port: int, path: str, content_type: str, chunks) -> tuple[int, dict]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    try:
        conn.putrequest("POST", path)
        conn.putheader("Content-Type", content_type)
        conn.putheader("Transfer-Encoding", "chunked")
        conn.endheaders()
        sent = 0
        try:
            for chunk in chunks:
                conn.send(b"%x\r\n%s\r\n" % (len(chunk), chunk))
                sent += len(chunk)
            conn.send(b"0\r\n\r\n")
        except (BrokenPipeError, ConnectionResetError):
            pass  # the server stopped reading: what the limit is for
        resp = conn.getresponse()
        return resp.status, json.loads(resp.read() or b"{}")
    finally:
        conn.close()


def test_body_limit_is_enforced_while_reading(live):
    port, data_dir = live
    # No Content-Length: 10 MB of JSON streamed in chunks; the server answers 413 after 100 kB.
    status, body = _chunked_post(port, "/api/jobs", "application/json", (b" " * 65536 for _ in range(160)))
    assert status == 413 and "100000" in body["detail"]
    boundary = "b0undary"
    head = (f"--{boundary}\r\nContent-Disposition: form-data; name=\"measurements\"; filename=\"m.csv\"\r\n"
            "Content-Type: text/csv\r\n\r\n").encode()
    chunks = [head, GOOD_CSV] + [b"0.004,0\n" * 8192 for _ in range(80)]  # ~5 MB of upload
    status, body = _chunked_post(port, "/api/identify", f"multipart/form-data; boundary={boundary}", chunks)
    assert status == 413
    # Nothing of the refused upload was kept.
    assert not any((data_dir / "jobs").iterdir()) if (data_dir / "jobs").exists() else True


@pytest.mark.parametrize("host", ["localhost:1@evil.example", "[::1].evil.example", "[::1]evil", "127.0.0.1:99999",
                                  "localhost:8000:1", "[::1", "[zz::1]", "local host", "127.0.0.1.evil.example"])
def test_host_headers_are_parsed_by_the_standard(api, host):
    with api() as client:
        resp = client.get("/api/jobs", headers={"host": host})
        assert resp.status_code == 400 and "AXLELOAD_ALLOWED_HOSTS" in resp.json()["detail"], host
        assert client.get("/api/health", headers={"host": "[::1]"}).status_code == 200


def test_origin_is_compared_with_scheme_and_port_and_referer_counts(api, small_case):
    with api() as client:
        refused = ({"origin": "https://127.0.0.1"}, {"origin": "http://127.0.0.1:8080"},
                   {"origin": "http://user@127.0.0.1"}, {"referer": "https://evil.example/page"},
                   {"referer": "https://127.0.0.1/"}, {"referer": "not a url"},
                   [("origin", "http://127.0.0.1"), ("origin", "http://127.0.0.1")],
                   [("origin", "http://127.0.0.1"), ("origin", "https://evil.example")])
        for headers in refused:
            resp = client.post("/api/jobs", json=small_case(), headers=headers)
            assert resp.status_code == 403, headers
        assert client.get("/api/jobs").json()["total"] == 0
        for headers in ({"origin": "http://127.0.0.1"}, {"origin": "http://127.0.0.1:80"},
                        {"referer": "http://127.0.0.1/index.html"}, {}):
            assert client.post("/api/jobs", json=small_case(), headers=headers).status_code == 201, headers


def test_redoc_loads_nothing_from_elsewhere(api):
    with api() as client:
        page = client.get("/redoc")
        policy = page.headers["content-security-policy"]
        assert "default-src 'self'" in policy and "img-src 'self' data: blob:" in policy
        bundle = client.get("/vendor/docs/redoc.standalone.js")
        assert bundle.status_code == 200 and len(bundle.content) > 100_000
        assert bundle.headers["content-type"].startswith("application/javascript")
        assert b"cdn.redoc.ly" not in bundle.content and b"https://cdn" not in bundle.content
        assert b"redocly logo" in bundle.content  # (the same bundle, its logo an inline image now)
        assert '"validatorUrl": null' in client.get("/docs").text


def test_https_origins_through_a_tls_terminating_proxy(api, small_case):
    with api(allowed_hosts="bridges.example.org") as client:
        public = {"host": "bridges.example.org", "origin": "https://bridges.example.org"}
        for proxy in ({"x-forwarded-proto": "https"}, {"forwarded": "for=10.0.0.2;proto=https"},
                      {"x-forwarded-for": "10.0.0.2"}, {"via": "1.1 proxy"}):
            assert client.post("/api/jobs", json=small_case(), headers={**public, **proxy}).status_code == 201, proxy
        for headers in ({**public},  # no proxy said anything: the connection's own scheme (http)
                        {**public, "x-forwarded-proto": "http"},
                        {"host": "bridges.example.org", "origin": "http://bridges.example.org",
                         "x-forwarded-proto": "https"},
                        {"host": "bridges.example.org", "origin": "https://evil.example", "x-forwarded-for": "1.2.3.4"}):
            assert client.post("/api/jobs", json=small_case(), headers=headers).status_code == 403, headers
