"""95 % bands on identified time-varying forces: on a constructed crossing with known white noise the
posterior bands hold the true force at their level (within the binomial spread of independent samples),
and a simulation's result carries each axle's and each group total's band and dynamic skill."""
import json
from dataclasses import replace
from types import SimpleNamespace

import numpy as np

import core
from core import presets
from core.identification import Problem, get_strategy
from core.identification.uncertainty import Z95, band_std, bias_scale, force_covariance
from core.simulation.metrics import constant_error_percent, dynamic_skill, error_percent

from ._two_axles import two_axle_crossing


def _problem(rng, sigma, amplitude=0.05):
    """Two axles 4 m apart crossing a 12 m span at 20 m/s, two stations (triangular influence lines), true
    forces that vary slowly about their static loads by ``amplitude`` (0: constant)."""
    t, x, on, H = two_axle_crossing()
    H /= np.max(np.abs(H))
    wave = np.sin(2 * np.pi * np.array([1.5, 2.0])[None, :] * t[:, None])
    F = np.array([60e3, 90e3])[None, :] * (1.0 + amplitude * wave)
    R = np.einsum("tsa,ta->ts", H, F) + rng.normal(0.0, sigma, (t.size, 2))
    return Problem(H=H, R=R, on=on, h_scale=1.0), np.where(on, F, np.nan)


#: Sampled instants: one per axle, both well inside the span, far from each other in time, so that
#: the samples are independent (one pair per realisation of the noise).
_STEPS = (300, 500)
#: 300 realisations x 2 instants.
_N = 600
_SPREAD = 2.0 * np.sqrt(0.95 * 0.05 / _N)  # two binomial standard deviations of the share


