"""The study's 95 % intervals on static weights: on records with known white noise they cover the true
loads within the binomial spread of the sample, and the study's coverage block counts right."""
from types import SimpleNamespace

import numpy as np
import pytest

from core.identification import IdentificationSettings
from core.studies.intervals import coverage_summary, truck_coverage
from core.wim.weigh import Z95, static_covariance

from ._two_axles import two_axle_crossing


def _problem(rng, loads, sigma):
    # two axles 4 m apart crossing a 12 m span at 20 m/s, two stations: triangular influence lines
    t, _x, on, H = two_axle_crossing()
    R = np.einsum("tsa,a->ts", H, loads) + rng.normal(0.0, sigma, (t.size, 2))
    return SimpleNamespace(H=H, R=R, on=on)


def test_intervals_cover_the_truth_at_their_level_with_known_noise():
    rng = np.random.default_rng(11)
    loads = np.array([60e3, 90e3])
    n_rep, hits = 300, np.zeros(3)
    for _ in range(n_rep):
        W, C = static_covariance(_problem(rng, loads, sigma=2e4))
        sd = np.sqrt(np.r_[np.diag(C), C.sum()])
        est, true = np.r_[W, W.sum()], np.r_[loads, loads.sum()]
        hits += np.abs(est - true) <= Z95 * sd
    share = hits / n_rep
    # two binomial standard deviations, and 1 % for the HAC estimate's own small-sample bias (on 600
    # repetitions of other seeds, 12 and 13, it covered 93.3-94.5 %)
    spread = 2.0 * np.sqrt(0.95 * 0.05 / n_rep)
    assert np.all(np.abs(share - 0.95) <= spread + 0.01), share


def test_coverage_counts_trucks_groups_and_axles():
    truck = SimpleNamespace(axle_loads_n=(50e3, 40e3, 40e3), groups=((0,), (1, 2)))
    inside = {"axle": [[49e3, 51e3], [39e3, 41e3], [41e3, 42e3]], "group": [[79e3, 81e3]], "gross": [129e3, 131e3]}
    cov = truck_coverage(truck, inside)
    assert cov == {"gross": True, "group": [True], "axle": [True, True, False]}
    outside = {"axle": [[51e3, 52e3]] * 3, "group": [[81e3, 82e3]], "gross": [131e3, 132e3]}
    rows = [{"coverage": cov}, {"coverage": truck_coverage(truck, outside)}]
    summary = coverage_summary(rows)
    assert summary["gross_weight"] == 0.5 and summary["group"] == 0.5 and summary["axle"] == 2 / 6
    assert summary["n"] == {"gross_weight": 2, "group": 2, "axle": 6, "samples": 0, "group_samples": 0}
    assert summary["samples"] is None and summary["samples_by_truck"] is None  # no truck's method gave bands
    assert summary["binomial_half_width"]["axle"] == Z95 * np.sqrt(0.95 * 0.05 / 6)


def test_coverage_pools_the_samples_of_the_trucks_bands():
    truck = SimpleNamespace(axle_loads_n=(50e3,), groups=((0,),))
    iv = {"axle": [[49e3, 51e3]], "group": [], "gross": [49e3, 51e3]}
    counts = [{"inside": 90, "n": 100, "group_inside": 0, "group_n": 0, "model_uncertainty": 0.02},
              {"inside": 290, "n": 300, "group_inside": 45, "group_n": 50, "model_uncertainty": 0.02}]
    rows = [{"coverage": truck_coverage(truck, iv, c)} for c in counts] + [{"coverage": truck_coverage(truck, iv)}]
    summary = coverage_summary(rows)
    assert summary["samples"] == 380 / 400 and summary["n"]["samples"] == 400
    assert summary["group_samples"] == 0.9 and summary["n"]["group_samples"] == 50
    assert summary["samples_by_truck"] == {"min": 0.9, "median": (0.9 + 290 / 300) / 2, "max": 290 / 300, "n": 2}
    assert summary["samples_model_uncertainty"] == 0.02


