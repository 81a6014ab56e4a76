"""The committed field study's report says what the shape calibration found (the supports and the segment)."""
import json
from pathlib import Path

from core.studies.study_report import study_markdown

FIELD = Path(__file__).resolve().parents[2] / "benchmarks" / "study_accuracy" / "field" / "accuracy.json"


def test_report_names_the_stiffness_segment():
    study = json.loads(FIELD.read_text())
    up = study["calibration"]["support_update"]
    assert up["segment"] is not None and up["residual_percent"] < up["residual_supports_percent"]
    md = study_markdown(study)
    assert "Supports updated first" in md and "stiffness segment 8–10 m × 0.605" in md
    up["segment"] = None
    assert "segment" not in study_markdown(study)
