"""Weighing one event: every vehicle on the span identified together, with 95 % intervals.

An event is a stretch of record (its window) and the vehicles that crossed during it, each with
its axle paths over the window's samples (from detector hits or from the records, see
:mod:`core.wim.axles`). All of them are identified in one problem, so that side-by-side and
following vehicles share the records the way they shared the bridge:

* the **best method** (the whole-crossing method, :mod:`core.identification.crossing`, with the
  inertia term from the accelerometers when the installation has them) gives time-varying axle
  forces and static axle weights;
* **Moses' method** (conventional B-WIM, no inertia term) gives static axle weights as well; when
  more axles are on the span at once than there are weigh stations (a busy event), the best
  method's forces are not determined and Moses' weights are the event's, with a warning.

Intervals
---------
A static weight is a least-squares estimate ``W = (AᵀA)⁻¹ Aᵀ b`` over every sample and station
of the window. Its covariance is not ``σ² (AᵀA)⁻¹``: the residual ``r = b − A W`` is far from
white (the vehicles' and the bridge's vibration, the model's error and the slow part of the noise
are correlated over many samples), and treating its samples as independent gives intervals several
times too narrow. We use the heteroscedasticity- and autocorrelation-consistent (HAC) "sandwich"
of Newey & West (1987),

    C = (AᵀA)⁻¹ (Σ_l Γ_l) (AᵀA)⁻¹,   Γ_l = Σ_t g_t g_{t−l}ᵀ,   g_t = Σ_s A_{t,s}ᵀ r_{t,s},

whose middle, the long-run sum of the scores ``g``, is estimated by pre-whitening with a VAR(1)
filter and a Bartlett kernel on the innovations with Andrews' (1991) plug-in bandwidth (Andrews &
Monahan 1992), so that a residual correlated over longer spans widens the interval accordingly.
The filter's roots are capped (:data:`MAX_PREWHITEN_ROOT` for the axles' intervals,
:data:`MAX_PREWHITEN_ROOT_SUMS` for groups and gross weight: one cap cannot give both their
nominal coverage, see there). An optional relative uncertainty ``u`` of the model's scale (for
instance what a calibration left: its residual) adds ``u² W Wᵀ``: ``(u·W)²`` to an axle's variance,
``(u·ΣW)²`` to a sum's, since a scale error moves every axle alike. A 95 % interval is
``W ± 1.96 √C_aa``; group and gross weights sum the axles' covariance (``1ᵀ C 1``). The intervals
speak of the static weight the records determine through this model; they are not a COST 323
accuracy class.

A vehicle whose arrival, speed, spacings and lateral position were estimated from the same records
(``EventVehicle.kinematics_from_records``: no detectors) has those as unknowns beside its weights:
the sandwich is that of the joint design ``[A, J]``, ``J`` the records' sensitivity to them, and
its weights' block holds their error too (:mod:`core.wim.kinematic_error`).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import CaseError
from ..identification import IdentificationSettings, Measurements, build_problem, identify
from ..identification.problem import GROUP_SPACING_M
from ..vehicles.kinematics import AxlePath
from .kinematic_error import influence_derivatives, kinematic_columns, vehicle_speed

#: Two-sided 95 % quantile of the standard normal distribution.
Z95 = 1.959963984540054


@dataclass(frozen=True)
class EventVehicle:
    """What weighing needs to know of one vehicle of an event.

    Attributes
    ----------
    paths : list of AxlePath
        The vehicle's axles over the event window's samples, front axle first (``vehicle`` fields
        are renumbered by :func:`weigh_event`).
    axle_spacings_m : tuple of float
        Spacing of each consecutive pair of axles (m); groups (tandem, tridem) are axles closer than
        :data:`core.identification.problem.GROUP_SPACING_M`.
    kinematics_from_records : bool
        Whether the paths were estimated from the same records (constant speed; no detectors): the
        intervals then include the kinematics' error (:mod:`core.wim.kinematic_error`).
    """

    paths: tuple[AxlePath, ...]
    axle_spacings_m: tuple[float, ...]
    kinematics_from_records: bool = False


@dataclass(frozen=True)
class VehicleWeights:
    """One vehicle's identified weights (N) and their 95 % intervals ``(low, high)``.

    ``groups`` lists each group's axle indices (single axles are groups of one); ``forces_n`` is
    the best method's time-varying force of each axle over the window (NaN off the span).
    """

    axle_loads_n: np.ndarray
    axle_load_interval_n: np.ndarray  # (n_axles, 2)
    groups: tuple[tuple[int, ...], ...]
    group_loads_n: np.ndarray
    group_load_interval_n: np.ndarray  # (n_groups, 2)
    gross_weight_n: float
    gross_weight_interval_n: tuple[float, float]
    moses_axle_loads_n: np.ndarray
    moses_gross_weight_n: float
    forces_n: np.ndarray  # (n_axles, n_t)
    std_n: np.ndarray = field(default_factory=lambda: np.zeros(0))  # axle standard deviations


@dataclass(frozen=True)
class EventWeights:
    """An event's vehicles weighed together, and what the identification said about it."""

    vehicles: list[VehicleWeights]
    residual_percent: float
    warnings: list[str]
    method: str
    time_s: np.ndarray


