"""The coupled vehicle–bridge interaction solver.

The bridge enters only through its modes (``q̈_j + 2ξ_jω_j q̇_j + ω_j² q_j = Σ_c φ_j(x_c, y_c) P_c``),
the vehicles through their linear matrices (:mod:`core.vehicles.vehicle`), the road through its profile
(:mod:`core.vehicles.road`). The state-independent parts of the problem (where every contact is, the mode
shapes and slopes there, the road under it) are evaluated once for every step and half step with
vectorised calls; the step loop itself is compiled (:mod:`core.simulation._kernels`).

Integrators
-----------
``"rk4"``
    Classical fourth-order Runge–Kutta, as in the paper. Conditionally stable: it diverges when
    ``ω_max · dt`` exceeds ≈ 2.8 (the edge of its stability region on the imaginary axis). A time
    step too coarse for it is sub-stepped: the integration runs at ``dt / n`` with the smallest
    ``n`` that is stable for the bridge's and vehicles' modes and for the coupled system
    (:mod:`core.simulation.stability`), and the result keeps every ``n``-th step, so its time axis
    is the one asked for. A stable step (``n = 1``) runs exactly as without sub-steps.
    ``SolverSettings.max_time_steps`` bounds the steps integrated (sub-steps counted).
``"newmark"``
    Average-acceleration Newmark (trapezoidal rule) on the coupled second-order system:
    unconditionally stable, second-order accurate; the choice for many modes.
"""
from __future__ import annotations

import functools
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from . import _kernels, stability
from ..bridge.base import ModalModel
from ..vehicles.contact import DEFAULT_PATCH, ContactPatch
from ..errors import CaseError
from ..vehicles.kinematics import crossing_duration_s
from ..responses.rows import static_correction, station_rows
from .results import AxleResult, SimulationResult, StationResponse
from ..vehicles.road import RoadProfile, generate_profile
from ..vehicles.roughness import RoughnessSpec
from ..responses.stations import Station, check_layout
from ..vehicles.vehicle import LinearVehicle, Vehicle

log = logging.getLogger(__name__)

#: RK4's stability limit on the imaginary axis is 2√2 ≈ 2.83; keep a small margin.
RK4_STABILITY_LIMIT = 2.8
#: Most RK4 sub-steps per output step; a step this much too coarse is better taken by Newmark.
MAX_RK4_SUBSTEPS = 1000
#: Largest steps × modes × wheel contacts of a sub-stepped run when its settings give no ``max_work``
#: (the solver keeps about 32 bytes per unit: ~1.9 GB), so that sub-steps never grow a run unbounded.
SUBSTEPPED_WORK = 60_000_000
INTEGRATORS = ("rk4", "newmark")
STRAIN_FORMULAS = ("exact", "three_node")


