"""The traffic endpoints against the real app: a simulated stream (POST /api/streams) weighed by its
job id (POST /api/wim) and as an uploaded CSV or HDF5 record (POST /api/wim/records), every result
format and dashboard view fetched; bad input refused with a 422 naming the field, before any job."""
from __future__ import annotations

import copy
import io
import json

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from core import presets, read_stream, write_stream

from .conftest import BASE_URL, poll
from .test_dask_isolation import blind_cluster  # noqa: F401 - a fixture: Dask workers blind to the data dir

#: 25 s of the wim preset's traffic with seed 1: three trucks (one event with two of them) and six cars.
DURATION, SEED = 25.0, 1


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    settings = Settings(data_dir=tmp_path_factory.mktemp("wim-api"), executor="inline")
    with TestClient(create_app(settings), base_url=BASE_URL) as http:
        yield http


@pytest.fixture(scope="module")
def case(client):
    resp = client.get("/api/presets/wim")
    assert resp.status_code == 200
    return resp.json()


@pytest.fixture(scope="module")
def stream(client, case):
    """A finished stream job: (its id, its truth)."""
    resp = client.post("/api/streams", json={"case": case, "duration": DURATION, "seed": SEED})
    assert resp.status_code == 201, resp.text
    job = poll(client, resp.json()["id"], timeout=120)
    assert job["status"] == "successful", job["error"]
    truth = client.get(f"/api/streams/{job['id']}/truth").json()
    return job["id"], truth


def weighed(client, resp) -> dict:
    assert resp.status_code == 201, resp.text
    job = poll(client, resp.json()["id"], timeout=180)
    assert job["status"] == "successful", job["error"]
    return job


def refusal(resp) -> tuple[list, str]:
    assert resp.status_code == 422, resp.text
    detail = resp.json()["detail"][0]
    return detail["loc"], detail["msg"]


def trucks(truth: dict) -> int:
    return sum(1 for v in truth["vehicles"] if v["kind"] == "truck")


def test_a_stream_job_keeps_its_record_truth_and_forces(client, stream):
    job_id, truth = stream
    result = client.get(f"/api/jobs/{job_id}/result").json()
    assert result["trucks"] == trucks(truth) == 3 and result["cars"] == truth["cars"]
    assert result["duration_s"] == DURATION and result["seed"] == SEED
    record = result["record"]
    assert record["format"] == "csv" and record["file"] == "record.csv"  # short: CSV, as the CLI's auto rule
    assert record["n_samples"] == int(DURATION * 500) and len(record["channels"]) == 12
    assert truth["schema"] == "axleload.stream-truth/1" and truth["record"] == "record.csv"
    csv = client.get(result["links"]["record"])
    assert csv.status_code == 200 and csv.headers["content-type"].startswith("text/csv")
    assert csv.text.startswith("# axleload measurements/1") and "# hit," in csv.text
    forces = np.load(io.BytesIO(client.get(result["links"]["forces"]).content))
    assert forces["axle_vehicle"].size == sum(v["axle_count"] for v in truth["vehicles"])
    assert client.get(f"/api/jobs/{job_id}/case").json()["duration"] == DURATION
    assert client.get(f"/api/streams/{job_id}/nothing").status_code == 422


