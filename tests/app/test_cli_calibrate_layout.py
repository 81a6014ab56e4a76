"""`axleload calibrate` checks the sensor layout before it runs, as ``POST /api/calibrations`` does
(app/jobs/layout.py's check_calibration): a layout that cannot work is a non-zero exit naming its field,
before anything is simulated; accelerometers an identification would refuse are a warning (the
calibration's static fit does not use them), and the calibration runs."""
import json

import core
from app.cli import main
from app.jobs.layout import CALIBRATION_ACCELEROMETERS

from .conftest import _small

ON_SUPPORT = ((0.0, 2.0), (0.0, 4.0), (0.0, 6.0))


def _write(tmp_path, case) -> str:
    path = tmp_path / "case.json"
    path.write_text(json.dumps(case))
    return str(path)


def test_detectors_no_axle_passes_stop_the_calibration_before_it_runs(tmp_path, capsys, monkeypatch):
    def never(*args, **kwargs):
        raise AssertionError("the calibration ran although its layout cannot work")

    monkeypatch.setattr(core, "calibrate_case", never)
    case = _small()
    case["identification"]["kinematics"] = {"source": "detectors", "positions": [-30.0, 3.0]}
    out = tmp_path / "model.json"
    assert main(["calibrate", _write(tmp_path, case), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: identification.kinematics.positions.0: vehicle 0 axle 0 does not pass the "
                          "detector at x = -30 m"), err
    assert "Traceback" not in err
    assert not out.exists()


def test_detectors_every_axle_passes_are_no_refusal(tmp_path, capsys, monkeypatch):
    """The same case with detectors the axles pass reaches the calibration (stopped here by the stand-in)."""
    reached = []

    def stand_in(case, records=None):
        reached.append(case.kinematics.detectors.positions_m)
        raise core.CaseError("identification", "stand-in calibration")

    monkeypatch.setattr(core, "calibrate_case", stand_in)
    case = _small()
    case["identification"]["kinematics"] = {"source": "detectors", "positions": [-3.0, -1.0]}
    assert main(["calibrate", _write(tmp_path, case), "-o", str(tmp_path / "m.json")]) == 2
    assert capsys.readouterr().err.strip() == "error: identification: stand-in calibration"
    assert [list(p) for p in reached] == [[-3.0, -1.0]]


def test_accelerometers_an_identification_would_refuse_are_a_warning_and_the_calibration_runs(tmp_path, capsys):
    case = _small()
    case["stations"] += [{"name": f"A{i + 1}", "x": x, "y": y} for i, (x, y) in enumerate(ON_SUPPORT)]
    case["identification"].update(inertia="sensors", accelerometers=["A1", "A2", "A3"])
    out = tmp_path / "model.json"
    assert main(["calibrate", _write(tmp_path, case), "-o", str(out)]) == 0
    captured = capsys.readouterr()
    warnings = [line for line in captured.err.splitlines() if line.startswith("warning: ")]
    assert len(warnings) == 1 and warnings[0].startswith("warning: " + CALIBRATION_ACCELEROMETERS), captured.err
    assert "see none of the 3 lowest modes" in warnings[0]
    assert out.exists() and "stiffness factor" in captured.out