def test_study_intervals_add_the_scale_and_redistribution_parts_of_the_model_term(monkeypatch):
    """The study's model uncertainty u adds u_s² W Wᵀ (u_s = SCALE_SHARE·u) and the redistribution parts
    (u_r = REDISTRIBUTION_SHARE·u over the truck, u_g = GROUP_SPLIT_SHARE·u inside a group;
    core.wim.weigh.model_scale_covariance): (u_s·W)² + (u_r² + u_g²) W² (1 − W²/ΣW²) to an axle's
    variance (the truck's two axles are one group), (u_s·ΣW)² alone to the gross weight's and the group's."""
    from core.studies import intervals

    rng = np.random.default_rng(5)
    problem = _problem(rng, np.array([60e3, 90e3]), sigma=2e4)
    monkeypatch.setattr(intervals, "build_problem", lambda *a, **k: problem)
    settings = IdentificationSettings()
    best = SimpleNamespace(influence="static")
    w = np.array([61e3, 88e3])

    def halves(u):
        iv = intervals.static_intervals(None, [], None, None, settings, best, w, ((0, 1),), u)
        return (np.array([(b - a) / 2 for a, b in iv["axle"]]), (iv["group"][0][1] - iv["group"][0][0]) / 2,
                (iv["gross"][1] - iv["gross"][0]) / 2, iv)

    a0, g0, s0, _ = halves(0.0)
    a1, g1, s1, iv = halves(0.02)
    u_s, u_r, u_g = (share * 0.02 for share in (intervals.SCALE_SHARE, intervals.REDISTRIBUTION_SHARE,
                                                intervals.GROUP_SPLIT_SHARE))
    assert iv["scale_uncertainty"] == pytest.approx(u_s) and iv["redistribution_uncertainty"] == pytest.approx(u_r)
    assert iv["group_split_uncertainty"] == pytest.approx(u_g)
    added = (u_s * w) ** 2 + (u_r ** 2 + u_g ** 2) * w ** 2 * (1.0 - w ** 2 / np.sum(w ** 2))
    np.testing.assert_allclose((a1 / Z95) ** 2 - (a0 / Z95) ** 2, added, rtol=1e-9)
    np.testing.assert_allclose((s1 / Z95) ** 2 - (s0 / Z95) ** 2, (u_s * w.sum()) ** 2, rtol=1e-9)
    np.testing.assert_allclose((g1 / Z95) ** 2 - (g0 / Z95) ** 2, (u_s * w.sum()) ** 2, rtol=1e-9)


def test_intervals_with_the_model_term_cover_a_known_scale_and_redistribution_error():
    """Records with known white noise of a model whose scale is off by ε_s ~ N(0, u_s²) and that moves
    load between the axles by ε_r ~ N(0, u_r²) (keeping the total): the HAC covariance plus the model
    term with those u_s, u_r covers the true loads within the binomial spread."""
    from core.wim.weigh import model_scale_covariance

    rng = np.random.default_rng(23)
    loads = np.array([60e3, 90e3])
    u_s, u_r = 0.02, 0.06
    n_rep, hits = 300, np.zeros(3)
    for _ in range(n_rep):
        W, C = static_covariance(_problem(rng, loads, sigma=1e4))
        # a model error: W' = (1 + ε_s) W + redistribution with the covariance stated
        R = model_scale_covariance(W, 0.0, u_r)
        W = (1.0 + rng.normal(0.0, u_s)) * W + rng.multivariate_normal(np.zeros(2), R, method="eigh")
        C = C + model_scale_covariance(W, u_s, u_r)
        sd = np.sqrt(np.r_[np.diag(C), C.sum()])
        hits += np.abs(np.r_[W, W.sum()] - np.r_[loads, loads.sum()]) <= Z95 * sd
    share = hits / n_rep
    spread = 2.0 * np.sqrt(0.95 * 0.05 / n_rep)
    assert np.all(np.abs(share - 0.95) <= spread + 0.01), share
