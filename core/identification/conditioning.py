"""How well the stations separate the axles: conditioning of an identification problem.

Counting axles against stations is not enough. Two vehicles 5 cm apart in one lane have almost
the same influence values at every station at every instant: their columns of ``H`` are nearly
parallel, and any method divides the model error and noise by the small angle between them (the
paper's method gave 495 % and 469 % per-axle error there, the whole-crossing method 116 %).

Two measures, both on **column-equilibrated** matrices (each axle's column scaled to unit norm),
so that an axle merely near a support, whose influence is small but whose direction is distinct,
does not count as ill-conditioned (that is the separate, expected loss of information the trimmed
error leaves out, the paper's conclusion 5):

* ``per_step``: at each instant, the 2-norm condition number of the stations × axles-on-span matrix
  ``H_t`` (what a per-step solution such as the paper's eqs. 25–27 inverts);
* ``whole_crossing``: the condition number of the Gram matrix ``Σ_t H_tᵀ H_t`` of the axles' whole
  influence histories (what Moses' static weights invert, and what the whole-crossing method's
  data term rests on).

An axle's column is left out of ``H_t`` while its norm is below :data:`SUPPORT_FRACTION` of the
axle's largest, i.e. in the instants just after entry and before exit.

Thresholds (chosen on the paper's two-vehicle presets, the documented 3-axle truck and the 5 cm
case, not on the cases reported elsewhere): per-step condition numbers stay near 100–160 for the
paper's two vehicles 4 m apart on two stations, reach ≈ 2.6·10³ for the 3-axle truck's tandem on
four stations (the paper's method errs 77 / 44 / 22 % per axle there), and ≈ 6·10⁵ for the 5 cm
case; whole-crossing condition numbers are ≈ 4, 80 and 2.3·10⁴. Above :data:`WARN_CONDITION` a
warning sentence is returned; a whole-crossing condition above :data:`SINGULAR_CONDITION` is
refused (the loads of such axles are not determined by these stations at all).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import CaseError

#: Condition number above which the problem is reported as near-singular.
WARN_CONDITION = 1e3
#: Whole-crossing condition number above which identification is refused.
SINGULAR_CONDITION = 1e8
#: An axle's column counts in a step's matrix once its norm exceeds this share of its largest.
SUPPORT_FRACTION = 1e-3


@dataclass(frozen=True)
class Conditioning:
    """Condition numbers of an identification problem.

    Attributes
    ----------
    per_step : ndarray (n_t,)
        Column-equilibrated condition number of ``H_t`` at each step (1 with one axle, NaN with none,
        inf where more axles count than stations measure).
    whole_crossing : float
        Column-equilibrated condition number of the axles' Gram matrix over the crossing.
    worst_pair : tuple of int or None
        The two axles (indices into the problem's axles) whose histories are the most alike.
    """

    per_step: np.ndarray
    whole_crossing: float
    worst_pair: tuple[int, int] | None


def measure(H: np.ndarray, on: np.ndarray) -> Conditioning:
    """Conditioning of ``R = H F`` (``H`` of shape (n_t, n_s, n_a), ``on`` (n_t, n_a) axles on the span)."""
    n_t, n_s, n_a = H.shape
    per_step = np.full(n_t, np.nan)
    norms = np.linalg.norm(H, axis=1)  # (n_t, n_a)
    peak = norms.max(axis=0, initial=0.0)
    counted = on & (norms > SUPPORT_FRACTION * peak[None, :])
    per_step[counted.sum(axis=1) == 1] = 1.0
    multi = np.where(counted.sum(axis=1) >= 2)[0]
    if multi.size:
        patterns, group = np.unique(counted[multi], axis=0, return_inverse=True)
        for g, cols in enumerate(patterns):
            steps = multi[group.ravel() == g]
            idx = np.where(cols)[0]
            if idx.size > n_s:
                per_step[steps] = np.inf
                continue
            block = H[steps][:, :, idx] / norms[steps][:, None, idx]
            sv = np.linalg.svd(block, compute_uv=False)  # (n, k), descending
            with np.errstate(divide="ignore"):
                per_step[steps] = sv[:, 0] / sv[:, -1]
    whole, pair = np.nan, None
    if n_a >= 2:
        gram = np.einsum("tsa,tsb->ab", H, H)
        d = np.sqrt(np.diag(gram))
        if np.all(d > 0):
            unit = gram / np.outer(d, d)
            sv = np.linalg.svd(unit, compute_uv=False)
            # An exactly singular Gram matrix (two axles with the same influence history) is the most
            # singular case there is: infinite, whatever the platform's SVD rounds its last value to.
            whole = float(sv[0] / sv[-1]) if sv[-1] > 0.0 and np.isfinite(sv[0] / sv[-1]) else np.inf
            off = np.abs(unit - np.diag(np.diag(unit)))
            pair = tuple(int(i) for i in np.unravel_index(int(np.argmax(off)), off.shape))
    elif n_a == 1:
        whole = 1.0
    return Conditioning(per_step=per_step, whole_crossing=whole, worst_pair=pair)


def _intervals(mask: np.ndarray, time_s: np.ndarray, limit: int = 3) -> str:
    """'t = a–b s, c–d s' for the runs of True in ``mask`` (at most ``limit`` listed)."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    runs = list(zip(edges[::2], edges[1::2] - 1))
    text = ", ".join(f"{time_s[a]:.3f}–{time_s[b]:.3f} s" for a, b in runs[:limit])
    if len(runs) > limit:
        text += f" and {len(runs) - limit} more interval(s)"
    return "t = " + text


def warnings_for(cond: Conditioning, time_s: np.ndarray, axle_labels: Sequence[str], station_names: Sequence[str],
                 solves_each_step: bool) -> list[str]:
    """Sentences for ``identification.warnings``; raises :class:`CaseError` when the loads are not determined.

    Parameters
    ----------
    cond : Conditioning
    time_s : ndarray (n_t,)
    axle_labels : sequence of str
        One label per axle (e.g. "vehicle 0 axle 1").
    station_names : sequence of str
    solves_each_step : bool
        The strategy solves each instant on its own (the per-step measure then matters most).
    """
    stations = ", ".join(station_names)
    out = []
    pair = ""
    if cond.worst_pair is not None:
        a, b = cond.worst_pair
        pair = f"; {axle_labels[a]} and {axle_labels[b]} are the least separable"
    if cond.whole_crossing > SINGULAR_CONDITION:  # NaN (not measured) is not; infinite is the worst
        number = "infinite" if not np.isfinite(cond.whole_crossing) else f"{cond.whole_crossing:.2g}"
        raise CaseError("identification.stations",
                        f"the axle loads are not determined by stations {stations}: the axles' influence "
                        f"histories are linearly dependent (condition number {number} "
                        f"> {SINGULAR_CONDITION:.0e}{pair}); vehicles overlapping in one lane cannot be "
                        "weighed separately")
    if cond.whole_crossing > WARN_CONDITION:
        out.append(f"Near-singular identification: over the whole crossing the axles' influence histories at "
                   f"stations {stations} are nearly alike (condition number {cond.whole_crossing:.3g} "
                   f"> {WARN_CONDITION:.0e}{pair}), so errors in the records or the model are amplified "
                   "up to that many times; vehicles overlapping or passing in one lane are the usual cause.")
    bad = cond.per_step > WARN_CONDITION
    if solves_each_step and np.any(bad):
        worst = int(np.nanargmax(np.where(np.isfinite(cond.per_step), cond.per_step, -1.0)))
        peak = cond.per_step[bad].max()
        peak_text = "infinite" if not np.isfinite(peak) else f"up to {peak:.3g}"
        out.append(f"Near-singular identification at {_intervals(bad, time_s)}: the stations {stations} do not "
                   f"separate the axles on the span at those instants (per-step condition number {peak_text}, "
                   f"worst at t = {time_s[worst]:.3f} s, > {WARN_CONDITION:.0e}); the per-step solution there "
                   "amplifies errors accordingly. More or better-placed stations, or the whole-crossing method, "
                   "help.")
    return out
