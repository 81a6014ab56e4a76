"""``--workers N`` and ``--dask ADDRESS`` of ``axleload study accuracy`` and ``axleload wim``: the same
files as the serial run; bad values refused naming the option; a study whose layout cannot work
refused before it runs; a running study job dismissed keeps the trucks it finished."""
from __future__ import annotations

import json
import time

import pytest

from app.cli import main
from core import presets


def test_study_on_two_worker_processes_writes_the_serial_files(tmp_path, capsys):
    args = ["study", "accuracy", "--setting", "idealised", "--trucks", "4", "--seed", "3"]
    assert main([*args, "-o", str(tmp_path / "serial")]) == 0
    assert main([*args, "--workers", "2", "-o", str(tmp_path / "pool")]) == 0
    for name in ("accuracy.json", "accuracy.csv"):
        assert (tmp_path / "pool" / name).read_bytes() == (tmp_path / "serial" / name).read_bytes(), name
    assert json.loads((tmp_path / "pool" / "accuracy.json").read_text())["setting"]["trucks"] == 4


def test_weighing_on_two_worker_processes_writes_the_serial_files(tmp_path, capsys):
    (tmp_path / "wim.json").write_text(json.dumps(presets.preset("wim")))
    assert main(["stream", "simulate", str(tmp_path / "wim.json"), "--duration", "40", "--seed", "1", "-o",
                 str(tmp_path / "s")]) == 0
    args = ["wim", str(tmp_path / "wim.json"), "--measurements", str(tmp_path / "s" / "record.csv"),
            "--window", "15", "--overlap", "5"]
    assert main([*args, "-o", str(tmp_path / "serial")]) == 0
    assert main([*args, "--workers", "2", "-o", str(tmp_path / "pool")]) == 0
    doc = json.loads((tmp_path / "pool" / "vehicles.json").read_text())
    assert len(doc["vehicles"]) >= 2 and len({e["index"] for e in doc["events"]}) == len(doc["events"])
    for name in ("vehicles.json", "vehicles.csv", "report.md"):
        assert (tmp_path / "pool" / name).read_bytes() == (tmp_path / "serial" / name).read_bytes(), name


@pytest.mark.parametrize("extra, message", [
    (["--workers", "0"], "--workers: must be within 1..256"),
    (["--dask", "localhost"], "--dask: must be a scheduler address"),
    (["--workers", "2", "--dask", "tcp://127.0.0.1:1"], "either --workers or --dask"),
])
def test_bad_executor_options_are_refused_naming_them(tmp_path, capsys, extra, message):
    assert main(["study", "accuracy", "--trucks", "2", *extra, "-o", str(tmp_path / "st")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "st").exists()


def test_the_stream_study_refuses_the_executor_options(tmp_path, capsys):
    assert main(["study", "stream", "--duration", "10", "--workers", "2", "-o", str(tmp_path / "st")]) == 2
    assert "--workers: the accuracy study's option" in capsys.readouterr().err


def test_a_study_with_fewer_stations_than_a_truck_has_axles_is_refused(tmp_path, capsys):
    case = presets.preset("baseline")  # the paper's method with one station (S5)
    (tmp_path / "c.json").write_text(json.dumps(case))
    for extra in ([], ["--workers", "1"]):
        assert main(["study", "accuracy", str(tmp_path / "c.json"), "--trucks", "3", *extra,
                     "-o", str(tmp_path / "st")]) == 2
        err = capsys.readouterr().err
        assert "identification.stations: under-determined: vehicle" in err and "1 station(s)" in err
    assert not (tmp_path / "st").exists()


def test_a_dismissed_study_keeps_the_trucks_it_finished(api, wait_job):
    with api() as client:
        job = client.post("/api/studies", json={"trucks": 40, "seed": 1}).json()
        running = wait_job(client, job["id"], timeout=240, interval=0.1,
                           until=lambda j: j["status"] != "running" or j["progress"] >= 20)
        assert running["status"] == "running" and "/40 trucks" in running["message"], running
        deadline = time.monotonic() + 120
        while (partial := client.get(f"/api/jobs/{job['id']}/result")).status_code == 409:  # no chunk ended yet
            assert time.monotonic() < deadline, partial.text
            time.sleep(0.05)
        assert partial.status_code == 200 and partial.headers["cache-control"] == "no-cache"
        doc = partial.json()
        assert doc["complete"] is False and 0 < doc["n_done"] < 40
        assert doc["cost323"]["gross_vehicle_weight"]["n"] == doc["n_done"] == len(doc["trucks"])
        assert client.delete(f"/api/jobs/{job['id']}").json()["status"] == "dismissed"
        deadline = time.monotonic() + 30
        while not (kept := client.get(f"/api/jobs/{job['id']}/result").json()).get("stopped"):
            assert time.monotonic() < deadline, "the dismissed study's partial result was not closed"
            time.sleep(0.05)
        assert kept["stopped"] == "the study was dismissed before it finished" and kept["complete"] is False
        assert kept["n_done"] < 40
        assert client.get(f"/api/jobs/{job['id']}").json()["status"] == "dismissed"


def test_the_api_refuses_such_a_study_before_queueing_it(api):
    with api() as client:
        resp = client.post("/api/studies", json={"case": presets.preset("baseline"), "trucks": 5, "seed": 1})
        assert resp.status_code == 422, resp.text
        detail = resp.json()["detail"][0]
        assert detail["loc"][-3:] == ["case", "identification", "stations"] and "under-determined" in detail["msg"]
        assert client.get("/api/jobs").json()["total"] == 0
