"""Identification of axle loads from bridge responses (Deng & Cai's method, B-WIM, and better).

For a linear bridge the response at a station is (the paper's eq. 23–24)

    R(t) = r_bridge(t) + Σ_i P_i(t) · h(x_i(t), y_i)

with ``h`` the station's influence surface (:mod:`core.influence`) and ``r_bridge`` the part caused by
the bridge's own inertia (and, optionally, damping) forces. Subtracting ``r_bridge`` leaves a linear
problem in the axle loads. Three solvers are offered:

``"paper"``
    The paper's eqs. 25–27: at each time step, ``F = (HᵀH + λI)⁻¹ HᵀR`` over the axles on the deck.
``"moses"``
    Conventional bridge weigh-in-motion (Moses 1979): one constant load per axle over the whole
    crossing, by least squares over every time step and station. Gives static axle and gross weights.
``"crossing"``
    The whole crossing at once (this project's method): all time histories are unknowns of one
    sparse least-squares problem, regularised in time by a second-difference (smoothness) penalty
    and by a weak prior pulling each axle towards its static weight, which is itself estimated from
    the same measurements by ``"moses"``. Near the supports the influence values, hence the data,
    vanish; a per-step solution then amplifies noise without bound (the paper's conclusion 5),
    whereas here the smoothness couples those instants to their well-measured neighbours and the
    prior takes over where there is no information at all. The penalty weight is chosen by
    generalised cross-validation (GCV), so clean data gets almost no smoothing and noisy data more.

What identification may use is what a field installation has: the measured channels, the bridge
model, and where each axle is over time. It never sees true forces or vehicle parameters.

Regularisation weights are **dimensionless**: the influence values are scaled so that the largest is
1 and the loads by a reference load (the Moses mean axle weight), so ``λ = 1e-3`` means "as strong
as an influence value of ≈ 3 % of the peak".
"""
from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.integrate
import scipy.linalg
import scipy.ndimage
import scipy.signal
import scipy.sparse as sp

from .bridge.base import ModalModel
from .errors import CaseError
from .influence import damping_response, inertia_response, influence_surface
from .solver import Station, supports_static_correction

log = logging.getLogger(__name__)

METHODS = ("paper", "moses", "crossing")
INERTIA = ("none", "full", "sensors")
RESPONSES = ("deflection", "strain")
NOISE_MODELS = ("std", "proportional")
REGULARIZATION_RULES = ("auto", "gcv", "lcurve")


@dataclass(frozen=True)
class NoiseSpec:
    """Measurement noise added to every channel used.

    ``"std"``: ``R + E·σ(R)·N(0, 1)`` with σ the standard deviation of the clean record;
    ``"proportional"``: ``R·(1 + E·N(0, 1))``. ``level`` is E (0.05 = 5 %).
    """

    level: float = 0.0
    model: str = "std"
    seed: int | None = 0


@dataclass(frozen=True)
class IdentificationSettings:
    """How to identify (the case file's ``identification`` block).

    Parameters
    ----------
    response : {"deflection", "strain"}
    stations : tuple of str
        Names of the stations whose response is used.
    method : {"paper", "moses", "crossing"}
    inertia : {"none", "full", "sensors"}
        "none": conventional B-WIM; "full": the paper's idealisation, the inertia term from the
        accelerations of the whole bridge (modal accelerations of the simulation); "sensors":
        estimated from the accelerometers named in ``accelerometers`` by modal expansion.
    accelerometers : tuple of str
        Station names whose accelerations are measured (for ``inertia="sensors"``).
    regularization : float or {"auto", "gcv", "lcurve"}
        A dimensionless weight, or a rule to choose it ("auto" = GCV, generalised cross-validation).
    noise : NoiseSpec
    influence : {"auto", "static", "modal"}
        Influence surfaces from the model's static stiffness (the paper's) or its truncated modes;
        "auto": static where the model has a stiffness (plate, beam), modal for imported modes.
    include_damping : bool or None
        Also subtract the response to the bridge's modal damping forces. None: the paper's choice
        for ``"paper"`` (no: its eq. 23 neglects damping), yes for the other methods whenever an
        inertia term is used (with ``"sensors"`` the modal velocities are the integral of the
        estimated modal accelerations from rest).
    trim_fraction : float
        Share of the span excluded at each end for the trimmed error (the paper's conclusion 5).
    strain_formula : {"exact", "three_node"}
        How the strain records were formed (the simulation's ``solver.strain_formula``); the strain
        influence surfaces and inertia terms are formed the same way.
    """

    response: str = "deflection"
    stations: tuple[str, ...] = ()
    method: str = "paper"
    inertia: str = "full"
    accelerometers: tuple[str, ...] = ()
    regularization: float | str = "auto"
    noise: NoiseSpec = NoiseSpec()
    influence: str = "auto"
    include_damping: bool | None = None
    trim_fraction: float = 0.1
    strain_formula: str = "exact"


