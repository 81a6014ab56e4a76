"""Bad input over HTTP: 422 whose ``detail[*].loc`` names the offending field; never a 500, never a job."""
from __future__ import annotations

import json

import pytest


def _locs(resp) -> list[list]:
    assert resp.status_code == 422, resp.text
    detail = resp.json()["detail"]
    assert isinstance(detail, list) and detail
    for err in detail:
        assert err["msg"] and isinstance(err["loc"], list) and err["loc"][0] == "body"
    return [err["loc"] for err in detail]


def _names(resp, *fields) -> None:
    """Some error's loc contains every one of ``fields``, in order."""
    locs = _locs(resp)
    for loc in locs:
        it = iter(loc)
        if all(any(part == f for part in it) for f in fields):
            return
    raise AssertionError(f"no loc names {fields}: {locs}")


def _second_vehicle(case):
    case["vehicles"].append(dict(case["vehicles"][0], start_position=-3.0, lateral_position=6.0))
    case["identification"].update(stations=["S5"], method="paper")


@pytest.mark.parametrize("edit, fields", [
    pytest.param(lambda c: c["vehicles"][0].update(kind="bicycle"), ("vehicles", 0), id="unknown-vehicle-kind"),
    pytest.param(lambda c: c["vehicles"][0].update(mass=-5.0), ("vehicles", 0, "mass"), id="negative-mass"),
    pytest.param(lambda c: c["solver"].update(time_step=0.0), ("solver", "time_step"), id="zero-time-step"),
    pytest.param(lambda c: c["solver"].update(time_step=-0.001), ("solver", "time_step"), id="negative-time-step"),
    pytest.param(lambda c: c["stations"][0].update(x=20.0), ("stations", 0), id="station-off-the-deck"),
    pytest.param(_second_vehicle, ("identification", "stations"), id="more-axles-than-stations"),
    pytest.param(lambda c: c["identification"].update(inertia="sensors"), ("identification", "accelerometers"),
                 id="sensors-without-accelerometers"),
    pytest.param(lambda c: c["identification"].update(stations=["S9"]), ("identification", "stations"),
                 id="unknown-identification-station"),
    pytest.param(lambda c: c["road"].update(roughness="Z"), ("road", "roughness"), id="unknown-roughness"),
    pytest.param(lambda c: c["bridge"].update(colour="red"), ("bridge", "colour"), id="unknown-field"),
    pytest.param(lambda c: c["bridge"].update(thickness=-1), ("bridge", "thickness"), id="negative-thickness"),
])
def test_bad_case_is_422_naming_the_field(api, small_case, edit, fields):
    case = small_case()
    edit(case)
    with api() as client:
        resp = client.post("/api/jobs", json=case)
        _names(resp, *fields)
        if fields[0] == "vehicles" and len(fields) == 2:
            assert "kind" in resp.json()["detail"][0]["msg"]
        assert client.get("/api/jobs").json()["total"] == 0  # nothing was stored


def test_not_json_and_too_many_time_steps(api, small_case):
    with api(max_time_steps=1000) as client:
        resp = client.post("/api/jobs", content=b"{not json", headers={"content-type": "application/json"})
        assert resp.status_code == 422
        resp = client.post("/api/jobs", json=small_case())  # 2201 steps
        _names(resp, "solver", "time_step")
        assert "1000" in resp.json()["detail"][0]["msg"]
        resp = client.post("/api/sweeps", json={"base": small_case(), "grid": {"vehicles.0.speed": [30.0, 5.0]}})
        _names(resp, "grid")
        assert "time_step" in resp.json()["detail"][0]["msg"]
        assert client.get("/api/jobs").json()["total"] == 0


@pytest.mark.parametrize("grid, fields", [
    pytest.param({"vehicles.0.speed": [5, 10, 15, 20]}, ("grid",), id="too-many-cases"),
    pytest.param({"vehicles.3.speed": [5]}, ("grid", "vehicles.3.speed"), id="no-such-vehicle"),
    pytest.param({"vehicles.0.wings": [2]}, ("grid", "vehicles.0.wings"), id="no-such-field"),
    pytest.param({"vehicles.0.speed": [10, -1]}, ("grid", "vehicles.0.speed"), id="invalid-value"),
])
def test_bad_sweep_is_422_naming_the_grid(api, small_case, grid, fields):
    with api(max_sweep_cases=3) as client:
        resp = client.post("/api/sweeps", json={"base": small_case(), "grid": grid})
        _names(resp, *fields)
        assert client.get("/api/jobs").json()["total"] == 0


def test_bad_sweep_base_and_empty_grid(api, small_case):
    base = small_case()
    base["stations"][1]["y"] = 9.0
    with api() as client:
        _names(client.post("/api/sweeps", json={"base": base, "grid": {"vehicles.0.speed": [5]}}),
               "base", "stations", 1)
        _names(client.post("/api/sweeps", json={"base": small_case(), "grid": {}}), "grid")
        _names(client.post("/api/sweeps", json={"base": small_case(), "grid": {"vehicles.0.speed": []}}), "grid")


