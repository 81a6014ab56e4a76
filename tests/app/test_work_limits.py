"""The service's work limits on every job kind that simulates, the disk budget on the files a job writes itself
(the engine's record, the views, a study's partial result, a weighing in windows), and Table 2's cost stated at
submission (issue 20)."""
from __future__ import annotations

import pytest

#: A work limit (steps × modes × wheel contacts) every simulation of these jobs is over, and their costing at
#: submission is not: the plate's RK4 sub-steps at 0.05 s (known once its modes are solved), a stream's
#: segments, a study's calibration crossings (neither costed by steps before they run).
TIGHT_WORK = 2000


def _coarse(case: dict) -> dict:
    case["solver"].update(time_step=0.05, integrator="rk4")
    return case


def _fails_on_the_time_step(done: dict) -> None:
    assert done["status"] == "failed", done
    assert done["error"].startswith("solver.time_step: "), done["error"]
    assert "work limit of 2,000" in done["error"] and "Traceback" not in done["error"], done["error"]


def test_a_calibration_is_held_to_the_service_s_work_limit(api, small_case, wait_job):
    # (was: held only by the solver's own 6e7 units: the calibration ran, successful)
    with api(max_workers=1, max_solver_work=TIGHT_WORK) as client:
        resp = client.post("/api/calibrations", json=_coarse(small_case()))
        assert resp.status_code == 201, resp.text
        _fails_on_the_time_step(wait_job(client, resp.json()["id"], timeout=120))


def test_a_beam_calibration_over_the_limits_is_refused_at_submission(api, small_case):
    # A beam's modes are a closed form: RK4's sub-steps are counted before the job is queued, as a simulation's.
    case = small_case()
    length = case["bridge"]["length"]
    # EI 1e9 N·m², 1000 kg/m, 30 modes: ω·dt in the hundreds at dt = 0.01 s, hundreds of sub-steps a step
    case["bridge"] = {"kind": "beam", "length": length, "flexural_rigidity": 1e9, "mass_per_length": 1000.0,
                      "n_modes": 30}
    case["solver"].update(time_step=0.01, integrator="rk4")
    for station in case["stations"]:
        station.pop("y", None)
    with api(max_workers=1, max_time_steps=20_000) as client:
        resp = client.post("/api/calibrations", json=case)
        assert resp.status_code == 422, resp.text
        detail = resp.json()["detail"][0]
        assert detail["loc"] == ["body", "solver", "time_step"], detail
        assert "sub-steps per step" in detail["msg"] and "exceed the limit of 20,000" in detail["msg"], detail
        assert client.get("/api/jobs").json()["total"] == 0


@pytest.mark.parametrize("executor", ["inline", "process"])
def test_a_stream_is_held_to_the_service_s_work_limit(api, wait_job, executor):
    from core import presets

    with api(executor=executor, max_workers=1, max_solver_work=TIGHT_WORK) as client:
        resp = client.post("/api/streams", json={"case": presets.preset("wim"), "duration": 5.0, "seed": 1})
        assert resp.status_code == 201, resp.text
        _fails_on_the_time_step(wait_job(client, resp.json()["id"], timeout=120))


def test_a_stream_study_is_held_to_the_service_s_work_limit(api, wait_job):
    with api(max_workers=1, max_solver_work=TIGHT_WORK) as client:
        resp = client.post("/api/streams/study", json={"duration": 10.0})
        assert resp.status_code == 201, resp.text
        _fails_on_the_time_step(wait_job(client, resp.json()["id"], timeout=120))


def test_a_study_is_held_to_the_service_s_work_limit(api, wait_job):
    with api(max_workers=1, max_solver_work=TIGHT_WORK) as client:
        resp = client.post("/api/studies", json={"trucks": 2})
        assert resp.status_code == 201, resp.text
        _fails_on_the_time_step(wait_job(client, resp.json()["id"], timeout=120))


def test_the_limits_reach_every_kind_s_solver_settings():
    from app.budget import Limits
    from app.jobs.simulation import bounded_solver
    from core import SolverSettings

    limits = Limits(max_time_steps=1234, max_solver_work=5678, max_result_values=1, max_plate_dof_modes=1,
                    max_grid_values=1)
    held = bounded_solver(SolverSettings(time_step_s=0.002), limits.as_dict())
    assert (held.max_time_steps, held.max_work, held.time_step_s) == (1234, 5678, 0.002)
    assert bounded_solver(SolverSettings(), None) == SolverSettings()


# -- the disk budget on what a job writes itself ----------------------------------------------------
def _left(tmp_path, job_id: str) -> list[str]:
    directory = tmp_path / "jobs" / job_id
    return sorted(p.name for p in directory.iterdir()) if directory.exists() else []