@dataclass(frozen=True)
class Measurements:
    """What the sensors recorded.

    Attributes
    ----------
    time_s : ndarray (n_t,)
    responses : mapping of station name → ndarray (n_t,)
        Deflection (m, downward) or strain (tension positive) per station.
    accelerations : mapping of station name → ndarray (n_t,)
        Vertical accelerations (m/s², downward) at accelerometer stations.
    modal_acceleration, modal_velocity : ndarray (n_t, n_modes) or None
        The whole bridge's motion, available only from a simulation (``inertia="full"``).
    """

    time_s: np.ndarray
    responses: Mapping[str, np.ndarray]
    accelerations: Mapping[str, np.ndarray] = field(default_factory=dict)
    modal_acceleration: np.ndarray | None = None
    modal_velocity: np.ndarray | None = None


@dataclass(frozen=True)
class AxlePath:
    """Where an axle is over time (known to a B-WIM installation: speed, lane, entry, spacing).

    ``wheel_y_m`` lists the lateral position of each wheel (one, or two for an axle with a track);
    the axle load is shared equally between them.
    """

    vehicle: int
    axle: int
    position_x_m: np.ndarray
    wheel_y_m: tuple[float, ...]


@dataclass(frozen=True)
class AxleIdentification:
    vehicle: int
    axle: int
    identified_force_n: np.ndarray  # NaN where the axle is off the bridge
    static_weight_n: float | None = None


@dataclass(frozen=True)
class IdentificationResult:
    axles: list[AxleIdentification]
    method: str
    regularization: float
    settings: IdentificationSettings

    @property
    def gross_weight_n(self) -> dict[int, float]:
        """Static gross weight per vehicle (Moses-type methods), N."""
        out: dict[int, float] = {}
        for ax in self.axles:
            if ax.static_weight_n is not None:
                out[ax.vehicle] = out.get(ax.vehicle, 0.0) + ax.static_weight_n
        return out


# ------------------------------------------------------------------------------------------------
# Noise and measurements


def add_noise(signal: np.ndarray, spec: NoiseSpec, rng: np.random.Generator) -> np.ndarray:
    """One noisy copy of a clean record (see :class:`NoiseSpec`)."""
    signal = np.asarray(signal, dtype=float)
    if spec.level == 0.0:
        return signal.copy()
    e = rng.standard_normal(signal.shape)
    if spec.model == "std":
        return signal + spec.level * np.std(signal) * e
    if spec.model == "proportional":
        return signal * (1.0 + spec.level * e)
    raise CaseError("identification.noise.model", f"must be one of {NOISE_MODELS}, got {spec.model!r}")


def measurements_from_simulation(result, settings: IdentificationSettings) -> Measurements:
    """The channels a field installation would record in a simulated run, with noise added.

    Noise goes on every measured channel (responses and accelerations), from one seeded generator
    in a fixed channel order. The modal motion for ``inertia="full"`` is the paper's idealisation
    and stays clean.
    """
    rng = np.random.default_rng(settings.noise.seed)
    responses = {}
    for name in settings.stations:
        st = result.stations.get(name)
        if st is None:
            raise CaseError("identification.stations", f"no station named {name!r} in the case")
        clean = st.deflection_m if settings.response == "deflection" else st.strain
        if clean is None:
            raise CaseError("identification.response", "this bridge model gives no strain "
                            "(a beam needs bottom_fibre_distance)")
        responses[name] = add_noise(clean, settings.noise, rng)
    accelerations = {}
    for name in settings.accelerometers:
        st = result.stations.get(name)
        if st is None:
            raise CaseError("identification.accelerometers", f"no station named {name!r} in the case")
        accelerations[name] = add_noise(st.acceleration_m_s2, settings.noise, rng)
    return Measurements(time_s=result.time_s, responses=responses, accelerations=accelerations,
                        modal_acceleration=result.modal_acceleration, modal_velocity=result.modal_velocity)


