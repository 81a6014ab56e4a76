"""The accuracy study's lateral option (never the truth by default), its absolute sensor noise, and
realistic setting 2 ("field"): the truth's end restraint in the stated band, the nominal pinned model,
and the CLI's --setting / --lateral."""
import dataclasses
import json

import numpy as np
import pytest

from core.bridge.cache import modal_model
from core.errors import CaseError
from core.responses.influence import influence_matrix, influence_surface
from core.responses.stations import Station
from core.studies import field_setting as fs
from core.studies.accuracy import baseline_setting, field_setting, named_setting, run_study
from core.vehicles.traffic import LANES_Y_M

QUIET = fs.AbsoluteNoise.none()


def test_field_truth_takes_15_to_25_percent_off_the_midspan_moment():
    s = field_setting()
    truth, model = modal_model(s.bridge), modal_model(s.model.bridge)
    pinned = modal_model(dataclasses.replace(s.bridge, support_rotational_stiffness=0.0, softened_zone=None))
    assert s.bridge.support_rotational_stiffness > 0 and s.bridge.softened_zone is not None
    assert s.model.bridge.support_rotational_stiffness == 0.0 and s.model.bridge.softened_zone is None
    assert (model.n_modes, s.model.bridge.nx, s.model.bridge.ny) == (10, 24, 16)
    st = Station("C", 6.0, 4.0)
    axle = (np.array([6.0, 6.0]), np.array([3.1, 4.9]))  # an axle of 1.8 m track centred at mid-span
    restrained = dataclasses.replace(s.bridge, softened_zone=None)
    ratio = (influence_matrix([influence_surface(modal_model(restrained), st, "strain")], *axle).sum()
             / influence_matrix([influence_surface(pinned, st, "strain")], *axle).sum())
    assert 0.75 <= ratio <= 0.85
    assert truth.frequencies_hz[0] > 1.1 * pinned.frequencies_hz[0]


def test_absolute_noise_is_its_rms_with_the_offset_removed_before_arrival():
    t = np.arange(4000) * 1e-3
    quiet = t < 0.5
    rng = np.random.default_rng(4)
    out = fs.AbsoluteNoise().corrupt(np.zeros((t.size, 3)), "deflection", t, quiet, rng)
    assert np.allclose(out[quiet].mean(axis=0), 0.0, atol=1e-15)
    # 2 µm RMS white noise; the offsets (0.1 mm σ) gone but for the quiet mean's error and 4 s of drift
    assert np.std(out, axis=0) == pytest.approx(np.full(3, 2e-6), rel=0.1)
    assert np.all(np.abs(out.mean(axis=0)) < 1e-6)


def test_lateral_options_are_checked():
    with pytest.raises(CaseError) as err:
        fs.check_lateral("estimated", baseline_setting().stations)
    assert err.value.field == "lateral" and "line of at least three strain gauges" in str(err.value)
    with pytest.raises(CaseError) as err:
        fs.check_lateral("wander", ())
    assert err.value.field == "lateral"
    with pytest.raises(CaseError) as err:
        field_setting(lateral="true")
    assert err.value.field == "lateral"
    with pytest.raises(CaseError) as err:
        named_setting("pristine")
    assert err.value.field == "setting"
    line = fs.check_lateral("estimated", field_setting().stations)
    assert [s.name for s in line] == ["G1", "S2", "G3", "S5", "G5", "G6", "G7"]


def test_study_hands_the_lane_centre_not_the_true_position():
    study = run_study(named_setting("field"), 2, seed=3)
    assert study["setting"]["lateral"] == "lane_centre" and study["setting"]["noise"]["model"] == "absolute"
    for r in study["trucks"]:
        lane_y = LANES_Y_M[r["truck"]["lane"]]
        assert r["lateral"]["used_m"] == lane_y and r["lateral"]["true_m"] == r["truck"]["lateral_position_m"]
        assert r["lateral"]["error_m"] == pytest.approx(lane_y - r["truck"]["lateral_position_m"])
        assert r["lateral"]["error_m"] != 0.0  # the wander
        assert len(r["best"]["dynamic_skill"]["axle"]) == len(r["truck"]["axle_loads_n"])
    sk = study["dynamic_skill"]
    assert set(sk) == {"single_axle", "group_total", "axle", "by_class"}
    assert sk["axle"]["n"] == sum(len(r["truck"]["axle_loads_n"]) for r in study["trucks"])
    assert study["lateral_error_m"]["n"] == 2
    json.dumps(study, allow_nan=False)


def test_estimated_lateral_position_through_an_exact_model():
    # the gauge line's estimate with the nominal slab as both truth and model and quiet sensors: the
    # fit itself, within 0.15 m (the model error of the field setting is what moves it there)
    s = field_setting("estimated", calibrated=False, sensor_noise=QUIET)
    nominal = dataclasses.replace(s.bridge, support_rotational_stiffness=0.0, softened_zone=None)
    model = dataclasses.replace(s.model, bridge=dataclasses.replace(nominal, n_modes=20))
    study = run_study(dataclasses.replace(s, bridge=nominal, model=model), 2, seed=3)
    errors = [abs(r["lateral"]["error_m"]) for r in study["trucks"]]
    assert max(errors) < 0.15
    assert study["setting"]["lateral_stations"] == ["G1", "S2", "G3", "S5", "G5", "G6", "G7"]


def test_cli_study_settings(tmp_path, capsys):
    from app.cli import main

    assert main(["study", "stream", "--setting", "field", "-o", str(tmp_path / "s")]) == 2
    assert "--setting" in capsys.readouterr().err
    assert main(["study", "accuracy", "--setting", "realistic", "--lateral", "estimated", "--trucks", "2",
                 "-o", str(tmp_path / "r")]) == 2
    assert "lateral" in capsys.readouterr().err
    assert main(["study", "accuracy", "--setting", "field", "--trucks", "2", "--seed", "3", "-o",
                 str(tmp_path / "f")]) == 0
    study = json.loads((tmp_path / "f" / "accuracy.json").read_text())
    assert study["setting"]["lateral"] == "lane_centre" and "partly fixed" in study["setting"]["description"]
    md = (tmp_path / "f" / "accuracy.md").read_text()
    assert "--setting field --trucks 2 --seed 3" in md and "Dynamic skill" in md
