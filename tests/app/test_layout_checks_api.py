"""The layout checks of core (core/identification/layout.py) through the web API and the command line:
the one-line accelerometer layout warned before the run (the submission's message, the form's "Before
you run", the command line's stderr before it simulates) with a bounded answer, a layout that cannot
work refused before the run naming its field and the limit (a 422, no job stored; a non-zero exit,
nothing simulated), the diagonal layout warned and its records identified without a traceback."""
import dataclasses
import json
import logging
import subprocess
import sys

from app.cli import main
from app.jobs.layout import WARNED
from app.schemas import CaseSchema
from core import run_case
from core.cases import case as case_module
from core.cases.measurements import records_from_simulation, write_records

ONE_LINE = ((3.2, 6.0), (6.0, 6.0), (8.8, 6.0))
DIAGONAL = ((3.2, 2.0), (6.0, 4.0), (8.8, 6.0))
ON_SUPPORT = ((0.0, 2.0), (0.0, 4.0), (0.0, 6.0))
TWO_AXLES = {"kind": "truck", "axle_spacings": [4.2], "unsprung_masses": [700, 1100],
             "suspension_stiffness": [730000, 1000000], "suspension_damping": [10000, 15000],
             "tyre_stiffness": [1750000, 3500000], "tyre_damping": [1000, 2000], "cg_from_front": 2.5,
             "speed": 15.0, "lateral_position": 3.0, "start_position": -1.0}


def _accelerometers(case: dict, points) -> dict:
    case["stations"] += [{"name": f"A{i + 1}", "x": x, "y": y} for i, (x, y) in enumerate(points)]
    case["identification"].update(inertia="sensors", accelerometers=["A1", "A2", "A3"])
    return case


def _result(client, wait_job, case):
    resp = client.post("/api/jobs", json=case)
    assert resp.status_code == 201, resp.text
    return wait_job(client, resp.json()["id"])


def test_one_line_accelerometers_warned_with_a_bounded_answer_through_the_api(api, small_case, wait_job):
    with api() as client:
        done = _result(client, wait_job, _accelerometers(small_case(), ONE_LINE))
        assert done["status"] == "successful", done["error"]
        result = client.get(f"/api/jobs/{done['id']}/result").json()
    warnings = result["identification"]["warnings"]
    assert any("Accelerometers A1, A2, A3 cannot tell mode 1" in w and "torsion" in w and "moved to" in w
               for w in warnings)
    assert result["axles"][0]["error_percent"] < 100.0


def test_one_line_accelerometers_warned_with_the_submission(api, small_case, wait_job):
    """The warning (modes named, the accelerometer to move and where) is the new job's message, before it runs."""
    with api() as client:
        resp = client.post("/api/jobs", json=_accelerometers(small_case(), ONE_LINE))
        assert resp.status_code == 201, resp.text
        job = resp.json()
        assert job["status"] == "accepted" and job["message"].startswith(WARNED)
        assert "cannot tell mode 1" in job["message"] and "torsion" in job["message"]
        assert "A2 moved to x = 6 m, y = 0.5 m" in job["message"]
        wait_job(client, job["id"])
        good = _accelerometers(small_case(), ((3.2, 2.0), (6.0, 2.0), (3.2, 4.0)))
        assert client.post("/api/jobs", json=good).json()["message"] == "accepted"  # a layout in use: no warning


def _refusal(resp, loc) -> str:
    assert resp.status_code == 422, resp.text
    detail = resp.json()["detail"]
    assert detail[0]["loc"][-len(loc):] == loc, detail
    return detail[0]["msg"]


def test_accelerometers_seeing_no_mode_refused_at_submission(api, small_case):
    """A 422 naming identification.accelerometers and the limit, before any job is stored."""
    with api() as client:
        msg = _refusal(client.post("/api/jobs", json=_accelerometers(small_case(), ON_SUPPORT)),
                       ["identification", "accelerometers"])
        assert "see none of the 3 lowest modes" in msg and "1e-03" in msg
        assert client.get("/api/jobs").json()["total"] == 0


def test_a_layout_not_checked_in_time_is_refused_by_the_job_before_it_simulates(api, small_case, wait_job,
                                                                                monkeypatch):
    """The plot worker too slow to answer: the job is queued, and its first stage refuses the layout."""
    import time

    from app.jobs import layout

    real = layout.layout_task

    def slow(*args, **kwargs):
        time.sleep(1.0)
        return real(*args, **kwargs)

    monkeypatch.setattr(layout, "SUBMIT_WAIT_S", 0.05)
    monkeypatch.setattr(layout, "layout_task", slow)
    with api() as client:
        resp = client.post("/api/jobs", json=_accelerometers(small_case(), ON_SUPPORT))
        assert resp.status_code == 201 and resp.json()["message"] == "accepted", resp.text
        done = wait_job(client, resp.json()["id"])
    assert done["status"] == "failed"
    assert "identification.accelerometers" in done["error"] and "see none" in done["error"]
    assert "Traceback" not in done["error"]


