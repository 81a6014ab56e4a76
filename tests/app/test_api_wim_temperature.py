"""The weighing's temperature compensation over the API: a stream job weighed by its id with the
case's temperature_compensation block (each event's factor in vehicles.json, the weights the
uncompensated ones times it), and a bad block refused with a 422 naming the field, before any job."""
from __future__ import annotations

import copy

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings

from .conftest import BASE_URL, poll


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    settings = Settings(data_dir=tmp_path_factory.mktemp("wim-temperature"), executor="inline")
    with TestClient(create_app(settings), base_url=BASE_URL) as http:
        yield http


@pytest.fixture(scope="module")
def case(client):
    return client.get("/api/presets/wim").json()


@pytest.fixture(scope="module")
def stream_id(client, case):
    resp = client.post("/api/streams", json={"case": case, "duration": 25.0, "seed": 1})
    assert resp.status_code == 201, resp.text
    job = poll(client, resp.json()["id"], timeout=120)
    assert job["status"] == "successful", job["error"]
    return job["id"]


def _vehicles(client, resp) -> dict:
    assert resp.status_code == 201, resp.text
    job = poll(client, resp.json()["id"], timeout=180)
    assert job["status"] == "successful", job["error"]
    return client.get(f"/api/jobs/{job['id']}/result").json()


def test_a_compensated_weighing_scales_each_event_by_its_factor(client, case, stream_id):
    plain = _vehicles(client, client.post("/api/wim", json={"case": case, "stream": stream_id}))
    warm = copy.deepcopy(case)
    warm["temperature_compensation"] = {"stiffness_per_kelvin": -0.003, "reference": 15.0,
                                        "readings": [[0.0, 19.0], [25.0, 21.0]]}
    comp = _vehicles(client, client.post("/api/wim", json={"case": warm, "stream": stream_id}))
    assert len(comp["vehicles"]) == len(plain["vehicles"]) > 0
    rows = {e["index"]: e for e in comp["events"]}
    assert not any("stiffness_factor" in e for e in plain["events"])
    for u, v in zip(plain["vehicles"], comp["vehicles"]):
        row = rows[v["event"]]
        assert 19.0 <= row["deck_temperature_c"] <= 21.0
        assert row["stiffness_factor"] == pytest.approx(1.0 - 0.003 * (row["deck_temperature_c"] - 15.0))
        assert v["gross_weight_n"] == pytest.approx(u["gross_weight_n"] * row["stiffness_factor"], rel=1e-5)


def test_a_bad_block_is_refused_naming_the_field(client, case, stream_id):
    before = client.get("/api/jobs").json()["total"]
    bad = copy.deepcopy(case)
    bad["temperature_compensation"] = {"stiffness_per_kelvin": -0.003, "reference": 15.0,
                                       "readings": [[10.0, 19.0], [5.0, 21.0]]}
    resp = client.post("/api/wim", json={"case": bad, "stream": stream_id})
    assert resp.status_code == 422, resp.text
    detail = resp.json()["detail"][0]
    assert "temperature_compensation" in detail["loc"] and "readings.1" in detail["msg"], detail
    bad["temperature_compensation"] = {"stiffness_per_kelvin": -0.003, "reference": 15.0}
    resp = client.post("/api/wim", json={"case": bad, "stream": stream_id})
    assert resp.status_code == 422 and "neither" in resp.json()["detail"][0]["msg"]
    assert client.get("/api/jobs").json()["total"] == before
