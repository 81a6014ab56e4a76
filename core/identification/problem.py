"""The identification problem: what was measured, where the axles were, and the linear system.

For a linear bridge the response at a station is (the paper's eq. 23–24)

    R(t) = r_bridge(t) + Σ_i P_i(t) · h(x_i(t), y_i)

with ``h`` the station's influence surface and ``r_bridge`` the part caused by the bridge's own
inertia (and, optionally, damping) forces. Subtracting ``r_bridge`` leaves a linear problem
``R = H F`` in the axle loads (:class:`Problem`), which a strategy
(:mod:`core.identification.registry`) solves.

What identification may use is what a field installation has: the measured channels, the bridge
model, and where each axle is over time (:class:`~core.vehicles.kinematics.AxlePath`). It never sees true
forces or vehicle parameters.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..bridge.base import ModalModel
from ..errors import CaseError
from ..responses.influence import influence_surface
from ..vehicles.kinematics import AxlePath, on_span
from ..responses.rows import damping_response, inertia_response
from ..responses.stations import Station
from .layout import modal_fit
from .inputs import INERTIA, LOAD_PRIOR_RANGE, NOISE_MODELS, RESPONSES, IdentificationSettings, Measurements, NoiseSpec, Problem
from .registry import REGULARIZATION_RULES, describe_strategies, get_strategy


# ------------------------------------------------------------------------------------------------
# Noise and simulated records


def add_noise(signal: np.ndarray, spec: NoiseSpec, rng: np.random.Generator | None) -> np.ndarray:
    """One noisy copy of a clean record (see :class:`NoiseSpec`); ``rng`` may be None at level 0."""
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
    # Clean records draw nothing: no generator to seed (seeding one costs more than copying a record).
    rng = np.random.default_rng(settings.noise.seed) if settings.noise.level != 0.0 else None
    responses = {}
    for name in settings.stations:
        st = result.stations.get(name)
        if st is None:
            raise CaseError("identification.stations", f"no station named {name!r} in the case")
        clean = st.deflection_m if settings.response == "deflection" else st.strain
        if clean is None:
            raise CaseError("identification.response", "the simulated bridge model gives no strain: it needs a "
                            "bottom-fibre distance or, in a modal file, strain_shapes")
        responses[name] = add_noise(clean, settings.noise, rng)
    accelerations = {}
    for name in settings.accelerometers:
        st = result.stations.get(name)
        if st is None:
            raise CaseError("identification.accelerometers", f"no station named {name!r} in the case")
        accelerations[name] = add_noise(st.acceleration_m_s2, settings.noise, rng)
    return Measurements(time_s=result.time_s, responses=responses, accelerations=accelerations,
                        modal_acceleration=result.modal_acceleration, modal_velocity=result.modal_velocity)


# ------------------------------------------------------------------------------------------------
# The linear problem R = H F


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
        if damping:
            from scipy.integrate import cumulative_trapezoid  # imported here: a heavy import few runs need

            qd = cumulative_trapezoid(qdd, meas.time_s, axis=0, initial=0.0)
        else:
            qd = None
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

    The fit is :func:`~core.identification.layout.modal_fit`'s: plain least squares where the
    accelerometers tell the modes apart, truncated SVD where they cannot (accelerometers on one line,
    :data:`~core.identification.layout.FIT_CONDITION_LIMIT`), so it degrades instead of dividing the
    records by round-off.
    """
    if not names:
        raise CaseError("identification.accelerometers", "inertia 'sensors' needs at least one accelerometer")
    by_name = {s.name: s for s in stations}
    missing = [n for n in names if n not in by_name or n not in meas.accelerations]
    if missing:
        raise CaseError("identification.accelerometers", f"no acceleration channel for {missing}")
    fit = modal_fit(bridge, [by_name[n] for n in names])
    k = fit.n_modes
    acc = np.stack([meas.accelerations[n] for n in names], axis=1)  # (n_t, n_acc)
    if k < bridge.n_modes and acc.shape[0] > 30:
        fs = 1.0 / float(np.mean(np.diff(meas.time_s)))
        cutoff = float(np.sqrt(bridge.frequencies_hz[k - 1] * bridge.frequencies_hz[k]))
        if cutoff < 0.45 * fs:
            from scipy.signal import butter, sosfiltfilt  # imported here: a heavy import few runs need

            acc = sosfiltfilt(butter(4, cutoff, fs=fs, output="sos"), acc, axis=0)
    out = np.zeros((acc.shape[0], bridge.n_modes))
    out[:, :k] = fit.solve(acc)
    return out


