"""Table 2 over the API in both settings (``POST /api/reproductions/table2``, ``setting``): the field
setting (realistic setting 2, as ``axleload reproduce table2 --setting field``) run on the worker with
the smallest options the job allows (one preset, one seed), and bad settings refused naming the field."""
from __future__ import annotations

import pytest

from app.schemas.requests import TABLE2_DEFAULT_SEEDS, Table2RequestSchema

URL = "/api/reproductions/table2"


def _refusal(resp, field: str) -> str:
    assert resp.status_code == 422, resp.text
    detail = resp.json()["detail"]
    assert detail[0]["loc"][-1] == field, detail
    return detail[0]["msg"]


def test_a_field_table2_job_runs_the_preset_before_and_after_calibration(api, wait_job):
    with api() as client:
        resp = client.post(URL, json={"setting": "field", "seeds": [6], "presets": ["baseline"]})
        assert resp.status_code == 201, resp.text
        job = resp.json()
        assert job["kind"] == "table2"
        done = wait_job(client, job["id"], timeout=300)
        assert done["status"] == "successful", done
        table = client.get(f"/api/jobs/{job['id']}/result").json()
        assert client.get(f"/api/jobs/{job['id']}/case").json() == {"seeds": [6], "setting": "field",
                                                                    "presets": ["baseline"]}
        # A rerun runs the same setting, presets and seeds: the same numbers.
        again = client.post(f"/api/jobs/{job['id']}/rerun")
        assert again.status_code == 201, again.text
        assert wait_job(client, again.json()["id"], timeout=300)["status"] == "successful"
        rerun = client.get(f"/api/jobs/{again.json()['id']}/result").json()
    assert table["setting"] == "field" and table["seeds"] == [6]
    rows = table["rows"]
    assert {r["id"] for r in rows} == {"baseline"} and [r["axle"] for r in rows] == [0]
    row = rows[0]
    assert row["response"] == "deflection"
    for key in ("before_crossing", "scale_crossing", "shape_crossing", "shape_paper"):
        assert len(row[f"{key}_percent_per_seed"]) == 1 and row[f"{key}_percent"] >= 0.0
    # The nominal pinned slab is far from the partly fixed truth; the calibrations bring it closer.
    assert row["shape_crossing_percent"] < row["scale_crossing_percent"] < row["before_crossing_percent"], row
    (calibration,) = row["calibration_per_seed"]
    assert 0.0 < calibration["shape"]["update"]["moment_reduction"] < 0.5
    assert rerun["setting"] == "field" and rerun["seeds"] == [6]
    assert rerun["rows"] == rows


@pytest.mark.parametrize("setting", ["realistic", "Field", "", 2])
def test_a_bad_setting_is_a_422_naming_the_field(api, setting):
    with api() as client:
        msg = _refusal(client.post(URL, json={"setting": setting, "seeds": [1]}), "setting")
        assert "'paper'" in msg and "'field'" in msg, msg
        assert client.get("/api/jobs").json()["total"] == 0


def test_presets_are_the_field_settings_and_must_exist(api):
    with api() as client:
        msg = _refusal(client.post(URL, json={"seeds": [1], "presets": ["baseline"]}), "presets")
        assert "only the field setting" in msg, msg
        msg = _refusal(client.post(URL, json={"setting": "field", "seeds": [6], "presets": ["base"]}), "presets")
        assert "no preset 'base'" in msg and "baseline" in msg, msg
        msg = _refusal(client.post(URL, json={"setting": "field", "presets": ["baseline", "baseline"]}), "presets")
        assert "at most once" in msg, msg
        assert client.get("/api/jobs").json()["total"] == 0


def test_omitted_seeds_are_the_settings_own_as_the_cli():
    from core import table2

    assert TABLE2_DEFAULT_SEEDS == {"paper": tuple(table2.DEFAULT_SEEDS), "field": tuple(table2.FIELD_SEEDS)}
    assert Table2RequestSchema().resolved_seeds() == [1, 2, 3, 4, 5]
    assert Table2RequestSchema(setting="field").resolved_seeds() == [6, 7, 8, 9, 10]
    assert Table2RequestSchema(setting="field", seeds=[3]).resolved_seeds() == [3]


def test_the_openapi_document_states_the_settings(api):
    with api() as client:
        schemas = client.get("/openapi.json").json()["components"]["schemas"]
    (name,) = [n for n, s in schemas.items() if "presets" in s.get("properties", {})
               and "setting" in s.get("properties", {})]
    setting = schemas[name]["properties"]["setting"]
    assert setting["enum"] == ["paper", "field"] and setting["default"] == "paper"
