"""``axleload stream simulate`` and the ``wim`` preset: the installation case file, the record, truth and
forces written, bad input refused naming the field with nothing written."""
import json

import numpy as np
import pytest

from app.cli import main
from app.schemas.wim import WimCaseSchema
from core import default_installation, presets, read_stream


def wim_case(tmp_path, **changes):
    case = presets.preset("wim")
    for path, value in changes.items():
        presets.set_path(case, path.replace("__", "."), value)
    path = tmp_path / "wim.json"
    path.write_text(json.dumps(case))
    return path


def test_the_wim_preset_is_the_default_installation(capsys):
    assert main(["presets", "show", "wim"]) == 0
    shown = json.loads(capsys.readouterr().out)
    case = WimCaseSchema.model_validate(shown)
    assert case.to_installation() == default_installation()
    assert case.traffic.duration == 3600.0
    assert "wim" in presets.all_names() and "wim" not in presets.names()  # not a crossing of Table 2
    assert main(["presets"]) == 0 and "wim " in capsys.readouterr().out


@pytest.mark.parametrize("fmt, suffix", [("auto", "csv"), ("h5", "h5")])
def test_stream_simulate_writes_record_truth_and_forces(tmp_path, capsys, fmt, suffix):
    out = tmp_path / "out"
    args = ["stream", "simulate", str(wim_case(tmp_path)), "--duration", "15", "--seed", "3", "-o", str(out)]
    assert main(args + ["--format", fmt]) == 0
    text = capsys.readouterr().out
    assert "trucks" in text and f"record.{suffix}" in text
    record = read_stream(out / f"record.{suffix}", default_installation())
    assert record.n_samples == 15 * 500 and len(record.channels) == 12
    truth = json.loads((out / "truth.json").read_text())
    assert truth["schema"] == "axleload.stream-truth/1" and truth["record"] == f"record.{suffix}"
    assert truth["settings"]["traffic"]["seed"] == 3 and truth["vehicles"]
    on_deck = [(v["index"], a) for v in truth["vehicles"]  # every axle that reaches the deck within the record
               for a, o in enumerate(np.concatenate([[0.0], np.cumsum(v["axle_spacings_m"])]))
               if v["arrival_s"] + o / v["speed_m_s"] < 15.0]
    with np.load(out / "forces.npz") as forces:
        assert list(zip(forces["axle_vehicle"].tolist(), forces["axle_index"].tolist())) == on_deck


@pytest.mark.parametrize("changes, message", [
    ({"traffic__trucks_per_h": [100.0, 100.0, 100.0]}, "traffic.trucks_per_h: one value per lane"),
    ({"identification__stations": ["G1", "G9"]}, "identification.stations: ['G9'] are not among the stations"),
    ({"lanes": [{"y": 2.0}, {"y": 9.0}]}, "lanes.1.y: the lane centre must lie on the deck"),
    ({"kinematics": {"source": "detectors"}}, "kinematics.positions"),
    ({"traffic__road": "bumpy"}, "traffic.road"),
    ({"sample_rate": 300.0}, "sample_rate: the record's step"),
    ({"traffic__platoon_share": 2.0}, "traffic.platoon_share"),
])
def test_bad_input_exits_naming_the_field_and_writes_nothing(tmp_path, capsys, changes, message):
    out = tmp_path / "out"
    code = main(["stream", "simulate", str(wim_case(tmp_path, **changes)), "--duration", "5", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err
    assert not out.exists()


def test_records_kinematics_defaults_to_the_entry_gauges(tmp_path):
    case = presets.preset("wim")
    case["kinematics"] = {"source": "records"}
    inst = WimCaseSchema.model_validate(case).to_installation()
    assert inst.kinematics == "records" and inst.axle_stations == ("E1", "E2") and not inst.detector_positions_m