def _diagonal(small_case, method="moses") -> dict:
    """Seven strain gauges across mid-span, accelerometers on a diagonal, a 2-axle truck on a smooth road."""
    case = small_case()
    case["vehicles"] = [dict(TWO_AXLES)]
    case["road"] = {"roughness": "smooth"}
    case["stations"] = ([{"name": f"G{j}", "x": 6.0, "y": float(j)} for j in range(1, 8)]
                        + [{"name": f"A{i + 1}", "x": x, "y": y} for i, (x, y) in enumerate(DIAGONAL)])
    case["identification"] = {"response": "strain", "stations": [f"G{j}" for j in range(1, 8)], "method": method,
                              "inertia": "sensors", "accelerometers": ["A1", "A2", "A3"], "noise": {"level": 0.0}}
    return case


def test_diagonal_layout_warned_with_the_submission(api, small_case, wait_job):
    with api() as client:
        job = client.post("/api/jobs", json=_diagonal(small_case)).json()
        assert job["message"].startswith(WARNED) and "cannot tell mode 2" in job["message"], job["message"]
        done = wait_job(client, job["id"])
        assert done["status"] == "successful", done["error"]


def _write_records(case: dict, path) -> dict:
    """The case's simulated records written to ``path``; returns the core case."""
    core_case = CaseSchema.model_validate(case).to_core()
    settings = dataclasses.replace(core_case.identification, strain_formula=core_case.settings.strain_formula)
    write_records(records_from_simulation(run_case(core_case), settings), path)
    return core_case


def test_measured_records_layouts_checked_at_submission(api, small_case, wait_job, tmp_path):
    """POST /api/identify: the diagonal layout's warning with the submission; accelerometers on a support
    a 422 at case.identification.accelerometers."""
    case = _diagonal(small_case, method="crossing")
    _write_records(case, tmp_path / "records.csv")
    csv_bytes = (tmp_path / "records.csv").read_bytes()
    with api() as client:
        resp = client.post("/api/identify", data={"case": json.dumps(case)},
                           files={"measurements": ("m.csv", csv_bytes, "text/csv")})
        assert resp.status_code == 201, resp.text
        assert resp.json()["message"].startswith(WARNED) and "cannot tell mode 2" in resp.json()["message"]
        assert wait_job(client, resp.json()["id"])["status"] == "successful"
        for i, (x, y) in enumerate(ON_SUPPORT):
            case["stations"][7 + i].update(x=x, y=y)
        resp = client.post("/api/identify", data={"case": json.dumps(case)},
                           files={"measurements": ("m.csv", csv_bytes, "text/csv")})
        assert "see none" in _refusal(resp, ["case", "identification", "accelerometers"])
        assert client.get("/api/jobs").json()["total"] == 1


def test_before_you_run_shows_the_layout_warning_and_refusal(api, small_case):
    """POST /api/cases/resolve: the one-line layout valid with its warning, the support line an error."""
    with api() as client:
        body = client.post("/api/cases/resolve", json=_accelerometers(small_case(), ONE_LINE)).json()
        assert body["valid"] is True
        assert len(body["warnings"]) == 1 and "cannot tell mode 1" in body["warnings"][0]
        assert "A2 moved to x = 6 m, y = 0.5 m" in body["warnings"][0]
        body = client.post("/api/cases/resolve", json=_accelerometers(small_case(), ON_SUPPORT)).json()
        assert body["valid"] is False
        assert body["errors"][0]["loc"] == ["identification", "accelerometers"]
        assert "1e-03" in body["errors"][0]["msg"]
        body = client.post("/api/cases/resolve", json=small_case()).json()
        assert body["valid"] is True and body["warnings"] == []
        assert client.get("/api/jobs").json()["total"] == 0  # nothing ran


def _watch_simulate(monkeypatch, caplog, allowed=True) -> list:
    """``simulate`` wrapped: each call records the layout warnings logged before it (refused if not ``allowed``)."""
    seen, real = [], case_module.simulate

    def watched(*args, **kwargs):
        if not allowed:
            raise AssertionError("simulated a case the layout checks should have refused")
        seen.append([r.getMessage() for r in caplog.records if "layout, before the run" in r.getMessage()])
        return real(*args, **kwargs)

    monkeypatch.setattr(case_module, "simulate", watched)
    caplog.set_level(logging.WARNING, logger="core.cases")
    return seen


