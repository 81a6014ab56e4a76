"""The accuracy study's COST 323 table from per-truck errors: classes, and the criteria too thinly
weighed to be classified, in the study's JSON and its markdown (the CLI's output)."""
import numpy as np
import pytest

from core.studies.accuracy import _classify, study_markdown


def _rows(n_trucks: int, seed: int = 0) -> list[dict]:
    """Per-truck errors (%) as run_study writes them: 2-axle trucks (two single axles, no group) with
    1 % gross-weight and 3 % axle spread, for both methods."""
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(n_trucks):
        errors = {"gross_percent": float(rng.normal(0.0, 1.0)), "group_percent": [],
                  "single_axle_percent": rng.normal(0.0, 3.0, 2).tolist(), "axle_of_group_percent": []}
        rows.append({"best": errors, "moses": errors})
    return rows


def _study(rows, table: dict) -> dict:
    return {"setting": {"trucks": len(rows), "seed": 0, "description": "d", "model": "m", "kinematics": "exact",
                        "test_conditions": "R2", "environment": "I"},
            "cost323": table, "moses": {"cost323": table, "dynamic_error_percent": {"mean": 1.0}},
            "dynamic_error_percent": {"mean": 1.0, "median": 1.0, "p95": 2.0}, "warnings_count": 0, "calibration": None}


@pytest.mark.parametrize("trucks", [9, 10])
def test_study_classifies_from_ten_weighings_on(trucks):
    table = _classify(_rows(trucks), "best", "R2", "I")
    gross, single, groups = table["gross_vehicle_weight"], table["single_axle"], table["group_of_axles"]
    assert gross["n"] == trucks and single["n"] == 2 * trucks and groups["n"] == 0
    # The single axles (18 or 20 weighings) are classified either way; groups were never weighed.
    assert single["classified"] and single["class"] in ("A(5)", "B+(7)")
    assert not groups["classified"] and groups["class"] is None
    md = study_markdown(_study(_rows(trucks), table))
    if trucks == 9:
        assert not gross["classified"] and gross["class"] is None and gross["pi0_percent"] is None
        assert gross["not_classified"] == "n = 9 weighings, at least 10 needed"
        assert table["overall"] is None
        assert table["overall_not_classified"] == ("too few weighings in gross vehicle weight "
                                                   "(n = 9 weighings, at least 10 needed)")
        assert "| gross vehicle weight | 9 | " in md
        assert "| not classified (n = 9 weighings, at least 10 needed) |" in md
        assert "Overall class: best not classified, Moses not classified (too few weighings in gross" in md
    else:
        assert gross["classified"] and gross["class"] == "A(5)" and gross["pi0_percent"] > 80.0
        assert table["overall"] == single["class"] and table["overall_not_classified"] is None
        assert "not classified" not in md and f"Overall class: best {table['overall']}," in md
    # A criterion never weighed shows as "–", not as a class or as "not classified".
    assert "| group of axles | 0 | – | – | – |" in md
