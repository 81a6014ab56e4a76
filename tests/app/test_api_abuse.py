"""Inputs that reached a 500 (issue 20), each now the right 4xx, and the physical bounds of the case file.

Every test sends what a probe sent: a NUL byte or 300 characters in a file name on every endpoint
that takes one, a lone surrogate, a 5000-digit integer, a damaged archive, JSON nested 100 000 deep,
tiny and huge numbers, and faults injected on disk (a rerun whose records are gone, a calibration's
result missing or corrupt, a corrupt NPZ behind ``?format=csv``).
"""
from __future__ import annotations

import copy
import json
import re
from pathlib import Path

import pytest

from app.schemas.limits import LIMITS, RATIOS

DOCS = Path(__file__).resolve().parents[2] / "docs" / "case-file.md"
GOOD_CSV = b"time [s],S5.deflection [m]\n0,0\n0.001,1e-5\n0.002,2e-5\n0.003,1e-5\n"


def _detail(resp, status: int = 422) -> list[dict]:
    assert resp.status_code == status, resp.text[:500]
    body = json.loads(resp.content.decode("utf-8"))  # strict UTF-8 JSON came back
    return body["detail"]


def _identify_case(small_case) -> dict:
    case = small_case()
    case["identification"]["inertia"] = "none"
    return case


# -- file names -----------------------------------------------------------------------------------
def _requests(small_case, name: str) -> list[tuple[str, dict, list]]:
    """(path, body, loc of the file name) of every JSON endpoint that takes a file name."""
    modal = {"kind": "modal", "file": name}
    case = small_case()
    case["identification"] = None
    case["bridge"] = modal
    case["stations"] = [{"name": "S", "x": 5.0, "y": 0.0}]
    named_model = small_case()
    named_model["identification"]["model"] = {"file": name}
    return [
        ("/api/jobs", case, ["body", "bridge", "file"]),
        ("/api/jobs", named_model, ["body", "identification", "model", "file"]),
        ("/api/sweeps", {"base": case, "grid": {"vehicles.0.speed": [5.0]}}, ["body", "base", "bridge", "file"]),
        ("/api/calibrations", named_model, ["body", "identification", "model", "file"]),
        ("/api/studies", {"case": named_model, "trucks": 2}, ["body", "case", "identification", "model", "file"]),
        ("/api/bridges/modes", {"bridge": modal}, ["body", "bridge", "file"]),
        ("/api/bridges/influence", {"bridge": modal, "station": {"name": "S", "x": 1.0}}, ["body", "bridge", "file"]),
    ]


@pytest.mark.parametrize("name", ["a\u0000.json", "a" * 300 + ".json", "sub/" + "b" * 256 + ".json"],
                         ids=["nul-byte", "300-characters", "long-part"])
def test_bad_file_names_are_422_on_every_endpoint(api, small_case, name):
    with api() as client:
        for path, body, loc in _requests(small_case, name):
            resp = client.post(path, json=body)
            if path == "/api/calibrations":  # a calibration refuses a file before confining it
                assert _detail(resp)[0]["loc"] == loc, path
                continue
            detail = _detail(resp)
            assert detail[0]["loc"] == loc, (path, detail)
            assert "NUL" in detail[0]["msg"] or "255 bytes" in detail[0]["msg"], detail
        for body_path in ([], ["identification", "model"]):
            case = _requests(small_case, name)[1 if body_path else 0][1]
            resolved = client.post("/api/cases/resolve", json=case).json()
            assert resolved["valid"] is False and resolved["errors"][0]["loc"][-1] == "file"
        assert client.get("/api/jobs").json()["total"] == 0


# -- text that is not text ------------------------------------------------------------------------
def test_a_lone_surrogate_is_a_422_that_can_be_sent(api, small_case):
    case = _identify_case(small_case)
    case["stations"][0]["name"] = "SURROGATE"
    text = json.dumps(case).replace("SURROGATE", "\\ud800")  # valid JSON text, no Unicode string
    with api() as client:
        detail = _detail(client.post("/api/jobs", content=text.encode(), headers={"content-type": "application/json"}))
        assert any(d["loc"][:4] == ["body", "stations", 0, "name"] for d in detail), detail
        form = {"data": {"case": text}, "files": {"measurements": ("m.csv", GOOD_CSV, "text/csv")}}
        detail = _detail(client.post("/api/identify", **form))
        assert detail[0]["loc"][:5] == ["body", "case", "stations", 0, "name"] and "\\ud800" in detail[0]["msg"]
        # A surrogate in a refused value of another kind: quoted escaped, the body still UTF-8.
        case = _identify_case(small_case)
        case["vehicles"][0]["kind"] = "KIND"
        text = json.dumps(case).replace("KIND", "\\udfff")
        assert _detail(client.post("/api/identify", data={"case": text},
                                   files={"measurements": ("m.csv", GOOD_CSV, "text/csv")}))
        assert client.get("/api/jobs").json()["total"] == 0


