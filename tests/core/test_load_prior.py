"""The whole-crossing method's vehicle-dynamics prior (``IdentificationSettings.load_prior``): checked
with the field named, and on a constructed crossing it pulls the loads towards their static weights
as its standard deviation shrinks, while the default (None) leaves the weak prior of before."""
import numpy as np
import pytest

from core.errors import CaseError
from core.identification import IdentificationSettings
from core.identification.crossing import WholeCrossing
from core.identification.inputs import LOAD_PRIOR_RANGE, Problem
from core.identification.problem import check_settings

from ._two_axles import two_axle_crossing


def _problem(seed=3):
    t, _, on, H = two_axle_crossing()
    static = np.array([60e3, 90e3])
    # each axle's load bounces ±15 % at 2.5 Hz (body bounce) about its static weight
    F = static[None, :] * (1.0 + 0.15 * np.sin(2 * np.pi * 2.5 * t[:, None] + np.array([0.0, 1.0])))
    rng = np.random.default_rng(seed)
    R = np.einsum("tsa,ta->ts", H, F * on) + rng.normal(0.0, 2e3, (t.size, 2))  # about 1 % of the peak
    return Problem(H=H, R=R, on=on, h_scale=1.0), F, static, on


def _dynamic_part(load_prior):
    problem, F, static, on = _problem()
    s = IdentificationSettings(method="crossing", regularization=1.0, load_prior=load_prior)
    sol = WholeCrossing().solve(problem, s)
    W = sol.static_weights_n
    dev = [np.std(sol.forces_n[on[:, a], a] - W[a]) / W[a] for a in range(2)]
    err = [np.sqrt(np.mean((sol.forces_n[on[:, a], a] - F[on[:, a], a]) ** 2)) / static[a] for a in range(2)]
    return np.array(dev), np.array(err)


def test_a_tight_prior_holds_the_loads_at_their_static_weights_and_a_moderate_one_helps():
    dev_none, err_none = _dynamic_part(None)
    _, err_mid = _dynamic_part(0.3)
    dev_tight, _ = _dynamic_part(0.01)
    # the true dynamic part is 0.15 / √2 = 0.106 of the static weight (RMS); the weak default follows
    # it and more (two stations, two axles: the split is poorly determined; measured 0.14 and 0.20)
    assert np.all(dev_none > 0.1), dev_none
    # a standard deviation of 1 % of the mean static weight flattens it (measured 0.05 and 0.045)
    assert np.all(dev_tight < 0.5 * dev_none), (dev_tight, dev_none)
    # one of 30 % (a truck's dynamic loads) brings the forces nearer the truth (measured 0.10 / 0.16
    # of the static weight RMS with the weak prior, 0.066 / 0.055 with it)
    assert np.all(err_mid < 0.8 * err_none), (err_mid, err_none)


@pytest.mark.parametrize("bad", [0.0, -0.3, LOAD_PRIOR_RANGE[1] * 2, float("nan"), "strong"])
def test_load_prior_out_of_range_is_refused_naming_the_field(bad):
    with pytest.raises(CaseError) as exc:
        check_settings(IdentificationSettings(method="crossing", load_prior=bad))
    assert exc.value.field == "identification.load_prior"
    assert f"{LOAD_PRIOR_RANGE[0]:g}..{LOAD_PRIOR_RANGE[1]:g}" in exc.value.message


def test_the_field_setting_uses_the_tuned_prior_and_the_default_does_not():
    from core.studies.accuracy import FIELD_LOAD_PRIOR, field_setting

    assert IdentificationSettings().load_prior is None
    assert field_setting().settings.load_prior == FIELD_LOAD_PRIOR
    assert field_setting(load_prior=None).settings.load_prior is None
    check_settings(field_setting().settings)
    with pytest.raises(CaseError) as exc:
        field_setting(load_prior=-1.0)
    assert exc.value.field == "identification.load_prior"
    assert "vehicle-dynamics prior of 0.3" in field_setting().description