def _coverage(method: str, seed: int, amplitude: float, bias: bool = False) -> float:
    rng = np.random.default_rng(seed)
    strategy, settings = get_strategy(method), SimpleNamespace(regularization="auto")
    hits = []
    for _ in range(_N // 2):
        problem, F_true = _problem(rng, 2e3, amplitude)
        sol = strategy.solve(problem, settings)
        std, _ = band_std(force_covariance(method, problem, sol), sol.forces_n, [],
                          bias=bias_scale(method) if bias else (0.0, 0.0))
        for a, step in enumerate(_STEPS):
            hits.append(abs(sol.forces_n[step, a] - F_true[step, a]) <= Z95 * std[step, a])
    return float(np.mean(hits))


def test_whole_crossing_posterior_bands_cover_a_constant_truth_at_their_level():
    # The truth is what the smoothness prior expects (no dynamics): the posterior alone must hold it at
    # 95 %, within two binomial standard deviations and 1 % for the noise level's own estimate (the
    # standardised errors' spread was 1.04 on this seed, 0.99 on seed 41: 92.7 / 95.3 % covered).
    share = _coverage("crossing", seed=21, amplitude=0.0)
    assert abs(share - 0.95) <= _SPREAD + 0.01, share


def test_whole_crossing_bands_with_the_bias_term_cover_a_varying_truth():
    # A 5 % dynamic load at 1.5-2 Hz: the smoothing GCV chooses biases the posterior mean (standardised
    # error 0.65 on average at the first axle's instant) and the posterior alone covers 89.5 % here,
    # the regularisation bias. The bias term (tuned on trucks, CROSSING_BIAS_SCALE) holds it, here
    # conservatively (100 %).
    assert _coverage("crossing", seed=21, amplitude=0.05, bias=True) >= 0.95 - _SPREAD


def test_per_step_bands_cover_at_their_level_with_known_noise():
    share = _coverage("paper", seed=22, amplitude=0.05)
    assert abs(share - 0.95) <= _SPREAD, share


def test_moses_gives_no_band():
    problem, _ = _problem(np.random.default_rng(1), 2e3)
    sol = get_strategy("moses").solve(problem, SimpleNamespace(regularization="auto"))
    assert force_covariance("moses", problem, sol) is None


def test_bands_widen_with_the_model_uncertainty_and_the_bias_term():
    cov = np.zeros((3, 2, 2))
    cov[:, 0, 0], cov[:, 1, 1], cov[:, 0, 1] = 4.0, 9.0, 1.0
    cov[:, 1, 0] = 1.0
    F = np.array([[10.0, 20.0], [12.0, 20.0], [14.0, 20.0]])
    std, totals = band_std(cov, F, [[0, 1]])
    assert np.allclose(std, np.sqrt([4.0, 9.0])) and np.allclose(totals[0], np.sqrt(4.0 + 9.0 + 2.0))
    std, totals = band_std(cov, F, [[0, 1]], model_uncertainty=0.1, bias=(0.5, 0.25))
    spread = np.std([10.0, 12.0, 14.0])  # the second axle's force is constant: no bias term
    assert np.allclose(std[:, 0], np.sqrt(4.0 + (0.1 * F[:, 0]) ** 2 + (0.5 * spread) ** 2))
    assert np.allclose(std[:, 1], np.sqrt(9.0 + (0.1 * 20.0) ** 2))
    assert np.allclose(totals[0], np.sqrt(15.0 + (0.1 * F.sum(axis=1)) ** 2 + (0.25 * spread) ** 2))


def test_result_carries_each_axles_band_and_dynamic_skill():
    case = presets.case("two-vehicles-same-lane")
    case = replace(case, identification=replace(case.identification, method="crossing",
                                                noise=replace(case.identification.noise, level=0.02, seed=5)))
    result = core.run_case(case)
    doc = result.to_dict()
    json.dumps(doc, allow_nan=False)  # strict JSON: the bands are null off the span, never NaN
    L = result.bridge_length_m
    for entry, ax, ident in zip(doc["axles"], result.axles, result.identification.axles):
        on = (ax.position_x_m > 0) & (ax.position_x_m < L)
        F = ident.identified_force_n
        assert entry["error_identified_percent"] == error_percent(F, ax.true_force_n, on)
        assert entry["error_constant_percent"] == constant_error_percent(ax.static_load_n, ax.true_force_n, on)
        assert entry["dynamic_skill"] == dynamic_skill(F, ax.true_force_n, ax.static_load_n, on)
        low = np.array([np.nan if v is None else v for v in entry["band"]["low"]])
        high = np.array([np.nan if v is None else v for v in entry["band"]["high"]])
        assert np.array_equal(np.isfinite(low), np.isfinite(F)) and np.all(low[on] < F[on]) and np.all(F[on] < high[on])
        assert np.allclose((low + high)[on] / 2, F[on])
    block = doc["identification"]["bands"]
    assert block["level"] == 0.95 and block["model_uncertainty"] == 0.0 and "posterior" in block["method"]
    arrays = result.to_arrays()
    assert {"v0.a0.band_low", "v0.a0.band_high", "v1.a0.band_high"} <= set(arrays)
    from core.simulation.results import unit_of

    assert unit_of("v0.a0.band_low") == "N"


def test_skill_of_a_constructed_identification():
    # the identified force halves the true force's deviation from its static load: skill 0.5
    t = np.linspace(0.0, 1.0, 101)
    true = 50e3 + 5e3 * np.sin(2 * np.pi * 3 * t)
    ident = 50e3 + 2.5e3 * np.sin(2 * np.pi * 3 * t)
    on = np.ones(t.size, dtype=bool)
    assert np.isclose(dynamic_skill(ident, true, 50e3, on), 0.5)
    from core.simulation.results import _skill_fields

    fields = _skill_fields(ident, true, 50e3, on)
    assert np.isclose(fields["dynamic_skill"], 0.5)
    assert np.isclose(fields["error_identified_percent"], fields["error_constant_percent"] / 2)


def _truck_case(method: str):
    """A truck of the study's population with a group of axles, alone on the idealised setting's slab."""
    from core.cases.case import Case
    from core.studies.accuracy import baseline_setting, study_trucks
    from core.vehicles.roughness import RoughnessSpec

    setting = baseline_setting(realistic=False)
    truck = next(t for t in study_trucks(10, seed=7) if any(len(g) > 1 for g in t.groups))
    case = Case(bridge=setting.bridge, vehicles=(truck.core_vehicle(),),
                road=RoughnessSpec(phi0_m3=setting.roughness_m3, seed=truck.road_seed), stations=setting.stations,
                settings=setting.solver, identification=replace(setting.settings, method=method))
    return case, truck


def test_moses_result_has_group_totals_and_skill_without_bands():
    case, truck = _truck_case("moses")
    doc = core.run_case(case).to_dict()
    assert doc["identification"]["bands"] is None and all("band" not in ax for ax in doc["axles"])
    groups = doc["identification"]["groups"]
    assert [g["axles"] for g in groups] == [list(g) for g in truck.groups if len(g) > 1]
    assert all(g["band"] is None and g["dynamic_skill"] is not None for g in groups)


def test_result_carries_each_group_totals_band_and_skill():
    case, truck = _truck_case("crossing")
    result = core.run_case(case)
    doc = result.to_dict()
    json.dumps(doc, allow_nan=False)
    groups = doc["identification"]["groups"]
    assert [g["axles"] for g in groups] == [[a for a in g] for g in truck.groups if len(g) > 1]
    L = result.bridge_length_m
    for g in groups:
        members = [result.axles[a] for a in g["axles"]]
        on = np.logical_and.reduce([(ax.position_x_m > 0) & (ax.position_x_m < L) for ax in members])
        ident = np.sum([result.identification.axles[a].identified_force_n for a in g["axles"]], axis=0)
        true = np.sum([ax.true_force_n for ax in members], axis=0)
        static = sum(ax.static_load_n for ax in members)
        assert np.allclose(np.array([np.nan if v is None else v for v in g["identified_force"]])[on], ident[on])
        assert g["dynamic_skill"] == dynamic_skill(ident, true, static, on)
        assert g["error_constant_percent"] == constant_error_percent(static, true, on)
        low = np.array([np.nan if v is None else v for v in g["band"]["low"]])
        assert np.array_equal(np.isfinite(low), on) and np.all(low[on] < ident[on])
        prefix = f"v0.g{g['axles'][0]}-{g['axles'][-1]}"
        assert {f"{prefix}.band_low", f"{prefix}.identified_force", f"{prefix}.true_force"} <= set(result.to_arrays())