@pytest.mark.parametrize("path", ["/api/identify", "/api/calibrations/records"])
def test_a_5000_digit_integer_in_the_case_text_is_422(api, small_case, path):
    text = json.dumps(_identify_case(small_case)).replace('"mass": 5000.0', '"mass": ' + "7" * 5000)
    assert "7" * 5000 in text
    with api() as client:
        detail = _detail(client.post(path, data={"case": text}, files={"measurements": ("m.csv", GOOD_CSV, "text/csv")}))
        assert detail[0]["loc"] == ["body", "case"] and "too many digits" in detail[0]["msg"]
        assert "set_int_max_str_digits" not in json.dumps(detail)


@pytest.mark.parametrize("name, content, words", [
    ("g.npz", b"PK\x03\x04garbage", "cannot be read as NPZ"),
    ("t.npz", b"", "NPZ"),
    ("deep.json", b"[" * 100_000 + b"]" * 100_000, "nested too deeply"),
])
def test_a_damaged_modes_upload_is_422(api, name, content, words, tmp_path):
    with api() as client:
        detail = _detail(client.post("/api/modes", files={"file": (name, content)}))
        assert detail[0]["loc"] == ["body", "file"] and words in detail[0]["msg"], detail
        assert not (tmp_path / "modes" / name).exists()
        assert [p.name for p in (tmp_path / "modes").iterdir()] == []  # no temporary file left


# -- numbers a bridge cannot have -----------------------------------------------------------------
@pytest.mark.parametrize("bridge, field, words", [
    ({"density": 2e-236}, "density", "greater than or equal to 10"),
    ({"elastic_modulus": 1e308}, "elastic_modulus", "less than or equal to 10000000000000"),
    ({"elastic_modulus": 3e-300}, "elastic_modulus", "greater than or equal to 1000000"),
    ({"kind": "beam", "length": 1.4e-45, "flexural_rigidity": 1e9, "mass_per_length": 1e3}, "length",
     "greater than or equal to 0.1"),
    ({"kind": "beam", "length": 20.0, "flexural_rigidity": 1e-300, "mass_per_length": 1e3}, "flexural_rigidity",
     "greater than or equal to 100"),
    ({"thickness": 1e-200}, "thickness", "greater than or equal to 0.01"),
    ({"length": 500.0, "width": 0.2}, "width", "plausible range"),
    ({"mesh": {"nx": 2, "ny": 40}}, "mesh", "plausible range"),
    ({"kind": "beam", "length": 20.0, "flexural_rigidity": 1e14, "mass_per_length": 1e3, "bearing_stiffness": 1e3},
     "bearing_stiffness", "plausible range"),
])
def test_implausible_bridges_are_422_naming_field_and_limit(api, small_case, bridge, field, words):
    base = small_case()["bridge"]
    body = dict(bridge) if bridge.get("kind") == "beam" else dict(base, **bridge)
    with api() as client:
        for path, payload in (("/api/bridges/modes", {"bridge": body}),
                              ("/api/bridges/influence", {"bridge": body, "station": {"name": "S", "x": 1.0}}),
                              ("/api/jobs", dict(small_case(), bridge=body))):
            detail = _detail(client.post(path, json=payload))
            hit = [d for d in detail if d["loc"][:3] == ["body", "bridge", field]]
            assert hit and words in hit[0]["msg"], (path, detail)
        assert client.get("/api/jobs").json()["total"] == 0


@pytest.mark.parametrize("edit, loc", [
    (lambda c: c["vehicles"][0].update(mass=1e300), ["body", "vehicles", 0, "mass"]),
    (lambda c: c["vehicles"][0].update(stiffness=1e-200), ["body", "vehicles", 0, "stiffness"]),
    (lambda c: c["vehicles"][0].update(damping=1e200), ["body", "vehicles", 0, "damping"]),
    (lambda c: c["vehicles"][0].update(speed=1e-200), ["body", "vehicles", 0, "speed"]),
    (lambda c: c["vehicles"][0].update(lateral_position=1e200), ["body", "vehicles", 0, "lateral_position"]),
    (lambda c: c["vehicles"].__setitem__(0, {"kind": "truck", "speed": 10.0, "lateral_position": 4.0,
                                             "axle_spacings": [4.2, 1e-100]}),
     ["body", "vehicles", 0, "axle_spacings", 1]),
    (lambda c: c["vehicles"].__setitem__(0, {"kind": "truck", "speed": 10.0, "lateral_position": 4.0,
                                             "tyre_stiffness": [1.75e6, 3.5e6, 1e300]}),
     ["body", "vehicles", 0, "tyre_stiffness", 2]),
    (lambda c: c["vehicles"].__setitem__(0, {"kind": "force", "speed": 10.0, "lateral_position": 4.0,
                                             "load": 1e-300}), ["body", "vehicles", 0, "load"]),
    (lambda c: c["solver"].update(contact_patch={"length": 1e-200, "width": 0.5}),
     ["body", "solver", "contact_patch", "length"]),
    (lambda c: c["road"].update(profile={"x": [0.0, 1.0], "elevation": [0.0, 1e300]}),
     ["body", "road", "profile", "elevation", 1]),
    (lambda c: c["identification"].update(regularization=1e300), ["body", "identification", "regularization"]),
])
def test_implausible_vehicles_and_crossings_are_422(api, small_case, edit, loc):
    case = small_case()
    edit(case)
    with api() as client:
        detail = _detail(client.post("/api/jobs", json=case))
        hit = [d for d in detail if d["loc"][:len(loc)] == loc]
        assert hit and re.search(r"(greater|less) than", hit[0]["msg"]), detail