def test_a_stream_is_weighed_by_its_job_id_in_every_format(client, case, stream):
    job_id, truth = stream
    job = weighed(client, client.post("/api/wim", json={"case": case, "stream": job_id}))
    assert job["kind"] == "wim" and set(job["links"]) >= {"result", "csv", "md"}
    assert job["summary"]["trucks"] == trucks(truth) and job["summary"]["cars"] == truth["cars"]
    assert job["summary"]["stream"] == job_id
    doc = client.get(f"/api/jobs/{job['id']}/result?format=json").json()
    assert doc["schema"] == "axleload.wim/1" and len(doc["vehicles"]) == trucks(truth)
    assert doc["cars"] == truth["cars"]
    true_lanes = sorted(v["lane"] for v in truth["vehicles"] if v["kind"] == "truck")
    assert sorted(v["lane"] for v in doc["vehicles"]) == true_lanes
    table = client.get(f"/api/jobs/{job['id']}/result?format=csv")
    assert table.headers["content-type"].startswith("text/csv") and "attachment" in table.headers["content-disposition"]
    rows = table.text.strip().splitlines()
    assert rows[0].startswith("arrival_s,lane,") and len(rows) == 1 + trucks(truth)
    report = client.get(f"/api/jobs/{job['id']}/result?format=md")
    assert report.headers["content-type"].startswith("text/markdown") and report.text.startswith("# Traffic report")
    assert refusal(client.get(f"/api/jobs/{job['id']}/result?format=npz"))[0] == ["query", "format"]

    # The dashboard's views: a bounded envelope of the strain channels, the cars, each truck's forces.
    line = client.get(f"/api/wim/{job['id']}/timeline").json()
    assert set(line["channels"]) == {f"G{i}.strain" for i in range(1, 8)} | {"E1.strain", "E2.strain"}
    assert 0 < len(line["t"]) <= 1500 and line["unit"] == "µε"
    for ch in line["channels"].values():
        assert len(ch["min"]) == len(ch["max"]) == len(line["t"])
        assert all(lo <= hi for lo, hi in zip(ch["min"], ch["max"]))
    assert len(line["cars"]) == truth["cars"]
    assert abs(line["duration_s"] - DURATION) < 1e-9
    for i, v in enumerate(doc["vehicles"]):
        f = client.get(f"/api/wim/{job['id']}/vehicles/{i}/forces").json()
        assert len(f["forces_n"]) == len(v["axle_loads_n"]) and 10 < len(f["time_s"]) <= 600
        assert all(len(row) == len(f["time_s"]) for row in f["forces_n"])
        on_span = [x for row in f["forces_n"] for x in row if x is not None]
        assert on_span and np.median(on_span) > 0  # compression positive: a truck pushes down
        assert f["time_s"][0] <= v["arrival_s"] <= f["time_s"][-1]  # the event's window
    assert client.get(f"/api/wim/{job['id']}/vehicles/{len(doc['vehicles'])}/forces").status_code == 404
    assert client.get(f"/api/wim/{job_id}/timeline").status_code == 404  # a stream job has no such view


@pytest.mark.parametrize("fmt", ["csv", "h5"])
def test_an_uploaded_record_is_weighed(client, case, stream, tmp_path, fmt):
    job_id, truth = stream
    path = tmp_path / "record.csv"
    path.write_bytes(client.get(f"/api/streams/{job_id}/record").content)
    if fmt == "h5":
        path = write_stream(read_stream(path), tmp_path / "record.h5")
    options = {"limits": {"gross": 100.0, "single_axle": 60.0}}  # low limits: the report lists overloads
    job = weighed(client, client.post("/api/wim/records", data={"case": json.dumps(case), "options": json.dumps(options)},
                                      files={"measurements": (path.name, path.read_bytes())}))
    doc = client.get(f"/api/jobs/{job['id']}/result").json()
    assert len(doc["vehicles"]) == trucks(truth) and job["summary"]["stream"] is None
    assert job["summary"]["overloads"] >= 1
    assert "gross 100 kN" in client.get(f"/api/jobs/{job['id']}/result?format=md").text
    params = client.get(f"/api/jobs/{job['id']}/case").json()
    assert params["options"]["limits"]["gross"] == 100.0 and params["stream"] is None


def _record_text(client, job_id) -> list[str]:
    return client.get(f"/api/streams/{job_id}/record").text.splitlines()


def _upload(client, case, lines: list[str], options: str | None = None):
    data = {"case": json.dumps(case)} | ({"options": options} if options is not None else {})
    return client.post("/api/wim/records", data=data, files={"measurements": ("r.csv", "\n".join(lines) + "\n")})


