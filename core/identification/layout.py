"""Checks of a sensor layout before a run, and the accelerometers' modal fit they judge.

**The accelerometers' modal fit** (``inertia="sensors"``). With ``k`` accelerometers the ``k`` lowest
modes' accelerations are fitted by least squares to the records: ``Φ_a q̈ = a`` with ``Φ_a`` the
mode shapes at the accelerometers (k × k). Whether the accelerometers tell those modes apart is the
conditioning of ``Φ_a``, measured with each mode scaled by its largest amplitude on the deck (so a mode
counts as seen by how much of its own motion the accelerometers catch, whatever its mass
normalisation): :class:`ModalFit`. Three accelerometers on one line along the span see a bending
mode and a torsion mode with the same shape along that line; on a line through the deck's centre
point-symmetric about it, the two modes antisymmetric about the centre look alike. ``Φ_a`` is then
singular (a scaled condition number of 10¹³ on the baseline slab) and a plain least-squares fit
divides the records by round-off: inertia terms of 10¹¹ times the records.

* scaled condition ≤ :data:`FIT_CONDITION_LIMIT`: the fit is the plain least squares (unchanged);
* above it: the fit is **truncated SVD**, the singular values below ``σ_max / FIT_CONDITION_LIMIT``
  dropped (the combinations of modes the accelerometers cannot see are set to zero, the smallest
  correction consistent with the records), and the result carries a warning naming the modes that
  cannot be told apart and the point where one more accelerometer would separate them;
* largest scaled singular value below :data:`FIT_VISIBLE` (every accelerometer where no fitted mode
  moves, e.g. on a support line): refused, naming ``identification.accelerometers``.

**Before a run** (:func:`check_before_run`, called by :func:`core.cases.case.run_case` before it
simulates, and in part by :func:`core.identification.solve.identify` for every path that identifies):
the accelerometers above; a method that solves each step with more axles on the span at once than
stations is refused (the same rule :func:`~core.identification.problem.check_determined` applies to
the records); with axle detectors, every axle of every vehicle must pass every detector during the
run (a detector the vehicles start beyond, or never reach, gives no hit).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import CaseError
from ..responses.stations import Station
from ..vehicles.kinematics import axle_paths, max_axles_on_span
from .registry import describe_strategies, get_strategy

__all__ = ["FIT_CONDITION_LIMIT", "FIT_VISIBLE", "ModalFit", "accelerometer_warning", "check_before_run",
           "check_detectors", "check_stations_for_axles", "modal_fit"]

#: Scaled condition number of the accelerometers' mode-shape matrix above which the modal fit is
#: regularised (truncated SVD) and a warning names the modes it cannot tell apart. Errors in the
#: acceleration records are amplified up to that many times in the fitted modes. Layouts in use
#: (the baseline slab's stations, the accuracy study's, the traffic installation's) measure 1–8; one
#: line of accelerometers along the span, or a diagonal through the centre, 10¹³.
FIT_CONDITION_LIMIT = 1e2
#: Largest scaled singular value below which the accelerometers see none of the fitted modes (each
#: mode's amplitude at every accelerometer under 0.1 % of its largest on the deck): refused.
FIT_VISIBLE = 1e-3
#: Grid (along × across) on which each mode's largest amplitude and its half-waves are read.
_GRID = (41, 21)
#: A mode counts in a combination the accelerometers cannot see when its share of it is at least this.
_SHARE = 0.1


def _grid(bridge) -> tuple[np.ndarray, np.ndarray]:
    xs = np.linspace(0.0, bridge.length_m, _GRID[0])
    ys = np.linspace(0.0, bridge.width_m, _GRID[1]) if bridge.width_m > 0.0 else np.zeros(1)
    return xs, ys


def _deck_shapes(bridge, k: int) -> np.ndarray:
    """The ``k`` lowest mode shapes on the grid, (n_x, n_y, k)."""
    xs, ys = _grid(bridge)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    return np.asarray(bridge.shapes(X.ravel(), Y.ravel()), dtype=float)[:, :k].reshape(xs.size, ys.size, k)


@dataclass(frozen=True)
class ModalFit:
    """The accelerometers' mode-shape matrix and the least-squares fit it defines.

    Attributes
    ----------
    phi : ndarray (n_acc, k)
        The ``k`` lowest mode shapes at the accelerometers.
    scale : ndarray (k,)
        Each mode's largest amplitude on the deck (the columns' scale in the measures below).
    singular_values : ndarray
        Of ``phi / scale``, descending.
    right_vectors : ndarray (k, k)
        Their right singular vectors (rows), in scaled modal coordinates.
    """

    phi: np.ndarray
    scale: np.ndarray
    singular_values: np.ndarray
    right_vectors: np.ndarray

    @property
    def n_modes(self) -> int:
        return self.phi.shape[1]

    @property
    def condition(self) -> float:
        s = self.singular_values
        if s.size == 0 or s[0] <= 0.0:
            return float("inf")
        return float(s[0] / s[-1]) if s[-1] > 0.0 and np.isfinite(s[0] / s[-1]) else float("inf")

    @property
    def regularised(self) -> bool:
        return self.condition > FIT_CONDITION_LIMIT

    @property
    def kept(self) -> int:
        """Singular values the fit keeps (all of them unless :attr:`regularised`)."""
        s = self.singular_values
        if not self.regularised:
            return s.size
        return int(np.count_nonzero(s >= s[0] / FIT_CONDITION_LIMIT))

    def unseen_modes(self) -> list[int]:
        """Indices of the modes in the combinations the fit drops: in each, those with a share (squared
        component) of at least 10 %, and the next one too when it holds 5 % (two modes that look alike)."""
        modes: set[int] = set()
        for v in self.right_vectors[self.kept:]:
            order = np.argsort(-(v**2))
            share = v[order] ** 2
            n = max(1, int(np.count_nonzero(share >= _SHARE)))
            if n == 1 and share.size > 1 and share[1] >= _SHARE / 2:
                n = 2
            modes.update(int(j) for j in order[:n])
        return sorted(modes)

    def solve(self, acc: np.ndarray) -> np.ndarray:
        """Modal accelerations (n_t, k) from accelerometer records (n_t, n_acc)."""
        if not self.regularised:
            coef, *_ = np.linalg.lstsq(self.phi, acc.T, rcond=None)
            return coef.T
        u, s, vt = np.linalg.svd(self.phi / self.scale[None, :], full_matrices=False)
        r = self.kept
        scaled = (vt[:r].T / s[:r][None, :]) @ (u[:, :r].T @ acc.T)  # (k, n_t)
        return (scaled / self.scale[:, None]).T


def modal_fit(bridge, accelerometers: Sequence[Station]) -> ModalFit:
    """The fit of the ``min(n_acc, n_modes)`` lowest modes to these accelerometers."""
    x = np.array([float(s.x_m) for s in accelerometers])
    y = np.array([float(s.y_m) for s in accelerometers])
    k = min(len(accelerometers), bridge.n_modes)
    phi = np.asarray(bridge.shapes(x, y), dtype=float)[:, :k]
    scale = np.abs(_deck_shapes(bridge, k)).reshape(-1, k).max(axis=0) if k else np.zeros(0)
    scale = np.where(scale > 0.0, scale, 1.0)
    if k == 0:
        return ModalFit(phi, scale, np.zeros(0), np.zeros((0, 0)))
    _, s, vt = np.linalg.svd(phi / scale[None, :])
    return ModalFit(phi, scale, s, vt)


def _half_waves(values: np.ndarray) -> int:
    """Half-waves of a sampled line of a mode shape: sign changes among its clearly non-zero values, plus one."""
    big = values[np.abs(values) > 0.05 * np.max(np.abs(values), initial=0.0)]
    return int(np.count_nonzero(np.diff(np.sign(big)) != 0)) + 1 if big.size else 0


def mode_label(bridge, j: int, shapes: np.ndarray | None = None) -> str:
    """'mode 2 (21.6 Hz, torsion: 1 half-wave along, 2 across)' for mode index ``j``."""
    f = float(bridge.frequencies_hz[j])
    if bridge.width_m <= 0.0:
        return f"mode {j + 1} ({f:.3g} Hz)"
    shapes = _deck_shapes(bridge, j + 1) if shapes is None else shapes
    m = shapes[:, :, j]
    ix, iy = np.unravel_index(int(np.argmax(np.abs(m))), m.shape)
    along, across = _half_waves(m[:, iy]), _half_waves(m[ix, :])
    kind = {1: "bending", 2: "torsion"}.get(across, "transverse bending")
    return (f"mode {j + 1} ({f:.3g} Hz, {kind}: {along} half-wave{'s' if along != 1 else ''} along, "
            f"{across} across)")


def _candidates(bridge) -> tuple[np.ndarray, np.ndarray]:
    """Candidate positions: every twentieth of the span inside it, every sixteenth of the width."""
    xs = bridge.length_m * np.arange(1, 20) / 20.0
    ys = bridge.width_m * np.arange(1, 16) / 16.0 if bridge.width_m > 0.0 else np.zeros(1)
    return xs, ys


def _conditions(bridge, rows: np.ndarray, k: int) -> np.ndarray:
    """Scaled condition numbers of a stack of accelerometer layouts: ``rows`` (n_layouts, n_acc, 2) of (x, y)."""
    scale = np.abs(_deck_shapes(bridge, k)).reshape(-1, k).max(axis=0)
    scale = np.where(scale > 0.0, scale, 1.0)
    phi = np.asarray(bridge.shapes(rows[..., 0].ravel(), rows[..., 1].ravel()), dtype=float)[:, :k]
    sv = np.linalg.svd(phi.reshape(rows.shape[0], rows.shape[1], k) / scale, compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(sv[:, -1] > 0.0, sv[:, 0] / sv[:, -1], np.inf)


def suggest_accelerometer(bridge, accelerometers: Sequence[Station]) -> dict:
    """Where one accelerometer more, or one of them moved, makes the fit well conditioned.

    Candidates are a grid of the deck's inside (:func:`_candidates`). ``"add"``: the best point for
    one more accelerometer (the fit then takes one mode more, as it would); ``"move"``: the best
    accelerometer to move and where, keeping its x where a new y suffices. Each is
    ``(name, x, y, condition)`` (name None for "add"), given only when that condition is at most
    :data:`FIT_CONDITION_LIMIT`.
    """
    xs, ys = _candidates(bridge)
    X, Y = (a.ravel() for a in np.meshgrid(xs, ys, indexing="ij"))
    here = np.array([[float(s.x_m), float(s.y_m) if bridge.width_m > 0.0 else 0.0] for s in accelerometers])
    out: dict = {}
    k = min(len(accelerometers) + 1, bridge.n_modes)
    if k > 0:
        layouts = np.concatenate([np.broadcast_to(here, (X.size,) + here.shape),
                                  np.stack([X, Y], axis=1)[:, None, :]], axis=1)
        cond = _conditions(bridge, layouts, k)
        best = int(np.argmin(cond))
        if cond[best] <= FIT_CONDITION_LIMIT:
            out["add"] = (None, float(X[best]), float(Y[best]), float(cond[best]))
    k = min(len(accelerometers), bridge.n_modes)
    for points in ([(i, float(x), float(y)) for i in range(len(here)) for x in [here[i, 0]] for y in ys],
                   [(i, float(x), float(y)) for i in range(len(here)) for x, y in zip(X, Y)]):
        if k == 0 or len(here) < 2:
            break
        layouts = np.broadcast_to(here, (len(points),) + here.shape).copy()
        for n, (i, x, y) in enumerate(points):
            layouts[n, i] = (x, y)
        cond = _conditions(bridge, layouts, k)
        best = int(np.argmin(cond))
        if cond[best] <= FIT_CONDITION_LIMIT:
            i, x, y = points[best]
            out["move"] = (accelerometers[i].name, x, y, float(cond[best]))
            break
    return out


def accelerometer_warning(bridge, accelerometers: Sequence[Station], fit: ModalFit | None = None) -> str | None:
    """A sentence on a fit the accelerometers cannot make, or None; raises when they see no mode at all."""
    names = ", ".join(s.name for s in accelerometers)
    fit = modal_fit(bridge, accelerometers) if fit is None else fit
    if fit.n_modes == 0:
        return None
    if fit.singular_values[0] < FIT_VISIBLE:
        raise CaseError("identification.accelerometers",
                        f"accelerometers {names} see none of the {fit.n_modes} lowest modes (the amplitude of each "
                        f"mode there is under {FIT_VISIBLE:.0e} of its largest on the deck, the limit: on a support "
                        "line?); put them where the deck moves, or use inertia 'none'")
    if not fit.regularised:
        return None
    shapes = _deck_shapes(bridge, fit.n_modes) if bridge.width_m > 0.0 else None
    unseen = fit.unseen_modes()
    labels = [mode_label(bridge, j, shapes) for j in unseen]
    told = (f"cannot tell {' from '.join([', '.join(labels[:-1]), labels[-1]])} apart" if len(labels) > 1
            else f"do not see {labels[0]}")
    number = "infinite" if not np.isfinite(fit.condition) else f"{fit.condition:.2g}"
    where = suggest_accelerometer(bridge, accelerometers)

    def at(x, y):
        return f"x = {x:.3g} m, y = {y:.3g} m" if bridge.width_m > 0.0 else f"x = {x:.3g} m"

    hints = []
    if "add" in where:
        _, x, y, c = where["add"]
        hints.append(f"one more accelerometer at {at(x, y)} (condition number then {c:.2g})")
    if "move" in where:
        name, x, y, c = where["move"]
        hints.append(f"{name} moved to {at(x, y)} (condition number then {c:.2g})")
    # The remedy second, before the explanation: a form or a terminal shows a text's start first.
    remedy = "separating them takes" if len(labels) > 1 else "seeing it takes"
    text = f"Accelerometers {names} {told}" + (
        f"; {remedy} {', or '.join(hints)}." if hints else
        "; no single accelerometer added or moved (on a grid of twentieths of the span and sixteenths of the "
        "width) makes the fit well conditioned: spread them over the deck, off one line and off its centre lines.")
    return text + (f" The mode shapes at the accelerometers, which the inertia term's modal fit inverts, have a "
                   f"condition number of {number} (> {FIT_CONDITION_LIMIT:.0e}; rank {fit.kept} of {fit.n_modes}), "
                   "so the fit drops the combination of those modes it cannot see (truncated SVD) and the inertia "
                   "term misses that part of the bridge's motion.")


def check_stations_for_axles(settings, vehicles: Sequence, length_m: float, alone: bool = False) -> None:
    """Refuse, before a run, a method that solves each step with more axles on the span at once than stations.

    ``alone``: each vehicle crosses on its own (a study's trucks), so each is counted by itself.
    Counted from the axles' entry and exit times (:func:`~core.vehicles.kinematics.max_axles_on_span`, the
    rule the case-file schema applies).
    """
    if not vehicles or not get_strategy(settings.method).needs_determined:
        return
    groups = [[v] for v in vehicles] if alone else [list(vehicles)]
    counts = [max_axles_on_span(g, length_m) for g in groups]
    worst = int(np.argmax(counts))
    n_st = len(settings.stations)
    if counts[worst] > n_st:
        unlimited = " or ".join(f"'{d['name']}'" for d in describe_strategies() if not d["needs_determined"])
        who = f"vehicle {worst} alone puts" if alone else "the vehicles put"
        raise CaseError("identification.stations",
                        f"under-determined: {who} up to {counts[worst]} axles on the bridge at once but only "
                        f"{n_st} station(s) measure; method '{settings.method}' solves each instant, so use at "
                        f"least as many stations as axles on the deck at once, or method {unlimited} for static "
                        "weights")


def check_detectors(vehicles: Sequence, positions_m: Sequence[float], time_s: np.ndarray) -> None:
    """Refuse axle detectors that some axle of some vehicle does not pass during the run."""
    if not vehicles or not len(time_s):
        return
    t = np.array([float(time_s[0]), float(time_s[-1])])
    for p in axle_paths(vehicles, t):
        start, end = float(p.position_x_m[0]), float(p.position_x_m[-1])
        for k, x in enumerate(float(v) for v in positions_m):
            if not start <= x <= end:
                raise CaseError(f"identification.kinematics.positions.{k}",
                                f"vehicle {p.vehicle} axle {p.axle} does not pass the detector at x = {x:g} m (it "
                                f"travels from x = {start:g} to {end:g} m during the run): put the detectors "
                                "between the vehicles' start positions and the bridge, or start the vehicles "
                                "before them")


def check_before_run(bridge, stations: Sequence[Station], vehicles: Sequence, settings,
                     time_s: np.ndarray | None = None, detector_positions: Sequence[float] | None = None,
                     alone: bool = False) -> list[str]:
    """Every layout check a run can make before it starts; returns the warnings, raises the refusals.

    Parameters
    ----------
    bridge : ModalModel
        The model the identification uses.
    stations : sequence of Station
        Every station of the case (measuring and accelerometers, looked up by name).
    vehicles : sequence of Vehicle
    settings : IdentificationSettings
    time_s : ndarray, optional
        The run's time axis (what the simulation will sample); needed for the detectors.
    detector_positions : sequence of float, optional
        Axle detectors' x (m) when the axle paths come from detectors.
    alone : bool
        Each vehicle crosses on its own (a study's trucks, one run each).
    """
    by_name = {s.name: s for s in stations}
    for field, names in (("identification.stations", settings.stations),
                         ("identification.accelerometers", settings.accelerometers)):
        for name in names:
            if name not in by_name:
                raise CaseError(field, f"no station named {name!r} in the case")
    check_stations_for_axles(settings, vehicles, bridge.length_m, alone=alone)
    if detector_positions is not None and time_s is not None:
        check_detectors(vehicles, detector_positions, time_s)
    warnings = []
    if settings.inertia == "sensors" and settings.accelerometers and bridge.n_modes:
        text = accelerometer_warning(bridge, [by_name[n] for n in settings.accelerometers])
        if text:
            warnings.append(text)
    return warnings