def test_bounds_are_in_the_openapi_document_and_the_docs(api):
    with api() as client:
        schemas = client.get("/openapi.json").json()["components"]["schemas"]
    plate = schemas["PlateBridge"]["properties"]
    assert plate["elastic_modulus"]["minimum"] == 1e6 and plate["elastic_modulus"]["maximum"] == 1e13
    assert plate["density"]["minimum"] == 10 and "1e6 ≤ x ≤ 1e13 Pa" in plate["elastic_modulus"]["description"]
    sdof = schemas["SDOFVehicle"]["properties"]
    assert sdof["mass"]["maximum"] == LIMITS["vehicle_mass"].hi and sdof["speed"]["minimum"] == LIMITS["speed"].lo
    # docs/case-file.md's Bounds section lists every bound with the text the schema uses.
    text = DOCS.read_text(encoding="utf-8")
    section = text[text.index("## Bounds"):text.index("## Errors")]
    for name, bound in {**LIMITS, **RATIOS}.items():
        row = next((line for line in section.splitlines() if f"| `{name}` |" in line), None)
        assert row is not None and row.rstrip().endswith(f"| {bound.text()} |"), (name, row)


def test_every_preset_and_the_baseline_corners_are_inside_the_bounds(small_case):
    from core import modal_model, presets

    from app.schemas import CaseSchema, PlateBridgeSchema

    for name in presets.names():
        CaseSchema.model_validate(presets.preset(name))
    # The extreme corners of a plate's own bounds still give finite positive frequencies.
    for e in (LIMITS["elastic_modulus"].lo, LIMITS["elastic_modulus"].hi):
        for rho in (LIMITS["density"].lo, LIMITS["density"].hi):
            for t in (LIMITS["thickness"].lo, LIMITS["thickness"].hi):
                bridge = dict(small_case()["bridge"], elastic_modulus=e, density=rho, thickness=t, n_modes=3,
                              mesh={"nx": 6, "ny": 4})
                freqs = modal_model(PlateBridgeSchema.model_validate(bridge).to_core()).frequencies_hz
                assert all(f > 0 for f in freqs), (e, rho, t, freqs)


# -- faults on disk -------------------------------------------------------------------------------
def _successful(client, kind: str, params: dict) -> str:
    """A job record stored as finished successfully (its files are the test's to write)."""
    store = client.app.state.service.store
    job = store.create(kind, params)
    assert store.finish(job.id, "successful", "done", summary={})
    return job.id


def test_a_rerun_whose_records_are_gone_is_404(api, small_case, wait_job, tmp_path):
    with api() as client:
        resp = client.post("/api/identify", data={"case": json.dumps(_identify_case(small_case))},
                           files={"measurements": ("m.csv", GOOD_CSV, "text/csv")})
        assert resp.status_code == 201, resp.text
        job = wait_job(client, resp.json()["id"])
        (tmp_path / "jobs" / job["id"] / "measurements.csv").unlink()
        resp = client.post(f"/api/jobs/{job['id']}/rerun")
        assert resp.status_code == 404 and "measurements.csv" in resp.json()["detail"]
        assert str(tmp_path) not in resp.text
        assert client.get("/api/jobs").json()["total"] == 1


@pytest.mark.parametrize("content", [None, b"{not json", b"[1, 2]", b"\xff\xfe"], ids=["missing", "corrupt", "a-list",
                                                                                     "not-utf8"])
