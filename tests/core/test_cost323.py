"""COST 323 acceptance procedure: tolerances, minimum confidence levels and the class decision.

Reference numbers: COST 323, *European Specification on Weigh-in-Motion of Road Vehicles*,
version 3.0 (LCPC, Paris, 1999): its table of accuracy classes (tolerances δ per criterion) and its
table of the minimum confidence level π0 against test conditions and sample size. Provenance, said
plainly: the specification's text was not at hand when these tests were written. The tolerance
table and the π0 entries below (environmental repeatability I) are the specification's tables as
recalled from it, and the formulas of ``core.field.cost323`` follow a public implementation of the
specification's acceptance spreadsheet; the recalled π0 entries agree with the formula to within
0.15 points, which is the tolerance used. Check both tables against the published document before
relying on a class near a boundary. The class examples are worked by hand with the specification's
formula for π (Student's t, 95 % on the mean).
"""
import numpy as np
import pytest

from core.field import cost323


def test_tolerances_of_the_specification():
    # Class table: gross / group / single axle / axle of a group (± %).
    assert cost323.TOLERANCES_PERCENT["A(5)"] == {"gross_vehicle_weight": 5, "group_of_axles": 7, "single_axle": 8,
                                                  "axle_of_group": 10}
    assert cost323.TOLERANCES_PERCENT["B+(7)"]["single_axle"] == 11
    assert cost323.TOLERANCES_PERCENT["B(10)"]["group_of_axles"] == 13
    assert cost323.TOLERANCES_PERCENT["D(25)"]["axle_of_group"] == 35


@pytest.mark.parametrize("conditions, n, expected", [
    # π0 (%) in environment I, the specification's table as recalled (n = 10, 30, 60, 120; see the docstring).
    ("r1", 10, 95.0), ("r1", 30, 97.9), ("r1", 60, 98.4), ("r1", 120, 98.7),
    ("r2", 10, 90.0), ("r2", 30, 95.3), ("r2", 60, 96.4), ("r2", 120, 97.1),
    ("R1", 10, 85.0), ("R1", 30, 92.5), ("R1", 60, 94.2), ("R1", 120, 95.2),
    ("R2", 10, 80.0), ("R2", 30, 89.6), ("R2", 60, 91.8), ("R2", 120, 93.1),
])
def test_minimum_confidence_table(conditions, n, expected):
    assert 100 * cost323.minimum_confidence(n, conditions, "I") == pytest.approx(expected, abs=0.15)


def test_minimum_confidence_limits_and_environment():
    # n → ∞: π0 = 2Φ(u) − 1, i.e. 99.25 % for r1 and 95.45 % for R2 (the table's last column).
    assert 100 * cost323.minimum_confidence(10**7, "r1") == pytest.approx(99.25, abs=0.02)
    assert 100 * cost323.minimum_confidence(10**7, "R2") == pytest.approx(95.45, abs=0.02)
    # A longer test period (II, III) asks less confidence of the same interval.
    assert cost323.minimum_confidence(30, "R2", "III") < cost323.minimum_confidence(30, "R2", "II") \
        < cost323.minimum_confidence(30, "R2", "I")
    with pytest.raises(ValueError, match="test_conditions"):
        cost323.minimum_confidence(30, "R3")
    with pytest.raises(ValueError, match="at least 2"):
        cost323.minimum_confidence(1)


def test_confidence_level_by_hand():
    # m = 0, s = 2 %, n = 100, δ = 5 %: t(99, 97.5 %) = 1.9842, shift 0.19842;
    # (5/2 − 0.19842) = 2.30158 → upper tail of t(99) = 0.01172 on each side → π = 0.97656.
    assert cost323.confidence_level(5.0, 0.0, 2.0, 100) == pytest.approx(0.97656, abs=2e-4)
    # A bias moves the interval off centre: π falls.
    assert cost323.confidence_level(5.0, 1.0, 2.0, 100) < cost323.confidence_level(5.0, 0.0, 2.0, 100)


def _sample(mean, std, n):
    """n values with exactly the given sample mean and standard deviation (ddof = 1)."""
    z = np.random.default_rng(0).standard_normal(n)
    z = (z - z.mean()) / z.std(ddof=1)
    return mean + std * z


