"""The API pieces the dashboard uses: resolved cases, record views, modes uploads, Table 2 as a job,
compression and caching headers."""
from __future__ import annotations

import gzip
import json
import os
from pathlib import Path

import numpy as np

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_resolve_fills_defaults_and_reports_errors_as_data(api, small_case):
    case = small_case()
    del case["solver"]
    with api() as client:
        resp = client.post("/api/cases/resolve", json=case)
        assert resp.status_code == 200
        body = resp.json()
        assert body["valid"] is True
        assert body["case"]["solver"]["time_step"] == 0.001 and body["case"]["solver"]["integrator"] == "rk4"
        assert body["case"]["bridge"]["poisson_ratio"] == 0.15
        case["stations"][0]["x"] = 99.0
        body = client.post("/api/cases/resolve", json=case).json()
        assert body["valid"] is False
        assert body["errors"][0]["loc"][-2:] == ["stations", 0]
        assert "off the deck" in body["errors"][0]["msg"]
        assert client.get("/api/jobs").json()["total"] == 0  # nothing ran


def test_resolve_refuses_what_a_submission_refuses_without_touching_a_model_file(api, small_case, tmp_path):
    """'Before you run' checks the files a case names and the size limits, as submitting it would, and
    naming a calibrated model file there does not count as a use of it (retention)."""
    case = small_case()
    case["identification"]["model"] = {"file": "bridge-2026.json"}
    with api(max_time_steps=100_000) as client:
        body = client.post("/api/cases/resolve", json=case).json()
        assert body["valid"] is False
        assert body["errors"][0]["loc"] == ["identification", "model", "file"]
        assert "no calibrated model file bridge-2026.json" in body["errors"][0]["msg"]
        assert client.post("/api/jobs", json=case).status_code == 422  # the submission says the same
        model = tmp_path / "models" / "bridge-2026.json"
        model.parent.mkdir(parents=True, exist_ok=True)
        model.write_text("{}")
        old = 1_700_000_000
        os.utime(model, (old, old))
        body = client.post("/api/cases/resolve", json=case).json()
        assert body["valid"] is True
        assert body["case"]["identification"]["model"]["file"] == "bridge-2026.json"  # as written, not resolved
        assert model.stat().st_mtime == old  # asked about, not used
        case["identification"]["model"] = {"file": "../outside.json"}
        body = client.post("/api/cases/resolve", json=case).json()
        assert body["valid"] is False and "inside the service's models directory" in body["errors"][0]["msg"]
        del case["identification"]["model"]
        case["solver"]["time_step"] = 1e-5  # far more steps than the limit
        body = client.post("/api/cases/resolve", json=case).json()
        assert body["valid"] is False
        assert body["errors"][0]["loc"] == ["solver", "time_step"]
        assert "AXLELOAD_MAX_TIME_STEPS" in body["errors"][0]["msg"]
        assert client.get("/api/jobs").json()["total"] == 0  # nothing ran


def test_views_hold_the_noisy_records_their_reconstruction_and_the_decomposition(api, small_case, wait_job):
    case = small_case()
    case["identification"]["noise"] = {"level": 0.05, "model": "std", "seed": 3}
    with api() as client:
        job = client.post("/api/jobs", json=case).json()["id"]
        assert wait_job(client, job)["status"] == "successful"
        result = client.get(f"/api/jobs/{job}/result").json()
        views = client.get(f"/api/jobs/{job}/views").json()
    name = case["identification"]["stations"][0]
    clean = np.array(result["stations"][name]["deflection"])
    rec = views["records"]["stations"][name]
    measured, recon, resid = (np.array(rec[k], dtype=float) for k in ("measured", "reconstructed", "residual"))
    assert measured.shape == clean.shape
    # The 'std' model adds E·σ(R)·N(0,1): the added noise's std is 5 % of the record's (± sampling error).
    added = np.std(measured - clean) / np.std(clean)
    assert abs(added - 0.05) < 0.005, added
    np.testing.assert_allclose(measured - recon, resid, atol=1e-15)
    # The identified forces explain the records down to about the noise.
    assert np.std(resid) < 2 * np.std(measured - clean)
    dec = views["decomposition"]["stations"][name]
    np.testing.assert_allclose(np.array(dec["interaction"]) + np.array(dec["inertia"]), clean, rtol=0, atol=1e-15)
    assert np.max(np.abs(dec["inertia"])) > 0  # the bridge's inertia part is not nothing
    assert len(views["road"]["x"]) == len(views["road"]["elevation"]) > 100


def test_views_follow_detector_kinematics_and_stop_at_another_model(api, small_case, wait_job):
    case = small_case()
    case["identification"]["kinematics"] = {"source": "detectors", "positions": [-9.0, -6.0, -3.0],  # every axle passes them (it starts at -10 m)
                                            "resolution": 0.001}
    other = small_case()
    other["identification"]["model"] = {"stiffness_factor": 1.1}
    with api() as client:
        jobs = [client.post("/api/jobs", json=c).json()["id"] for c in (case, other)]
        for job in jobs:
            assert wait_job(client, job)["status"] == "successful"
        detectors, modelled = (client.get(f"/api/jobs/{j}/views").json() for j in jobs)
    rec = detectors["records"]["stations"]["S5"]
    measured, resid = np.array(rec["measured"]), np.array(rec["residual"])
    # Reconstructed along the detector-estimated paths the method used: the records are explained.
    assert np.std(resid) < 0.05 * np.std(measured)
    assert set(modelled["records"]["stations"]["S5"]) == {"measured"}
    assert any("identification.model" in n for n in modelled["notes"])


