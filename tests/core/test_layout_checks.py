"""Layout checks before a run (core/identification/layout.py): the accelerometers' modal fit, stations
against axles, detectors; the regularised fit that degrades instead of exploding."""
import copy
import dataclasses

import numpy as np
import pytest

from app.schemas import CaseSchema
from core import presets, run_case
from core.bridge.cache import modal_model
from core.cases import case as case_module
from core.cases.measurements import identify_case, records_from_simulation
from core.errors import CaseError
from core.identification import layout
from core.identification.residual import Residual, residual_warning
from core.responses.stations import Station

ONE_LINE = ((3.2, 6.0), (6.0, 6.0), (8.8, 6.0))
DIAGONAL = ((3.2, 2.0), (6.0, 4.0), (8.8, 6.0))


def _with_accelerometers(points, method="paper", stations=("S5",)):
    """The baseline slab preset with accelerometers A1..A3 at ``points`` and the inertia term from them."""
    c = presets.preset("baseline")
    c["stations"] += [{"name": f"A{i + 1}", "x": x, "y": y} for i, (x, y) in enumerate(points)]
    c["identification"].update(inertia="sensors", accelerometers=["A1", "A2", "A3"], method=method,
                               stations=list(stations))
    return c


TWO_AXLES = {"kind": "truck", "axle_spacings": [4.2], "unsprung_masses": [700, 1100],
             "suspension_stiffness": [730000, 1000000], "suspension_damping": [10000, 15000],
             "tyre_stiffness": [1750000, 3500000], "tyre_damping": [1000, 2000], "cg_from_front": 2.5,
             "speed": 15.0, "lateral_position": 3.0, "start_position": -1.0}
THREE_AXLES = {"kind": "truck", "speed": 15.0, "lateral_position": 2.0, "start_position": -1.0}


def _diagonal(method, inertia):
    """Seven strain gauges across mid-span, accelerometers on a diagonal, a 2-axle truck on a smooth road."""
    c = presets.preset("baseline")
    c["vehicles"] = [TWO_AXLES]
    c["road"] = {"roughness": "smooth"}
    c["stations"] = ([{"name": f"G{j}", "x": 6.0, "y": float(j)} for j in range(1, 8)]
                     + [{"name": f"A{i + 1}", "x": x, "y": y} for i, (x, y) in enumerate(DIAGONAL)])
    c["identification"] = {"response": "strain", "stations": [f"G{j}" for j in range(1, 8)], "method": method,
                           "inertia": inertia, "accelerometers": ["A1", "A2", "A3"] if inertia == "sensors" else [],
                           "noise": {"level": 0.0}}
    return CaseSchema.model_validate(c).to_core()


def _core(case_dict):
    return CaseSchema.model_validate(case_dict).to_core()


@pytest.fixture(scope="module")
def slab():
    return modal_model(_core(presets.preset("baseline")).bridge)


def _stations(points):
    return [Station(f"A{i + 1}", x, y) for i, (x, y) in enumerate(points)]


def test_one_line_of_accelerometers_is_singular_and_the_warning_names_the_modes(slab):
    fit = layout.modal_fit(slab, _stations(ONE_LINE))
    assert fit.condition > 1e10 and fit.regularised and fit.kept == 2
    assert fit.unseen_modes() == [0, 1]  # the first bending mode and the first torsion mode
    text = layout.accelerometer_warning(slab, _stations(ONE_LINE))
    assert "cannot tell mode 1" in text and "mode 2" in text and "bending" in text and "torsion" in text
    assert "truncated SVD" in text and "A2 moved to x = 6 m, y = 0.5 m" in text
    # The suggestion holds: that layout is well conditioned.
    moved = [(3.2, 6.0), (6.0, 0.5), (8.8, 6.0)]
    assert layout.modal_fit(slab, _stations(moved)).condition < 10


