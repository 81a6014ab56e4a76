"""axleload wim and axleload study stream through the CLI: files written, bad input refused naming the
option or field with a non-zero exit and nothing written."""
import json

import pytest

from app.cli import main
from core import presets


@pytest.fixture(scope="module")
def streamed(tmp_path_factory):
    out = tmp_path_factory.mktemp("stream")
    case = out / "wim.json"
    case.write_text(json.dumps(presets.preset("wim")))
    assert main(["stream", "simulate", str(case), "--duration", "30", "--seed", "5", "-o", str(out / "s")]) == 0
    return case, out / "s" / "record.csv"


def test_wim_writes_the_vehicle_table_and_report(streamed, tmp_path, capsys):
    case, record = streamed
    assert main(["wim", str(case), "--measurements", str(record), "-o", str(tmp_path / "w")]) == 0
    doc = json.loads((tmp_path / "w" / "vehicles.json").read_text())
    assert doc["schema"] == "axleload.wim/1"
    truth = json.loads((record.parent / "truth.json").read_text())
    assert len(doc["vehicles"]) == sum(1 for v in truth["vehicles"] if v["kind"] == "truck")
    assert (tmp_path / "w" / "vehicles.csv").read_text().startswith("arrival_s,lane,")
    assert "# Traffic report" in (tmp_path / "w" / "report.md").read_text()
    assert "weighed 30 s of record" in capsys.readouterr().out


@pytest.mark.parametrize("args, message", [
    (["--window", "0"], "--window"),
    (["--overlap", "400"], "--overlap"),
    (["--model-uncertainty", "2"], "--model-uncertainty"),
])
def test_wim_refuses_bad_options(streamed, tmp_path, capsys, args, message):
    case, record = streamed
    assert main(["wim", str(case), "--measurements", str(record), "-o", str(tmp_path / "w"), *args]) != 0
    assert message in capsys.readouterr().err
    assert not (tmp_path / "w").exists()


def test_wim_refuses_a_record_with_a_lane_the_installation_lacks(streamed, tmp_path, capsys):
    case, record = streamed
    bad = tmp_path / "bad.csv"
    lines = record.read_text().splitlines()
    lines.insert(1, "# hit,7,-4.0,1.0")
    bad.write_text("\n".join(lines) + "\n")
    assert main(["wim", str(case), "--measurements", str(bad), "-o", str(tmp_path / "w")]) != 0
    err = capsys.readouterr().err
    assert "lane" in err and "Traceback" not in err
    assert not (tmp_path / "w").exists()


def test_wim_refuses_a_case_without_lanes(streamed, tmp_path, capsys):
    case, record = streamed
    data = json.loads(case.read_text())
    data["lanes"] = []
    bad = tmp_path / "case.json"
    bad.write_text(json.dumps(data))
    assert main(["wim", str(bad), "--measurements", str(record), "-o", str(tmp_path / "w")]) != 0
    assert "lanes" in capsys.readouterr().err


def test_study_stream_writes_its_report(tmp_path, capsys):
    assert main(["study", "stream", "--duration", "20", "--seed", "2", "--setting", "idealised",
                 "-o", str(tmp_path / "st")]) == 0
    study = json.loads((tmp_path / "st" / "stream_accuracy.json").read_text())
    assert study["schema"] == "axleload.stream_accuracy/1"
    for kin in ("detectors", "records"):
        block = study[kin]
        assert block["trucks"] >= 1 and block["detected"] <= block["trucks"]
        assert set(block["cost323"]) == {"gross_vehicle_weight", "group_of_axles", "single_axle"}
    assert "# Stream accuracy" in (tmp_path / "st" / "stream_accuracy.md").read_text()
