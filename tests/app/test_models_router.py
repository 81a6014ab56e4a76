"""Calibrated model files over the API: saved from a calibration job (the dashboard's way) as a file a case names,
listed, deleted, and kept or expired by retention."""
from __future__ import annotations

import json
import os
import time
from datetime import datetime


def _calibration_case(small_case) -> dict:
    """A crawl run of the weighed vehicle, identified through a model with 0.95 of the bridge's stiffness."""
    case = small_case()
    case["identification"]["model"] = {"stiffness_factor": 0.95, "n_modes": 6, "mesh": {"nx": 12, "ny": 8}}
    case["vehicles"][0]["speed"] = 5.0
    return case


def test_a_saved_calibration_model_is_a_file_a_case_names(api, small_case, wait_job, tmp_path):
    with api() as client:
        calib = wait_job(client, client.post("/api/calibrations", json=_calibration_case(small_case)).json()["id"])
        assert calib["status"] == "successful", calib
        resp = client.post(f"/api/models/from-job/{calib['id']}")
        assert resp.status_code == 201, resp.text
        saved = resp.json()
        assert saved["name"] == f"calibration-{calib['id'][:12]}.json"
        # The file on disk is the job's result, whole, and says which job it came from and when; saving
        # again gives the same name.
        on_disk = json.loads((tmp_path / "models" / saved["name"]).read_text())
        source = on_disk.pop("saved_from")
        assert on_disk == client.get(f"/api/jobs/{calib['id']}/result").json()
        assert source["job"] == calib["id"]
        assert abs(datetime.fromisoformat(source["saved_at"]).timestamp() - time.time()) < 60
        assert saved["factors"]["stiffness_factor"] == on_disk["model"]["stiffness_factor"]
        assert client.post(f"/api/models/from-job/{calib['id']}").json()["name"] == saved["name"]

        # A case names it relative to the models directory, and the identification uses it.
        run = small_case()
        run["identification"]["model"] = {"file": saved["name"]}
        job = wait_job(client, client.post("/api/jobs", json=run).json()["id"])
        assert job["status"] == "successful", job
        label = client.get(f"/api/jobs/{job['id']}/result").json()["identification"]["model"]["label"]
        assert saved["name"] in label

        # Not a calibration, or no such job: a 4xx saying so; nothing written.
        other = client.post(f"/api/models/from-job/{job['id']}")
        assert other.status_code == 409 and "not a calibration" in other.json()["detail"]
        assert client.post("/api/models/from-job/nope").status_code == 404
        assert sorted(p.name for p in (tmp_path / "models").iterdir()) == [saved["name"]]


def _save(client, small_case, wait_job) -> str:
    """Calibrate and save the model: its file's name."""
    calib = wait_job(client, client.post("/api/calibrations", json=_calibration_case(small_case)).json()["id"])
    assert calib["status"] == "successful", calib
    return client.post(f"/api/models/from-job/{calib['id']}").json()["name"]