def test_a_layout_no_single_accelerometer_mends_says_so(slab):
    """Four on the deck's centre line (y = 4 m): two combinations unseen, no one added or moved suffices."""
    points = ((6.0, 4.0), (3.0, 4.0), (9.0, 4.0), (4.5, 4.0))
    assert layout.suggest_accelerometer(slab, _stations(points)) == {}
    text = layout.accelerometer_warning(slab, _stations(points))
    assert "cannot tell mode 2" in text and "no single accelerometer added or moved" in text
    assert "one more accelerometer at" not in text and "moved to" not in text
    # A layout one accelerometer more mends is told where: two on one line, the third at mid-span near an edge.
    text = layout.accelerometer_warning(slab, _stations(((3.0, 6.0), (9.0, 6.0))))
    assert "one more accelerometer at x = 6 m, y = 0.5 m" in text


def test_layouts_in_use_are_well_conditioned_and_fit_by_plain_least_squares(slab):
    for points in (((3.2, 2.0), (6.0, 2.0), (3.2, 4.0)), ((3.0, 2.0), (6.0, 6.0), (9.0, 3.5))):
        fit = layout.modal_fit(slab, _stations(points))
        assert fit.condition < 10 and not fit.regularised
        assert layout.accelerometer_warning(slab, _stations(points)) is None
        acc = np.random.default_rng(1).standard_normal((50, 3))
        plain, *_ = np.linalg.lstsq(fit.phi, acc.T, rcond=None)
        assert np.array_equal(fit.solve(acc), plain.T)  # the regularisation is inactive: the same numbers


def _error_percent(case) -> tuple[float, list]:
    data = run_case(case).to_dict()
    return data["axles"][0]["error_percent"], data["identification"]["warnings"]


def test_regularised_fit_keeps_the_one_line_error_bounded(monkeypatch):
    case = _core(_with_accelerometers(ONE_LINE))
    error, warnings = _error_percent(case)
    assert error < 100.0  # 1.24e12 % with the plain least-squares fit
    assert any("cannot tell mode 1" in w for w in warnings)
    # Without the regularisation the same case explodes: the bound comes from the truncation.
    monkeypatch.setattr(layout, "FIT_CONDITION_LIMIT", np.inf)
    assert _error_percent(case)[0] > 1e6


@pytest.mark.parametrize("method,stations", [("paper", ("S5",)), ("paper", ("S1", "S2", "S4", "S5")),
                                             ("crossing", ("S1", "S2", "S4", "S5"))])
def test_regularised_one_line_fit_stays_under_100_percent_with_noise(method, stations):
    """The one-line layout under each per-instant method and noise up to 10 %: every error under 100 %
    (measured 7.8-11.7 %, 1.2e12 % before the regularisation)."""
    for level, seed in ((0.0, None), (0.05, 2), (0.1, 3)):
        c = _with_accelerometers(ONE_LINE, method=method, stations=stations)
        c["identification"]["noise"] = {"level": level, "seed": seed}
        data = run_case(_core(c)).to_dict()
        assert all(a["error_percent"] < 100.0 for a in data["axles"]), (level, data["axles"][0]["error_percent"])


def test_diagonal_layout_gives_bounded_static_weights_near_inertia_none():
    gross = {}
    for inertia in ("sensors", "none"):
        ident = run_case(_diagonal("moses", inertia)).identification
        gross[inertia] = ident.gross_weight_n[0]
    assert abs(gross["sensors"] / gross["none"] - 1.0) < 0.03  # ±5e10 kN before
    warnings = run_case(_diagonal("moses", "sensors")).identification.warnings
    assert any("cannot tell mode 2" in w and "mode 3" in w for w in warnings)


def test_diagonal_layout_whole_crossing_from_records_has_no_traceback():
    case = _diagonal("crossing", "sensors")
    result = run_case(case)  # raised numpy.linalg.LinAlgError before
    records = records_from_simulation(result, dataclasses.replace(case.identification,
                                                                  strain_formula=case.settings.strain_formula))
    out = identify_case(case, records)
    weights = [a["static_weight"] for a in out["axles"]]
    none = identify_case(dataclasses.replace(
        case, identification=dataclasses.replace(case.identification, inertia="none", accelerometers=())), records)
    assert abs(sum(weights) / sum(a["static_weight"] for a in none["axles"]) - 1.0) < 0.03
    assert any("cannot tell" in w for w in out["identification"]["warnings"])