def resolved_influence(bridge: ModalModel, influence: str) -> str:
    """The influence model a setting stands for on this bridge ("auto" → static where there is a stiffness)."""
    if influence == "auto":
        return "static" if bridge.has_static_stiffness else "modal"
    if influence == "static" and not bridge.has_static_stiffness:
        raise CaseError("identification.influence", "'static' needs the bridge's stiffness, which imported modes "
                        "do not have; use 'modal' or 'auto'")
    return influence


def build_problem(bridge: ModalModel, stations: Sequence[Station], meas: Measurements,
                  paths: Sequence[AxlePath], settings: IdentificationSettings,
                  all_stations: Sequence[Station] | None = None, surfaces: Sequence | None = None) -> Problem:
    """Influence matrix per time step and the responses net of the bridge's own part.

    ``stations`` are the measuring stations used; ``all_stations`` (default the same) is where
    accelerometer stations are looked up. ``surfaces`` (one callable ``(x, y) → values`` per station
    used) replaces the model's influence surfaces, e.g. calibrated influence lines.
    """
    if not stations:
        raise CaseError("identification.stations", "at least one station is needed")
    n_t = meas.time_s.size
    n_s, n_a = len(stations), len(paths)
    damping = settings.include_damping
    if damping is None:
        damping = get_strategy(settings.method).default_damping(settings)
    if surfaces is None:
        method = resolved_influence(bridge, settings.influence)
        surfaces = [influence_surface(bridge, st, response=settings.response, method=method,
                                      strain_formula=settings.strain_formula, contact_patch=settings.contact_patch)
                    for st in stations]
    H = np.zeros((n_t, n_s, n_a))
    on = np.zeros((n_t, n_a), dtype=bool)
    for a, path in enumerate(paths):
        x = np.asarray(path.position_x_m, dtype=float)
        if x.size != n_t:
            raise CaseError("identification", f"axle {a}: path has {x.size} samples, the records {n_t}")
        on[:, a] = on_span(x, bridge.length_m)  # over a support the span feels nothing
        xs = x[on[:, a]]
        for y in path.wheel_y_m:
            ys = np.full(xs.size, float(y))
            for s, surf in enumerate(surfaces):
                H[on[:, a], s, a] += surf(xs, ys) / len(path.wheel_y_m)
    R = np.stack([np.asarray(meas.responses[st.name], dtype=float) for st in stations], axis=1)
    part = _bridge_part(bridge, stations, meas, settings, damping, all_stations or stations)
    R = R - part
    h_scale = float(np.max(np.abs(H))) or 1.0
    return Problem(H=H / h_scale, R=R / h_scale, on=on, h_scale=h_scale, group_pairs=axle_group_pairs(paths),
                   bridge_part=part)


#: Axles of one vehicle closer than this (m) form a group (tandem, tridem), as B-WIM classifies them
#: from the measured spacings.
GROUP_SPACING_M = 2.0


def axle_group_pairs(paths: Sequence[AxlePath]) -> tuple:
    """Index pairs (into ``paths``) of consecutive axles of one vehicle less than GROUP_SPACING_M apart."""
    pairs = []
    for i in range(len(paths) - 1):
        a, b = paths[i], paths[i + 1]
        if a.vehicle != b.vehicle:
            continue
        spacing = float(np.nanmean(np.asarray(a.position_x_m, dtype=float) - np.asarray(b.position_x_m, dtype=float)))
        if 0.0 < spacing < GROUP_SPACING_M:
            pairs.append((i, i + 1))
    return tuple(pairs)


def check_determined(problem: Problem, n_stations: int, time_s: np.ndarray) -> None:
    """Refuse a per-step problem with more axles on the span at some step than stations measuring."""
    counts = problem.on.sum(axis=1)
    worst = int(np.argmax(counts))
    if counts[worst] > n_stations:
        unlimited = " or ".join(f"'{d['name']}'" for d in describe_strategies() if not d["needs_determined"])
        raise CaseError("identification.stations",
                        f"under-determined: {int(counts[worst])} axles are on the bridge at t = {time_s[worst]:.3f} s "
                        f"but only {n_stations} station(s) measure; use at least as many stations as axles "
                        f"on the deck at once, or method {unlimited} for static weights")


def check_settings(s: IdentificationSettings) -> None:
    """The settings every strategy shares, checked; errors name the field."""
    get_strategy(s.method)  # an unknown method names the registered ones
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
    prior = s.load_prior
    if prior is not None and not (isinstance(prior, (int, float)) and math.isfinite(prior)
                                  and LOAD_PRIOR_RANGE[0] <= prior <= LOAD_PRIOR_RANGE[1]):
        raise CaseError("identification.load_prior", f"must be a share of the static weight within "
                        f"{LOAD_PRIOR_RANGE[0]:g}..{LOAD_PRIOR_RANGE[1]:g}, or null, got {prior!r}")