def test_saved_models_are_listed_and_deleted(api, small_case, wait_job, tmp_path):
    with api() as client:
        assert client.get("/api/models").json() == []  # no directory yet: an empty list
        name = _save(client, small_case, wait_job)
        models = tmp_path / "models"
        (models / "notes.json").write_text('{"not": "a model"}')  # a stray file put there by hand
        (models / "readme.txt").write_text("not JSON at all")  # not a .json: not listed, not deletable
        (models / f".{name}.abc.tmp").write_text("{")  # a write in progress: hidden
        os.utime(models / "notes.json", (time.time() - 3600,) * 2)
        rows = client.get("/api/models").json()
        assert [r["name"] for r in rows] == [name, "notes.json"]  # newest first
        saved = rows[0]
        on_disk = json.loads((models / name).read_text())
        assert saved["factors"] == on_disk["model"] and saved["error"] is None
        # What it holds, from the file itself: the job and time it was saved from, the records and stations
        # it was calibrated on, the model's bridge, the runs and the residual.
        assert saved["job"] == on_disk["saved_from"]["job"] and name == f"calibration-{saved['job'][:12]}.json"
        assert datetime.fromisoformat(saved["saved_at"]) == datetime.fromisoformat(on_disk["saved_from"]["saved_at"])
        assert saved["response"] == on_disk["response"] == "deflection"
        assert saved["stations"] == [s["name"] for s in on_disk["stations"]] and saved["stations"]
        assert saved["bridge_kind"] == on_disk["bridge"]["kind"] == "plate"
        assert saved["runs"] == on_disk["calibration"]["runs"] == 1
        assert saved["residual_percent"] == on_disk["calibration"]["residual_percent"]
        assert saved["size_bytes"] == (models / name).stat().st_size
        assert abs(datetime.fromisoformat(saved["modified_at"]).timestamp() - (models / name).stat().st_mtime) < 1e-3
        assert rows[1]["factors"] is None and "not a calibrated model file" in rows[1]["error"]
        assert rows[1]["job"] is None and rows[1]["stations"] == [] and rows[1]["saved_at"] is None
        # A model file written by `axleload calibrate` (or an older save) names no job: listed, without one;
        # a source that does not read as a time is left out, not a failed listing.
        cli = {k: v for k, v in on_disk.items() if k != "saved_from"}
        (models / "cli.json").write_text(json.dumps({**cli, "saved_from": {"job": 7, "saved_at": "yesterday"}}))
        row = next(r for r in client.get("/api/models").json() if r["name"] == "cli.json")
        assert row["error"] is None and row["factors"] == on_disk["model"]
        assert row["job"] is None and row["saved_at"] is None and row["stations"] == saved["stations"]
        (models / "cli.json").unlink()

        assert client.delete(f"/api/models/{name}").status_code == 204
        assert not (models / name).exists()
        assert [r["name"] for r in client.get("/api/models").json()] == ["notes.json"]
        # Gone, never there, outside the directory or not a model file: 404, and nothing else touched.
        for missing in (name, "nope.json", "readme.txt", f".{name}.abc.tmp", "..%2Faxleload.db", "%2E%2E"):
            resp = client.delete(f"/api/models/{missing}")
            assert resp.status_code == 404, (missing, resp.text)
        assert (models / "readme.txt").exists() and (tmp_path / "axleload.db").exists()
        # A case naming the deleted file is refused at once, naming the field.
        run = small_case()
        run["identification"]["model"] = {"file": name}
        resp = client.post("/api/jobs", json=run)
        assert resp.status_code == 422
        assert resp.json()["detail"][0]["loc"] == ["body", "identification", "model", "file"]
        assert f"no calibrated model file {name}" in resp.json()["detail"][0]["msg"]


def test_list_and_delete_are_in_the_openapi_schema_with_their_404(api):
    with api() as client:
        paths = client.get("/openapi.json").json()["paths"]
    listing = paths["/api/models"]["get"]
    assert listing["operationId"] == "list_calibrated_models" and "404" not in listing["responses"]
    item = listing["responses"]["200"]["content"]["application/json"]["schema"]["items"]["$ref"]
    assert item.endswith("/ModelFile")
    delete = paths["/api/models/{name}"]["delete"]
    assert delete["operationId"] == "delete_calibrated_model"
    assert set(delete["responses"]) >= {"204", "404"}
    assert "calibrated model" in delete["responses"]["404"]["description"]


def test_retention_covers_model_files_and_a_job_naming_one_keeps_it(api, small_case, wait_job, tmp_path):
    day = 86400.0
    with api(retention_days=7) as client:
        service = client.app.state.service
        name = _save(client, small_case, wait_job)
        models = tmp_path / "models"
        (models / "old.json").write_text((models / name).read_text())
        (models / "recent.json").write_text((models / name).read_text())
        for file, age in ((name, 8), ("old.json", 8), ("recent.json", 6)):
            os.utime(models / file, (time.time() - age * day,) * 2)
        # A job naming the first file counts as a use: retention counts from there.
        run = small_case()
        run["identification"]["model"] = {"file": name}
        job = wait_job(client, client.post("/api/jobs", json=run).json()["id"])
        assert job["status"] == "successful", job
        assert time.time() - (models / name).stat().st_mtime < 60
        assert service.maintain()["expired_models"] == 1
        assert sorted(p.name for p in models.iterdir()) == sorted([name, "recent.json"])
    with api() as client:  # without retention nothing is expired, however old
        os.utime(models / "recent.json", (time.time() - 100 * day,) * 2)
        assert client.app.state.service.maintain()["expired_models"] == 0
        assert (models / "recent.json").exists()
