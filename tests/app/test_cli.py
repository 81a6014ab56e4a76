"""The command line: run a case, modes, and bad input (non-zero exit, field named, nothing written)."""
import json
import shutil
from pathlib import Path

import pytest

from app.cli import main

ROOT = Path(__file__).resolve().parents[2]
BASELINE = json.loads((ROOT / "examples" / "paper_baseline.json").read_text())


def write_case(tmp_path, data, name="case.json"):
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


def small_case():
    case = json.loads(json.dumps(BASELINE))
    case["bridge"]["mesh"] = {"nx": 12, "ny": 8}
    case["bridge"]["n_modes"] = 8
    return case


def test_run_writes_result_schema(tmp_path, capsys):
    out = tmp_path / "res.json"
    assert main(["run", str(write_case(tmp_path, small_case())), "-o", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["schema"] == "axleload.result/1"
    n = len(res["time"])
    assert res["time"][0] == 0.0 and n == 1201
    assert len(res["modes"]["frequencies_hz"]) == 8
    (axle,) = res["axles"]
    assert axle["vehicle"] == 0 and axle["axle"] == 0 and axle["lateral_position"] == 2.0
    assert axle["static_load"] == pytest.approx(5000 * 9.81)
    assert len(axle["true_force"]) == n and len(axle["position_x"]) == n
    s5 = res["stations"]["S5"]
    assert (s5["x"], s5["y"]) == (6.0, 4.0)
    for key in ("deflection", "strain", "acceleration"):
        assert len(s5[key]) == n
    assert max(s5["deflection"]) > 0
    assert "station S5" in capsys.readouterr().out


def test_modes_command(tmp_path):
    out = tmp_path / "modes.json"
    assert main(["modes", str(write_case(tmp_path, small_case())), "-o", str(out)]) == 0
    freqs = json.loads(out.read_text())["frequencies_hz"]
    assert len(freqs) == 8 and freqs == sorted(freqs) and freqs[0] == pytest.approx(9.06, rel=0.02)


@pytest.mark.parametrize("edit, field", [
    (lambda c: c["vehicles"][0].update(mass=-5.0), "vehicles.0.mass"),
    (lambda c: c["vehicles"][0].update(kind="bicycle"), "vehicles.0"),
    (lambda c: c["solver"].update(time_step=0.0), "solver.time_step"),
    (lambda c: c["solver"].update(time_step=0.05), "solver.time_step"),  # RK4 unstable
    (lambda c: c["stations"][0].update(x=20.0), "stations.0"),
    (lambda c: c["bridge"].update(thickness=-1), "bridge.thickness"),
    (lambda c: c["road"].update(roughness="Z"), "road.roughness"),
    (lambda c: c["bridge"].update(colour="red"), "bridge.colour"),
])
def test_bad_input_exits_nonzero_naming_the_field(tmp_path, capsys, edit, field):
    case = small_case()
    edit(case)
    out = tmp_path / "res.json"
    assert main(["run", str(write_case(tmp_path, case)), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [tmp_path / "case.json"]  # no partial or temp file left


def test_unreadable_and_invalid_json(tmp_path, capsys):
    assert main(["run", str(tmp_path / "missing.json"), "-o", str(tmp_path / "r.json")]) == 2
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["run", str(bad), "-o", str(tmp_path / "r.json")]) == 2
    err = capsys.readouterr().err
    assert "cannot read" in err and "not valid JSON" in err


def test_modal_file_relative_to_case(tmp_path):
    shutil.copy(ROOT / "examples" / "modes_example.json", tmp_path / "modes.json")
    case = {"bridge": {"kind": "modal", "file": "modes.json"},
            "vehicles": [{"kind": "force", "load": 1e5, "speed": 10.0}],
            "stations": [{"name": "m", "x": 5.0}], "solver": {"integrator": "newmark"}}
    sub = tmp_path / "run"
    sub.mkdir()
    out = tmp_path / "res.json"
    assert main(["run", str(write_case(tmp_path, case)), "-o", str(out)]) == 0
    assert json.loads(out.read_text())["stations"]["m"]["deflection"]