def test_class_decision_worked_examples():
    # Traffic sample, R2-I, n = 100: π0 = 2Φ(2 − 0.19842) − 1 = 92.83 %.
    # Gross weight m = 0, s = 2 %: π(5 %) = 97.7 % ≥ π0 → A(5).
    r = cost323.classify(_sample(0.0, 2.0, 100), "gross_vehicle_weight")
    assert r.accepted_class == "A(5)" and r.pi0 == pytest.approx(0.9283, abs=5e-4)
    # s = 3 %: π(5 %) = 1 − 2·T(1.4683) = 85.5 % < π0; π(7 %) = 1 − 2·T(2.1350) = 96.5 % → B+(7).
    r = cost323.classify(_sample(0.0, 3.0, 100), "gross_vehicle_weight")
    assert r.accepted_class == "B+(7)" and r.delta_percent == 7.0
    assert r.pi == pytest.approx(0.965, abs=2e-3)
    # Single axles m = −2 %, s = 6 %: δ = 15 gives π = 1 − T(2.635) − T(1.968) = 97.0 % → B(10) (δ 15),
    # while δ = 11 gives 1 − T(1.968) − T(1.302) = 87.6 % < π0.
    r = cost323.classify(_sample(-2.0, 6.0, 100), "single_axle")
    assert r.accepted_class == "B(10)"
    # The same sample is fine for 100 runs but fails the stricter r1 test (π0 = 98.9 % at n = 100).
    assert cost323.classify(_sample(-2.0, 6.0, 100), "single_axle", "r1").accepted_class == "C(15)"
    # Hopeless: E.
    assert cost323.classify(_sample(0.0, 40.0, 50), "gross_vehicle_weight").accepted_class == "E"


def test_smallest_tolerance_is_the_class_boundary():
    e = _sample(0.5, 2.5, 60)
    r = cost323.classify(e, "gross_vehicle_weight")
    assert cost323.confidence_level(r.delta_min_percent, r.mean_percent, r.std_percent, r.n) == pytest.approx(r.pi0,
                                                                                                              abs=1e-6)
    assert r.delta_min_percent <= r.delta_percent


def test_overall_class_is_the_worst():
    a = cost323.classify(_sample(0.0, 1.0, 40), "gross_vehicle_weight")
    b = cost323.classify(_sample(0.0, 6.0, 40), "single_axle")
    assert cost323.overall_class([a, b]) == b.accepted_class != a.accepted_class


def test_smallest_sample_a_class_is_decided_from():
    # π0 ≤ 0 below n = 4 (R2, I): every class would pass. The table starts at n = 10: so does a class.
    assert cost323.minimum_confidence(3, "R2", "I") <= 0.0 < cost323.minimum_confidence(4, "R2", "I")
    for conditions in cost323.TEST_CONDITIONS:
        for environment in cost323.ENVIRONMENT:
            assert cost323.minimum_sample_size(conditions, environment) == 10
            assert cost323.minimum_confidence(10, conditions, environment) > 0.0


@pytest.mark.parametrize("n", [9, 10, 11])
def test_sample_just_below_the_limit_is_not_classified_just_above_is(n):
    r = cost323.classify(_sample(0.0, 1.0, n), "gross_vehicle_weight")
    assert r.n == n and r.n_required == 10
    assert r.mean_percent == pytest.approx(0.0, abs=1e-12) and r.std_percent == pytest.approx(1.0)
    d = r.to_dict()
    if n < 10:
        assert not r.classified and r.accepted_class is None and r.pi0 is None and r.delta_min_percent is None
        assert r.reason == "n = 9 weighings, at least 10 needed"
        assert d["class"] is None and d["classified"] is False and d["not_classified"] == r.reason
        assert d["pi0_percent"] is None and d["delta_min_percent"] is None
    else:
        # s = 1 %: π(5 %) is close to 1 and π0 (80.1 % at n = 10) is reached: A(5).
        assert r.classified and r.accepted_class == "A(5)" and r.reason is None
        assert d["classified"] is True and d["not_classified"] is None and 0.80 < r.pi0 < 0.82


def test_a_tiny_sample_no_longer_passes_every_class():
    # Three weighings 40 % apart: π0 < 0 at n = 3, which used to accept A(5); now no class at all.
    r = cost323.classify([-40.0, 0.0, 40.0], "gross_vehicle_weight")
    assert not r.classified and r.reason == "n = 3 weighings, at least 10 needed"
    # The same spread over ten weighings is a class, and the right one: E.
    assert cost323.classify(_sample(0.0, 40.0, 10), "gross_vehicle_weight").accepted_class == "E"
    one = cost323.classify([1.0], "single_axle")
    assert one.reason == "n = 1 weighing, at least 10 needed" and one.mean_percent == 1.0 and one.std_percent is None
    none = cost323.classify([], "group_of_axles")
    assert none.n == 0 and none.mean_percent is None and not none.classified


def test_overall_class_undecided_when_a_weighed_criterion_is_not_classified():
    gross = cost323.classify(_sample(0.0, 1.0, 40), "gross_vehicle_weight")
    axles = cost323.classify(_sample(0.0, 6.0, 40), "single_axle")
    few_groups = cost323.classify(_sample(0.0, 1.0, 4), "group_of_axles")
    no_groups = cost323.classify([], "group_of_axles")
    # Groups never weighed (a sample of 2-axle trucks) are not part of the test ...
    assert cost323.overall_class([gross, axles, no_groups]) == axles.accepted_class
    # ... but groups weighed four times leave the system's class undecided.
    assert cost323.overall_class([gross, axles, few_groups]) is None
    assert cost323.overall_class([no_groups]) is None