def axle_paths(result, vehicles) -> list[AxlePath]:
    """Axle paths of a simulated run (positions from the vehicles' speeds, lanes and spacings)."""
    paths = []
    for ax in result.axles:
        paths.append(AxlePath(vehicle=ax.vehicle, axle=ax.axle, position_x_m=ax.position_x_m,
                              wheel_y_m=vehicles[ax.vehicle].wheel_y_m()))
    return paths


# ------------------------------------------------------------------------------------------------
# The linear problem R = H F


@dataclass(frozen=True)
class _Problem:
    H: np.ndarray  # (n_t, n_s, n_a) influence values (scaled: max |H| = 1)
    R: np.ndarray  # (n_t, n_s) responses minus the bridge's own part (scaled like H)
    on: np.ndarray  # (n_t, n_a) axle on the deck
    h_scale: float  # physical influence = H · h_scale


def _bridge_part(bridge, stations, meas: Measurements, settings: IdentificationSettings, damping: bool,
                 all_stations):
    """Response at each station due to the bridge's own inertia (and damping) forces, (n_t, n_s)."""
    n_t = meas.time_s.size
    out = np.zeros((n_t, len(stations)))
    if settings.inertia == "none":
        return out
    if settings.inertia == "full":
        if meas.modal_acceleration is None:
            raise CaseError("identification.inertia", "'full' needs the whole bridge's accelerations, which only "
                            "a simulation has; use 'sensors' with accelerometers, or 'none'")
        qdd = meas.modal_acceleration
        qd = meas.modal_velocity if damping else None
    elif settings.inertia == "sensors":
        qdd = estimate_modal_acceleration(bridge, settings.accelerometers, meas, all_stations)
        # Velocities are not measured: integrate from rest (records start before the first axle
        # arrives, when the bridge is still).
        qd = scipy.integrate.cumulative_trapezoid(qdd, meas.time_s, axis=0, initial=0.0) if damping else None
    else:
        raise CaseError("identification.inertia", f"must be one of {INERTIA}, got {settings.inertia!r}")
    for i, st in enumerate(stations):
        out[:, i] = inertia_response(bridge, st, qdd, response=settings.response,
                                     strain_formula=settings.strain_formula)
        if qd is not None:
            out[:, i] += damping_response(bridge, st, qd, response=settings.response,
                                          strain_formula=settings.strain_formula)
    return out


def estimate_modal_acceleration(bridge: ModalModel, names: Sequence[str], meas: Measurements,
                                stations: Sequence[Station]) -> np.ndarray:
    """Modal accelerations from a few accelerometers by modal expansion, (n_t, n_modes).

    With ``k`` accelerometers the ``k`` lowest modes are estimated by least squares (the others are
    set to zero): the inertia term weights mode ``j`` by ``1/ω_j²``, so the lowest modes carry it.
    The higher modes' accelerations are not small, and a bare expansion folds them into the low
    ones; the records are therefore first low-passed (zero-phase 4th-order Butterworth) at the
    geometric mean of the k-th and (k+1)-th natural frequencies. On the paper's slab with three
    accelerometers this cuts the error of the inertia term at S5 from ~20 % to ~5 %.
    """
    if not names:
        raise CaseError("identification.accelerometers", "inertia 'sensors' needs at least one accelerometer")
    by_name = {s.name: s for s in stations}
    missing = [n for n in names if n not in by_name or n not in meas.accelerations]
    if missing:
        raise CaseError("identification.accelerometers", f"no acceleration channel for {missing}")
    x = np.array([by_name[n].x_m for n in names])
    y = np.array([by_name[n].y_m for n in names])
    k = min(len(names), bridge.n_modes)
    phi = bridge.shapes(x, y)[:, :k]  # (n_acc, k)
    acc = np.stack([meas.accelerations[n] for n in names], axis=1)  # (n_t, n_acc)
    if k < bridge.n_modes and acc.shape[0] > 30:
        fs = 1.0 / float(np.mean(np.diff(meas.time_s)))
        cutoff = float(np.sqrt(bridge.frequencies_hz[k - 1] * bridge.frequencies_hz[k]))
        if cutoff < 0.45 * fs:
            acc = scipy.signal.sosfiltfilt(scipy.signal.butter(4, cutoff, fs=fs, output="sos"), acc, axis=0)
    coef, *_ = np.linalg.lstsq(phi, acc.T, rcond=None)
    out = np.zeros((acc.shape[0], bridge.n_modes))
    out[:, :k] = coef.T
    return out