GOOD_CSV = b"time [s],S5.deflection [m]\n0,0\n0.001,1e-5\n0.002,2e-5\n0.003,1e-5\n"


def _identify_case(small_case, inertia="none"):
    case = small_case()
    case["identification"].update(inertia=inertia, method="crossing")
    return case


@pytest.mark.parametrize("case_text, csv_bytes, fields", [
    pytest.param("{not json", GOOD_CSV, ("case",), id="case-not-json"),
    pytest.param(None, b"t [s],S5.deflection [m]\n0,0\n0.001,1\n0.002,2\n", ("measurements",), id="csv-no-time"),
    pytest.param(None, b"time [s],S5.bogus\n0,0\n0.001,1\n0.002,2\n", ("measurements",), id="csv-bad-column"),
    pytest.param(None, b"time [s],S5.deflection [furlong]\n0,0\n0.001,1\n0.002,2\n", ("measurements",),
                 id="csv-bad-unit"),
    pytest.param(None, b"time [s],S5.deflection\n0,0\n0.001,x\n0.002,2\n", ("measurements",), id="csv-not-a-number"),
    pytest.param(None, b"\xff\xfe\x00garbage", ("measurements",), id="csv-not-utf8"),
    pytest.param("full", GOOD_CSV, ("case", "identification", "inertia"), id="inertia-full"),
    pytest.param("no-identification", GOOD_CSV, ("case", "identification"), id="no-identification-block"),
    pytest.param("bad-mass", GOOD_CSV, ("case", "vehicles", 0, "mass"), id="case-invalid"),
])
def test_bad_identify_upload_is_422(api, small_case, case_text, csv_bytes, fields):
    case = _identify_case(small_case)
    if case_text == "full":
        case["identification"]["inertia"] = "full"
    elif case_text == "no-identification":
        case["identification"] = None
    elif case_text == "bad-mass":
        case["vehicles"][0]["mass"] = -1.0
    text = json.dumps(case) if case_text in (None, "full", "no-identification", "bad-mass") else case_text
    with api() as client:
        resp = client.post("/api/identify", data={"case": text},
                           files={"measurements": ("m.csv", csv_bytes, "text/csv")})
        _names(resp, *fields)
        assert client.get("/api/jobs").json()["total"] == 0


def test_identify_needs_both_parts(api, small_case):
    with api() as client:
        _names(client.post("/api/identify", data={"case": json.dumps(_identify_case(small_case))}), "measurements")
        _names(client.post("/api/identify", files={"measurements": ("m.csv", GOOD_CSV, "text/csv")}), "case")


def test_too_large_upload_is_413(api, small_case):
    with api(max_upload_bytes=1000) as client:
        big = GOOD_CSV + b"".join(b"%d,0\n" % i for i in range(1000))
        resp = client.post("/api/identify", data={"case": json.dumps(_identify_case(small_case))},
                           files={"measurements": ("m.csv", big, "text/csv")})
        assert resp.status_code == 413 and "measurements" in resp.json()["detail"]


def test_unknown_job_and_bad_format(api):
    with api() as client:
        assert client.get("/api/jobs/nope").status_code == 404
        assert client.get("/api/jobs/nope/result").status_code == 404
        assert client.delete("/api/jobs/nope").status_code == 404
        assert client.post("/api/jobs/nope/rerun").status_code == 404
        resp = client.get("/api/jobs/nope/result", params={"format": "xlsx"})
        assert resp.status_code == 422 and resp.json()["detail"][0]["loc"] == ["query", "format"]
        assert client.get("/api/jobs", params={"limit": 0}).status_code == 422
        assert client.get("/api/jobs", params={"offset": -1}).status_code == 422


def test_modal_bridge_files_stay_inside_the_modes_directory(api, small_case, wait_job, tmp_path):
    import shutil
    from pathlib import Path

    case = small_case()
    case["bridge"] = {"kind": "modal", "file": "/etc/passwd"}
    with api() as client:
        _names(client.post("/api/jobs", json=case), "bridge", "file")
        case["bridge"]["file"] = "../../etc/passwd"
        _names(client.post("/api/jobs", json=case), "bridge", "file")
        _names(client.post("/api/bridges/modes", json={"bridge": case["bridge"]}), "bridge", "file")
        assert client.get("/api/jobs").json()["total"] == 0
        # A file the operator put into <data_dir>/modes is accepted by its relative name.
        modes_dir = client.app.state.service.modes_dir
        modes_dir.mkdir(parents=True, exist_ok=True)
        shutil.copy(Path(__file__).resolve().parents[2] / "examples" / "modes_example.json", modes_dir / "m.json")
        resp = client.post("/api/bridges/modes", json={"bridge": {"kind": "modal", "file": "m.json"}})
        assert resp.status_code == 200 and len(resp.json()["frequencies_hz"]) == 5
