"""The field-realistic preset (``axleload presets show field-realistic``): the baseline crossing in
the accuracy study's realistic setting, a crossing a user can run as it is. Its run says it is not
the idealised problem (another model, calibrated; detector kinematics; accelerometers), and the
calibration finds the model's documented error (stiffness × 0.95, mass × 1.03) about where it is."""
from __future__ import annotations

import pytest

from app.schemas import CaseSchema
from core import presets, run_case


def test_the_field_realistic_preset_runs_as_the_realistic_setting():
    case = presets.preset("field-realistic")
    assert "field-realistic" in presets.all_names() and "field-realistic" not in presets.names()  # not Table 2
    result = run_case(CaseSchema.model_validate(case).to_core(), cache_dir=False).to_dict()
    ident = result["identification"]
    assert ident["model"]["simulating_model"] is False
    assert ident["kinematics"]["source"] == "detectors"
    assert ident["inertia"] == "sensors" and ident["accelerometers"] == ["S1", "S2", "S4"]
    calib = ident["model"]["calibration"]
    # the calibration undoes the documented scale error: 1 / 0.95 and 1 / 1.03, within 3 %
    assert calib["stiffness_factor"] == pytest.approx(1.0 / 0.95, rel=0.03)
    assert calib["mass_factor"] == pytest.approx(1.0 / 1.03, rel=0.03)
    (vehicle,) = ident["vehicles"]
    assert abs(vehicle["error_percent"]) < 5.0
