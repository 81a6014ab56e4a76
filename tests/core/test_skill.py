"""The dynamic skill 1 − E_identified / E_constant (eq. 28 both) on constructed forces with a
closed-form answer: per axle, per group total (the intersection of the axles' time on the span),
and the study's summary by single axle, group total and truck class."""
from types import SimpleNamespace

import numpy as np
import pytest

from core.simulation.metrics import constant_error_percent, dynamic_skill, error_percent
from core.studies.skill import skill_summary, truck_skill

T = np.linspace(0.0, 1.0, 1001)
S = np.sin(2 * np.pi * 3.0 * T)
C = np.cos(2 * np.pi * 5.0 * T)
ALL = np.ones(T.size, dtype=bool)


@pytest.mark.parametrize(("share", "skill"), [(1.0, 1.0), (0.5, 0.5), (0.0, 0.0), (-1.0, -1.0), (0.25, 0.25), (1.5, 0.5)])
def test_skill_of_a_share_of_the_dynamic_part(share, skill):
    # true P + A sin, identified P + share·A sin: |E_id| = |1 − share| · E_const, so skill = 1 − |1 − share|
    p, a = 50e3, 8e3
    true = p + a * S
    ident = p + share * a * S
    assert dynamic_skill(ident, true, p, ALL) == pytest.approx(skill, abs=1e-12)
    # E_const in closed form: Σ|A sin| / Σ|P + A sin| (P > A: no sign change)
    assert constant_error_percent(p, true, ALL) == pytest.approx(100 * np.sum(np.abs(a * S)) / np.sum(true), rel=1e-12)


def test_skill_counts_missing_steps_as_zero_and_is_undefined_for_a_constant_truth():
    p, a = 50e3, 8e3
    true = p + a * S
    ident = true.copy()
    ident[:10] = np.nan  # nothing identified there: F_id = 0, as eq. 28 counts it
    e_id = 100 * np.sum(true[:10]) / np.sum(true)
    assert error_percent(ident, true, ALL) == pytest.approx(e_id, rel=1e-12)
    assert dynamic_skill(ident, true, p, ALL) == pytest.approx(1 - e_id / constant_error_percent(p, true, ALL), rel=1e-12)
    assert np.isnan(dynamic_skill(np.full(T.size, p), np.full(T.size, p), p, ALL))
    assert np.isnan(dynamic_skill(true, true, p, np.zeros(T.size, dtype=bool)))


def _axle(x, true, static):
    return SimpleNamespace(position_x_m=x, true_force_n=true, static_load_n=static)


def test_truck_skill_per_axle_and_per_group_total():
    # A steer axle and a tandem. The tandem's two axles bounce in antiphase (± B sin) about a common
    # C cos; the identification gets each axle's C cos but none of the antiphase part, so each axle's
    # skill is 1 − Σ|B sin| / Σ|B sin + C cos| while the group's total is exact (skill 1).
    L = 12.0
    x0 = -2.0 + 20.0 * T  # the steer axle, on the span for 0.1 < t < 0.7
    x1, x2 = x0 - 4.0, x0 - 5.3
    p, b, c = 40e3, 5e3, 3e3
    axles = [_axle(x0, p + 0.5 * b * S, p), _axle(x1, p + b * S + c * C, p), _axle(x2, p - b * S + c * C, p)]
    ident = [p + 0.25 * b * S, p + c * C, p + c * C]
    # outside the steps both tandem axles are on the span, axle 1's identified force is junk and axle
    # 2's missing: the group total ignores those steps, each axle's own skill does not
    both = np.logical_and.reduce([(a.position_x_m > 0) & (a.position_x_m < L) for a in axles[1:]])
    ident[1] = np.where(both, ident[1], 3 * p)
    ident[2] = np.where(both, ident[2], np.nan)
    res = SimpleNamespace(axles=axles)
    idr = SimpleNamespace(axles=[SimpleNamespace(identified_force_n=f) for f in ident])
    truck = SimpleNamespace(groups=((0,), (1, 2)))
    out = truck_skill(truck, res, idr, L)
    assert out["single_axle"] == [pytest.approx(0.5, abs=1e-12)]  # half of its dynamic part
    assert out["group_total"] == [pytest.approx(1.0, abs=1e-12)]
    on1 = (x1 > 0) & (x1 < L)
    expected = dynamic_skill(ident[1], axles[1].true_force_n, p, on1)
    assert out["axle"][1] == pytest.approx(expected, abs=1e-12) and expected < 0.5


def test_skill_summary_by_part_and_class():
    rows = [{"truck": {"configuration": "11"}, "best": {"dynamic_skill": {"axle": [0.2, 0.4], "single_axle": [0.2, 0.4],
                                                                          "group_total": []}}},
            {"truck": {"configuration": "12"}, "best": {"dynamic_skill": {"axle": [0.6, 0.0, 0.3],
                                                                          "single_axle": [0.6],
                                                                          "group_total": [float("nan")]}}},
            {"truck": {"configuration": "12"}, "best": {"dynamic_skill": {"axle": [1.0, 0.5, 0.5],
                                                                          "single_axle": [1.0],
                                                                          "group_total": [0.8]}}}]
    sk = skill_summary(rows)
    assert sk["single_axle"] == {"mean": pytest.approx(0.55), "median": pytest.approx(0.5), "n": 4}
    assert sk["group_total"] == {"mean": pytest.approx(0.8), "median": pytest.approx(0.8), "n": 1}  # NaN left out
    assert sk["by_class"]["11"]["group_total"] == {"mean": None, "median": None, "n": 0}
    assert sk["by_class"]["12"]["single_axle"]["mean"] == pytest.approx(0.8)
    assert sk["by_class"]["12"]["axle"]["n"] == 6


def test_table2_rows_carry_the_skill():
    from core.studies.table2 import table2, table2_csv, table2_markdown

    result = table2(seeds=(1,), workers=1)
    rows = {(r["id"], r["response"], r["axle"]): r for r in result["rows"]}
    base = rows[("baseline", "deflection", 0)]
    assert base["best_dynamic_skill"] > 0.9 and base["best_dynamic_skill_per_seed"] == [base["best_dynamic_skill"]]
    assert rows[("inertia-no", "deflection", 0)]["best_dynamic_skill"] < 0.5 < base["dynamic_skill"]
    assert "dynamic_skill" not in table2_csv(result).splitlines()[0]  # the CSV's columns do not move
    assert "| baseline | 0 | " in table2_markdown(result).split("Dynamic skill")[1]
