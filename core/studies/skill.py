"""The dynamic skill of identified forces: do the time-varying loads beat a static weight?

``dynamic_skill = 1 − E_identified / E_constant`` (:func:`core.simulation.metrics.dynamic_skill`),
both eq. 28 errors, ``E_constant`` the error of a constant equal to the true static load. It is
computed

* for every identified axle, over the steps it is on the span (``0 < x < L``);
* for every group's total force (the sum of a tandem's or tridem's axles, which is what the records
  can separate), over the steps where **every** axle of the group is on the span (an axle off the
  span is not identified, so a partial sum would compare a part with the whole), against the sum of
  the group's true forces and static loads;

and summarised over trucks by single axle (the axles that form a group of one) and group total, and
by truck class (configuration code).
"""
from __future__ import annotations

import numpy as np

from ..simulation.metrics import dynamic_skill


def truck_skill(truck, res, ident, length_m: float) -> dict:
    """One truck's skills: ``axle`` (every axle), ``single_axle`` and ``group_total`` (lists)."""
    def on(ax):
        return (ax.position_x_m > 0.0) & (ax.position_x_m < length_m)

    axles = [dynamic_skill(ident.axles[a].identified_force_n, ax.true_force_n, ax.static_load_n, on(ax))
             for a, ax in enumerate(res.axles)]
    groups = [list(g) for g in truck.groups]
    single = [axles[g[0]] for g in groups if len(g) == 1]
    totals = []
    for g in (g for g in groups if len(g) > 1):
        mask = np.logical_and.reduce([on(res.axles[a]) for a in g])
        ident_sum = sum(np.nan_to_num(np.asarray(ident.axles[a].identified_force_n, dtype=float), nan=0.0) for a in g)
        true_sum = sum(np.asarray(res.axles[a].true_force_n, dtype=float) for a in g)
        totals.append(dynamic_skill(ident_sum, true_sum, sum(res.axles[a].static_load_n for a in g), mask))
    return {"axle": [float(s) for s in axles], "single_axle": [float(s) for s in single],
            "group_total": [float(s) for s in totals]}


def skill_stats(values) -> dict:
    """``mean``, ``median`` and ``n`` of the finite values (None when there are none)."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if v.size == 0:
        return {"mean": None, "median": None, "n": 0}
    return {"mean": float(v.mean()), "median": float(np.median(v)), "n": int(v.size)}


def skill_summary(rows: list[dict], key: str = "best") -> dict:
    """The study's ``dynamic_skill`` block: ``single_axle``, ``group_total``, ``axle`` (every axle) and
    ``by_class`` (configuration → the same three), from each truck row's ``rows[i][key]["dynamic_skill"]``."""
    def block(sel):
        return {part: skill_stats([s for r in sel for s in r[key]["dynamic_skill"][part]])
                for part in ("single_axle", "group_total", "axle")}

    classes = sorted({r["truck"]["configuration"] for r in rows})
    out = block(rows)
    out["by_class"] = {c: block([r for r in rows if r["truck"]["configuration"] == c]) for c in classes}
    return out