@dataclass(frozen=True)
class SolverSettings:
    """How to integrate a crossing.

    Parameters
    ----------
    time_step_s : float
        Time step (s).
    integrator : {"rk4", "newmark"}
    free_vibration_s : float
        Extra time simulated after the last axle has left the bridge (s).
    strain_formula : {"exact", "three_node"}
        "exact": bottom-fibre strain from the model's curvature; "three_node": the paper's
        approximation from three deflections along x (eq. 22).
    loss_of_contact : bool
        Release a wheel whose force would turn negative (P = 0) and repeat the step.
    contact_patch : ContactPatch or None
        Tyre contact patch of every wheel for the static strain of a plate (the point-load strain
        under a wheel is singular; :mod:`core.vehicles.contact`); None: point loads.
    static_correction : bool
        Add the static response of the modes left out (mode-acceleration method) to the station
        deflections and strains: ``Σ_c P_c · (IS_static − IS_modal)`` at each contact. Truncated modes
        miss most of the local strain under a wheel; this restores it. Applied where the bridge model
        has a static stiffness (plate, beam), not for imported modes.
    max_time_steps, max_work : int or None
        Most steps the integrator may take over the crossing, and most steps × modes × wheel
        contacts, RK4's sub-steps counted (a service's work budget); a case that needs more is
        refused (``solver.time_step``). None: no limit (a sub-stepped run: at most
        :data:`SUBSTEPPED_WORK`).
    """

    time_step_s: float = 0.001
    integrator: str = "rk4"
    free_vibration_s: float = 0.0
    strain_formula: str = "exact"
    loss_of_contact: bool = True
    static_correction: bool = True
    contact_patch: ContactPatch | None = DEFAULT_PATCH
    max_time_steps: int | None = None
    max_work: int | None = None

    def check_steps(self, bridge: ModalModel, vehicles: Sequence[Vehicle]) -> int:
        """The sub-steps per step RK4 takes for the bridge's and the vehicles' own modes (1 for Newmark),
        refused as :func:`simulate` refuses them (:class:`CaseError` at ``solver.time_step``) when they
        exceed :data:`MAX_RK4_SUBSTEPS` or the limits: what is known before the run from the modes alone
        (the run's coupled check may add sub-steps)."""
        _check_inputs(bridge, vehicles, (), self)
        models = [v.linear_model() for v in vehicles]
        n_t = _output_steps(bridge, vehicles, models, self)
        n_sub = _rk4_substeps(bridge, models, float(self.time_step_s)) if self.integrator == "rk4" else 1
        _check_substeps(self, n_t, n_sub, max(bridge.n_modes, 1) * sum(len(v.wheel_y_m()) * m.n_axles
                                                                        for v, m in zip(vehicles, models)))
        return n_sub


@dataclass(frozen=True)
class InitialState:
    """A state to start a simulation from instead of rest: a run continued from an earlier one.

    Parameters
    ----------
    modal_displacement, modal_velocity : ndarray (n_modes,)
        The bridge's modal coordinates q and q̇ at t = 0 (mass-normalised modes, as
        :attr:`SimulationResult.modal_displacement`).
    vehicles : tuple
        One entry per vehicle: ``None`` (at rest in static equilibrium on the road under its
        wheels, as without an initial state) or ``(z, ż)``, its DOFs and their rates at t = 0
        (its block of :attr:`SimulationResult.vehicle_displacement` and ``vehicle_velocity``).
        Shorter than the vehicles: the rest start at rest.
    """

    modal_displacement: np.ndarray
    modal_velocity: np.ndarray
    vehicles: tuple = ()


@dataclass(frozen=True)
class _Contacts:
    """All wheels of all vehicles, flattened (internal)."""

    vehicle: np.ndarray  # (n_c,) vehicle index
    axle: np.ndarray  # (n_c,) global axle index
    offset_m: np.ndarray  # (n_c,) distance behind its vehicle's front axle
    y_m: np.ndarray  # (n_c,)
    dof_map: np.ndarray  # (n_c, n_v) global vehicle DOFs → top of the contact spring
    stiffness: np.ndarray
    damping: np.ndarray
    static_load: np.ndarray
    mass: np.ndarray  # (n_v, n_v) global vehicle matrices
    damping_matrix: np.ndarray
    stiffness_matrix: np.ndarray
    axle_vehicle: np.ndarray  # (n_axles,) vehicle index of each axle
    axle_index: np.ndarray  # (n_axles,) axle number within its vehicle
    axle_static_load: np.ndarray  # (n_axles,)
    axle_lateral_m: np.ndarray  # (n_axles,)
    axle_offset_m: np.ndarray  # (n_axles,)
    mass_inverse: np.ndarray  # (n_v, n_v)
    stability_terms: tuple  # stability.vehicle_terms of the vehicle matrices


@functools.lru_cache(maxsize=16)
def _contacts_of(vehicles: tuple) -> _Contacts:
    """:func:`_flatten` kept by value: vehicles are frozen dataclasses, and every run of a case (a
    sweep's, the dashboard's reruns) flattens the same ones. Its arrays are shared: read them only."""
    return _flatten(vehicles, [v.linear_model() for v in vehicles])


