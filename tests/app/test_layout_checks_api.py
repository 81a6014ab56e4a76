"""The layout checks of core (core/identification/layout.py) through the web API and the command line:
the one-line accelerometer layout warned with a bounded answer, a layout that cannot work refused
naming its field, the diagonal layout's records identified without a traceback."""
import dataclasses
import json

from app.cli import main
from app.schemas import CaseSchema
from core import run_case
from core.cases.measurements import records_from_simulation, write_records

ONE_LINE = ((3.2, 6.0), (6.0, 6.0), (8.8, 6.0))
ON_SUPPORT = ((0.0, 2.0), (0.0, 4.0), (0.0, 6.0))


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


def test_accelerometers_seeing_no_mode_refused_through_the_api(api, small_case, wait_job):
    with api() as client:
        done = _result(client, wait_job, _accelerometers(small_case(), ON_SUPPORT))
    assert done["status"] == "failed"
    assert "identification.accelerometers" in done["error"] and "see none" in done["error"]
    assert "Traceback" not in done["error"]


def test_one_line_accelerometers_warned_and_refusals_through_the_cli(tmp_path, small_case, capsys):
    path = tmp_path / "case.json"
    path.write_text(json.dumps(_accelerometers(small_case(), ONE_LINE)))
    assert main(["run", str(path), "-o", str(tmp_path / "r.json")]) == 0
    out = capsys.readouterr().out
    assert "warning: Accelerometers A1, A2, A3 cannot tell mode 1" in out
    assert json.loads((tmp_path / "r.json").read_text())["axles"][0]["error_percent"] < 100.0
    path.write_text(json.dumps(_accelerometers(small_case(), ON_SUPPORT)))
    assert main(["run", str(path), "-o", str(tmp_path / "bad.json")]) == 2
    captured = capsys.readouterr()
    assert "identification.accelerometers" in captured.err and "Traceback" not in captured.err + captured.out
    assert not (tmp_path / "bad.json").exists()


def test_diagonal_layout_records_identified_without_a_traceback_through_the_cli(tmp_path, small_case, capsys):
    case = small_case()
    case["vehicles"] = [{"kind": "truck", "axle_spacings": [4.2], "unsprung_masses": [700, 1100],
                         "suspension_stiffness": [730000, 1000000], "suspension_damping": [10000, 15000],
                         "tyre_stiffness": [1750000, 3500000], "tyre_damping": [1000, 2000], "cg_from_front": 2.5,
                         "speed": 15.0, "lateral_position": 3.0, "start_position": -1.0}]
    case["road"] = {"roughness": "smooth"}
    case["stations"] = ([{"name": f"G{j}", "x": 6.0, "y": float(j)} for j in range(1, 8)]
                        + [{"name": f"A{i + 1}", "x": x, "y": y}
                           for i, (x, y) in enumerate(((3.2, 2.0), (6.0, 4.0), (8.8, 6.0)))])
    case["identification"] = {"response": "strain", "stations": [f"G{j}" for j in range(1, 8)],
                              "method": "crossing", "inertia": "sensors", "accelerometers": ["A1", "A2", "A3"],
                              "noise": {"level": 0.0}}
    core_case = CaseSchema.model_validate(case).to_core()
    settings = dataclasses.replace(core_case.identification, strain_formula=core_case.settings.strain_formula)
    write_records(records_from_simulation(run_case(core_case), settings), tmp_path / "records.csv")
    path = tmp_path / "case.json"
    path.write_text(json.dumps(case))
    code = main(["identify", str(path), "--measurements", str(tmp_path / "records.csv"), "-o", str(tmp_path / "i.json")])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "Traceback" not in captured.err and "LinAlgError" not in captured.err
    assert "cannot tell mode 2" in captured.out
    weights = [a["static_weight"] for a in json.loads((tmp_path / "i.json").read_text())["axles"]]
    gross = float(sum(core_case.vehicles[0].linear_model().static_loads_n))
    assert abs(sum(weights) / gross - 1.0) < 0.03  # static weights of ±5e13 N before
