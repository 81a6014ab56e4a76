"""COST 323 accuracy classes of a weigh-in-motion system and their statistical acceptance test.

The European specification on weigh-in-motion of road vehicles (COST 323, 1999) classifies a WIM
system by the width of the interval that contains its relative weighing errors with a required
confidence. For a criterion (gross vehicle weight, group of axles, single axle, axle of a group)
and a sample of ``n`` relative errors with mean ``m`` and standard deviation ``s`` (both in %):

* each class has a tolerance ``δ`` (± %) per criterion (:data:`TOLERANCES_PERCENT`);
* the confidence level of the interval ``[−δ, +δ]`` for an individual weighing is estimated,
  with the uncertainty of ``m`` and ``s`` from a sample of ``n`` accounted for by Student's t:

  ``π = 1 − T_ν((δ − m)/s − t_ν/√n) − T_ν((δ + m)/s − t_ν/√n)``

  with ``ν = n − 1``, ``T_ν`` the upper tail of Student's t with ν degrees of freedom and ``t_ν``
  its two-sided 95 % point;
* the class is accepted for the criterion when ``π ≥ π0``, the minimum confidence level for the
  test's conditions and sample size:

  ``π0 = 2 Φ(u / κ − t_ν/√n) − 1``

  where ``u`` depends on the repeatability/reproducibility conditions of the test (r1 full
  repeatability: one vehicle, repeated passes; r2 extended repeatability: one vehicle, several
  speeds, loads or lateral positions; R1 limited reproducibility: a small fleet of test vehicles;
  R2 full reproducibility: vehicles taken from the traffic flow) and ``κ`` on the environmental
  conditions (I: within a day; II: over several days of a week or season; III: over a year).

A simulated traffic study draws its trucks from a population, as a sample of the traffic flow
does (R2), under one bridge state and temperature (I): that is the default here.

Smallest sample: the formula for π0 is only a confidence level while ``u/κ > t_ν/√n``; below
that it is zero or negative (n ≤ 3 for R2, I) and every class would pass, whatever the errors.
Just above, it asks for little (31.7 % at n = 4, 55.2 % at n = 5 for R2, I) because the t shift
swamps the interval. The specification tabulates π0 from n = 10 on, so a criterion with fewer
weighings than :func:`minimum_sample_size` is *not classified* (:attr:`CriterionResult.classified`
False, with the reason) rather than given a class.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

#: Class name → tolerance δ (± %) for gross weight, group of axles, single axle, axle of a group.
TOLERANCES_PERCENT: dict[str, dict[str, float]] = {
    "A(5)": {"gross_vehicle_weight": 5.0, "group_of_axles": 7.0, "single_axle": 8.0, "axle_of_group": 10.0},
    "B+(7)": {"gross_vehicle_weight": 7.0, "group_of_axles": 10.0, "single_axle": 11.0, "axle_of_group": 14.0},
    "B(10)": {"gross_vehicle_weight": 10.0, "group_of_axles": 13.0, "single_axle": 15.0, "axle_of_group": 20.0},
    "C(15)": {"gross_vehicle_weight": 15.0, "group_of_axles": 18.0, "single_axle": 20.0, "axle_of_group": 25.0},
    "D+(20)": {"gross_vehicle_weight": 20.0, "group_of_axles": 23.0, "single_axle": 25.0, "axle_of_group": 30.0},
    "D(25)": {"gross_vehicle_weight": 25.0, "group_of_axles": 28.0, "single_axle": 30.0, "axle_of_group": 35.0},
}
CLASSES = tuple(TOLERANCES_PERCENT)
#: What a sample that fits no class is called (the specification's class E: worse than D(25)).
WORSE_THAN_D = "E"
CRITERIA = ("gross_vehicle_weight", "group_of_axles", "single_axle", "axle_of_group")
#: Repeatability/reproducibility conditions of the test → u (a standard normal quantile).
TEST_CONDITIONS = {"r1": 2.675, "r2": 2.36, "R1": 2.155, "R2": 2.0}
#: Environmental conditions → κ, the factor that widens the interval for a longer test period.
ENVIRONMENT = {"I": 1.0, "II": 1.05, "III": 1.1}


#: The smallest sample size the specification's table of π0 starts from.
SMALLEST_TABULATED_SAMPLE = 10


def _check_sample(n: int) -> None:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"n: a COST 323 acceptance test needs a sample of at least 2 weighings, got {n!r}")


def minimum_confidence(n: int, test_conditions: str = "R2", environment: str = "I") -> float:
    """π0, the confidence level (fraction, 0..1) a class must reach for a sample of ``n`` weighings.

    Parameters
    ----------
    n : int
        Sample size (≥ 2).
    test_conditions : {"r1", "r2", "R1", "R2"}
    environment : {"I", "II", "III"}
    """
    _check_sample(n)
    if test_conditions not in TEST_CONDITIONS:
        raise ValueError(f"test_conditions: must be one of {tuple(TEST_CONDITIONS)}, got {test_conditions!r}")
    if environment not in ENVIRONMENT:
        raise ValueError(f"environment: must be one of {tuple(ENVIRONMENT)}, got {environment!r}")
    u = TEST_CONDITIONS[test_conditions] / ENVIRONMENT[environment]
    t = stats.t.ppf(0.975, n - 1)
    return float(2.0 * stats.norm.cdf(u - t / math.sqrt(n)) - 1.0)


def minimum_sample_size(test_conditions: str = "R2", environment: str = "I") -> int:
    """The fewest weighings a criterion is classified from: at least the specification's smallest
    tabulated sample (:data:`SMALLEST_TABULATED_SAMPLE`) and enough for π0 > 0.

    Parameters
    ----------
    test_conditions, environment : str
        See :func:`minimum_confidence`.
    """
    n = SMALLEST_TABULATED_SAMPLE
    # π0 grows with n towards 2Φ(u/κ) − 1 > 0, so this ends (at n = 10 for every listed condition).
    while minimum_confidence(n, test_conditions, environment) <= 0.0:
        n += 1
    return n


def confidence_level(delta_percent: float, mean_percent: float, std_percent: float, n: int) -> float:
    """π, the estimated confidence level (fraction) that one weighing's error lies within ±δ.

    Parameters
    ----------
    delta_percent : float
        Half-width δ of the interval (%).
    mean_percent, std_percent : float
        Sample mean and standard deviation of the relative errors (%).
    n : int
        Sample size (≥ 2).
    """
    _check_sample(n)
    if std_percent <= 0.0:
        return 1.0 if abs(mean_percent) < delta_percent else 0.0
    nu = n - 1
    shift = stats.t.ppf(0.975, nu) / math.sqrt(n)
    upper = stats.t.sf((delta_percent - mean_percent) / std_percent - shift, nu)
    lower = stats.t.sf((delta_percent + mean_percent) / std_percent - shift, nu)
    return float(max(0.0, 1.0 - upper - lower))


def smallest_tolerance(mean_percent: float, std_percent: float, n: int, pi0: float) -> float:
    """The smallest δ (%) whose confidence level reaches ``pi0`` (bisection; π grows with δ)."""
    lo, hi = 0.0, abs(mean_percent) + 50.0 * max(std_percent, 1e-9) + 1.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if confidence_level(mid, mean_percent, std_percent, n) >= pi0:
            hi = mid
        else:
            lo = mid
    return hi


@dataclass(frozen=True)
class CriterionResult:
    """The acceptance test of one criterion.

    Attributes
    ----------
    criterion : str
        One of :data:`CRITERIA`.
    n : int
        Weighings in the sample.
    mean_percent, std_percent : float or None
        Sample statistics of the relative errors (identified − static)/static × 100 (%); None when
        the sample is too small to give them (no weighing; one, for the standard deviation).
    pi0 : float or None
        Minimum confidence level required (fraction); None when not classified.
    accepted_class : str or None
        The tightest class whose tolerance reaches π0, or "E" (none does); None when not classified.
    delta_percent : float or None
        That class's tolerance δ (%); None for "E" and when not classified.
    pi : float or None
        The confidence level of that class's interval (fraction).
    delta_min_percent : float or None
        The smallest tolerance that would reach π0 (%); None when not classified.
    n_required : int
        The fewest weighings a class is decided from (:func:`minimum_sample_size`).
    """

    criterion: str
    n: int
    mean_percent: float | None
    std_percent: float | None
    pi0: float | None
    accepted_class: str | None
    delta_percent: float | None
    pi: float | None
    delta_min_percent: float | None
    n_required: int = SMALLEST_TABULATED_SAMPLE

    @property
    def classified(self) -> bool:
        """Whether the sample was large enough for a class (``n ≥ n_required``)."""
        return self.accepted_class is not None

    @property
    def reason(self) -> str | None:
        """Why the criterion is not classified (None when it is), e.g. "n = 3 weighings, at least 10 needed"."""
        if self.classified:
            return None
        return f"n = {self.n} weighing{'' if self.n == 1 else 's'}, at least {self.n_required} needed"

    def to_dict(self) -> dict:
        return {"class": self.accepted_class, "classified": self.classified, "not_classified": self.reason,
                "n": self.n, "n_required": self.n_required,
                "mean_percent": self.mean_percent, "std_percent": self.std_percent,
                "pi0_percent": None if self.pi0 is None else 100.0 * self.pi0,
                "pi_percent": None if self.pi is None else 100.0 * self.pi,
                "delta_percent": self.delta_percent, "delta_min_percent": self.delta_min_percent}


def classify(errors_percent, criterion: str, test_conditions: str = "R2", environment: str = "I") -> CriterionResult:
    """The COST 323 class of one criterion from a sample of relative errors (%).

    A sample of fewer than :func:`minimum_sample_size` weighings is not classified: the result has
    no class (``classified`` False, ``reason`` says how many were needed), and only its mean and
    standard deviation.

    Parameters
    ----------
    errors_percent : array_like
        Relative weighing errors, (WIM − static)/static × 100, one per vehicle (gross weight),
        group or axle. Non-finite values are left out.
    criterion : {"gross_vehicle_weight", "group_of_axles", "single_axle", "axle_of_group"}
    test_conditions, environment : str
        See :func:`minimum_confidence`.
    """
    if criterion not in CRITERIA:
        raise ValueError(f"criterion: must be one of {CRITERIA}, got {criterion!r}")
    n_required = minimum_sample_size(test_conditions, environment)
    e = np.asarray(errors_percent, dtype=float).ravel()
    e = e[np.isfinite(e)]
    n = int(e.size)
    m = float(np.mean(e)) if n else None
    s = float(np.std(e, ddof=1)) if n >= 2 else None
    if n < n_required:
        return CriterionResult(criterion=criterion, n=n, mean_percent=m, std_percent=s, pi0=None,
                               accepted_class=None, delta_percent=None, pi=None, delta_min_percent=None,
                               n_required=n_required)
    pi0 = minimum_confidence(n, test_conditions, environment)
    chosen, delta, pi = WORSE_THAN_D, None, None
    for name in CLASSES:
        d = TOLERANCES_PERCENT[name][criterion]
        p = confidence_level(d, m, s, n)
        if p >= pi0:
            chosen, delta, pi = name, d, p
            break
    return CriterionResult(criterion=criterion, n=n, mean_percent=m, std_percent=s, pi0=pi0, accepted_class=chosen,
                           delta_percent=delta, pi=pi, delta_min_percent=smallest_tolerance(m, s, n, pi0),
                           n_required=n_required)


def class_rank(name: str) -> int:
    """Position of a class from the tightest (0, A(5)) to "E" (len(CLASSES))."""
    return CLASSES.index(name) if name in CLASSES else len(CLASSES)


def overall_class(results) -> str | None:
    """The system's class: the loosest of its criteria's classes (every criterion must pass).

    Criteria without any weighing (say, groups of axles in a sample of 2-axle trucks) are not part
    of the test. None when a criterion that was weighed is not classified (too small a sample:
    the system's class is undecided there), or when no criterion was weighed.
    """
    weighed = [r for r in results if r.n > 0]
    if not weighed or any(not r.classified for r in weighed):
        return None
    worst = max(class_rank(r.accepted_class) for r in weighed)
    return CLASSES[worst] if worst < len(CLASSES) else WORSE_THAN_D