def test_one_line_accelerometers_warned_before_simulating_and_refusals_through_the_cli(tmp_path, small_case, capsys,
                                                                                      monkeypatch, caplog):
    path = tmp_path / "case.json"
    path.write_text(json.dumps(_accelerometers(small_case(), ONE_LINE)))
    seen = _watch_simulate(monkeypatch, caplog)
    assert main(["run", str(path), "-o", str(tmp_path / "r.json")]) == 0
    assert len(seen) == 1 and any("cannot tell mode 1" in m and "A2 moved to" in m for m in seen[0])  # before
    out = capsys.readouterr().out
    assert "warning: Accelerometers A1, A2, A3 cannot tell mode 1" in out  # and again with the result
    assert json.loads((tmp_path / "r.json").read_text())["axles"][0]["error_percent"] < 100.0
    path.write_text(json.dumps(_accelerometers(small_case(), ON_SUPPORT)))
    _watch_simulate(monkeypatch, caplog, allowed=False)
    assert main(["run", str(path), "-o", str(tmp_path / "bad.json")]) == 2
    captured = capsys.readouterr()
    assert "identification.accelerometers" in captured.err and "1e-03" in captured.err
    assert "Traceback" not in captured.err + captured.out
    assert not (tmp_path / "bad.json").exists()


def test_the_command_line_prints_the_layout_warning_on_stderr(tmp_path, small_case):
    """The program itself (not main() under pytest's log capture): the warning reaches the terminal."""
    path = tmp_path / "case.json"
    path.write_text(json.dumps(_diagonal(small_case)))
    done = subprocess.run([sys.executable, "-m", "app.cli", "run", str(path), "-o", str(tmp_path / "r.json")],
                          capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    assert "layout, before the run: Accelerometers A1, A2, A3 cannot tell mode 2" in done.stderr
    assert "Traceback" not in done.stderr


def test_diagonal_layout_warned_before_simulating_through_the_cli(tmp_path, small_case, monkeypatch, caplog, capsys):
    """axleload run, Moses, inertia from the diagonal accelerometers: warned first, static weights bounded."""
    path = tmp_path / "case.json"
    case = _diagonal(small_case)
    path.write_text(json.dumps(case))
    seen = _watch_simulate(monkeypatch, caplog)
    assert main(["run", str(path), "-o", str(tmp_path / "r.json")]) == 0
    assert len(seen) == 1 and any("cannot tell mode 2" in m for m in seen[0])
    weights = [a["static_weight"] for a in json.loads((tmp_path / "r.json").read_text())["axles"]]
    gross = float(sum(CaseSchema.model_validate(case).to_core().vehicles[0].linear_model().static_loads_n))
    assert abs(sum(weights) / gross - 1.0) < 0.05  # -5e10 and +5e10 kN before the regularised fit


def test_diagonal_layout_records_identified_without_a_traceback_through_the_cli(tmp_path, small_case, capsys,
                                                                               monkeypatch, caplog):
    case = _diagonal(small_case, method="crossing")
    core_case = _write_records(case, tmp_path / "records.csv")
    path = tmp_path / "case.json"
    path.write_text(json.dumps(case))
    from core.cases import measurements

    seen, real = [], measurements.identify

    def watched(*args, **kwargs):
        seen.append([r.getMessage() for r in caplog.records if "before the identification" in r.getMessage()])
        return real(*args, **kwargs)

    monkeypatch.setattr(measurements, "identify", watched)
    caplog.set_level(logging.WARNING, logger="core.cases")
    code = main(["identify", str(path), "--measurements", str(tmp_path / "records.csv"), "-o", str(tmp_path / "i.json")])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert len(seen) == 1 and any("cannot tell mode 2" in m for m in seen[0])  # warned before identifying
    assert "Traceback" not in captured.err and "LinAlgError" not in captured.err
    assert "cannot tell mode 2" in captured.out
    weights = [a["static_weight"] for a in json.loads((tmp_path / "i.json").read_text())["axles"]]
    gross = float(sum(core_case.vehicles[0].linear_model().static_loads_n))
    assert abs(sum(weights) / gross - 1.0) < 0.03  # static weights of ±5e13 N before
    for i, (x, y) in enumerate(ON_SUPPORT):
        case["stations"][7 + i].update(x=x, y=y)
    path.write_text(json.dumps(case))
    seen.clear()
    code = main(["identify", str(path), "--measurements", str(tmp_path / "records.csv"), "-o", str(tmp_path / "j.json")])
    assert code == 2 and not seen and not (tmp_path / "j.json").exists()  # refused before identifying
    assert "identification.accelerometers" in capsys.readouterr().err