def _refused_before_simulating(monkeypatch, case):
    def no_run(*args, **kwargs):
        raise AssertionError("simulated a case the layout checks should have refused")

    monkeypatch.setattr(case_module, "simulate", no_run)
    with pytest.raises(CaseError) as err:
        run_case(case)
    return err.value


def test_fewer_stations_than_axles_fails_before_the_run(monkeypatch):
    c = presets.preset("baseline")
    c["vehicles"] = [THREE_AXLES]
    c["identification"].update(method="moses", stations=["S2", "S5"])  # the schema refuses 'crossing' here
    case = _core(c)
    case = dataclasses.replace(case, identification=dataclasses.replace(case.identification, method="crossing"))
    err = _refused_before_simulating(monkeypatch, case)
    assert err.field == "identification.stations" and "up to 3 axles" in err.message and "'moses'" in err.message


def test_a_study_s_trucks_are_counted_each_alone():
    c = presets.preset("baseline")
    c["vehicles"] = [TWO_AXLES, dict(THREE_AXLES, start_position=-40.0)]
    c["identification"]["method"] = "moses"
    case = _core(c)
    two = dataclasses.replace(case.identification, stations=("S1", "S2"), method="paper")
    with pytest.raises(CaseError, match="vehicle 1 alone puts up to 3 axles"):
        layout.check_stations_for_axles(two, case.vehicles, 12.0, alone=True)
    layout.check_stations_for_axles(two, case.vehicles[:1], 12.0, alone=True)
    layout.check_stations_for_axles(dataclasses.replace(two, method="moses"), case.vehicles, 12.0, alone=True)


def test_detectors_an_axle_does_not_pass_are_refused_before_the_run(monkeypatch):
    c = presets.preset("baseline")
    c["vehicles"][0]["start_position"] = -2.0
    c["identification"]["kinematics"] = {"source": "detectors", "positions": [-4.0, -1.0]}
    err = _refused_before_simulating(monkeypatch, _core(c))
    assert err.field == "identification.kinematics.positions.0" and "x = -4 m" in err.message


def test_accelerometers_that_see_no_mode_are_refused(monkeypatch, slab):
    points = ((0.0, 2.0), (0.0, 4.0), (0.0, 6.0))  # on the supported edge
    with pytest.raises(CaseError) as err:
        layout.accelerometer_warning(slab, _stations(points))
    assert err.value.field == "identification.accelerometers" and "see none" in err.value.message
    err = _refused_before_simulating(monkeypatch, _core(_with_accelerometers(points)))
    assert err.field == "identification.accelerometers"


def test_residual_warning_says_when_the_inertia_estimate_dominates():
    res = Residual(relative_percent=40.0, noise_ratio=900.0, noise_percent=0.1, per_station_percent={},
                   inertia_percent=3e5)
    assert "dominates the residual" in residual_warning(res, "sensors")
    assert "bridge model or the axle paths" in residual_warning(res, "full")  # exact inertia: not an estimate
    smaller = dataclasses.replace(res, inertia_percent=60.0)
    assert "can account for it" in residual_warning(smaller, "sensors")
    assert "bridge model or the axle paths" in residual_warning(dataclasses.replace(res, inertia_percent=5.0),
                                                                "sensors")


def test_unregularised_one_line_residual_blames_the_inertia_estimate(monkeypatch):
    monkeypatch.setattr(layout, "FIT_CONDITION_LIMIT", np.inf)
    case = _core(_with_accelerometers(ONE_LINE, method="crossing", stations=("S1", "S2", "S4", "S5")))
    warnings = run_case(case).identification.warnings
    assert any("dominates the residual" in w for w in warnings)


def test_check_before_run_is_what_run_case_calls(slab):
    case = _core(_with_accelerometers(ONE_LINE))
    warnings = case_module.check_case_layout(slab, case)
    assert len(warnings) == 1 and "cannot tell mode 1" in warnings[0]
    assert case_module.check_case_layout(slab, dataclasses.replace(case, identification=None)) == []
    good = copy.deepcopy(_with_accelerometers(((3.2, 2.0), (6.0, 2.0), (3.2, 4.0))))
    assert case_module.check_case_layout(slab, _core(good)) == []