@pytest.mark.parametrize("executor", ["inline", "process"])
def test_a_stream_s_record_is_counted_as_soon_as_it_is_written(api, wait_job, tmp_path, monkeypatch, executor):
    from app import budget
    from core import presets

    monkeypatch.setattr(budget, "stream_output_bytes", lambda case, duration, fmt: 100_000)  # (in the service)
    with api(executor=executor, max_workers=1, max_data_bytes=200_000_000) as client:
        resp = client.post("/api/streams", json={"case": presets.preset("wim"), "duration": 5.0, "seed": 1})
        assert resp.status_code == 201, resp.text
        done = wait_job(client, resp.json()["id"], timeout=300)
        assert done["status"] == "failed", done
        # Refused once the record was closed (was: its forces and truth written too, all counted at the result write).
        assert "outgrew its estimate: its record brought" in done["error"], done["error"]
        assert "AXLELOAD_MAX_DATA_BYTES" in done["error"]
        assert _left(tmp_path, done["id"]) == []


def test_a_study_s_writes_are_held_to_its_estimate(api, wait_job, tmp_path, monkeypatch):
    from app.jobs.study import Study

    # (was: the study's thread wrote its partial and final results unchecked: successful whatever its estimate)
    monkeypatch.setattr(Study, "output_bytes", lambda self, params: 2_000)
    with api(max_workers=1, max_data_bytes=200_000_000) as client:
        resp = client.post("/api/studies", json={"trucks": 2})
        assert resp.status_code == 201, resp.text
        done = wait_job(client, resp.json()["id"], timeout=300)
        assert done["status"] == "failed", done
        assert "outgrew its estimate" in done["error"] and "AXLELOAD_MAX_DATA_BYTES" in done["error"], done["error"]
        assert _left(tmp_path, done["id"]) == []  # no partial result kept either
        assert client.get(f"/api/jobs/{done['id']}/result").status_code in (404, 409)


def test_a_weighing_in_windows_is_held_to_its_estimate(api, wait_job, tmp_path, monkeypatch):
    from app.jobs.wim import Weighing
    from core import presets

    wim = presets.preset("wim")
    with api(max_workers=2, max_data_bytes=200_000_000) as client:
        stream = client.post("/api/streams", json={"case": wim, "duration": 20.0, "seed": 1}).json()["id"]
        assert wait_job(client, stream, timeout=300)["status"] == "successful"
        # (was: the windows' thread wrote the vehicle table, report, forces and timeline unchecked)
        monkeypatch.setattr(Weighing, "record_bytes", staticmethod(lambda case, duration_s, upload=0: 2_000))
        resp = client.post("/api/wim", json={"case": wim, "stream": stream, "options": {"window": 4.0,
                                                                                          "overlap": 1.0}})
        assert resp.status_code == 201, resp.text
        done = wait_job(client, resp.json()["id"], timeout=300)
        assert done["status"] == "failed", done
        assert "outgrew its estimate" in done["error"] and "AXLELOAD_MAX_DATA_BYTES" in done["error"], done["error"]
        assert _left(tmp_path, done["id"]) == []


# -- Table 2's cost -----------------------------------------------------------------------------------
def test_a_field_table2_over_its_run_limit_is_a_422_stating_its_cost(api):
    with api(max_workers=1) as client:
        resp = client.post("/api/reproductions/table2", json={"setting": "field", "seeds": list(range(1, 21))})
        assert resp.status_code == 422, resp.text
        detail = resp.json()["detail"][0]
        assert detail["loc"][-1] == "seeds", detail
        assert "15 presets × 20 seeds = 300 runs" in detail["msg"] and "65 min" in detail["msg"], detail
        assert "AXLELOAD_MAX_TABLE2_RUNS" in detail["msg"] and "of 100 runs" in detail["msg"], detail
    with api(max_workers=1, max_table2_runs=3) as client:
        resp = client.post("/api/reproductions/table2", json={"setting": "field", "seeds": [6, 7],
                                                               "presets": ["baseline", "noise-10"]})
        assert resp.status_code == 422 and "2 presets × 2 seeds = 4 runs" in resp.text, resp.text
        assert client.get("/api/jobs").json()["total"] == 0


@pytest.mark.parametrize(("n_seeds", "presets", "refused"), [(5, None, False), (6, None, False), (7, None, True),
                                                             (20, ["baseline"] * 5, False)])
def test_the_default_field_table2_fits_its_limit(n_seeds, presets, refused):
    from app.errors import InputError
    from app.jobs.table2 import check_field_runs

    if refused:
        with pytest.raises(InputError):
            check_field_runs(n_seeds, presets, 100)
    else:
        check_field_runs(n_seeds, presets, 100)  # 15 × 5 (the default seeds) = 75, 15 × 6 = 90, 5 × 20 = 100
