"""The command line: run a case, modes, and bad input (non-zero exit, field named, nothing written)."""
import json
import shutil
from pathlib import Path

import numpy as np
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
    (lambda c: c["solver"].update(time_step=0.5), "solver.time_step"),  # over the bound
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
    from core.cases.measurements import records_from_simulation, write_records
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


# ---- identify from measured records: the reported problems ---------------------------------------

@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    """A small simulated crossing written as measured records (5 % noise) and its case dict."""
    from core import run_case
    from core.identification import IdentificationSettings, NoiseSpec
    from core.cases.measurements import records_from_simulation, write_records
    from app.cli import load_case_file

    tmp = tmp_path_factory.mktemp("measured")
    case = small_case()
    case["vehicles"][0]["start_position"] = -5.0
    case["solver"] = {"time_step": 0.002, "integrator": "newmark"}
    res = run_case(load_case_file(write_case(tmp, case)).to_core())
    settings = IdentificationSettings(stations=("S5",), noise=NoiseSpec(level=0.05, seed=1))
    csv_path = write_records(records_from_simulation(res, settings), tmp / "measured.csv")
    case["identification"] = {"stations": ["S5"], "method": "moses", "inertia": "none"}
    return case, csv_path.read_text()


def identify_cli(tmp_path, case, csv_text):
    """Run ``identify``; returns (exit status, output path, files left in tmp_path)."""
    case_path = write_case(tmp_path, case)
    csv_path = tmp_path / "m.csv"
    csv_path.write_text(csv_text, encoding="utf-8")
    out = tmp_path / "res.json"
    code = main(["identify", str(case_path), "--measurements", str(csv_path), "-o", str(out)])
    return code, out, sorted(p.name for p in tmp_path.iterdir())


def assert_refused(capsys, code, out, files, *fragments):
    err = capsys.readouterr().err
    assert code == 2
    for fragment in fragments:
        assert fragment in err
    assert "Traceback" not in err and all(line.startswith("error: ") for line in err.splitlines())
    assert not out.exists() and files == ["case.json", "m.csv"]  # nothing written, no temp file left
    return err


@pytest.mark.parametrize("edit, fragment", [
    (lambda c: c["stations"][3].update(x=20.0), "error: stations.3: station 'S5' at (20, 4) m is off the deck"),
    (lambda c: c["vehicles"][0].update(lateral_position=7.9, track=1.8),
     "error: vehicles.0.lateral_position: wheels at y = 7..8.8 m leave the deck width 0..8 m"),
    (lambda c: c["identification"].update(stations=["S9"]), "error: identification.stations"),
])
def test_identify_makes_the_checks_of_run(tmp_path, capsys, measured, edit, fragment):
    case, csv_text = measured
    case = json.loads(json.dumps(case))
    edit(case)
    assert_refused(capsys, *identify_cli(tmp_path, case, csv_text), fragment)


def test_identify_passes_the_strain_formula(tmp_path, measured):
    """Strains made with solver.strain_formula = 'three_node' are identified as ``run`` would."""
    from dataclasses import replace

    from app.cli import load_case_file
    from core import run_case
    from core.bridge.cache import modal_model
    from core.cases.case import identify_simulated
    from core.cases.measurements import records_from_simulation, write_records

    case, _ = measured
    case = json.loads(json.dumps(case))
    case["solver"]["strain_formula"] = "three_node"
    case["identification"] = {"response": "strain", "stations": ["S4", "S5"], "method": "paper",
                              "inertia": "none", "regularization": 0.0}
    core_case = load_case_file(write_case(tmp_path, case, "sim.json")).to_core()
    res = run_case(replace(core_case, identification=None))
    csv_text = write_records(records_from_simulation(res, core_case.identification), tmp_path / "s.csv").read_text()
    code, out, _ = identify_cli(tmp_path, case, csv_text)
    assert code == 0
    got = [np.nan if v is None else v for v in json.loads(out.read_text())["axles"][0]["identified_force"]]
    expected = identify_simulated(modal_model(core_case.bridge), core_case, res).axles[0].identified_force_n
    assert np.allclose(got, expected, equal_nan=True, rtol=1e-9, atol=1e-6)


