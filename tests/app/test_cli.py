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


def test_run_with_identification_block(tmp_path):
    case = small_case()
    case["vehicles"][0]["start_position"] = -5.0
    case["identification"] = {"response": "deflection", "stations": ["S5"], "method": "crossing",
                              "noise": {"level": 0.05, "seed": 3}}
    out = tmp_path / "res.json"
    assert main(["run", str(write_case(tmp_path, case)), "-o", str(out)]) == 0
    res = json.loads(out.read_text())
    (axle,) = res["axles"]
    ident = axle["identified_force"]
    assert len(ident) == len(res["time"])
    assert ident[0] is None  # on the approach: nothing to identify
    assert 0 < axle["error_percent"] < 5 and 0 < axle["error_percent_trimmed"] < axle["error_percent"] + 1
    assert abs(axle["static_weight_error_percent"]) < 2
    block = res["identification"]
    assert block["method"] == "crossing" and "idealisation" in block["inertia_source"]
    assert block["vehicles"][0]["cost323_class"] == "A(5)"


def test_under_determined_identification_is_refused(tmp_path, capsys):
    case = small_case()
    case["vehicles"].append(dict(case["vehicles"][0], start_position=-3.0, lateral_position=6.0))
    case["identification"] = {"stations": ["S5"]}
    assert main(["run", str(write_case(tmp_path, case)), "-o", str(tmp_path / "r.json")]) == 2
    err = capsys.readouterr().err
    assert "identification.stations" in err and "under-determined" in err


def test_identification_names_unknown_stations(tmp_path, capsys):
    case = small_case()
    case["identification"] = {"stations": ["S9"]}
    assert main(["run", str(write_case(tmp_path, case)), "-o", str(tmp_path / "r.json")]) == 2
    assert "identification.stations" in capsys.readouterr().err


def test_identify_from_csv_command(tmp_path, capsys):
    from core.identification import IdentificationSettings, NoiseSpec
    from core.measurements import records_from_simulation, write_records
    from app.cli import load_case_file
    from core import run_case

    case = small_case()
    case["vehicles"][0]["start_position"] = -5.0
    case_path = write_case(tmp_path, case)
    res = run_case(load_case_file(case_path).to_core())
    settings = IdentificationSettings(stations=("S5",), accelerometers=("S1", "S2", "S4"),
                                      noise=NoiseSpec(level=0.05, seed=1))
    csv_path = write_records(records_from_simulation(res, settings), tmp_path / "measured.csv")
    case["identification"] = {"stations": ["S5"], "method": "moses", "inertia": "none"}
    ident_case = write_case(tmp_path, case, "ident.json")
    out = tmp_path / "ident_result.json"
    assert main(["identify", str(ident_case), "--measurements", str(csv_path), "-o", str(out)]) == 0
    data = json.loads(out.read_text())
    weight = data["axles"][0]["static_weight"]
    assert weight == pytest.approx(5000 * 9.81, rel=0.05)
    assert "true_force" not in data["axles"][0]
    # 'full' inertia is impossible with measured data: refused, naming the field.
    case["identification"] = {"stations": ["S5"], "inertia": "full"}
    bad = write_case(tmp_path, case, "bad.json")
    assert main(["identify", str(bad), "--measurements", str(csv_path), "-o", str(tmp_path / "x.json")]) == 2
    assert "identification.inertia" in capsys.readouterr().err
