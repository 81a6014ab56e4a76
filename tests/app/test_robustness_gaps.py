"""Robustness gaps of the service closed after issue 20: unreadable JSON bodies, shutdown on every executor,
disk estimates per kind, the budget during writes, the per-client table's bound."""
from __future__ import annotations

import json

import pytest

GOOD_CSV = b"time [s],S5.deflection [m]\n0,0\n0.001,1e-5\n0.002,2e-5\n0.003,1e-5\n"
BIG = "7" * 5000


def _json_bodies(small_case) -> list[tuple[str, str]]:
    text = json.dumps(small_case()).replace('"mass": 5000.0', '"mass": ' + BIG)
    assert BIG in text
    return [("/api/jobs", text), ("/api/sweeps", '{"base": ' + text + ', "grid": {"vehicles.0.speed": [5.0]}}'),
            ("/api/calibrations", text), ("/api/cases/resolve", text), ("/api/studies", '{"case": ' + text + '}'),
            ("/api/bridges/modes", '{"bridge": {"kind": "beam", "length": ' + BIG + '}}')]


def test_a_5000_digit_integer_in_a_json_body_is_a_422_naming_the_body_and_the_limit(api, small_case):
    with api() as client:
        for path, body in _json_bodies(small_case):
            resp = client.post(path, content=body.encode(), headers={"content-type": "application/json"})
            assert resp.status_code == 422, (path, resp.status_code, resp.text[:300])
            detail = resp.json()["detail"]
            assert detail[0]["loc"] == ["body"] and "too many digits" in detail[0]["msg"], detail
            assert "4300" in detail[0]["msg"] and "set_int_max_str_digits" not in resp.text
        assert client.get("/api/jobs").json()["total"] == 0


@pytest.mark.parametrize("path", ["/api/identify", "/api/calibrations/records"])
def test_a_5000_digit_integer_in_the_case_text_names_the_limit(api, small_case, path):
    case = small_case()
    case["identification"]["inertia"] = "none"
    text = json.dumps(case).replace('"mass": 5000.0', '"mass": ' + BIG)
    with api() as client:
        resp = client.post(path, data={"case": text}, files={"measurements": ("m.csv", GOOD_CSV, "text/csv")})
        assert resp.status_code == 422, resp.text[:300]
        detail = resp.json()["detail"]
        assert detail[0]["loc"] == ["body", "case"] and "at most 4300 digits" in detail[0]["msg"], detail
        assert "set_int_max_str_digits" not in resp.text


def test_a_json_body_nested_100000_deep_is_a_422(api):
    with api() as client:
        resp = client.post("/api/jobs", content=b"[" * 100_000 + b"]" * 100_000,
                           headers={"content-type": "application/json"})
        assert resp.status_code == 422, resp.text[:300]
        assert "nested too deeply" in resp.json()["detail"][0]["msg"]


def test_other_framework_errors_are_unchanged(api):
    with api() as client:
        resp = client.post("/api/jobs", content=b"{", headers={"content-type": "application/json"})
        assert resp.status_code == 422  # the framework's own JSON decode error
        assert client.get("/api/jobs/nope").status_code == 404
