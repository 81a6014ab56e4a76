"""What used to be a failed job is known at submission: a 422 naming the field, or (RK4 too coarse) a run.

A crossing of a deck the case states (beam, plate) is checked as the engine checks it before a run:
wheels within a plate's width (the schema, since an identification of measured records checks it too),
a vehicle that starts beyond the deck or stops on it (``POST /api/jobs``: a measured record's vehicle may
stop). A time step too coarse for RK4 runs in sub-steps, held to the service's limits.
"""
from __future__ import annotations

import pytest

from app.schemas import CaseSchema


def _loc(resp) -> tuple[list, str]:
    assert resp.status_code == 422, resp.text
    first = resp.json()["detail"][0]
    return first["loc"], first["msg"]


@pytest.mark.parametrize("edit, field, words", [
    pytest.param({"lateral_position": 8.5}, "lateral_position", "leave the deck width 0..8 m", id="off-the-width"),
    pytest.param({"lateral_position": -0.5}, "lateral_position", "leave the deck width", id="negative-y"),
    pytest.param({"acceleration": -10.0}, "acceleration", "stops before its last axle", id="stops-on-the-deck"),
    pytest.param({"start_position": 30.0}, "start_position", "starts beyond the bridge", id="starts-beyond"),
])
def test_a_crossing_that_cannot_run_is_a_422_at_submission(api, small_case, edit, field, words):
    case = small_case()
    case["vehicles"][0].update(edit)
    with api() as client:
        loc, msg = _loc(client.post("/api/jobs", json=case))
        assert [str(p) for p in loc] == ["body", "vehicles", "0", field], loc
        assert words in msg
        assert client.get("/api/jobs").json()["total"] == 0  # no job stored


def test_the_same_checks_pass_a_crossing_that_runs(small_case):
    case = small_case()
    case["vehicles"][0].update(lateral_position=7.9, acceleration=-1.0)  # 10 m/s stops after 50 m: off the deck
    CaseSchema.model_validate(case)
    # a beam has no width: any lateral position is a line load's
    beam = {"kind": "beam", "length": 10.0, "flexural_rigidity": 1e9, "mass_per_length": 1000.0, "n_modes": 2}
    CaseSchema.model_validate(dict(case, bridge=beam, stations=[], identification=None,
                                   vehicles=[dict(case["vehicles"][0], lateral_position=50.0)]))


def test_a_stopping_vehicle_is_refused_for_a_simulation_only():
    # The schema leaves it to the simulation: an identification of measured records may have a vehicle stop.
    beam = {"kind": "beam", "length": 10.0, "flexural_rigidity": 1e9, "mass_per_length": 1000.0, "n_modes": 2}
    CaseSchema.model_validate({"bridge": beam, "vehicles": [{"kind": "force", "load": 1e4, "speed": 1.0,
                                                             "acceleration": -1.0}]})


def test_rk4_too_coarse_runs_in_sub_steps_and_keeps_its_time_axis(api, small_case, wait_job):
    case = small_case()
    case["solver"]["time_step"] = 0.05  # 12 sub-steps per step for the plate's 8 modes
    with api() as client:
        job = client.post("/api/jobs", json=case)
        assert job.status_code == 201, job.text
        done = wait_job(client, job.json()["id"])
        assert done["status"] == "successful", done["error"]
        result = client.get(f"/api/jobs/{done['id']}/result").json()
        assert result["rk4_substeps"] == 12
        times = result["time"]
        assert times[1] - times[0] == pytest.approx(0.05) and len(times) == 45


def _fast_beam_case(n_modes: int) -> dict:
    # 10 m beam, EI 1e9 N·m², 1000 kg/m: ω_n = (nπ/L)²·√(EI/μ) ≈ 98.7·n² rad/s; 1 s crossing at 10 m/s
    beam = {"kind": "beam", "length": 10.0, "flexural_rigidity": 1e9, "mass_per_length": 1000.0, "n_modes": n_modes}
    return {"bridge": beam, "vehicles": [{"kind": "force", "load": 1e4, "speed": 10.0}],
            "stations": [{"name": "mid", "x": 5.0}], "solver": {"time_step": 0.01}}


def test_rk4_sub_steps_over_the_limit_are_a_422_for_a_closed_form_beam(api, wait_job):
    # 30 modes: ω ≈ 88 800 rad/s, ω·dt = 888 at dt = 0.01 s: 318 sub-steps × 100 steps > 20 000
    with api(max_time_steps=20_000) as client:
        loc, msg = _loc(client.post("/api/jobs", json=_fast_beam_case(30)))
        assert [str(p) for p in loc] == ["body", "solver", "time_step"]
        assert "318 sub-steps per step" in msg and "newmark" in msg and "exceed the limit of 20,000" in msg
        assert client.get("/api/jobs").json()["total"] == 0
        # 3 modes: 4 sub-steps, 400 steps: accepted and run
        job = client.post("/api/jobs", json=_fast_beam_case(3))
        assert job.status_code == 201, job.text
        done = wait_job(client, job.json()["id"])
        assert done["status"] == "successful", done["error"]
        result = client.get(f"/api/jobs/{done['id']}/result").json()
        assert result["rk4_substeps"] == 4 and len(result["time"]) == 101
        # Newmark takes none: the 30 modes run
        newmark = dict(_fast_beam_case(30), solver={"time_step": 0.01, "integrator": "newmark"})
        assert client.post("/api/jobs", json=newmark).status_code == 201
