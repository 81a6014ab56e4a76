"""POST /api/identify: a case (JSON text) and a measurements CSV from a simulated run → identified loads."""
from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from app.schemas import CaseSchema
from core.cases.case import run_case
from core.cases.measurements import records_from_simulation, write_records


@pytest.mark.parametrize("inertia", ["sensors", "none"])
def test_identify_from_uploaded_measurements(api, small_case, wait_job, tmp_path, inertia):
    case = small_case()
    case["identification"] = {"response": "deflection", "stations": ["S4", "S5"], "method": "crossing",
                              "inertia": inertia, "accelerometers": ["S5"] if inertia == "sensors" else []}
    # What the sensors would have recorded on a simulated crossing of the same case.
    simulation = run_case(CaseSchema.model_validate(dict(case, identification=None)).to_core(), cache_dir=False)
    settings = CaseSchema.model_validate(case).identification.to_core()
    path = write_records(records_from_simulation(simulation, settings), tmp_path / "measured.csv")
    true_force = np.asarray(simulation.to_dict()["axles"][0]["true_force"])

    with api(data_dir=tmp_path / "data") as client:
        resp = client.post("/api/identify", data={"case": json.dumps(case)},
                           files={"measurements": ("measured.csv", path.read_bytes(), "text/csv")})
        assert resp.status_code == 201, resp.text
        job = resp.json()
        assert job["kind"] == "identify" and resp.headers["location"] == f"/api/jobs/{job['id']}"
        done = wait_job(client, job["id"])
        assert done["status"] == "successful", done
        assert done["summary"]["n_steps"] == len(true_force)

        res = client.get(f"/api/jobs/{job['id']}/result").json()
        assert res["schema"] == "axleload.result/1"
        assert res["time"] == simulation.to_dict()["time"]
        assert res["identification"]["inertia"] == inertia and res["identification"]["noise"] is None
        # measured records: no simulating model, no exact paths to speak of
        assert not res["identification"]["model"]["label"].startswith("simulating model")
        assert res["identification"]["kinematics"]["source"] == "given"
        assert "exact" not in res["identification"]["kinematics"]["label"]
        (axle,) = res["axles"]
        identified = np.array([np.nan if v is None else v for v in axle["identified_force"]])
        on = np.isfinite(identified)
        assert on.sum() > 0.4 * len(identified)  # while the axle is on the span
        assert np.isnan(identified[0])  # on the approach
        static = 5000.0 * 9.81
        assert np.mean(identified[on]) == pytest.approx(static, rel=0.1)
        rms = np.sqrt(np.mean((identified[on] - true_force[on]) ** 2)) / np.sqrt(np.mean(true_force[on] ** 2))
        assert rms < (0.1 if inertia == "sensors" else 0.4)
        assert set(res["stations"]) == {"S4", "S5"}

        # The measured records come back in the exports too.
        rows = list(csv.reader(io.StringIO(client.get(f"/api/jobs/{job['id']}/result?format=csv").text)))
        assert "v0.a0.identified_force [N]" in rows[0] and "S5.deflection [m]" in rows[0]
        assert len(rows) - 1 == len(true_force)

        # The upload is kept with the job, so it can be rerun.
        rerun = client.post(f"/api/jobs/{job['id']}/rerun")
        assert rerun.status_code == 201
        again = wait_job(client, rerun.json()["id"])
        assert again["status"] == "successful" and again["kind"] == "identify"
        assert client.get(f"/api/jobs/{again['id']}/result").json()["axles"] == res["axles"]


def test_identify_with_missing_channel_fails_with_its_error(api, small_case, wait_job, tmp_path):
    """A CSV that parses but lacks the case's station column: the job fails and says which column."""
    case = small_case()
    case["identification"] = {"stations": ["S5"], "method": "crossing", "inertia": "none"}
    csv_text = "time [s],S4.deflection [m]\n" + "".join(f"{i * 0.001!r},{1e-6 * i}\n" for i in range(50))
    with api() as client:
        resp = client.post("/api/identify", data={"case": json.dumps(case)},
                           files={"measurements": ("m.csv", csv_text.encode(), "text/csv")})
        assert resp.status_code == 201, resp.text
        done = wait_job(client, resp.json()["id"])
        assert done["status"] == "failed" and "S5.deflection" in done["error"]
        assert client.get(f"/api/jobs/{done['id']}/result").status_code == 409
