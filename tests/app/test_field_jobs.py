"""Field-realistic identification over the CLI and the API: calibrate, a calibrated model file, a study."""
from __future__ import annotations

import dataclasses
import json

import pytest

from app.cli import main


def test_cli_calibrate_then_identify_with_the_file(tmp_path, small_case, capsys, realistic):
    case = realistic(small_case())
    calib_case = json.loads(json.dumps(case))
    calib_case["vehicles"][0]["speed"] = 5.0  # a crawl run of the same (weighed) vehicle
    (tmp_path / "calib.json").write_text(json.dumps(calib_case))
    assert main(["calibrate", str(tmp_path / "calib.json"), "-o", str(tmp_path / "model.json")]) == 0
    out = capsys.readouterr().out
    assert "stiffness factor" in out
    doc = json.loads((tmp_path / "model.json").read_text())
    assert doc["schema"] == "axleload.calibrated-model/1"
    # The model was 0.95 of the truth's stiffness: calibration brings it back to 1 (mesh error included).
    assert doc["model"]["stiffness_factor"] == pytest.approx(1.0, abs=0.01)
    assert set(doc["influence_lines"]) == {"S1", "S2", "S4", "S5"}

    # A case names the file: the identification uses it, and says so.
    run_case = json.loads(json.dumps(case))
    run_case["identification"]["model"] = {"file": str(tmp_path / "model.json")}
    (tmp_path / "run.json").write_text(json.dumps(run_case))
    assert main(["run", str(tmp_path / "run.json"), "-o", str(tmp_path / "res.json")]) == 0
    summary = capsys.readouterr().out
    assert "model: " in summary and "model.json" in summary and "kinematics: axle detectors" in summary
    res = json.loads((tmp_path / "res.json").read_text())
    block = res["identification"]
    assert block["model"]["simulating_model"] is False and block["kinematics"]["source"] == "detectors"
    assert res["axles"][0]["error_percent"] < 3.0

    # The same file's influence lines alone (no modes) identify static weights.
    run_case["identification"].update(model={"file": str(tmp_path / "model.json"), "use": "influence_lines"},
                                      inertia="none", accelerometers=[], method="moses")
    (tmp_path / "lines.json").write_text(json.dumps(run_case))
    assert main(["run", str(tmp_path / "lines.json"), "-o", str(tmp_path / "lines_res.json")]) == 0
    lines_res = json.loads((tmp_path / "lines_res.json").read_text())
    assert abs(lines_res["axles"][0]["static_weight_error_percent"]) < 3.0
    assert "influence lines only" in lines_res["identification"]["model"]["label"]


def test_cli_bad_model_file(tmp_path, small_case, capsys):
    case = small_case()
    case["identification"]["model"] = {"file": str(tmp_path / "missing.json")}
    (tmp_path / "c.json").write_text(json.dumps(case))
    assert main(["run", str(tmp_path / "c.json"), "-o", str(tmp_path / "r.json")]) == 2
    assert "identification.model.file" in capsys.readouterr().err
    assert not (tmp_path / "r.json").exists()
    case["identification"]["model"] = {"file": "x.json", "stiffness_factor": 0.9}
    (tmp_path / "c.json").write_text(json.dumps(case))
    assert main(["run", str(tmp_path / "c.json"), "-o", str(tmp_path / "r.json")]) == 2
    assert "give it alone" in capsys.readouterr().err


def test_cli_study_writes_the_issue_structure(tmp_path, small_case, capsys, realistic):
    case = realistic(small_case())
    case["identification"]["model"]["calibration"] = {"vehicles": [dict(case["vehicles"][0], speed=5.0)]}
    (tmp_path / "c.json").write_text(json.dumps(case))
    assert main(["study", "accuracy", str(tmp_path / "c.json"), "--trucks", "3", "--seed", "2", "-o",
                 str(tmp_path / "st")]) == 0
    data = json.loads((tmp_path / "st" / "accuracy.json").read_text())
    for criterion in ("gross_vehicle_weight", "group_of_axles", "single_axle"):
        assert {"class", "mean_percent", "std_percent", "n"} <= set(data["cost323"][criterion])
    gross = data["cost323"]["gross_vehicle_weight"]
    # Three trucks are too few weighings for a COST 323 class (at least 10): said so, no class given.
    assert gross["n"] == 3 and gross["class"] is None
    assert gross["not_classified"] == "n = 3 weighings, at least 10 needed"
    assert data["cost323"]["overall"] is None
    assert "gross vehicle weight (n = 3" in data["cost323"]["overall_not_classified"]
    assert {"mean", "median", "p95"} <= set(data["dynamic_error_percent"])
    assert "cost323" in data["moses"] and data["calibration"]["stiffness_factor"] > 1.0
    hist = data["histograms"]["gross_percent"]["best"]
    assert sum(hist["counts"]) + hist["outside"] == 3 and len(hist["edges"]) == len(hist["counts"]) + 1
    assert (tmp_path / "st" / "accuracy.csv").read_text().count("\n") == 4
    md = (tmp_path / "st" / "accuracy.md").read_text()
    assert "| gross vehicle weight | 3 |" in md and "not classified (n = 3 weighings, at least 10 needed)" in md
    assert "Overall class: best not classified, Moses not classified" in capsys.readouterr().out  # the CLI prints it