def test_views_of_measured_records(api, wait_job):
    case = (EXAMPLES / "identify_example.json").read_text()
    csv = (EXAMPLES / "measurements_example.csv").read_bytes()
    with api() as client:
        resp = client.post("/api/identify", data={"case": case}, files={"measurements": ("m.csv", csv)})
        job = resp.json()["id"]
        assert wait_job(client, job)["status"] == "successful"
        result = client.get(f"/api/jobs/{job}/result").json()
        views = client.get(f"/api/jobs/{job}/views").json()
    assert set(views["records"]["stations"]) == set(json.loads(case)["identification"]["stations"])
    for name, rec in views["records"]["stations"].items():
        measured = np.array(rec["measured"])
        np.testing.assert_array_equal(measured, result["stations"][name]["deflection"])  # the file's column
        np.testing.assert_allclose(measured - np.array(rec["reconstructed"]), rec["residual"], atol=1e-15)
        assert np.std(rec["residual"]) < 0.2 * np.std(measured)  # the identified loads explain the records


def test_modes_upload_is_checked_stored_and_listed(api, small_case, wait_job, tmp_path):
    text = (EXAMPLES / "modes_example.json").read_bytes()
    with api() as client:
        resp = client.post("/api/modes", files={"file": ("slab.json", text, "application/json")})
        assert resp.status_code == 201, resp.text
        info = resp.json()
        assert info["name"] == "slab.json" and info["length"] == 12.0 and info["width"] == 8.0
        assert (tmp_path / "modes" / "slab.json").read_bytes() == text
        assert [m["name"] for m in client.get("/api/modes").json()] == ["slab.json"]
        # The same file again is fine; another one under that name is refused.
        assert client.post("/api/modes", files={"file": ("slab.json", text)}).status_code == 201
        assert client.post("/api/modes", files={"file": ("slab.json", text + b" ")}).status_code == 409
        bad = client.post("/api/modes", files={"file": ("bad.json", b'{"frequencies_hz": [1]}')})
        assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["body", "file"]
        assert not (tmp_path / "modes" / "bad.json").exists()
        assert not [p for p in (tmp_path / "modes").iterdir() if p.name.startswith(".upload")]
        for name in ("../x.json", "x.exe", ".hidden.json"):
            resp = client.post("/api/modes", files={"file": ("f", text)}, data={"name": name})
            assert resp.status_code == 422 and resp.json()["detail"][0]["loc"] == ["body", "name"], name
        # The uploaded file as a case's bridge.
        case = small_case()
        case["bridge"] = {"kind": "modal", "file": "slab.json"}
        case["stations"] = [{"name": "S1", "x": 6.0, "y": 4.0}]
        case["identification"] = None
        job = client.post("/api/jobs", json=case).json()["id"]
        assert wait_job(client, job)["status"] == "successful"
        assert client.get(f"/api/jobs/{job}/result").json()["bridge"]["length"] == 12.0


def test_modes_upload_size_cap(api):
    with api(max_upload_bytes=1000) as client:
        resp = client.post("/api/modes", files={"file": ("big.json", b" " * 1001)})
        assert resp.status_code == 413 and "1000 bytes" in resp.json()["detail"]


def test_table2_job_lists_every_row_with_the_papers_value(api, wait_job):
    from core import presets

    with api() as client:
        resp = client.post("/api/reproductions/table2", json={"seeds": [1]})
        assert resp.status_code == 201
        job = resp.json()
        assert job["kind"] == "table2"
        done = wait_job(client, job["id"], timeout=120)
        assert done["status"] == "successful", done
        table = client.get(f"/api/jobs/{job['id']}/result").json()
        assert client.get(f"/api/jobs/{job['id']}/case").json() == {"seeds": [1]}
    ids = {r["id"] for r in table["rows"]}
    assert set(presets.names()) <= ids
    paper = [r for r in table["rows"] if r["paper_percent"] is not None]
    assert paper and all(r["paper_percent"] == presets.paper_value(r["id"], r["response"], r["axle"]) for r in paper)


def test_plotly_and_results_are_gzipped_with_caching_headers(api, small_case, wait_job):
    with api() as client:
        resp = client.get("/vendor/plotly.min.js", headers={"Accept-Encoding": "gzip"})
        assert resp.status_code == 200
        assert resp.headers["content-encoding"] == "gzip"
        assert resp.headers["cache-control"] == "public, max-age=86400"
        assert "etag" in resp.headers
        again = client.get("/vendor/plotly.min.js", headers={"If-None-Match": resp.headers["etag"]})
        assert again.status_code == 304 and again.content == b""  # revalidated, not sent again
        job = client.post("/api/jobs", json=small_case()).json()["id"]
        wait_job(client, job)
        resp = client.get(f"/api/jobs/{job}/result", headers={"Accept-Encoding": "gzip"})
        assert resp.headers["content-encoding"] == "gzip" and resp.headers["cache-control"].startswith("private")
        assert json.loads(resp.content)["schema"] == "axleload.result/1"  # httpx undid the gzip
        raw = client.get(f"/api/jobs/{job}", headers={"Accept-Encoding": "identity"})
        assert raw.headers["cache-control"] == "no-cache"
        assert gzip.decompress(gzip.compress(b"x")) == b"x"