def test_saving_a_calibration_whose_result_is_missing_or_corrupt_is_404(api, tmp_path, content):
    with api() as client:
        job_id = _successful(client, "calibrate", {"case": {}, "measured": False})
        if content is not None:
            (tmp_path / "jobs" / job_id).mkdir(parents=True)
            (tmp_path / "jobs" / job_id / "result.json").write_bytes(content)
        resp = client.post(f"/api/models/from-job/{job_id}")
        if content == b"[1, 2]":  # JSON, but no calibrated model file
            assert resp.status_code == 409, resp.text
        else:
            assert resp.status_code == 404 and "missing or damaged" in resp.json()["detail"], resp.text
        assert not (tmp_path / "models").exists() or not any((tmp_path / "models").iterdir())


def test_csv_of_a_corrupt_result_npz_is_404(api, tmp_path):
    with api() as client:
        job_id = _successful(client, "simulate", {"case": {}})
        directory = tmp_path / "jobs" / job_id
        directory.mkdir(parents=True)
        (directory / "result.json").write_text("{}")
        for damaged in (b"PK\x03\x04garbage", b"", b"\x93NUMPY garbage"):
            (directory / "result.npz").write_bytes(damaged)
            resp = client.get(f"/api/jobs/{job_id}/result", params={"format": "csv"})
            assert resp.status_code == 404 and "damaged" in resp.json()["detail"], resp.text


def test_error_texts_are_clean():
    from app.errors import Redactor

    redact = Redactor(Path("/srv/axleload-data"))
    assert redact("must name a file inside the service's modes directory (<data_dir>/modes), relative to it") \
        == "must name a file inside the service's modes directory (<data_dir>/modes), relative to it"
    assert redact("x: got np.float64(0.25) at np.int64(3)") == "x: got 0.25 at 3"
    assert redact("Exceeds the limit (4300 digits) for integer string conversion: value has 5000 digits; use "
                  "sys.set_int_max_str_digits() to increase the limit") == \
        "Exceeds the limit (4300 digits) for integer string conversion: value has 5000 digits"
    assert redact("cannot read /srv/axleload-data/modes/m.json nor /etc/passwd") == \
        "cannot read modes/m.json nor <path>"
    assert redact("bad \ud800 name").encode("utf-8")


def test_copying_the_case_does_not_change_it(small_case):
    # (a guard for the helpers above: every request gets its own copy of the preset)
    case = small_case()
    assert copy.deepcopy(case) == small_case()


# -- measurements CSV cells -----------------------------------------------------------------------
@pytest.mark.parametrize("cell, words", [
    ("\uff11", "ASCII decimal numbers only"), ("1_000", "ASCII decimal numbers only"),
    ("\u0661", "ASCII decimal numbers only"), ("1e-320", "subnormal"),
])
def test_csv_cells_are_parsed_strictly(api, small_case, cell, words):
    text = "time [s],S5.deflection [m]\n0,0\n0.001,1e-5\n0.002," + cell + "\n0.003,1e-5\n"
    with api() as client:
        for path in ("/api/identify", "/api/calibrations/records"):
            detail = _detail(client.post(path, data={"case": json.dumps(_identify_case(small_case))},
                                         files={"measurements": ("m.csv", text.encode(), "text/csv")}))
            assert detail[0]["loc"] == ["body", "measurements"], detail
            msg = detail[0]["msg"]
            assert words in msg and "row 4" in msg and "S5.deflection" in msg, msg
        assert client.get("/api/jobs").json()["total"] == 0


def test_a_column_of_an_unknown_station_is_refused_at_submission(api, small_case):
    text = "time [s],S5.deflection [m],S9.deflection [m]\n" + "".join(f"{i * 0.001!r},0,0\n" for i in range(5))
    with api() as client:
        detail = _detail(client.post("/api/identify", data={"case": json.dumps(_identify_case(small_case))},
                                     files={"measurements": ("m.csv", text.encode(), "text/csv")}))
        assert detail[0]["loc"] == ["body", "measurements"] and "S9" in detail[0]["msg"], detail
        assert client.get("/api/jobs").json()["total"] == 0


def test_true_false_or_text_inside_a_list_of_numbers_is_422(api, small_case):
    beam = {"kind": "beam", "length": 0.1, "flexural_rigidity": 100.0, "mass_per_length": 1.0,
            "bearing_stiffness": 1000.0, "support_rotational_stiffness": [False, 0.0]}  # (schemathesis found it)
    truck = {"kind": "truck", "speed": 10.0, "lateral_position": 4.0, "tyre_stiffness": [1.75e6, True, "3.5e6"]}
    with api() as client:
        detail = _detail(client.post("/api/bridges/modes", json={"bridge": beam}))
        assert detail[0]["loc"][:3] == ["body", "bridge", "support_rotational_stiffness"], detail
        detail = _detail(client.post("/api/jobs", json=dict(small_case(), vehicles=[truck])))
        assert any(d["loc"][:4] == ["body", "vehicles", 0, "tyre_stiffness"] for d in detail), detail