def test_api_calibration_and_study_jobs(api, small_case, wait_job, realistic):
    case = realistic(small_case(), speed=5.0)  # a crawl run of the weighed truck
    with api() as client:
        resp = client.post("/api/calibrations", json=case)
        assert resp.status_code == 201, resp.text
        job = wait_job(client, resp.json()["id"])
        assert job["status"] == "successful", job
        assert job["kind"] == "calibrate" and job["summary"]["stiffness_factor"] > 1.0
        doc = client.get(f"/api/jobs/{job['id']}/result").json()
        assert doc["schema"] == "axleload.calibrated-model/1"
        assert client.get(f"/api/jobs/{job['id']}/result?format=csv").status_code == 422

        study_case = realistic(small_case())
        resp = client.post("/api/studies", json={"case": study_case, "trucks": 2, "seed": 3})
        assert resp.status_code == 201, resp.text
        job = wait_job(client, resp.json()["id"])
        assert job["status"] == "successful", job
        acc = client.get(f"/api/jobs/{job['id']}/result").json()
        assert acc["schema"] == "axleload.accuracy/1" and acc["cost323"]["gross_vehicle_weight"]["n"] == 2
        assert acc["cost323"]["gross_vehicle_weight"]["not_classified"] == "n = 2 weighings, at least 10 needed"
        # The job's summary carries the undecided state too (no class, and why).
        assert job["summary"]["cost323"]["overall"] is None
        assert "at least 10 needed" in job["summary"]["cost323"]["overall_not_classified"]
        assert client.get(f"/api/jobs/{job['id']}/case").json()["trucks"] == 2
        # Bad input: 4xx naming the field.
        bad = client.post("/api/studies", json={"trucks": 1})
        assert bad.status_code == 422 and "trucks" in bad.text
        outside = json.loads(json.dumps(study_case))
        outside["identification"]["model"] = {"file": "/etc/passwd"}
        resp = client.post("/api/jobs", json=outside)
        assert resp.status_code == 422
        crawl = json.loads(json.dumps(study_case))
        crawl["identification"]["model"]["calibration"] = {"vehicles": [dict(crawl["vehicles"][0], speed=0.001)]}
        too_long = client.post("/api/jobs", json=crawl)
        assert too_long.status_code == 422 and "calibration vehicle 0" in too_long.text
        assert resp.json()["detail"][0]["loc"] == ["body", "identification", "model", "file"]


def test_cli_calibrate_from_measured_records_with_detector_hits(tmp_path, small_case, capsys, realistic):
    # A measured calibration crossing (records + detector hits + free vibration) calibrates the model.
    from app.schemas import CaseSchema
    from core.cases.case import run_case
    from core.field.detectors import simulate_hits
    from core.cases.measurements import records_from_simulation, write_records

    case = realistic(small_case(), speed=5.0)  # a crawl run of the weighed truck
    case["solver"] = {"free_vibration_time": 1.0}
    core_case = CaseSchema.model_validate(case).to_core()
    sim = run_case(dataclasses.replace(core_case, identification=None), cache_dir=False)
    settings = core_case.identification
    hits = simulate_hits(core_case.vehicles, core_case.kinematics.detectors)
    write_records(records_from_simulation(sim, settings, hits=hits), tmp_path / "cal.csv")
    case["identification"]["inertia"] = "none"
    case["identification"]["accelerometers"] = []
    (tmp_path / "case.json").write_text(json.dumps(case))
    assert main(["calibrate", str(tmp_path / "case.json"), "--records", str(tmp_path / "cal.csv"), "-o",
                 str(tmp_path / "m.json")]) == 0
    doc = json.loads((tmp_path / "m.json").read_text())
    assert doc["model"]["stiffness_factor"] == pytest.approx(1.0, abs=0.01)
    assert doc["calibration"]["measured_frequency_hz"] is not None
    assert "records" in capsys.readouterr().out


def test_api_calibration_from_measured_records(api, small_case, wait_job, tmp_path, realistic):
    from app.schemas import CaseSchema
    from core.cases.case import run_case
    from core.field.detectors import simulate_hits
    from core.cases.measurements import records_from_simulation, write_records

    case = realistic(small_case(), speed=5.0)  # a crawl run of the weighed truck
    case["solver"] = {"free_vibration_time": 1.0}
    core_case = CaseSchema.model_validate(case).to_core()
    sim = run_case(dataclasses.replace(core_case, identification=None), cache_dir=False)
    hits = simulate_hits(core_case.vehicles, core_case.kinematics.detectors)
    csv_path = write_records(records_from_simulation(sim, core_case.identification, hits=hits), tmp_path / "c.csv")
    case["identification"].update(inertia="none", accelerometers=[])
    with api() as client:
        resp = client.post("/api/calibrations/records", data={"case": json.dumps(case)},
                           files={"measurements": ("c.csv", csv_path.read_bytes(), "text/csv")})
        assert resp.status_code == 201, resp.text
        job = wait_job(client, resp.json()["id"])
        assert job["status"] == "successful", job
        assert job["summary"]["stiffness_factor"] == pytest.approx(1 / 0.95, rel=0.01)
        again = client.post(f"/api/jobs/{job['id']}/rerun")
        assert again.status_code == 201
        assert wait_job(client, again.json()["id"])["summary"]["stiffness_factor"] == job["summary"]["stiffness_factor"]
        bad = client.post("/api/calibrations/records", data={"case": json.dumps(case)},
                          files={"measurements": ("c.csv", b"time,S5.deflection\n0,0\n", "text/csv")})
        assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["body", "measurements"]