def axle_groups(spacings_m: Sequence[float]) -> tuple[tuple[int, ...], ...]:
    """Axle indices grouped as B-WIM does: consecutive axles closer than ``GROUP_SPACING_M``."""
    groups, current = [], [0]
    for i, s in enumerate(spacings_m):
        if 0.0 < float(s) < GROUP_SPACING_M:
            current.append(i + 1)
        else:
            groups.append(tuple(current))
            current = [i + 1]
    groups.append(tuple(current))
    return tuple(groups)


def _andrews_bandwidth(g: np.ndarray) -> float:
    """Bartlett-kernel bandwidth (in samples) by Andrews' (1991) AR(1) plug-in rule for scores ``g``."""
    n = g.shape[0]
    num = den = 0.0
    for j in range(g.shape[1]):
        x = g[:, j]
        if not np.any(x):
            continue
        rho = float(np.dot(x[1:], x[:-1]) / max(np.dot(x[:-1], x[:-1]), 1e-300))
        rho = min(max(rho, -0.99), 0.99)
        s2 = float(np.mean((x[1:] - rho * x[:-1]) ** 2))
        num += 4.0 * rho ** 2 * s2 ** 2 / ((1.0 - rho) ** 6 * (1.0 + rho) ** 2)
        den += s2 ** 2 / (1.0 - rho) ** 4
    if den == 0.0:
        return 1.0
    return float(min(max(1.1447 * (num / den * n) ** (1.0 / 3.0), 1.0), n - 1))


def _bartlett_sum(u: np.ndarray) -> np.ndarray:
    """``Σ_l k(l/S) Γ_l`` of a series ``u`` (n_t, n): Bartlett kernel, Andrews bandwidth ``S``."""
    S = _andrews_bandwidth(u)
    out = u.T @ u
    for lag in range(1, int(math.ceil(S))):
        w = 1.0 - lag / S
        if w <= 0.0:
            break
        gamma = u[lag:].T @ u[:-lag]
        out += w * (gamma + gamma.T)
    return out


#: Largest eigenvalue modulus allowed to the pre-whitening VAR(1) filter: the recolouring multiplies
#: the innovations' variance by up to ``1/(1 − root)²``, and on an event's few hundred samples of
#: vibration a fitted root near 1 makes that explode. The scores of an event sampled at hundreds of
#: hertz are smooth, so the fitted root is nearly always above the cap and the cap sets the width.
#: 0.9, chosen on 300 s and 400 s streams of seeds 101 and 102. Recalibrated on 1200 s of each
#: (detectors, 197 trucks, 764 axles), 0.82 for axles and 0.65 for sums gave 95.5 % and 96.4 %
#: there, but on the reported hours (seeds 1, 2, checked once) the gross intervals covered 89.0 %
#: and 83.5 % (a +0.6 % bias shared by those hours' trucks), and from the records (seed 101) 60 %
#: against 90.5 % at 0.9: not adopted (docs/method.md, "95 % intervals").
MAX_PREWHITEN_ROOT = 0.9
#: The cap for the intervals of sums of axles (groups and gross weight), which may be set apart from
#: the axles' (the axles' errors are more negatively correlated than the capped filter's covariance
#: says, docs/method.md); the same for now.
MAX_PREWHITEN_ROOT_SUMS = 0.9


