"""The traffic-stream accuracy study over the API (POST /api/streams/study, job kind stream_study):
the result is the study the core runs for the same installation, duration, seed and setting, its
markdown is served beside it; bad input is refused with a 422 naming the field, before any job."""
from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.schemas.wim import WimCaseSchema
from app.settings import Settings
from core import IDEALISED_STREAM, presets, run_stream_study

from .conftest import BASE_URL, poll

#: 25 s of the wim preset's traffic, seed 1 (three trucks, six cars), the idealised setting (no
#: calibration runs: the shortest study that weighs with and without detectors).
DURATION, SEED = 25.0, 1


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    # 60 s at the preset's 500 Hz within the study's budget of time steps; an hour is refused
    settings = Settings(data_dir=tmp_path_factory.mktemp("stream-study-api"), executor="inline", max_time_steps=30_000)
    with TestClient(create_app(settings), base_url=BASE_URL) as http:
        yield http


def test_stream_study_job_gives_the_cores_study(client):
    resp = client.post("/api/streams/study", json={"duration": DURATION, "seed": SEED, "setting": "idealised"})
    assert resp.status_code == 201, resp.text
    job = poll(client, resp.json()["id"], timeout=300)
    assert job["status"] == "successful", job["error"]
    assert job["kind"] == "stream_study"
    result = client.get(f"/api/jobs/{job['id']}/result").json()
    case = WimCaseSchema.model_validate(presets.preset("wim"))
    direct = run_stream_study(case.to_installation(), case.traffic.to_core(seed=SEED), DURATION, seed=SEED,
                              noise=case.noise.to_core(SEED, case.kinematics), setting=IDEALISED_STREAM)
    assert result == json.loads(json.dumps(direct))
    assert result["detectors"]["trucks"] == 3 and result["detectors"]["detected"] == 3
    assert job["summary"]["detectors"]["detected"] == 3
    md = client.get(f"/api/jobs/{job['id']}/result?format=md")
    assert md.status_code == 200 and md.headers["content-type"].startswith("text/markdown")
    assert "| detected | 3 (100.0 %) |" in md.text
    assert client.get(f"/api/jobs/{job['id']}/result?format=csv").status_code == 422


@pytest.mark.parametrize("body, field", [({"duration": 5.0}, "duration"), ({"setting": "field"}, "setting"),
                                         ({"seed": -1}, "seed"), ({"duration": 3600.0}, "duration")])
def test_bad_stream_study_requests_are_refused_naming_the_field(client, body, field):
    resp = client.post("/api/streams/study", json=body)
    assert resp.status_code == 422, resp.text
    assert resp.json()["detail"][0]["loc"][-1] == field