def test_records_the_installation_cannot_weigh_are_refused_naming_the_field(client, case, stream):
    job_id, _ = stream
    lines = _record_text(client, job_id)
    before = client.get("/api/jobs").json()["total"]
    header = next(i for i, line in enumerate(lines) if line.startswith("time [s]"))

    loc, msg = refusal(_upload(client, case, [lines[0], "# hit,7,-4.0,1.0", *lines[1:]]))
    assert loc == ["body", "measurements"] and "lane 7 does not exist" in msg and "row 2" in msg

    nan = lines[header + 5].split(",")
    nan[3] = "nan"
    loc, msg = refusal(_upload(client, case, [*lines[:header + 5], ",".join(nan), *lines[header + 6:]]))
    assert loc == ["body", "measurements"] and f"row {header + 6}" in msg

    gap = [*lines[:header + 5], *lines[header + 7:]]  # two rows left out: the time column jumps
    loc, msg = refusal(_upload(client, case, gap))
    assert loc == ["body", "measurements"] and f"row {header + 6}" in msg

    renamed = [*lines[:header], lines[header].replace("G3.strain", "Z9.strain"), *lines[header + 1:]]
    loc, msg = refusal(_upload(client, case, renamed))
    assert loc == ["body", "measurements"] and "Z9" in msg

    without = copy.deepcopy(case)  # the record lacks none of the stations, but one channel the case weighs with
    without["stations"].append({"name": "G8", "x": 6.0, "y": 7.5})
    without["identification"]["stations"].append("G8")
    loc, msg = refusal(_upload(client, without, lines))
    assert loc == ["body", "measurements"] and "G8.strain" in msg

    loc, _ = refusal(_upload(client, {**case, "lanes": []}, lines))
    assert loc[:3] == ["body", "case", "lanes"]
    loc, msg = refusal(_upload(client, case, lines, options='{"window": 10, "overlap": 20}'))
    assert loc == ["body", "options", "overlap"] and "shorter than the window" in msg
    assert client.get("/api/jobs").json()["total"] == before  # nothing was queued


def test_weighing_a_stream_by_id_is_refused_naming_the_field(client, case, stream):
    job_id, _ = stream
    one_lane = copy.deepcopy(case)
    one_lane["lanes"] = [{"y": 2.0}]
    one_lane["traffic"].update(trucks_per_h=210.0, cars_per_h=300.0)
    loc, msg = refusal(client.post("/api/wim", json={"case": one_lane, "stream": job_id}))
    assert loc == ["body", "stream"] and "lane 1 does not exist" in msg
    loc, msg = refusal(client.post("/api/wim", json={"case": case, "stream": "no-such-job"}))
    assert loc == ["body", "stream"] and "no stream job" in msg
    other = client.post("/api/wim", json={"case": case, "stream": job_id}).json()["id"]  # a wim job is no stream
    loc, msg = refusal(client.post("/api/wim", json={"case": case, "stream": other}))
    assert loc == ["body", "stream"]
    poll(client, other, timeout=180)


def test_a_stream_over_the_budget_is_refused_naming_the_field_and_the_limit(client, case):
    loc, msg = refusal(client.post("/api/streams", json={"case": case, "duration": 3600}))
    assert loc == ["body", "duration"] and "AXLELOAD_MAX_RESULT_VALUES" in msg and "10,000,000" in msg
    # No duration: the case's traffic.duration (an hour in the preset) is what is refused.
    loc, msg = refusal(client.post("/api/streams", json={"case": case}))
    assert loc == ["body", "case", "traffic", "duration"]
    loc, _ = refusal(client.post("/api/streams", json={"case": case, "duration": 20, "seed": -1}))
    assert loc == ["body", "seed"]
    bad = copy.deepcopy(case)
    bad["lanes"].append({"y": 12.0})  # off the 8 m deck
    loc, msg = refusal(client.post("/api/streams", json={"case": bad, "duration": 20}))
    assert loc[:4] == ["body", "case", "lanes", 2]


def test_an_upload_over_the_size_limit_is_refused(api, case):
    with api(max_upload_bytes=1000) as small:
        resp = small.post("/api/wim/records", data={"case": json.dumps(case)},
                          files={"measurements": ("r.csv", "x" * 2000)})
        assert resp.status_code == 413 and "AXLELOAD_MAX_UPLOAD_BYTES" in resp.json()["detail"]


def test_streams_and_weighing_on_workers_that_cannot_see_the_data_dir(api, case, blind_cluster):
    """On Dask the record, truth and forces come back through Dask, and a stream's record goes to the
    weighing worker as bytes: the workers never open the service's data directory."""
    cluster, data_dir = blind_cluster
    with api(data_dir=data_dir, dask_address=cluster.scheduler_address) as http:
        assert not http.app.state.service.runner.shares_disk
        stream = weighed(http, http.post("/api/streams", json={"case": case, "duration": DURATION, "seed": SEED}))
        assert (data_dir / "jobs" / stream["id"] / "record.csv").is_file()  # stored by the service
        job = weighed(http, http.post("/api/wim", json={"case": case, "stream": stream["id"]}))
        assert job["summary"]["trucks"] == stream["summary"]["trucks"] == 3
        assert http.get(f"/api/wim/{job['id']}/vehicles/0/forces").status_code == 200
        assert http.get(f"/api/jobs/{job['id']}/result?format=md").text.startswith("# Traffic report")
