"""Accuracy measures for identified loads: the paper's error (eq. 28) and COST 323 classes."""
from __future__ import annotations

import numpy as np

from ..vehicles.kinematics import on_span

#: COST 323 accuracy classes: name → (gross weight, single axle) tolerance, ± %.
COST323_CLASSES = (("A(5)", 5.0, 8.0), ("B+(7)", 7.0, 11.0), ("B(10)", 10.0, 15.0), ("C(15)", 15.0, 20.0),
                   ("D+(20)", 20.0, 25.0), ("D(25)", 25.0, 30.0))


def error_percent(identified, true, mask) -> float:
    """The paper's eq. 28, ``Σ|F_id − F_true| / Σ|F_true| × 100``, over the masked steps.

    Steps where nothing was identified (NaN) count as F_id = 0.
    """
    mask = np.asarray(mask, dtype=bool)
    ident = np.nan_to_num(np.asarray(identified, dtype=float)[mask], nan=0.0)
    ref = np.asarray(true, dtype=float)[mask]
    denom = float(np.sum(np.abs(ref)))
    return float(100.0 * np.sum(np.abs(ident - ref)) / denom) if denom > 0 else float("nan")


def axle_errors(position_x_m, identified, true, length_m: float, trim_fraction: float = 0.1) -> tuple[float, float]:
    """Error over the whole time the axle is on the bridge, and with the first and last
    ``trim_fraction`` of the span excluded (the paper's conclusion 5); both in %.

    "On the bridge" is ``0 < x < L``: an axle right over a support loads the support, not the span,
    and no response can see it.
    """
    x = np.asarray(position_x_m, dtype=float)
    on = on_span(x, length_m)
    inner = (x >= trim_fraction * length_m) & (x <= (1.0 - trim_fraction) * length_m)
    return error_percent(identified, true, on), error_percent(identified, true, inner)


def cost323_class(error_pct: float, kind: str = "gross") -> str | None:
    """Tightest COST 323 class whose tolerance contains a single weighing's error.

    COST 323 classes are defined on confidence intervals over a sample of vehicles; for one
    weighing this only says which class tolerance the error falls within. ``kind`` is "gross" or
    "axle". None when the error exceeds every class.
    """
    col = 1 if kind == "gross" else 2
    for row in COST323_CLASSES:
        if abs(error_pct) <= row[col]:
            return row[0]
    return None


def constant_error_percent(static_load, true, mask) -> float:
    """Eq. 28 of a constant equal to the true static load: ``Σ|P − F_true| / Σ|F_true| × 100`` over the
    masked steps (the error of a static weigher that knew the static load exactly)."""
    mask = np.asarray(mask, dtype=bool)
    return error_percent(np.full(mask.shape, float(static_load)), true, mask)


def dynamic_skill(identified, true, static_load, mask) -> float:
    """``1 − E_identified / E_constant`` (eq. 28 both, over the masked steps): how much of the
    dynamic part of the load the identification recovered beyond the true static load.

    1: the true force exactly; 0: no better than the exact static load; negative: worse. NaN when
    the true force is constant over the mask (E_constant = 0) or the mask is empty.
    """
    e_id = error_percent(identified, true, mask)
    e_const = constant_error_percent(static_load, true, mask)
    if not (np.isfinite(e_id) and np.isfinite(e_const)) or e_const <= 0.0:
        return float("nan")
    return float(1.0 - e_id / e_const)