def _flatten(vehicles: Sequence[Vehicle], models: Sequence[LinearVehicle]) -> _Contacts:
    n_v = sum(m.n_dof for m in models)
    mass = np.zeros((n_v, n_v))
    damp = np.zeros((n_v, n_v))
    stiff = np.zeros((n_v, n_v))
    rows: dict[str, list] = {k: [] for k in ("vehicle", "axle", "offset", "y", "map", "k", "c", "p")}
    ax_rows: dict[str, list] = {k: [] for k in ("vehicle", "index", "p", "y", "offset")}
    base = 0
    n_axles = 0
    for iv, (veh, mod) in enumerate(zip(vehicles, models)):
        sl = slice(base, base + mod.n_dof)
        mass[sl, sl], damp[sl, sl], stiff[sl, sl] = mod.mass, mod.damping, mod.stiffness
        wheels = veh.wheel_y_m()
        share = 1.0 / len(wheels)
        for a in range(mod.n_axles):
            for y in wheels:
                row = np.zeros(n_v)
                row[sl] = mod.axle_dof[a]
                rows["vehicle"].append(iv)
                rows["axle"].append(n_axles)
                rows["offset"].append(mod.axle_offsets_m[a])
                rows["y"].append(y)
                rows["map"].append(row)
                rows["k"].append(share * mod.tyre_stiffness_n_m[a])
                rows["c"].append(share * mod.tyre_damping_ns_m[a])
                rows["p"].append(share * mod.static_loads_n[a])
            ax_rows["vehicle"].append(iv)
            ax_rows["index"].append(a)
            ax_rows["p"].append(mod.static_loads_n[a])
            ax_rows["y"].append(veh.lateral_position_m)
            ax_rows["offset"].append(mod.axle_offsets_m[a])
            n_axles += 1
        base += mod.n_dof
    dof_map = np.array(rows["map"], float).reshape(len(rows["k"]), n_v)
    return _Contacts(
        vehicle=np.array(rows["vehicle"], int), axle=np.array(rows["axle"], int),
        offset_m=np.array(rows["offset"], float), y_m=np.array(rows["y"], float),
        dof_map=dof_map,
        stiffness=np.array(rows["k"], float), damping=np.array(rows["c"], float),
        static_load=np.array(rows["p"], float), mass=mass, damping_matrix=damp,
        stiffness_matrix=stiff, axle_vehicle=np.array(ax_rows["vehicle"], int),
        axle_index=np.array(ax_rows["index"], int), axle_static_load=np.array(ax_rows["p"], float),
        axle_lateral_m=np.array(ax_rows["y"], float), axle_offset_m=np.array(ax_rows["offset"], float),
        mass_inverse=np.linalg.inv(mass) if n_v else np.zeros((0, 0)),
        stability_terms=stability.vehicle_terms(dof_map, mass, damp, stiff),
    )


def _check_inputs(bridge: ModalModel, vehicles, stations, settings: SolverSettings) -> None:
    if settings.time_step_s <= 0 or not math.isfinite(settings.time_step_s):
        raise CaseError("solver.time_step", f"must be > 0 s, got {settings.time_step_s}")
    if settings.integrator not in INTEGRATORS:
        raise CaseError("solver.integrator", f"must be one of {INTEGRATORS}, got {settings.integrator!r}")
    if settings.strain_formula not in STRAIN_FORMULAS:
        raise CaseError("solver.strain_formula",
                        f"must be one of {STRAIN_FORMULAS}, got {settings.strain_formula!r}")
    if settings.free_vibration_s < 0:
        raise CaseError("solver.free_vibration_time", "must be ≥ 0 s")
    check_layout(bridge, vehicles, stations)


def _rk4_substeps(bridge: ModalModel, models: Sequence[LinearVehicle], dt: float) -> int:
    """Sub-steps per output step that keep RK4 inside its stability limit for the bridge's and the
    vehicles' own modes (1: the step is stable as it is)."""
    w_bridge = float(np.max(bridge.omegas)) if bridge.n_modes else 0.0
    w_vehicle = max((m.max_circular_frequency() for m in models), default=0.0)
    return stability.substeps_for(max(w_bridge, w_vehicle) * dt, RK4_STABILITY_LIMIT)