def test_identify_refuses_records_with_no_axle_on_the_span(tmp_path, capsys, measured):
    case, csv_text = measured
    lines = csv_text.splitlines()
    shifted = lines[:2] + [f"{float(l.split(',', 1)[0]) + 100.0!r},{l.split(',', 1)[1]}" for l in lines[2:]]
    err = assert_refused(capsys, *identify_cli(tmp_path, case, "\n".join(shifted) + "\n"), "error: vehicles: ",
                         "t = 100..101.7 s", "start_position")
    assert len(err.splitlines()) == 1


def test_identify_checks_units_and_converts_known_ones(tmp_path, capsys, measured):
    case, csv_text = measured
    header, *rows = csv_text.splitlines()[1:]
    assert header == "time [s],S5.deflection [m]"
    code, out, _ = identify_cli(tmp_path, case, csv_text)
    weight_m = json.loads(out.read_text())["axles"][0]["static_weight"]
    in_mm = [f"{r.split(',')[0]},{float(r.split(',')[1]) * 1e3!r}" for r in rows]
    code, out, _ = identify_cli(tmp_path, case, "\n".join(["time [s],S5.deflection [mm]"] + in_mm))
    assert code == 0 and json.loads(out.read_text())["axles"][0]["static_weight"] == pytest.approx(weight_m)
    out.unlink()
    assert_refused(capsys, *identify_cli(tmp_path, case, "\n".join(["time [s],S5.deflection [in]"] + rows)),
                   "error: measurements: column 'S5.deflection [in]': unit [in] is not accepted for deflection; "
                   "expected [m]")


def test_identify_accepts_a_byte_order_mark_before_a_comment(tmp_path, measured):
    case, csv_text = measured
    assert csv_text.startswith("#")
    code, out, _ = identify_cli(tmp_path, case, "\ufeff" + csv_text)
    assert code == 0 and json.loads(out.read_text())["axles"][0]["static_weight"] > 0


def test_identify_errors_give_the_line_of_the_file(tmp_path, capsys, measured):
    case, csv_text = measured
    lines = csv_text.splitlines()
    lines.insert(1, "# a second comment")
    lines.insert(2, "")
    lines[6] = lines[6].split(",")[0] + ",oops"  # line 7 of the file
    assert_refused(capsys, *identify_cli(tmp_path, case, "\n".join(lines)),
                   "error: measurements: row 7: not a number in column 'S5.deflection [m]': 'oops'")


def test_identify_result_says_noise_is_not_applied(tmp_path, measured):
    case, csv_text = measured
    case = json.loads(json.dumps(case))
    case["identification"]["noise"] = {"level": 0.05, "seed": 3}
    code, out, _ = identify_cli(tmp_path, case, csv_text)
    block = json.loads(out.read_text())["identification"]
    assert code == 0 and block["noise"] is None and "not applied" in block["noise_note"]


def test_every_line_of_a_multi_error_message_is_prefixed(tmp_path, capsys):
    case = small_case()
    case["vehicles"][0].update(mass=-5.0, speed=-1.0)
    case["bridge"]["thickness"] = -1
    assert main(["run", str(write_case(tmp_path, case)), "-o", str(tmp_path / "r.json")]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) >= 3 and all(line.startswith("error: ") for line in lines)
    assert any("vehicles.0.mass" in l for l in lines) and any("bridge.thickness" in l for l in lines)