def build_problem(bridge: ModalModel, stations: Sequence[Station], meas: Measurements,
                  paths: Sequence[AxlePath], settings: IdentificationSettings,
                  all_stations: Sequence[Station] | None = None) -> _Problem:
    """Influence matrix per time step and the responses net of the bridge's own part.

    ``stations`` are the measuring stations used; ``all_stations`` (default the same) is where
    accelerometer stations are looked up.
    """
    if not stations:
        raise CaseError("identification.stations", "at least one station is needed")
    n_t = meas.time_s.size
    n_s, n_a = len(stations), len(paths)
    damping = settings.include_damping
    if damping is None:
        damping = settings.method != "paper" and settings.inertia != "none"
    method = settings.influence
    if method == "auto":
        method = "static" if supports_static_correction(bridge) else "modal"
    elif method == "static" and not supports_static_correction(bridge):
        raise CaseError("identification.influence", "'static' needs the bridge's stiffness, which imported modes "
                        "do not have; use 'modal' or 'auto'")
    surfaces = [influence_surface(bridge, st, response=settings.response, method=method,
                                  strain_formula=settings.strain_formula) for st in stations]
    H = np.zeros((n_t, n_s, n_a))
    on = np.zeros((n_t, n_a), dtype=bool)
    for a, path in enumerate(paths):
        x = np.asarray(path.position_x_m, dtype=float)
        if x.size != n_t:
            raise CaseError("identification", f"axle {a}: path has {x.size} samples, the records {n_t}")
        on[:, a] = (x > 0.0) & (x < bridge.length_m)  # over a support the span feels nothing
        xs = x[on[:, a]]
        for y in path.wheel_y_m:
            ys = np.full(xs.size, float(y))
            for s, surf in enumerate(surfaces):
                H[on[:, a], s, a] += surf(xs, ys) / len(path.wheel_y_m)
    R = np.stack([np.asarray(meas.responses[st.name], dtype=float) for st in stations], axis=1)
    R = R - _bridge_part(bridge, stations, meas, settings, damping, all_stations or stations)
    h_scale = float(np.max(np.abs(H))) or 1.0
    return _Problem(H=H / h_scale, R=R / h_scale, on=on, h_scale=h_scale)


def max_axles_on_bridge(vehicles, length_m: float, time_step_s: float | None = None) -> int:
    """Most axles on the span (0 < x < L) at the same time during a crossing (kinematics only).

    Counted from each axle's entry and exit times, so it costs nothing however fine the time
    step (``time_step_s`` is accepted for symmetry with the solver and not needed).
    """
    events = []
    for veh in vehicles:
        for off in veh.linear_model().axle_offsets_m:
            x0 = veh.start_position_m - float(off)
            if x0 >= length_m:
                continue
            t_in = veh.time_to_travel(-x0) if x0 < 0 else 0.0
            t_out = veh.time_to_travel(length_m - x0)
            if t_in < t_out:
                events += [(t_in, 1), (t_out, -1)]
    count = best = 0
    for _, step in sorted(events):  # at a tie the exit (−1) sorts first: the span is open
        count += step
        best = max(best, count)
    return best


def _check_determined(problem: _Problem, stations, time_s) -> None:
    counts = problem.on.sum(axis=1)
    worst = int(np.argmax(counts))
    if counts[worst] > len(stations):
        raise CaseError("identification.stations",
                        f"under-determined: {int(counts[worst])} axles are on the bridge at t = {time_s[worst]:.3f} s "
                        f"but only {len(stations)} station(s) measure; use at least as many stations as axles "
                        "on the deck at once, or method 'moses' for static weights")