def long_run_sum(g: np.ndarray, max_root: float = MAX_PREWHITEN_ROOT) -> np.ndarray:
    """The long-run sum ``Σ_l Γ_l`` of a score series ``g`` (n_t, n), pre-whitened.

    Andrews & Monahan (1992): fit a VAR(1) ``g_t = Φ g_{t−1} + u_t``, take the Bartlett–Andrews
    HAC sum of the innovations ``u`` and recolour it, ``(I − Φ)⁻¹ Ω_u (I − Φ)⁻ᵀ``. On residuals
    correlated over many samples (vibration at a few hertz sampled at hundreds) this is much closer
    to the truth than a kernel estimate on ``g`` itself, which needs a bandwidth the record cannot
    support.
    """
    n = g.shape[1]
    if g.shape[0] < 3 * n + 3:
        return _bartlett_sum(g)
    x, y = g[:-1], g[1:]
    phi = np.linalg.lstsq(x, y, rcond=None)[0].T  # y_t ≈ Φ x_t
    roots = np.abs(np.linalg.eigvals(phi))
    if roots.size and roots.max() > max_root:
        phi = phi * (max_root / roots.max())
    u = y - x @ phi.T
    omega = _bartlett_sum(u) * (g.shape[0] / u.shape[0])
    inv = np.linalg.inv(np.eye(n) - phi)
    return inv @ omega @ inv.T