def _coupled_substeps(dt, n_sub, omega2, c2, phi, vdphi, contacts: _Contacts, minv) -> int | None:
    """None if RK4 at ``dt / n_sub`` is stable for the coupled vehicle–bridge system (tyres on the
    deflecting deck), else the sub-steps per output step its largest stable step asks for."""
    found = stability.rk4_coupled_check(dt / n_sub, omega2, c2, phi, vdphi, contacts.dof_map, contacts.stiffness,
                                        contacts.damping, contacts.mass, minv, contacts.damping_matrix,
                                        contacts.stiffness_matrix, contacts.stability_terms)
    if found is None:
        return None
    return max(n_sub + 1, math.ceil(dt / (0.95 * found[1])))


def _output_steps(bridge: ModalModel, vehicles, models, settings: SolverSettings) -> int:
    """Samples of the result: from t = 0 until the last axle has left the deck, plus the free vibration."""
    duration = crossing_duration_s(vehicles, bridge.length_m, models) + settings.free_vibration_s
    return int(math.ceil(duration / float(settings.time_step_s) - 1e-9)) + 1


def _check_substeps(settings: SolverSettings, n_t: int, n_sub: int, n_units: int) -> None:
    """:func:`_check_steps`, after refusing more than :data:`MAX_RK4_SUBSTEPS` sub-steps per step."""
    if n_sub > MAX_RK4_SUBSTEPS:
        dt = float(settings.time_step_s)
        raise CaseError("solver.time_step",
                        f"RK4 would need {n_sub} sub-steps per step of {dt:g} s to stay stable here (at most "
                        f"{MAX_RK4_SUBSTEPS}); use dt ≤ {dt / n_sub:.3g} s or solver.integrator = 'newmark' "
                        "(unconditionally stable)")
    _check_steps(settings, n_t, n_sub, n_units)


def _check_steps(settings: SolverSettings, n_t: int, n_sub: int, n_units: int) -> None:
    """Refuse a crossing whose steps (sub-steps counted) exceed ``settings.max_time_steps``, or whose
    steps × modes × wheel contacts (``n_units`` per step) exceed ``settings.max_work``
    (:data:`SUBSTEPPED_WORK` for a sub-stepped run when it is None)."""
    n_steps = (n_t - 1) * n_sub
    work_limit = settings.max_work if settings.max_work is not None or n_sub == 1 else SUBSTEPPED_WORK
    why = (f" (RK4 needs {n_sub} sub-steps per step of {settings.time_step_s:g} s to stay stable)" if n_sub > 1
           else "")
    if settings.max_time_steps is not None and n_steps > settings.max_time_steps:
        over = f"{n_steps:,} time steps{why} exceed the limit of {settings.max_time_steps:,}"
    elif work_limit is not None and n_steps * n_units > work_limit:
        over = (f"{n_steps:,} time steps{why} × {n_units} modes × wheel contacts = {n_steps * n_units:,} exceed "
                f"the solver's work limit of {work_limit:,}")
    else:
        return
    fix = "solver.integrator = 'newmark' (unconditionally stable, no sub-steps), " if n_sub > 1 else ""
    raise CaseError("solver.time_step", f"{over}; use {fix}a larger time step, fewer modes or a shorter "
                                        "free_vibration_time")


#: Steps between two growth checks of the state.
_GROWTH_CHECK_STEPS = 1024
#: A state this many times its physical scale has diverged (resonance over a crossing stays far below).
_GROWTH_FACTOR = 1e6