def test_help_is_plain_text(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "``" not in out and ":mod:" not in out and "identify" in out


def test_summary_counts_the_span_without_the_supports():
    """"On the bridge" in the run summary is 0 < x < L, as identification and the metrics count it."""
    from types import SimpleNamespace

    from app.cli import _summary

    axle = SimpleNamespace(vehicle=0, axle=0, static_load_n=5e3,
                           position_x_m=np.array([-1.0, 0.0, 6.0, 12.0, 13.0]),
                           true_force_n=np.array([1e3, 9e3, 5e3, 8e3, 2e3]))
    result = SimpleNamespace(time_s=np.arange(5) * 0.1, frequencies_hz=np.array([9.0]), axles=[axle],
                             bridge_length_m=12.0, stations={})
    assert "on the bridge 5.00..5.00 kN" in _summary(result, 0.1, "r.json")


def test_run_summary_reports_identification(tmp_path, capsys):
    case = small_case()
    case["identification"] = {"stations": ["S5"], "method": "crossing"}
    assert main(["run", str(write_case(tmp_path, case)), "-o", str(tmp_path / "r.json")]) == 0
    out = capsys.readouterr().out
    assert "identified by 'crossing' from deflection at S5" in out
    assert "static weight" in out and "COST 323 class" in out


def test_engine_spec_errors_are_field_errors(tmp_path, capsys):
    case = small_case()
    case["bridge"].update(n_modes=300, mesh={"nx": 2, "ny": 1})  # more modes than the mesh has
    assert main(["run", str(write_case(tmp_path, case)), "-o", str(tmp_path / "r.json")]) == 2
    err = capsys.readouterr().err
    assert "bridge.n_modes" in err and "Traceback" not in err


def test_no_nan_in_results_when_the_trimmed_window_is_empty(tmp_path):
    case = {"bridge": {"kind": "beam", "length": 10.0, "flexural_rigidity": 1e10, "mass_per_length": 1e4,
                       "n_modes": 2},
            "vehicles": [{"kind": "force", "load": 1e5, "speed": 100.0}],
            "stations": [{"name": "m", "x": 5.0}], "solver": {"time_step": 0.09, "integrator": "newmark"},
            "identification": {"stations": ["m"], "method": "moses", "inertia": "none"}}
    out = tmp_path / "r.json"
    assert main(["run", str(write_case(tmp_path, case)), "-o", str(out)]) == 0
    axle = json.loads(out.read_text())["axles"][0]
    assert axle["error_percent_trimmed"] is None or axle["error_percent_trimmed"] >= 0


def test_run_sub_steps_a_coupled_rk4_instability(tmp_path, capsys):
    """Each check alone passes, the coupled system does not (was 2.7e32 mm, then refused): RK4 is sub-stepped,
    the result keeps the 0.02 s steps asked for and says how many sub-steps each took."""
    case = {"bridge": {"kind": "beam", "length": 10.0, "flexural_rigidity": 1e7, "mass_per_length": 100.0,
                       "n_modes": 1},
            "vehicles": [{"kind": "sdof", "mass": 5000.0, "stiffness": 2e7, "damping": 0.0, "speed": 10.0}],
            "stations": [{"name": "mid", "x": 5.0}],
            "solver": {"time_step": 0.02, "integrator": "rk4"}}
    out = tmp_path / "res.json"
    assert main(["run", str(write_case(tmp_path, case)), "-o", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["rk4_substeps"] >= 2 and len(result["time"]) == 51
    # bounded, not diverged: within twice the static midspan deflection P·L³ / (48 EI) = 0.102 m
    assert max(abs(v) for v in result["stations"]["mid"]["deflection"]) < 2 * 5000 * 9.81 * 10.0**3 / (48 * 1e7)


def test_one_shot_commands_run_without_the_cycle_collector_and_restore_it(monkeypatch, capsys):
    import gc

    from app import cli

    seen = []

    def _cmd_presets(args):  # the name is what marks a one-shot command
        seen.append(gc.isenabled())
        return 0

    monkeypatch.setattr(cli, "_cmd_presets", _cmd_presets)
    assert gc.isenabled()
    assert cli.main(["presets"]) == 0
    assert seen == [False] and gc.isenabled()
    with pytest.raises(SystemExit):
        cli.main(["presets", "--no-such-option"])
    assert gc.isenabled()


def test_the_program_runs_as_a_process_and_keeps_the_exit_status(tmp_path):
    """``python -m app.cli`` (and the console script) go through ``entry``: main's status, frozen heap."""
    import subprocess
    import sys

    env = {**__import__("os").environ, "AXLELOAD_CACHE_DIR": str(tmp_path / "cache")}
    out = tmp_path / "res.json"
    ok = subprocess.run([sys.executable, "-m", "app.cli", "run", str(write_case(tmp_path, small_case())), "-o",
                         str(out)], cwd=ROOT, env=env, capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    assert json.loads(out.read_text())["axles"]
    bad = subprocess.run([sys.executable, "-m", "app.cli", "run", str(tmp_path / "missing.json"), "-o",
                          str(tmp_path / "x.json")], cwd=ROOT, env=env, capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.startswith("error: cannot read case file")
    assert not (tmp_path / "x.json").exists()


def test_progress_bar_only_when_shown(capsys):
    from app.cli import _Progress

    hidden = _Progress("hidden", enabled=False)
    hidden(0.5)
    hidden.close()
    assert hidden.bar is None and capsys.readouterr().err == ""
    shown = _Progress("shown", enabled=True)
    shown(0.5)
    shown.close()
    assert "shown" in capsys.readouterr().err and shown.bar.n == 50.0
