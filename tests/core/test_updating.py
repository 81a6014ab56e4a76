"""Model updating with the supports' rotational stiffness as a parameter: on a slab whose edges are
partly fixed (the field setting's truth without its softened zone), one calibration run of the
weighed 3-axle truck recovers the end restraint and, with the stiffness factor, the truth's static
influence lines (peak and area) to 2 % at every station, where a stiffness factor alone cannot."""
import dataclasses

import numpy as np
import pytest

from core.bridge.cache import modal_model
from core.bridge.perturb import ModelError
from core.errors import CaseError
from core.field.model import IdentificationModel, build_model, calibrate, calibration_runs
from core.field.updating import flexural_rigidity, update_support
from core.responses.influence import influence_matrix, influence_surface
from core.studies.accuracy import FIELD_MOMENT_REDUCTION, calibration_truck, field_setting
from core.vehicles.roughness import RoughnessSpec


def _axle_line(model, station, x):
    """Deflection under an axle (two wheels 1.8 m apart) centred on the slow lane (y = 2 m)."""
    surf = influence_surface(model, station, "deflection")
    y = np.r_[np.full(x.size, 1.1), np.full(x.size, 2.9)]
    return influence_matrix([surf], np.r_[x, x], y).reshape(2, -1).sum(axis=0)


@pytest.fixture(scope="module")
def partly_fixed():
    s = field_setting()
    truth_spec = dataclasses.replace(s.bridge, softened_zone=None)
    truth = modal_model(truth_spec)
    runs = calibration_runs(truth, (calibration_truck(),), RoughnessSpec(phi0_m3=s.roughness_m3, seed=5),
                            s.stations, s.solver, s.settings, s.kinematics, 1.0)
    return s, truth_spec, truth, runs


def _line_errors(s, truth_spec, truth, runs, spec):
    c = calibrate(modal_model(spec), ModelError(), s.stations, s.settings, runs)
    model = build_model(IdentificationModel(bridge=spec), truth_spec, error=c.error)
    x = np.linspace(0.01, 11.99, 600)
    errors = []
    for st in s.stations[:4]:
        a, b = _axle_line(truth, st, x), _axle_line(model, st, x)
        errors += [b.max() / a.max() - 1.0, b.sum() / a.sum() - 1.0]
    return np.abs(errors), c


def test_support_update_recovers_the_end_restraint_and_the_lines(partly_fixed):
    s, truth_spec, truth, runs = partly_fixed
    up = update_support(s.model.bridge, s.stations, s.settings, runs)
    assert up.moment_reduction == pytest.approx(FIELD_MOMENT_REDUCTION, abs=0.01)
    assert up.rotational_stiffness == pytest.approx(truth_spec.support_rotational_stiffness, rel=0.05)
    assert up.residual_percent < 0.6 * up.residual_before_percent
    errors, calib = _line_errors(s, truth_spec, truth, runs, up.spec)
    assert errors.max() < 0.02
    assert calib.stiffness_factor == pytest.approx(1.0, abs=0.02)
    # the scale-only calibration of the pinned model: a stiffness factor far from 1 and lines off by more
    errors_scale, calib_scale = _line_errors(s, truth_spec, truth, runs, s.model.bridge)
    assert errors_scale.max() > 0.03 and calib_scale.stiffness_factor > 1.2


def test_support_update_refusals():
    with pytest.raises(CaseError) as err:
        update_support(field_setting().model.bridge, (), None, [])
    assert err.value.field == "identification.model.calibration.vehicles"
    with pytest.raises(CaseError) as err:
        flexural_rigidity(object())
    assert err.value.field == "identification.model.calibration.update" and "plate or a beam" in str(err.value)


@pytest.fixture(scope="module")
def with_zone():
    """The field setting's truth itself (partly fixed edges and the softened zone), one noise-free run."""
    s = field_setting()
    truth = modal_model(s.bridge)
    runs = calibration_runs(truth, (calibration_truck(),), RoughnessSpec(phi0_m3=s.roughness_m3, seed=5),
                            s.stations, s.solver, s.settings, s.kinematics, 1.0)
    return s, s.bridge, truth, runs


def test_a_stiffness_segment_takes_up_the_softened_zone(with_zone, partly_fixed):
    s, truth_spec, truth, runs = with_zone
    supports_only = update_support(s.model.bridge, s.stations, s.settings, runs, segments=False)
    up = update_support(s.model.bridge, s.stations, s.settings, runs)
    assert supports_only.segment is None
    # a softer segment over the zone (7-9 m), not the zone itself: the candidates are fixed thirds, quarters, sixths
    assert up.segment is not None and up.segment.start_m <= 7.0 and up.segment.end_m >= 8.0 and up.segment.factor < 0.9
    assert up.residual_percent < 0.9 * supports_only.residual_percent
    assert up.to_dict()["segment"]["factor"] == up.segment.factor
    errors, _ = _line_errors(s, truth_spec, truth, runs, up.spec)
    errors_supports, _ = _line_errors(s, truth_spec, truth, runs, supports_only.spec)
    assert errors.max() < 0.02 < errors_supports.max()
    # on the truth without a zone the search keeps no segment
    s0, _, _, runs0 = partly_fixed
    assert update_support(s0.model.bridge, s0.stations, s0.settings, runs0).segment is None