def _growth_limits(omega2: np.ndarray, phi: np.ndarray, contacts: "_Contacts", r: np.ndarray) -> tuple[float, float]:
    """Scales (m) above which the modal and the vehicle state count as diverged.

    Modal: the largest static modal response of the total static load placed where the wheels go;
    vehicle: the static tyre deflection plus the road's amplitude. Each times ``_GROWTH_FACTOR``.
    """
    load = float(np.sum(np.abs(contacts.static_load))) or 1.0
    if omega2.size:
        # (n_m,) largest |φ_j| under any wheel; every 8th sub-step is plenty for a scale
        reach = np.max(stability.contact_maxima(phi, 8), axis=0, initial=0.0)
        q_scale = float(np.max(load * reach / omega2))
    else:
        q_scale = 0.0
    soft = contacts.stiffness[contacts.stiffness > 0]
    z_scale = (load / float(np.min(soft)) if soft.size else 0.0) + float(np.max(np.abs(r), initial=0.0))
    q_scale = q_scale or z_scale or 1.0
    return _GROWTH_FACTOR * q_scale, _GROWTH_FACTOR * (z_scale or q_scale)


def _check_growth(integrator: str, dt: float, t_s: float, q: np.ndarray, z: np.ndarray,
                  limits: tuple[float, float]) -> None:
    """Stop a diverging integration with a message instead of returning its numbers.

    ``q``, ``z``: the state at the end of a chunk of steps (a diverging state grows without bound,
    or turns inf/NaN, which the chunk's last state carries).
    """
    q_max = float(np.max(np.abs(q), initial=0.0))
    z_max = float(np.max(np.abs(z), initial=0.0))
    if math.isfinite(q_max) and math.isfinite(z_max) and q_max <= limits[0] and z_max <= limits[1]:
        return
    fix = ("use a smaller solver.time_step or solver.integrator = 'newmark'" if integrator == "rk4"
           else "use a smaller solver.time_step")
    raise CaseError("solver.time_step",
                    f"the time integration ({integrator}, dt = {dt:g} s) diverged by t = {t_s:.4g} s: the state "
                    f"grew beyond {_GROWTH_FACTOR:.0e} times its static scale; {fix}")


def _contact_tables(bridge: ModalModel, vehicles, contacts: _Contacts, t_sub: np.ndarray):
    """Where every contact is at the instants ``t_sub`` (x, speed, y), the mode shapes and speed ×
    slopes under it (zero off the deck) and whether it is on the deck: ``(x_c, v_c, y_c, phi, vdphi, on)``."""
    x_front = np.stack([v.front_position_m(t_sub) for v in vehicles], axis=1)  # (n_sub, n_veh)
    speed = np.stack([v.speed_at(t_sub) for v in vehicles], axis=1)
    x_c = x_front[:, contacts.vehicle] - contacts.offset_m  # (n_sub, n_c)
    v_c = speed[:, contacts.vehicle]
    y_c = np.broadcast_to(contacts.y_m, x_c.shape)

    n_sub, n_c = x_c.shape
    n_m = bridge.n_modes
    phi = np.zeros((n_sub, n_c, n_m))
    vdphi = np.zeros((n_sub, n_c, n_m))
    on = (x_c >= 0.0) & (x_c <= bridge.length_m)
    if on.any():
        # Points ordered contact by contact: each contact's rows are one block of the result, and
        # its sub-steps on the deck one run of rows of phi (vehicles only move forward), so the
        # values are copied block by block rather than through a 3-D boolean mask.
        on_t = on.T
        steps = np.flatnonzero(on_t[0])
        if n_c == 1 and steps[-1] - steps[0] + 1 == steps.size:
            # One wheel on the deck for one run of sub-steps: the model writes straight into the tables.
            where = slice(steps[0], steps[-1] + 1)
            bridge.shapes_and_slopes(x_c[where, 0], y_c[where, 0], out=(phi[where, 0], vdphi[where, 0]))
            vdphi[where, 0] *= v_c[where, 0][:, None]
            on_t = on_t[:0]  # nothing left to copy below
        shapes, slopes = bridge.shapes_and_slopes(x_c.T[on_t], y_c.T[on_t]) if on_t.size else (None, None)
        start = 0
        for c in range(on_t.shape[0]):
            steps = np.flatnonzero(on_t[c])
            if steps.size == 0:
                continue
            rows = slice(start, start + steps.size)
            start += steps.size
            if steps[-1] - steps[0] + 1 == steps.size:  # one run of sub-steps: write into the views
                where = slice(steps[0], steps[-1] + 1)
                phi[where, c] = shapes[rows]
                np.multiply(slopes[rows], v_c[where, c][:, None], out=vdphi[where, c])
            else:
                phi[steps, c] = shapes[rows]
                vdphi[steps, c] = slopes[rows] * v_c[steps, c][:, None]
    return x_c, v_c, y_c, phi, vdphi, on


