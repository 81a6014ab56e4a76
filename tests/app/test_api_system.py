"""Health, presets, bridge modes and influence surfaces, and the OpenAPI schema."""
from __future__ import annotations

import numpy as np
import pytest

from core import __version__, presets


def test_health(api):
    with api() as client:
        health = client.get("/api/health").json()
        disk = health.pop("disk")
        assert health == {"status": "ok", "version": __version__, "executor": "inline"}
        # The data directory's use and its file system's free space (no budget set).
        assert disk["budget_bytes"] is None and disk["budget_used"] is None and disk["held_bytes"] == 0
        assert disk["data_bytes"] > 0 and disk["free_bytes"] > 0


def test_presets(api):
    with api() as client:
        listing = client.get("/api/presets").json()
        assert len(listing) == 16
        assert [p["name"] for p in listing] == presets.names() + ["field-realistic"]
        assert listing[0] == {"name": "baseline", "description": presets.describe("baseline"),
                              "href": "/api/presets/baseline"}
        baseline = client.get("/api/presets/baseline").json()
        assert baseline == presets.preset("baseline")
        assert baseline["bridge"]["kind"] == "plate" and baseline["identification"]["stations"] == ["S5"]
        two = client.get(listing[-2]["href"]).json()
        assert len(two["vehicles"]) == 2
        field = client.get(listing[-1]["href"]).json()
        assert field == presets.preset("field-realistic")
        assert field["identification"]["model"]["calibration"]["vehicles"][0]["kind"] == "truck"
        assert field["identification"]["kinematics"]["source"] == "detectors"
        assert client.get("/api/presets/nope").status_code == 404


def test_modes_on_a_grid(api, small_case):
    bridge = small_case()["bridge"]
    with api() as client:
        resp = client.post("/api/bridges/modes", json={"bridge": bridge, "grid": {"nx": 13, "ny": 9}})
        assert resp.status_code == 200, resp.text
        modes = resp.json()
        freqs = modes["frequencies_hz"]
        assert len(freqs) == 8 and freqs == sorted(freqs) and freqs[0] == pytest.approx(9.06, rel=0.02)
        shapes = np.asarray(modes["shapes"])
        assert shapes.shape == (8, 9, 13)
        assert modes["x"][0] == 0.0 and modes["x"][-1] == 12.0 and modes["y"][-1] == 8.0
        assert np.allclose(shapes[:, :, 0], 0.0, atol=1e-9) and np.allclose(shapes[:, :, -1], 0.0, atol=1e-9)
        assert np.abs(shapes[0]).max() > 0
        # The same bridge again comes from the modes cache: same numbers.
        assert client.post("/api/bridges/modes", json={"bridge": bridge, "grid": {"nx": 13, "ny": 9}}).json() == modes
        _bad = client.post("/api/bridges/modes", json={"bridge": dict(bridge, n_modes=0)})
        assert _bad.status_code == 422 and ["body", "bridge", "n_modes"] in [e["loc"] for e in
                                                                                    _bad.json()["detail"]]


def test_influence_surface(api, small_case):
    bridge = small_case()["bridge"]
    with api() as client:
        resp = client.post("/api/bridges/influence", json={
            "bridge": bridge, "station": {"name": "S5", "x": 6.0, "y": 4.0}, "grid": {"nx": 25, "ny": 17}})
        assert resp.status_code == 200, resp.text
        surface = resp.json()
        values = np.asarray(surface["values"])
        assert values.shape == (17, 25) and np.isfinite(values).all()
        assert len(surface["x"]) == 25 and len(surface["y"]) == 17
        # A unit load deflects the deck most near the station itself, none at the supports.
        i, j = np.unravel_index(np.argmax(values), values.shape)
        assert abs(surface["x"][j] - 6.0) <= 1.0 and abs(surface["y"][i] - 4.0) <= 1.5
        assert np.allclose(values[:, 0], 0.0, atol=1e-12 + 1e-6 * values.max())

        off = client.post("/api/bridges/influence", json={"bridge": bridge, "station": {"name": "X", "x": 20.0}})
        assert off.status_code == 422
        assert any("station" in e["loc"] for e in off.json()["detail"])
        assert "off the deck" in off.json()["detail"][0]["msg"]


def test_openapi_documents_the_case_schema_with_units(api):
    with api() as client:
        spec = client.get("/openapi.json").json()
    schemas = spec["components"]["schemas"]
    assert {"Case", "Sweep", "Job", "JobPage", "PlateBridge", "SDOFVehicle", "Solver"} <= set(schemas)
    assert set(schemas["Case"]["properties"]) >= {"bridge", "vehicles", "road", "stations", "solver",
                                                  "identification"}
    plate = schemas["PlateBridge"]["properties"]
    assert "(m)" in plate["length"]["description"] and "(m)" in plate["thickness"]["description"]
    assert "(Pa)" in plate["elastic_modulus"]["description"]
    assert "(s)" in schemas["Solver"]["properties"]["time_step"]["description"]
    assert "(m/s)" in schemas["SDOFVehicle"]["properties"]["speed"]["description"]
    assert "(kg)" in schemas["SDOFVehicle"]["properties"]["mass"]["description"]
    paths = spec["paths"]
    assert {"/api/jobs", "/api/jobs/{job_id}", "/api/jobs/{job_id}/result", "/api/sweeps", "/api/identify",
            "/api/bridges/modes", "/api/bridges/influence", "/api/health", "/api/presets"} <= set(paths)
    body = paths["/api/jobs"]["post"]["requestBody"]["content"]["application/json"]["schema"]
    assert body["$ref"].endswith("/Case")


def test_job_case_endpoint_and_clean_error_locations(api, small_case, wait_job):
    with api() as client:
        case = small_case()
        job = client.post("/api/jobs", json=case).json()
        assert wait_job(client, job["id"])["status"] == "successful"
        stored = client.get(f"/api/jobs/{job['id']}/case").json()
        assert stored["vehicles"][0]["speed"] == case["vehicles"][0]["speed"]
        result = client.get(f"/api/jobs/{job['id']}/result").json()
        assert result["bridge"] == {"length": 12.0, "width": 8.0}
        bad = small_case()
        bad["vehicles"][0]["mass"] = -1.0
        locs = [d["loc"] for d in client.post("/api/jobs", json=bad).json()["detail"]]
        assert ["body", "vehicles", 0, "mass"] in locs  # no union tag ("sdof") in the path
