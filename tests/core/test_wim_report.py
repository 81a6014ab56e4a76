"""The vehicle table and the traffic report (core.wim.report) from a hand-made weighing result."""
import csv
import io
import json

import pytest

from core.wim.report import WIM_SCHEMA, LegalLimits, overloads, report_markdown, vehicles_csv, write_wim_outputs


def _vehicle(arrival, lane, gross_kn, groups, sizes, event=0, warnings=()):
    axles = [g / n for g, n in zip(groups, sizes) for _ in range(n)]
    return {"arrival_s": arrival, "lane": lane, "lateral_position_m": 2.0 + 4 * lane, "speed_m_s": 20.0,
            "axle_spacings_m": [3.5] + [1.3] * (len(axles) - 2) if len(axles) > 1 else [],
            "axle_loads_n": [a * 1e3 for a in axles], "axle_load_interval_n": [[a * 990, a * 1010] for a in axles],
            "group_loads_n": [g * 1e3 for g in groups], "group_sizes": list(sizes), "gross_weight_n": gross_kn * 1e3,
            "group_load_interval_n": [[g * 980, g * 1020] for g in groups],
            "gross_weight_interval_n": [gross_kn * 980, gross_kn * 1020], "kind": "truck", "event": event,
            "residual_percent": 3.0, "warnings": list(warnings)}


@pytest.fixture
def result():
    vehicles = [_vehicle(10.0, 0, 180.0, [60.0, 120.0], [1, 2]),
                _vehicle(10.5, 1, 430.0, [70.0, 120.0, 240.0], [1, 2, 3], warnings=["a warning."]),
                _vehicle(3700.0, 0, 250.0, [120.0, 130.0], [1, 1], event=1)]
    events = [{"index": 0, "start_s": 9.0, "end_s": 12.0, "lanes": [0, 1], "vehicles": [0, 1],
               "multiple_presence": True},
              {"index": 1, "start_s": 3699.0, "end_s": 3702.0, "lanes": [0], "vehicles": [2],
               "multiple_presence": False}]
    return {"vehicles": vehicles, "cars": 4, "car_list": [{"lane": 1, "arrival_s": 5.0}] * 4, "events": events,
            "record": {"start_s": 0.0, "duration_s": 7200.0}, "kinematics": "detectors", "model": "nominal"}


def test_overloads_name_what_is_exceeded(result):
    assert overloads(result["vehicles"][0], LegalLimits()) == []
    heavy = overloads(result["vehicles"][1], LegalLimits())
    assert any(s.startswith("gross 430.0 kN > 400 kN") for s in heavy)
    assert any("tridem" in s for s in heavy) is False  # 240 kN is at, not above, the tridem limit
    assert overloads(result["vehicles"][2], LegalLimits()) == ["axle 120.0 kN > 115 kN", "axle 130.0 kN > 115 kN"]
    assert overloads(result["vehicles"][0], LegalLimits(gross_n=150e3)) == ["gross 180.0 kN > 150 kN"]


def test_csv_has_a_row_per_vehicle(result):
    rows = list(csv.DictReader(io.StringIO(vehicles_csv(result))))
    assert len(rows) == 3
    assert rows[1]["axles"] == "6" and rows[1]["gross_weight_kn"] == "430.00" and rows[1]["lane"] == "1"
    assert rows[1]["warnings"] == "a warning."


def test_report_sections_and_counts(result):
    text = report_markdown(result)
    for heading in ("## Flow per lane and hour", "## Speed", "## Gross vehicle weight", "## Axle load spectrum",
                    "## Group load spectrum", "## Above the legal limits", "## Multiple presence", "## Warnings"):
        assert heading in text
    assert "| 0 | 1 | 1 | 0 |" in text  # lane 0, hour 1: one truck
    assert "| 1 | 0 | 1 | 4 |" in text  # lane 1, hour 0: one truck, four cars
    assert "1 event(s) with more than one truck on the span." in text
    assert "1 vehicle(s) with warnings." in text


def test_outputs_written(result, tmp_path):
    paths = write_wim_outputs(result, tmp_path / "out")
    assert sorted(p.name for p in paths) == ["report.md", "vehicles.csv", "vehicles.json"]
    doc = json.loads((tmp_path / "out" / "vehicles.json").read_text())
    assert doc["schema"] == WIM_SCHEMA and doc["cars"] == 4 and len(doc["vehicles"]) == 3
    keys = {"arrival_s", "lane", "lateral_position_m", "speed_m_s", "axle_spacings_m", "axle_loads_n",
            "axle_load_interval_n", "group_loads_n", "gross_weight_n", "gross_weight_interval_n", "kind", "event",
            "residual_percent", "warnings"}
    assert keys <= set(doc["vehicles"][0])
    assert doc["vehicles"][1]["gross_weight_interval_n"] == [421400.0, 438600.0]
    assert doc["vehicles"][1]["group_load_interval_n"][2] == [235200.0, 244800.0]
    assert doc["vehicles"][1]["group_sizes"] == [1, 2, 3]