def simulate(bridge: ModalModel, vehicles: Sequence[Vehicle], road: RoadProfile | RoughnessSpec | None,
             stations: Sequence[Station] = (), settings: SolverSettings = SolverSettings(),
             progress: Callable[[float], None] | None = None,
             initial_state: InitialState | None = None) -> SimulationResult:
    """Simulate vehicles crossing a bridge.

    Parameters
    ----------
    bridge : ModalModel
        Modes of the bridge (see :mod:`core.bridge`).
    vehicles : sequence of Vehicle
    road : RoadProfile, RoughnessSpec or None
        A given profile, a random roughness to generate over the wheels' paths, or None (smooth).
    stations : sequence of Station
        Where deflection, strain and acceleration are reported.
    settings : SolverSettings
    progress : callable, optional
        Called with the fraction done (0..1) as the time loop advances.
    initial_state : InitialState, optional
        Where the bridge (and any vehicle given one) starts, instead of at rest: a run split in
        time continues exactly where the previous part stopped (the integrators are one-step
        methods). Vehicles without a state start in static equilibrium on the deflected deck.

    Returns
    -------
    SimulationResult
        Time axis from t = 0 until the last axle has left the bridge (plus the free-vibration tail).
    """
    _check_inputs(bridge, vehicles, stations, settings)
    dt_out = float(settings.time_step_s)
    models = [v.linear_model() for v in vehicles]
    try:
        contacts = _contacts_of(tuple(vehicles))
    except TypeError:  # a vehicle class that is not hashable
        contacts = _flatten(vehicles, models)
    n_t = _output_steps(bridge, vehicles, models, settings)
    time = np.arange(n_t) * dt_out

    # Contact kinematics at every sub-step: RK4 needs the half steps too (sub-step s ↔ t = s·dt/2),
    # Newmark only the steps (s ↔ t = s·dt). (2k)·(dt/2) and k·dt are the same double. RK4 at a step
    # too coarse for it integrates at dt = dt_out / n_sub (n_sub = 1: the step asked for, exactly).
    rk4 = settings.integrator == "rk4"
    stride = 2 if rk4 else 1
    n_sub = _rk4_substeps(bridge, models, dt_out) if rk4 else 1
    omega2 = bridge.omegas**2
    c2 = 2.0 * bridge.damping_ratios * bridge.omegas
    minv = contacts.mass_inverse
    while True:
        _check_substeps(settings, n_t, n_sub, max(bridge.n_modes, 1) * contacts.stiffness.size)
        dt = dt_out / n_sub
        n_int = (n_t - 1) * n_sub + 1  # steps integrated, the output's every n_sub-th
        t_sub = np.arange(stride * (n_int - 1) + 1) * (dt / stride)
        x_c, v_c, y_c, phi, vdphi, on = _contact_tables(bridge, vehicles, contacts, t_sub)
        more = _coupled_substeps(dt_out, n_sub, omega2, c2, phi, vdphi, contacts, minv) if rk4 else None
        if more is None:
            break
        n_sub = more

    profiles = {}  # lateral wheel path (m) → its profile
    r, slope = np.empty_like(x_c), np.empty_like(x_c)
    for y in np.unique(contacts.y_m):
        cols = contacts.y_m == y
        track = road.for_track(y) if isinstance(road, RoughnessSpec) else road
        key = track.seed if isinstance(track, RoughnessSpec) else None
        if key not in profiles:
            profiles[key] = _road_profile(track, float(x_c.min()), float(x_c.max()))
        r[:, cols], slope[:, cols] = profiles[key].evaluate(x_c[:, cols])
    profile = next(iter(profiles.values()))
    rd = slope * v_c

    n_v = contacts.mass.shape[0]
    n_m, n_c = bridge.n_modes, x_c.shape[1]
    q = np.zeros((n_int, n_m))
    qd = np.zeros((n_int, n_m))
    qdd = np.zeros((n_int, n_m))
    z = np.zeros((n_int, n_v))
    zd = np.zeros((n_int, n_v))
    zdd = np.zeros((n_int, n_v))
    forces = np.zeros((n_int, n_c))
    released = np.zeros((n_int, n_c), dtype=bool)
    # At rest in static equilibrium at the start positions. A wheel already on the span meets a
    # bridge deflected under it (the static modal response to the static loads), not a step load;
    # q̇ = 0, which is also where the accelerometer option starts its velocity integral.
    if initial_state is not None:
        q[0] = _state_vector(initial_state.modal_displacement, n_m, "modal_displacement")
        qd[0] = _state_vector(initial_state.modal_velocity, n_m, "modal_velocity")
    elif n_m:
        q[0] = (phi[0].T @ contacts.static_load) / omega2
    n_axles = contacts.axle_static_load.size
    wheels_per_axle = np.bincount(contacts.axle, minlength=n_axles)
    support = r[0] - phi[0] @ q[0]  # road height under each wheel on the deflected deck (m, up)
    support_at_axle = np.bincount(contacts.axle, weights=support, minlength=n_axles) / wheels_per_axle
    given = () if initial_state is None else tuple(initial_state.vehicles)
    base = 0
    for iv, mod in enumerate(models):
        if iv < len(given) and given[iv] is not None:
            z[0, base:base + mod.n_dof] = _state_vector(given[iv][0], mod.n_dof, f"vehicles.{iv}")
            zd[0, base:base + mod.n_dof] = _state_vector(given[iv][1], mod.n_dof, f"vehicles.{iv}")
        elif mod.n_dof:
            z[0, base:base + mod.n_dof] = mod.equilibrium_on_road(support_at_axle[contacts.axle_vehicle == iv])
        base += mod.n_dof
    args = (omega2, c2, phi, vdphi, on, r, rd, contacts.dof_map, contacts.stiffness, contacts.damping,
            contacts.static_load)
    state = (q, qd, qdd, z, zd, zdd, forces, released)
    _kernels.initial_accelerations(*args, minv, contacts.damping_matrix, contacts.stiffness_matrix, *state)

    # Chunks bound how far a diverging run gets before the growth check stops it (and pace progress).
    n_chunks = max(20 if progress is not None else 1, int(math.ceil((n_int - 1) / _GROWTH_CHECK_STEPS)))
    edges = [k * (n_int - 1) // n_chunks for k in range(n_chunks + 1)]
    limits = _growth_limits(omega2, phi, contacts, r)
    for a, b in zip(edges[:-1], edges[1:]):
        if b <= a:
            continue
        if settings.integrator == "rk4":
            _kernels.rk4_steps(a, b, dt, *args, minv, contacts.damping_matrix, contacts.stiffness_matrix,
                               settings.loss_of_contact, *state)
        else:
            _kernels.newmark_steps(a, b, dt, *args, contacts.mass, minv, contacts.damping_matrix,
                                   contacts.stiffness_matrix, settings.loss_of_contact, *state, stride)
        _check_growth(settings.integrator, dt, b * dt, q[b], z[b], limits)
        if progress is not None:
            progress(b / (n_int - 1))

    if n_sub > 1:  # the output steps among the sub-steps
        q, qd, qdd, z, zd, forces, released = (np.ascontiguousarray(a[::n_sub])
                                               for a in (q, qd, qdd, z, zd, forces, released))
    out = stride * n_sub
    result = _assemble_result(bridge, vehicles, contacts, stations, settings, time, x_c[::out], y_c[::out],
                              phi[::out], forces, released, q, qd, qdd, z, profile, zd)
    result.extra["road"] = _road_info(road)
    if n_sub > 1:
        result.extra["rk4_substeps"] = n_sub
    return result


def _state_vector(values, n: int, name: str) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ValueError(f"initial_state.{name}: expected {n} finite values, got shape {v.shape}")
    return v


def _road_info(road) -> dict:
    """What road was used, for the result (a random road with its seed, so it can be reproduced)."""
    if isinstance(road, RoughnessSpec):
        return {"kind": "smooth" if road.is_smooth else "random", "phi0_m3": road.phi0_m3, "n_min": road.n_min,
                "n_max": road.n_max, "seed": road.seed, "independent_tracks": road.independent_tracks}
    if road is None:
        return {"kind": "smooth"}
    return {"kind": "profile", "x_min": float(road.x_min), "x_max": float(road.x_max)}


def _road_profile(road, x_lo: float, x_hi: float) -> RoadProfile:
    if road is None:
        road = RoughnessSpec(phi0_m3=0.0)
    if isinstance(road, RoughnessSpec):
        return generate_profile(road, x_lo, x_hi)
    if not road.covers(x_lo, x_hi):
        raise CaseError("road.profile.x", f"the profile must cover every wheel's path, x = {x_lo:g}..{x_hi:g} m")
    return road


def _assemble_result(bridge, vehicles, contacts, stations, settings, time, x_c, y_c, phi_c, forces, released,
                     q, qd, qdd, z, profile, zd=None) -> SimulationResult:
    n_axles = contacts.axle_static_load.size
    wheels_of_axle = np.zeros((forces.shape[1], n_axles))
    wheels_of_axle[np.arange(forces.shape[1]), contacts.axle] = 1.0
    axle_force = forces @ wheels_of_axle  # each axle's one or two wheel forces, summed
    axles = []
    for a in range(n_axles):
        iv = contacts.axle_vehicle[a]
        x_axle = vehicles[iv].front_position_m(time) - contacts.axle_offset_m[a]
        axles.append(AxleResult(
            vehicle=int(iv), axle=int(contacts.axle_index[a]), position_x_m=x_axle,
            lateral_position_m=float(contacts.axle_lateral_m[a]),
            static_load_n=float(contacts.axle_static_load[a]), true_force_n=axle_force[:, a],
            wheel_released=released[:, contacts.axle == a].any(axis=1),
        ))
    defl_shapes, strain_shapes = station_rows(bridge, stations, settings.strain_formula)
    correct = settings.static_correction and bridge.has_static_stiffness
    records = {"deflection": q @ defl_shapes.T}  # (n_t, n_stations)
    if strain_shapes is not None:
        records["strain"] = q @ strain_shapes.T
    if correct and stations:
        fields = [(st, kind) for kind in records for st in stations]
        rows = np.vstack([defl_shapes] + ([] if strain_shapes is None else [strain_shapes]))
        corrections = static_correction(bridge, fields, settings.strain_formula, rows, x_c, y_c, phi_c, forces,
                                        settings.contact_patch)
        for k, kind in enumerate(records):
            records[kind] = records[kind] + corrections[:, k * len(stations):(k + 1) * len(stations)]
    accelerations = qdd @ defl_shapes.T
    out = {}
    for i, st in enumerate(stations):
        strain = None if strain_shapes is None else np.ascontiguousarray(records["strain"][:, i])
        out[st.name] = StationResponse(x_m=st.x_m, y_m=st.y_m,
                                       deflection_m=np.ascontiguousarray(records["deflection"][:, i]),
                                       strain=strain, acceleration_m_s2=np.ascontiguousarray(accelerations[:, i]))
    return SimulationResult(time_s=time, frequencies_hz=np.asarray(bridge.frequencies_hz, float),
                            axles=axles, stations=out, modal_displacement=q, modal_velocity=qd,
                            modal_acceleration=qdd, vehicle_displacement=z, road=profile,
                            bridge_length_m=bridge.length_m, bridge_width_m=bridge.width_m,
                            static_correction=correct, vehicle_velocity=zd)
