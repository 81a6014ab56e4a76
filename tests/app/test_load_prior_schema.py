"""The whole-crossing method's vehicle-dynamics prior (``identification.load_prior``) in a case:
accepted within its bounds for method 'crossing', refused naming the field otherwise, and used."""
from __future__ import annotations

import pytest

from app.schemas import CaseSchema
from core import LOAD_PRIOR_RANGE


def _crossing(case: dict, **extra) -> dict:
    case["identification"].update(method="crossing", **extra)
    return case


def test_the_prior_reaches_the_engine_settings(small_case):
    schema = CaseSchema.model_validate(_crossing(small_case(), load_prior=0.3))
    assert schema.identification.to_core().load_prior == 0.3
    assert CaseSchema.model_validate(_crossing(small_case())).identification.to_core().load_prior is None


@pytest.mark.parametrize("extra, words", [
    pytest.param({"load_prior": LOAD_PRIOR_RANGE[0] / 2}, "greater than or equal to 0.01", id="below"),
    pytest.param({"load_prior": 11.0}, "less than or equal to 10", id="above"),
    pytest.param({"load_prior": 0.3, "method": "paper"}, "applies to method 'crossing' only", id="other-method"),
])
def test_a_bad_prior_is_a_422_naming_the_field(api, small_case, extra, words):
    case = _crossing(small_case())
    case["identification"].update(extra)
    with api() as client:
        resp = client.post("/api/jobs", json=case)
        assert resp.status_code == 422, resp.text
        detail = resp.json()["detail"][0]
        assert "identification" in [str(p) for p in detail["loc"]]
        assert "load_prior" in str(detail["loc"]) + detail["msg"] and words in detail["msg"], detail
        assert client.get("/api/jobs").json()["total"] == 0


def test_the_prior_set_in_the_case_is_used_by_the_job(api, small_case, wait_job):
    spreads = {}
    with api() as client:
        for prior in (None, 0.01):
            extra = {} if prior is None else {"load_prior": prior}
            job = client.post("/api/jobs", json=_crossing(small_case(), **extra)).json()["id"]
            assert wait_job(client, job)["status"] == "successful"
            result = client.get(f"/api/jobs/{job}/result").json()
            # null where the axle is off the span
            forces = [[f for f in a["identified_force"] if f is not None] for a in result["axles"]]
            spreads[prior] = max(max(f) - min(f) for f in forces)
    # The baseline's records are far more precise than the tightest prior (1 % of the static weight), so
    # the prior moves the forces little here (15.8 → 13.5 kN of spread); tests/core/test_load_prior.py
    # measures what it does where the records say less.
    assert spreads[0.01] < 0.95 * spreads[None], spreads