def _sandwich_parts(A: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The bread ``(AᵀA)⁺`` and the per-step scores (the steps where any is non-zero) of the sandwich."""
    n_t, n_s, n = A.shape
    flat = A.reshape(n_t * n_s, n)
    bread = np.linalg.pinv(flat.T @ flat)
    g = np.einsum("tsa,ts->ta", A, r)  # one score per time step: stations of a step are not independent
    return bread, g[np.any(g != 0.0, axis=1)]


def hac_covariance(A: np.ndarray, r: np.ndarray, max_root: float = MAX_PREWHITEN_ROOT) -> np.ndarray:
    """Autocorrelation-consistent covariance of a least-squares estimate (the sandwich of the module
    docstring, its middle pre-whitened: :func:`long_run_sum`, its filter's roots capped at ``max_root``).

    Parameters
    ----------
    A : ndarray (n_t, n_s, n)
        The design: per time step and station, the unknowns' coefficients.
    r : ndarray (n_t, n_s)
        The residual ``b − A W`` of the fitted estimate.
    max_root : float
    """
    bread, g = _sandwich_parts(A, r)
    return bread @ long_run_sum(g, max_root) @ bread


def _moses_fit(problem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Moses' constant axle loads of a problem (N), its design ``A`` and residual ``r``."""
    on = problem.on[:, None, :]
    A = problem.H * on
    n_t, n_s, n_a = A.shape
    flat = A.reshape(n_t * n_s, n_a)
    b = problem.R.reshape(-1)
    used = np.any(flat != 0, axis=1)
    W, *_ = np.linalg.lstsq(flat[used], b[used], rcond=None)
    r = problem.R - np.einsum("tsa,a->ts", A, W)
    r[~np.any(A != 0, axis=2)] = 0.0  # samples no axle reaches carry no information on W
    return W, A, r


def static_covariance(problem, max_root: float = MAX_PREWHITEN_ROOT) -> tuple[np.ndarray, np.ndarray]:
    """Moses' constant axle loads of a problem (N) and their HAC covariance (N²), the pre-whitening
    filter's roots capped at ``max_root`` (:data:`MAX_PREWHITEN_ROOT` for axles; the intervals of
    sums of axles use :data:`MAX_PREWHITEN_ROOT_SUMS`, see :func:`static_covariances`)."""
    W, A, r = _moses_fit(problem)
    return W, hac_covariance(A, r, max_root)


def static_covariances(problem, kinematics: Callable[[np.ndarray], np.ndarray] | None = None
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Moses' constant axle loads (N) and two HAC covariances (N²): for the axles' intervals (roots
    capped at :data:`MAX_PREWHITEN_ROOT`) and for sums of axles, groups and gross weight
    (:data:`MAX_PREWHITEN_ROOT_SUMS`); the sandwich's parts computed once.

    ``kinematics(W)``, when given, returns the design's columns (n_t, n_s, n_θ) of kinematic
    parameters estimated from the same records (:mod:`core.wim.kinematic_error`): the sandwich is
    then the joint one of ``[A, J]`` and the covariances its weights' block."""
    W, A, r = _moses_fit(problem)
    n_a = A.shape[2]
    if kinematics is not None:
        J = kinematics(W)
        if J.shape[2]:
            A = np.concatenate([A, J * np.any(A != 0, axis=2)[:, :, None]], axis=2)
    bread, g = _sandwich_parts(A, r)
    roots = (MAX_PREWHITEN_ROOT,) if MAX_PREWHITEN_ROOT_SUMS == MAX_PREWHITEN_ROOT else (
        MAX_PREWHITEN_ROOT, MAX_PREWHITEN_ROOT_SUMS)
    C = [(bread @ long_run_sum(g, root) @ bread)[:n_a, :n_a] for root in roots]
    return W, C[0], C[-1]


def model_scale_covariance(weights_n: np.ndarray, model_uncertainty: float, redistribution: float = 0.0,
                           vehicles: Sequence[Sequence[int]] | None = None) -> np.ndarray:
    """The covariance (N²) the model's uncertainty adds to weights ``W``, in two parts.

    * Its **scale** part ``u² W Wᵀ`` (``u = model_uncertainty``, relative): a scale error moves every
      axle of an event by the same factor, so it adds ``(u·W_a)²`` to an axle's variance and
      ``(u·Σ W)²`` to a sum's (not ``Σ (u·W_a)²``).
    * Its **redistribution** part (``u_r = redistribution``, relative), per vehicle (``vehicles``: each
      vehicle's axle indices; default one vehicle of every axle): an error of the model's shape moves
      load between a vehicle's axles and keeps its total, ``u_r² (D − D 1 1ᵀ D / 1ᵀ D 1)`` with
      ``D = diag(W²)`` over the vehicle's axles: positive semi-definite, it adds
      ``u_r² W_a² (1 − W_a² / Σ W²)`` to an axle's variance and nothing to the vehicle's gross weight.
    """
    w = np.asarray(weights_n, dtype=float)
    out = (float(model_uncertainty) ** 2) * np.outer(w, w)
    if redistribution:
        for idx in (vehicles if vehicles is not None else [range(w.size)]):
            idx = np.asarray(list(idx), dtype=int)
            d = w[idx] ** 2
            total = d.sum()
            if idx.size < 2 or total <= 0.0:
                continue
            out[np.ix_(idx, idx)] += float(redistribution) ** 2 * (np.diag(d) - np.outer(d, d) / total)
    return out


def scaled_weights(weights: VehicleWeights, factor: float) -> VehicleWeights:
    """A vehicle's weights, their intervals and forces times ``factor`` (the deck's stiffness at the
    weighing over its stiffness at the calibration: a stiffer deck responds less, so the model
    calibrated softer under-weighs by that factor; :meth:`core.wim.installation.Installation.stiffness_factor`)."""
    f = float(factor)
    return replace(weights, axle_loads_n=weights.axle_loads_n * f, axle_load_interval_n=weights.axle_load_interval_n * f,
                   group_loads_n=weights.group_loads_n * f, group_load_interval_n=weights.group_load_interval_n * f,
                   gross_weight_n=weights.gross_weight_n * f,
                   gross_weight_interval_n=tuple(v * f for v in weights.gross_weight_interval_n),
                   moses_axle_loads_n=weights.moses_axle_loads_n * f, moses_gross_weight_n=weights.moses_gross_weight_n * f,
                   forces_n=weights.forces_n * f, std_n=weights.std_n * f)


def _interval(value: float, var: float) -> tuple[float, float]:
    half = Z95 * math.sqrt(max(var, 0.0))
    return (value - half, value + half)


def _kinematics_columns(model, stations, weigh_stations, meas, paths, settings, problem,
                        vehicles: Sequence[EventVehicle], t: np.ndarray):
    """The callable ``W → J`` of :func:`static_covariances` for the vehicles whose kinematics come
    from the records (None when there are none)."""
    starts = np.cumsum([0] + [len(v.paths) for v in vehicles])
    estimated = [k for k, v in enumerate(vehicles) if v.kinematics_from_records]
    if not estimated:
        return None
    used = [next(s for s in stations if s.name == n) for n in weigh_stations]

    def build(p):
        return build_problem(model, used, meas, p, settings, all_stations=stations)

    d_x, d_y = influence_derivatives(build, paths, problem.h_scale)
    axles = [list(range(starts[k], starts[k + 1])) for k in estimated]
    fronts = [np.asarray(vehicles[k].paths[0].position_x_m, dtype=float) for k in estimated]
    speeds = [vehicle_speed(x, t) for x in fronts]
    return lambda W: kinematic_columns(d_x, d_y, W, axles, fronts, speeds)


def weigh_event(model, stations, record_window, vehicles: Sequence[EventVehicle], response: str = "strain",
                weigh_stations: Sequence[str] = (), accelerometers: Sequence[str] = (),
                model_uncertainty: float = 0.0, contact_patch=None) -> EventWeights:
    """Identify every vehicle of an event together.

    Parameters
    ----------
    model : ModalModel
        The identification model (nominal or calibrated), built.
    stations : sequence of Station
        All the installation's stations (weigh stations and accelerometers are looked up by name).
    record_window : StreamRecord
        The event's samples (baseline already removed).
    vehicles : sequence of EventVehicle
    response : {"strain", "deflection"}
    weigh_stations, accelerometers : sequence of str
    model_uncertainty : float
        Relative standard uncertainty of the model's scale (e.g. 0.01), added to each weight's variance.
    """
    if not vehicles:
        raise CaseError("vehicles", "an event needs at least one vehicle")
    t = record_window.time_s()
    responses, accels = {}, {}
    for name in weigh_stations:
        key = f"{name}.{response}"
        if key not in record_window.channels:
            raise CaseError("measurements", f"the record has no channel {key!r}")
        responses[name] = np.asarray(record_window.channels[key], dtype=float)
    for name in accelerometers:
        key = f"{name}.acceleration"
        if key not in record_window.channels:
            raise CaseError("measurements", f"the record has no channel {key!r}")
        accels[name] = np.asarray(record_window.channels[key], dtype=float)
    meas = Measurements(time_s=t, responses=responses, accelerations=accels)
    paths = [replace(p, vehicle=iv) for iv, veh in enumerate(vehicles) for p in veh.paths]
    kw = {} if contact_patch is None else {"contact_patch": contact_patch}
    inertia = "sensors" if accelerometers else "none"
    best_settings = IdentificationSettings(response=response, stations=tuple(weigh_stations), method="crossing",
                                           inertia=inertia, accelerometers=tuple(accelerometers), **kw)
    moses_settings = replace(best_settings, method="moses", inertia="none", accelerometers=())
    moses = identify(model, stations, meas, paths, moses_settings)
    extra: list[str] = []
    try:
        best = identify(model, stations, meas, paths, best_settings)
    except CaseError as exc:
        if exc.field != "identification.stations":
            raise
        # more axles on the span at once than weigh stations (a busy event): the time-varying
        # forces are not determined, the static weights over the whole window still are
        best, best_settings = moses, moses_settings
        extra.append(f"weighed by Moses' method alone (static weights, no time-varying forces): {exc.message}")
    # The intervals of the best method's static weights: its problem (inertia term removed), HAC.
    problem = best.problem if best.problem is not None else build_problem(
        model, [next(s for s in stations if s.name == n) for n in weigh_stations], meas, paths,
        replace(best_settings, influence=best.influence or "auto"), all_stations=stations)
    _, C, C_sums = static_covariances(problem, _kinematics_columns(
        model, stations, weigh_stations, meas, paths,
        replace(moses_settings, influence=best.influence or "auto"), problem, vehicles, t))
    W_best = np.array([ax.static_weight_n for ax in best.axles], dtype=float)
    scale = model_scale_covariance(W_best, model_uncertainty)
    C, C_sums = C + scale, C_sums + scale
    out, start = [], 0
    for veh in vehicles:
        n = len(veh.paths)
        idx = np.arange(start, start + n)
        start += n
        w = W_best[idx]
        c, c_sums = C[np.ix_(idx, idx)], C_sums[np.ix_(idx, idx)]
        groups = axle_groups(veh.axle_spacings_m)
        g_loads = np.array([w[list(g)].sum() for g in groups])
        # a group of one axle is that axle: its interval is the axle's
        g_int = np.array([_interval(g_loads[k], (c if len(g) == 1 else c_sums)[np.ix_(list(g), list(g))].sum())
                          for k, g in enumerate(groups)])
        gross = float(w.sum())
        out.append(VehicleWeights(
            axle_loads_n=w, axle_load_interval_n=np.array([_interval(w[a], c[a, a]) for a in range(n)]),
            groups=groups, group_loads_n=g_loads, group_load_interval_n=g_int, gross_weight_n=gross,
            gross_weight_interval_n=_interval(gross, float(c.sum() if n == 1 else c_sums.sum())),
            moses_axle_loads_n=np.array([moses.axles[i].static_weight_n for i in idx], dtype=float),
            moses_gross_weight_n=float(sum(moses.axles[i].static_weight_n for i in idx)),
            forces_n=np.stack([best.axles[i].identified_force_n for i in idx]),
            std_n=np.sqrt(np.clip(np.diag(c), 0.0, None))))
    residual = best.residual.relative_percent if best.residual is not None else float("nan")
    return EventWeights(vehicles=out, residual_percent=float(residual), warnings=extra + list(best.warnings),
                        method=best.method, time_s=t)