# ------------------------------------------------------------------------------------------------
# Solvers


def _per_step(problem: _Problem, lam: float) -> np.ndarray:
    """The paper's per-step Tikhonov solution, (n_t, n_a) in scaled units (NaN off the deck)."""
    n_t, n_s, n_a = problem.H.shape
    F = np.full((n_t, n_a), np.nan)
    patterns, inverse = np.unique(problem.on, axis=0, return_inverse=True)
    for p, pattern in enumerate(patterns):
        steps = np.flatnonzero(inverse.ravel() == p)
        cols = np.flatnonzero(pattern)
        if cols.size == 0:
            continue
        Hp = problem.H[steps][:, :, cols]  # (k, n_s, m)
        HtH = np.einsum("kst,ksu->ktu", Hp, Hp) + lam * np.eye(cols.size)
        HtR = np.einsum("kst,ks->kt", Hp, problem.R[steps])
        F[np.ix_(steps, cols)] = _solve_stack(HtH, HtR)
    return F


def _solve_stack(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve a stack of small systems; singular ones (zero influence at a support) give 0."""
    out = np.zeros_like(b)
    det_ok = np.abs(np.linalg.det(A)) > 1e-300
    if det_ok.any():
        out[det_ok] = np.linalg.solve(A[det_ok], b[det_ok][..., None])[..., 0]
    return out


def _per_step_spectra(problem: _Problem):
    """Singular values and projected data of every step, for GCV and the L-curve."""
    n_t, n_s, n_a = problem.H.shape
    Hm = problem.H * problem.on[:, None, :]
    U, sv, _ = np.linalg.svd(Hm, full_matrices=False)  # (n_t, n_s, k), (n_t, k)
    beta = np.einsum("tsk,ts->tk", U, problem.R)
    outside = np.sum(problem.R**2) - np.sum(beta**2)
    return sv, beta, max(outside, 0.0)


def choose_lambda_per_step(problem: _Problem, rule: str, grid: np.ndarray | None = None) -> float:
    """Pick the per-step Tikhonov weight by GCV or the L-curve (maximum curvature)."""
    sv, beta, outside = _per_step_spectra(problem)
    grid = np.logspace(-12, 1, 79) if grid is None else grid
    s2 = sv**2
    n_rows = problem.R.size  # every record sample; those with no axle on the deck are pure residual
    res, sol, gcv = [], [], []
    for lam in grid:
        filt = np.where(s2 > 0, s2 / (s2 + lam), 0.0)
        r2 = np.sum(((1 - filt) * beta) ** 2) + outside
        x2 = np.sum(np.where(sv > 0, filt * beta / np.where(sv > 0, sv, 1), 0.0) ** 2)
        dof = n_rows - np.sum(filt)
        res.append(r2)
        sol.append(x2)
        gcv.append(r2 / max(dof, 1e-300) ** 2)
    if rule in ("gcv", "auto"):
        return float(grid[int(np.argmin(gcv))])
    return float(_lcurve_corner(grid, np.array(res), np.array(sol)))


def _lcurve_corner(grid: np.ndarray, res2: np.ndarray, sol2: np.ndarray) -> float:
    """λ at the L-curve's point of maximum curvature (log residual norm vs log solution norm)."""
    rho = 0.5 * np.log(np.maximum(res2, 1e-300))
    eta = 0.5 * np.log(np.maximum(sol2, 1e-300))
    t = np.log(grid)
    d_rho, d_eta = np.gradient(rho, t), np.gradient(eta, t)
    dd_rho, dd_eta = np.gradient(d_rho, t), np.gradient(d_eta, t)
    curvature = (d_rho * dd_eta - dd_rho * d_eta) / np.maximum((d_rho**2 + d_eta**2) ** 1.5, 1e-300)
    inner = slice(2, len(grid) - 2)  # one-sided differences at the ends are unreliable
    return grid[inner][int(np.argmax(curvature[inner]))]


def _moses(problem: _Problem) -> np.ndarray:
    """Constant load per axle over the whole crossing (scaled units), shape (n_a,)."""
    n_t, n_s, n_a = problem.H.shape
    A = (problem.H * problem.on[:, None, :]).reshape(n_t * n_s, n_a)
    b = problem.R.reshape(-1)
    used = np.any(A != 0, axis=1)
    W, *_ = np.linalg.lstsq(A[used], b[used], rcond=None)
    return W


def _second_difference(n: int) -> sp.csr_matrix:
    if n < 3:
        return sp.csr_matrix((0, n))
    return sp.diags([np.ones(n - 2), -2 * np.ones(n - 2), np.ones(n - 2)], [0, 1, 2], shape=(n - 2, n), format="csr")


@dataclass(frozen=True)
class _Crossing:
    A: sp.csr_matrix  # data rows → unknowns
    b: np.ndarray
    D: sp.csr_matrix  # smoothness rows
    prior: np.ndarray  # prior value of every unknown
    index: np.ndarray  # (n_t, n_a) unknown index or −1


def _crossing_system(problem: _Problem, weights: np.ndarray) -> _Crossing:
    n_t, n_s, n_a = problem.H.shape
    index = np.full((n_t, n_a), -1)
    index[problem.on] = np.arange(int(problem.on.sum()))
    # Data rows: one per (step, station), unknowns of the axles on the deck then.
    rows, cols, vals = [], [], []
    for a in range(n_a):
        steps = np.flatnonzero(problem.on[:, a])
        for s in range(n_s):
            rows.append(steps * n_s + s)
            cols.append(index[steps, a])
            vals.append(problem.H[steps, s, a])
    rows, cols, vals = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
    A = sp.csr_matrix((vals, (rows, cols)), shape=(n_t * n_s, index.max() + 1))
    keep = np.flatnonzero(np.diff(A.indptr) > 0)
    blocks, prior = [], np.zeros(index.max() + 1)
    for a in range(n_a):
        idx = index[problem.on[:, a], a]
        D = _second_difference(idx.size)
        blocks.append(sp.csr_matrix((D.data, idx[D.indices], D.indptr), shape=(D.shape[0], index.max() + 1)))
        prior[idx] = weights[a]
    return _Crossing(A=A[keep], b=problem.R.reshape(-1)[keep], D=sp.vstack(blocks).tocsr(), prior=prior,
                     index=index)


class _Normal:
    """The normal equations of a crossing problem, factored quickly for any α.

    Unknowns are numbered time-major, so ``AᵀA`` (one block per step) and ``DᵀD`` (neighbours
    two steps apart) are banded with a bandwidth of about twice the number of axles: a banded
    Cholesky factorisation costs O(n) per α.
    """

    def __init__(self, sys_: _Crossing, probes: np.ndarray | None):
        self.sys = sys_
        self.AtA = (sys_.A.T @ sys_.A).tocsr()
        self.DtD = (sys_.D.T @ sys_.D).tocsr()
        self.Atb = sys_.A.T @ sys_.b
        self.AtZ = None if probes is None else np.asarray(sys_.A.T @ probes)
        self.probes = probes
        both = (abs(self.AtA) + abs(self.DtD)).tocoo()
        self.band = int(np.max(np.abs(both.row - both.col))) if both.nnz else 0
        self._ab_data = self._banded(self.AtA)
        self._ab_smooth = self._banded(self.DtD)

    def _banded(self, M: sp.csr_matrix) -> np.ndarray:
        """Upper banded storage (LAPACK's) of a symmetric sparse matrix."""
        n = M.shape[0]
        ab = np.zeros((self.band + 1, n))
        for k in range(self.band + 1):
            ab[self.band - k, k:] = M.diagonal(k)
        return ab

    def _factor(self, alpha: float, beta: float):
        ab = self._ab_data + alpha * self._ab_smooth
        ab[self.band] += beta
        return scipy.linalg.cholesky_banded(ab, lower=False, check_finite=False)

    def solve(self, alpha: float, beta: float, want_trace: bool = False):
        """Minimiser of ``|A f − b|² + α|D f|² + β|f − prior|²`` and, on request, Hutchinson's
        estimate of ``trace(A N⁻¹ Aᵀ)`` with the fixed ±1 probes (deterministic)."""
        cb = self._factor(alpha, beta)
        f = scipy.linalg.cho_solve_banded((cb, False), self.Atb + beta * self.sys.prior, check_finite=False)
        trace = None
        if want_trace and self.AtZ is not None:
            X = scipy.linalg.cho_solve_banded((cb, False), self.AtZ, check_finite=False)
            trace = float(np.mean(np.sum(self.AtZ * X, axis=0)))
        return f, trace


def noise_std(records: np.ndarray) -> np.ndarray:
    """Robust estimate of white measurement noise per channel, from second differences.

    For white noise of standard deviation σ the second difference has variance 6σ²; a smooth
    bridge response sampled at ~1 kHz contributes almost nothing to it. The median absolute
    deviation keeps the estimate insensitive to the response itself.

    Parameters
    ----------
    records : ndarray (n_t, n_channels)
    """
    d2 = np.diff(records, n=2, axis=0)
    mad = np.median(np.abs(d2 - np.median(d2, axis=0)), axis=0)
    return 1.4826 * mad / np.sqrt(6.0)


def local_noise_std(records: np.ndarray, window: int = 101) -> np.ndarray:
    """Noise level per sample and channel, (n_t, n_channels): :func:`noise_std` in a sliding window.

    Noise that scales with the signal (the "proportional" model, or a sensor whose error grows
    with its reading) is then weighted correctly; for uniform noise it equals the global value
    up to sampling scatter.
    """
    d2 = np.diff(records, n=2, axis=0)
    d2 = np.concatenate([d2[:1], d2, d2[-1:]], axis=0)  # back to n_t rows
    size = min(window, d2.shape[0] | 1)
    local = scipy.ndimage.median_filter(np.abs(d2), size=(size, 1), mode="nearest")
    # For zero-mean Gaussian d2, median |d2| = 0.6745 σ_d2 and σ_d2 = √6 σ.
    return local / (0.6745 * np.sqrt(6.0))


def _force_spread(problem: _Problem, weights: np.ndarray) -> float:
    """Spread of the dynamic loads about the static prior, from a per-step solution mid-span.

    Used as the prior's standard deviation: measured where the influence values are large, so
    it reflects the loads rather than noise amplified near the supports.
    """
    F = _per_step(problem, 0.0)
    spreads = []
    for a in range(F.shape[1]):
        h = np.max(np.abs(problem.H[:, :, a]), axis=1)
        strong = problem.on[:, a] & (h >= 0.5)
        if strong.sum() > 10:
            spreads.append(np.std(F[strong, a] - weights[a]))
    return max(float(np.median(spreads)) if spreads else 0.2, 0.02)


#: The prior's standard deviation is ten times the loads' measured spread (weight 1/100): weak
#: enough not to bias the loads wherever the data or the smoothness carry information, it only
#: decides the loads where neither does (an axle right at a support). Measured on the paper's case
#: at 10 % noise (5 road seeds): mean error 2.5 % with weight 1, 1.4 % with 0.1, 1.3 % with 0.01.
PRIOR_SCALE = 0.01
#: Smallest noise level assumed, relative to each record's standard deviation. Clean records still
#: carry model error (a sensor-estimated inertia term, a discretisation); without a floor GCV
#: would read them as noise-free and switch the smoothing off.
NOISE_FLOOR = 1e-2


def _crossing(problem: _Problem, weights: np.ndarray, reg, probes_n: int = 6):
    """Whole-crossing solution in units of the reference load; returns (F, α)."""
    sigma = np.maximum(local_noise_std(problem.R), NOISE_FLOOR * np.std(problem.R, axis=0)[None, :])
    # Rows weighted by each channel's noise: the residual of the true loads is then ≈ unit white noise.
    weighted = _Problem(H=problem.H / sigma[:, :, None], R=problem.R / sigma, on=problem.on,
                        h_scale=problem.h_scale)
    sys_ = _crossing_system(weighted, weights)
    beta = PRIOR_SCALE / _force_spread(problem, weights) ** 2  # Gaussian prior N(W, spread²) on every load
    m = sys_.A.shape[0]
    use_gcv = reg in ("auto", "gcv")
    probes = np.random.default_rng(12345).choice([-1.0, 1.0], size=(m, probes_n)) if use_gcv else None
    normal = _Normal(sys_, probes)
    if isinstance(reg, (int, float)):
        alpha = float(reg)
    else:
        def evaluate(grid):
            scores, res2, dev2 = [], [], []
            for a in grid:
                f, tr = normal.solve(a, beta, want_trace=use_gcv)
                r2 = float(np.sum((sys_.A @ f - sys_.b) ** 2))
                res2.append(r2)
                dev2.append(float(np.sum((sys_.D @ f) ** 2)))
                if tr is not None:
                    scores.append(m * r2 / max(m - tr, 1.0) ** 2)
            return np.array(scores), np.array(res2), np.array(dev2)

        if use_gcv:
            # GCV is smooth in log α: a coarse scan by factors of 100, then quarter decades around its minimum.
            coarse = np.logspace(-8, 16, 13)
            best = coarse[int(np.argmin(evaluate(coarse)[0]))]
            fine = best * np.logspace(-2, 2, 17)
            alpha = float(fine[int(np.argmin(evaluate(fine)[0]))])
        else:
            grid = np.logspace(-8, 16, 49)
            _, res2, dev2 = evaluate(grid)
            alpha = float(_lcurve_corner(grid, res2, dev2))
    f, _ = normal.solve(alpha, beta)
    F = np.full(sys_.index.shape, np.nan)
    F[sys_.index >= 0] = f[sys_.index[sys_.index >= 0]]
    return F, alpha


def identify(bridge: ModalModel, stations: Sequence[Station], measurements: Measurements,
             paths: Sequence[AxlePath], settings: IdentificationSettings) -> IdentificationResult:
    """Identify the axle loads of a crossing.

    Parameters
    ----------
    bridge : ModalModel
        The bridge model (its influence surfaces and modes).
    stations : sequence of Station
        The measuring stations used, in the order of ``settings.stations``, plus any accelerometer
        stations (looked up by name).
    measurements : Measurements
    paths : sequence of AxlePath
        Every axle's position over time.
    settings : IdentificationSettings

    Returns
    -------
    IdentificationResult
        Forces in N (NaN where an axle is off the bridge) and static weights for Moses-type methods.
    """
    _check_settings(settings)
    by_name = {s.name: s for s in stations}
    used = [by_name[n] for n in settings.stations]
    problem = build_problem(bridge, used, measurements, paths, settings, all_stations=stations)
    if settings.method != "moses":
        _check_determined(problem, used, measurements.time_s)
    reg = settings.regularization
    static = None
    # H and R are both scaled by the peak influence value, so F comes out in newtons.
    if settings.method == "paper":
        lam = float(reg) if isinstance(reg, (int, float)) else choose_lambda_per_step(problem, reg)
        F = _per_step(problem, lam)
    else:
        W = _moses(problem)
        static = W
        if settings.method == "moses":
            lam = 0.0
            F = np.where(problem.on, W[None, :], np.nan)
        else:
            # Unknowns in units of the mean Moses weight keep the weights dimensionless.
            ref = float(np.mean(np.abs(W))) or 1.0
            scaled = _Problem(H=problem.H, R=problem.R / ref, on=problem.on, h_scale=problem.h_scale)
            F, lam = _crossing(scaled, W / ref, reg)
            F = F * ref
    axles = [AxleIdentification(vehicle=p.vehicle, axle=p.axle, identified_force_n=F[:, a],
                                static_weight_n=None if static is None else float(static[a]))
             for a, p in enumerate(paths)]
    return IdentificationResult(axles=axles, method=settings.method, regularization=float(lam), settings=settings)


def _check_settings(s: IdentificationSettings) -> None:
    if s.method not in METHODS:
        raise CaseError("identification.method", f"must be one of {METHODS}, got {s.method!r}")
    if s.inertia not in INERTIA:
        raise CaseError("identification.inertia", f"must be one of {INERTIA}, got {s.inertia!r}")
    if s.response not in RESPONSES:
        raise CaseError("identification.response", f"must be one of {RESPONSES}, got {s.response!r}")
    reg = s.regularization
    if isinstance(reg, str):
        if reg not in REGULARIZATION_RULES:
            raise CaseError("identification.regularization",
                            f"must be a number ≥ 0 or one of {REGULARIZATION_RULES}, got {reg!r}")
    elif not (math.isfinite(reg) and reg >= 0):
        raise CaseError("identification.regularization", f"must be ≥ 0, got {reg}")
