"""Table 2 in realistic setting 2 ("field"): the baseline preset at one seed, through the nominal pinned slab
before calibration, after the scale calibration and after the shape calibration (supports and a segment)."""
import numpy as np

from core import table2
from core.studies.table2_field import field_truth, nominal_model


def test_field_truth_and_model_of_a_preset():
    from core.cases import presets

    spec = presets.case_from_dict(presets.preset("baseline")).bridge
    truth, model = field_truth(spec), nominal_model(spec)
    assert truth.support_rotational_stiffness > 0 and truth.softened_zone.factor == 0.7 and truth.damping_ratio == 0.03
    assert model.support_rotational_stiffness == 0 and model.softened_zone is None and (model.nx, model.n_modes) == (24, 10)


def test_baseline_row_in_the_field_setting(tmp_path):
    result = table2.table2_field(seeds=(6,), names=["baseline"])
    (row,) = result["rows"]
    assert row["id"] == "baseline" and result["seeds"] == [6] and result["setting"] == "field"
    before, scale, shape = (row[f"{m}_crossing_percent"] for m in ("before", "scale", "shape"))
    # the nominal pinned model is far off; scaling helps; correcting the shape helps more
    assert before > 15.0 and shape < scale < before and shape < 3.0
    assert np.isfinite(row["shape_paper_percent"]) and row["shape_crossing_skill"] is not None
    update = row["calibration_per_seed"][0]["shape"]["update"]
    assert abs(update["moment_reduction"] - 0.2) < 0.03
    paths = table2.write_field_outputs(result, tmp_path)
    assert [p.name for p in paths] == ["table2_field.json", "table2_field.md"]
    assert "| baseline | 0 |" in (tmp_path / "table2_field.md").read_text()


def test_cli_reproduce_table2_field(tmp_path, monkeypatch, capsys):
    """``axleload reproduce table2 --setting field --seeds 1``: seed 6, the field files (one preset here)."""
    import json

    from app.cli import main
    from core.studies import table2_field as tf

    monkeypatch.setattr(tf.presets, "names", lambda: ["station-S1"])
    assert main(["reproduce", "table2", "--setting", "field", "--seeds", "1", "-o", str(tmp_path)]) == 0
    result = json.loads((tmp_path / "table2_field.json").read_text())
    assert result["seeds"] == [6] and [r["id"] for r in result["rows"]] == ["station-S1"]
    assert not (tmp_path / "table2.json").exists()
    assert "| station-S1 | 0 |" in capsys.readouterr().out
