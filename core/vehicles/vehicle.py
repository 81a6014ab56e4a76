"""Vehicle models: a moving force, SDOF, quarter car, and rigid-body half car / N-axle truck.

Every dynamic vehicle is reduced to one linear form (:class:`LinearVehicle`): vertical DOFs ``z``
measured from static equilibrium on a rigid smooth road, **downward positive**, with

    M z̈ + C ż + K z = −Σ_a b_a (P_a − P_static,a)

where ``b_a`` picks the DOF that sits on axle ``a``'s tyre (or the SDOF's spring) and ``P_a`` is the
tyre force on the road, compression positive:

    P_a = P_static,a + k_a (b_a·z − w_a + r_a) + c_a (b_a·ż − ẇ_a + ṙ_a)

with ``w_a`` the deck deflection under the axle (downward positive) and ``r_a`` the road elevation
(upward positive). A bump (``r`` rising) compresses the tyre and raises ``P``; on a smooth rigid
deck ``P`` stays at its static value. Static axle loads come from static equilibrium of the whole
vehicle under gravity (``g = 9.81 m/s²``), so multi-axle trucks share their weight according to
their suspension and tyre stiffnesses.
"""
from __future__ import annotations

import abc
import functools
from dataclasses import dataclass, field

import numpy as np

GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class LinearVehicle:
    """A vehicle reduced to linear matrices (SI units).

    Attributes
    ----------
    mass, damping, stiffness : ndarray, shape (n_dof, n_dof)
        Internal matrices (kg, N·s/m, N/m; rotational DOFs in kg·m², N·m·s, N·m).
    axle_offsets_m : ndarray, shape (n_axles,)
        Distance of each axle behind the front axle (m), first entry 0.
    axle_dof : ndarray, shape (n_axles, n_dof)
        Row ``a`` maps the vehicle DOFs to the displacement at the top of axle ``a``'s tyre.
    tyre_stiffness_n_m, tyre_damping_ns_m : ndarray, shape (n_axles,)
        Contact spring and damper per axle (0 for a pure moving force).
    static_loads_n : ndarray, shape (n_axles,)
        Static axle loads (N, compression positive).
    """

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    axle_offsets_m: np.ndarray
    axle_dof: np.ndarray
    tyre_stiffness_n_m: np.ndarray
    tyre_damping_ns_m: np.ndarray
    static_loads_n: np.ndarray

    @property
    def n_dof(self) -> int:
        return int(self.mass.shape[0])

    @property
    def n_axles(self) -> int:
        return int(self.axle_offsets_m.size)

    def stiffness_on_rigid_road(self) -> np.ndarray:
        """Internal stiffness plus the tyre springs (N/m): the vehicle on a rigid road."""
        b = self.axle_dof
        return self.stiffness + (b.T * self.tyre_stiffness_n_m) @ b

    def max_circular_frequency(self) -> float:
        """Highest natural circular frequency on a rigid road (rad/s); 0 for a moving force."""
        if self.n_dof == 0:
            return 0.0
        cached = self.__dict__.get("_max_circular_frequency")
        if cached is None:  # an eigenproblem per call otherwise, and every RK4 run asks
            eig = np.linalg.eigvals(np.linalg.solve(self.mass, self.stiffness_on_rigid_road()))
            cached = float(np.sqrt(np.max(np.abs(eig))))
            object.__setattr__(self, "_max_circular_frequency", cached)
        return cached

    def equilibrium_on_road(self, road_elevation_m: np.ndarray) -> np.ndarray:
        """DOFs at rest in static equilibrium with the tyres on road heights ``r_a`` (m).

        Solves ``(K + Σ k_a b_a b_aᵀ) z = −Σ k_a b_a r_a``: the tyre deflections are then those of
        the static state, so the springs carry exactly the static loads (exactly so for one axle).
        """
        if self.n_dof == 0:
            return np.zeros(0)
        rhs = -(self.axle_dof.T @ (self.tyre_stiffness_n_m * np.asarray(road_elevation_m, dtype=float)))
        return np.linalg.solve(self.stiffness_on_rigid_road(), rhs)


def _built_once(build):
    """``linear_model`` kept on the (frozen) vehicle after its first call: the solver, the kinematics
    and the identification each ask for it, and building it solves the static equilibrium."""

    @functools.wraps(build)
    def linear_model(self) -> LinearVehicle:
        model = self.__dict__.get("_linear_model")
        if model is None:
            model = build(self)
            for value in vars(model).values():
                if isinstance(value, np.ndarray):
                    value.flags.writeable = False
            object.__setattr__(self, "_linear_model", model)
        return model

    return linear_model


def _with_static_loads(mass, damping, stiffness, offsets, axle_dof, k_tyre, c_tyre, gravity_n):
    """Assemble a :class:`LinearVehicle`, computing static axle loads from equilibrium."""
    k_rigid = stiffness + (axle_dof.T * k_tyre) @ axle_dof
    z_static = np.linalg.solve(k_rigid, gravity_n)
    loads = k_tyre * (axle_dof @ z_static)
    return LinearVehicle(
        mass=np.asarray(mass, float), damping=np.asarray(damping, float),
        stiffness=np.asarray(stiffness, float), axle_offsets_m=np.asarray(offsets, float),
        axle_dof=np.asarray(axle_dof, float), tyre_stiffness_n_m=np.asarray(k_tyre, float),
        tyre_damping_ns_m=np.asarray(c_tyre, float), static_loads_n=loads,
    )


@dataclass(frozen=True, kw_only=True)
class Vehicle(abc.ABC):
    """Where and how fast a vehicle travels (common to every kind).

    Parameters
    ----------
    speed_m_s : float
        Speed at t = 0 (m/s), positive: travel is in +x.
    lateral_position_m : float
        y of the vehicle's centre line (m).
    start_position_m : float
        x of the front axle at t = 0 (m); negative = still on the approach.
    acceleration_m_s2 : float
        Constant longitudinal acceleration (m/s²).
    track_m : float or None
        Wheel spacing across the axle (m); when given, each axle has two wheels at
        ``lateral_position_m ± track_m/2`` sharing its tyre stiffness, damping and load.
    """

    speed_m_s: float
    lateral_position_m: float = 0.0
    start_position_m: float = 0.0
    acceleration_m_s2: float = 0.0
    track_m: float | None = None

    kind = "vehicle"

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        build = cls.__dict__.get("linear_model")
        if build is not None and not getattr(build, "__isabstractmethod__", False):
            cls.linear_model = _built_once(build)

    @abc.abstractmethod
    def linear_model(self) -> LinearVehicle:
        """The vehicle's :class:`LinearVehicle` form (built once per vehicle; its arrays are read-only)."""

    def wheel_y_m(self) -> tuple[float, ...]:
        """Lateral position of each wheel of an axle (m): one, or two ``track_m`` apart."""
        if self.track_m:
            half = self.track_m / 2
            return (self.lateral_position_m - half, self.lateral_position_m + half)
        return (self.lateral_position_m,)

    def _moving_time(self, time_s):
        """Time spent moving: a decelerating vehicle stops (it never reverses)."""
        t = np.asarray(time_s, dtype=float)
        if self.acceleration_m_s2 < 0:
            t = np.minimum(t, -self.speed_m_s / self.acceleration_m_s2)
        return t

    def front_position_m(self, time_s):
        """x of the front axle at time ``time_s`` (m)."""
        t = self._moving_time(time_s)
        return self.start_position_m + self.speed_m_s * t + 0.5 * self.acceleration_m_s2 * t**2

    def speed_at(self, time_s):
        """Forward speed at ``time_s`` (m/s); zero once a decelerating vehicle has stopped."""
        return self.speed_m_s + self.acceleration_m_s2 * self._moving_time(time_s)

    def time_to_travel(self, distance_m: float) -> float:
        """Time (s) for the front axle to advance ``distance_m``; ``inf`` if it stops first."""
        v, a, d = self.speed_m_s, self.acceleration_m_s2, float(distance_m)
        if d <= 0.0:
            return 0.0
        if abs(a) < 1e-12:
            return d / v
        disc = v * v + 2.0 * a * d
        if disc < 0.0:
            return float("inf")
        return (-v + np.sqrt(disc)) / a


@dataclass(frozen=True, kw_only=True)
class MovingForce(Vehicle):
    """A constant force ``load_n`` (N, compression positive) moving with the vehicle."""

    load_n: float
    kind = "force"

    def linear_model(self) -> LinearVehicle:
        empty = np.zeros((0, 0))
        return LinearVehicle(empty, empty, empty, np.zeros(1), np.zeros((1, 0)), np.zeros(1),
                             np.zeros(1), np.array([float(self.load_n)]))


@dataclass(frozen=True, kw_only=True)
class SDOFVehicle(Vehicle):
    """The paper's single-degree-of-freedom vehicle: one mass on a spring and damper.

    Parameters
    ----------
    mass_kg, stiffness_n_m, damping_ns_m : float
    """

    mass_kg: float
    stiffness_n_m: float
    damping_ns_m: float = 0.0
    kind = "sdof"

    def linear_model(self) -> LinearVehicle:
        m = np.array([[self.mass_kg]])
        return _with_static_loads(m, np.zeros((1, 1)), np.zeros((1, 1)), [0.0], np.ones((1, 1)),
                                  np.array([self.stiffness_n_m]), np.array([self.damping_ns_m]),
                                  np.array([self.mass_kg * GRAVITY_M_S2]))


@dataclass(frozen=True, kw_only=True)
class QuarterCar(Vehicle):
    """Sprung mass on a suspension over an unsprung mass on a tyre (one axle)."""

    sprung_mass_kg: float
    unsprung_mass_kg: float
    suspension_stiffness_n_m: float
    suspension_damping_ns_m: float
    tyre_stiffness_n_m: float
    tyre_damping_ns_m: float = 0.0
    kind = "quarter_car"

    def linear_model(self) -> LinearVehicle:
        m = np.diag([self.sprung_mass_kg, self.unsprung_mass_kg])
        e = np.array([1.0, -1.0])  # suspension stretch = z_sprung − z_unsprung
        k = self.suspension_stiffness_n_m * np.outer(e, e)
        c = self.suspension_damping_ns_m * np.outer(e, e)
        gravity = GRAVITY_M_S2 * np.array([self.sprung_mass_kg, self.unsprung_mass_kg])
        return _with_static_loads(m, c, k, [0.0], np.array([[0.0, 1.0]]),
                                  np.array([self.tyre_stiffness_n_m]),
                                  np.array([self.tyre_damping_ns_m]), gravity)


@dataclass(frozen=True, kw_only=True)
class RigidBodyVehicle(Vehicle):
    """A rigid body in bounce and pitch on N ≥ 2 suspended axles (half car when N = 2, truck otherwise).

    DOFs: body bounce at the centre of gravity (m, downward), pitch (rad, front down positive),
    then one unsprung mass per axle (m, downward).

    Parameters
    ----------
    body_mass_kg : float
    pitch_inertia_kgm2 : float
        About the centre of gravity.
    axle_spacings_m : tuple of float
        Distances between consecutive axles, front to rear (N − 1 values, m).
    cg_from_front_m : float
        Distance of the centre of gravity behind the front axle (m).
    unsprung_masses_kg, suspension_stiffness_n_m, suspension_damping_ns_m,
    tyre_stiffness_n_m, tyre_damping_ns_m : tuple of float
        One value per axle.
    """

    body_mass_kg: float
    pitch_inertia_kgm2: float
    axle_spacings_m: tuple[float, ...]
    cg_from_front_m: float
    unsprung_masses_kg: tuple[float, ...]
    suspension_stiffness_n_m: tuple[float, ...]
    suspension_damping_ns_m: tuple[float, ...]
    tyre_stiffness_n_m: tuple[float, ...]
    tyre_damping_ns_m: tuple[float, ...]
    kind: str = field(default="truck")

    def linear_model(self) -> LinearVehicle:
        offsets = np.concatenate([[0.0], np.cumsum(self.axle_spacings_m)])
        n_ax = offsets.size
        n = 2 + n_ax
        lever = self.cg_from_front_m - offsets  # distance of each axle ahead of the CG (m)
        m = np.diag(np.concatenate([[self.body_mass_kg, self.pitch_inertia_kgm2], self.unsprung_masses_kg]))
        k = np.zeros((n, n))
        c = np.zeros((n, n))
        b = np.zeros((n_ax, n))
        for a in range(n_ax):
            e = np.zeros(n)
            e[0], e[1], e[2 + a] = 1.0, lever[a], -1.0  # suspension stretch at axle a
            k += self.suspension_stiffness_n_m[a] * np.outer(e, e)
            c += self.suspension_damping_ns_m[a] * np.outer(e, e)
            b[a, 2 + a] = 1.0
        gravity = GRAVITY_M_S2 * np.concatenate([[self.body_mass_kg, 0.0], self.unsprung_masses_kg])
        return _with_static_loads(m, c, k, offsets, b, np.asarray(self.tyre_stiffness_n_m, float),
                                  np.asarray(self.tyre_damping_ns_m, float), gravity)


# A representative three-axle truck (steer axle + tandem): body 20 t, order-of-magnitude values of
# the heavy-vehicle models used in VBI studies. Gross weight ≈ 22.9 t.
DEFAULT_TRUCK = dict(
    body_mass_kg=20000.0,
    pitch_inertia_kgm2=1.2e5,
    axle_spacings_m=(4.2, 1.3),
    cg_from_front_m=3.6,
    unsprung_masses_kg=(700.0, 1100.0, 1100.0),
    suspension_stiffness_n_m=(7.3e5, 1.0e6, 1.0e6),
    suspension_damping_ns_m=(1.0e4, 1.5e4, 1.5e4),
    tyre_stiffness_n_m=(1.75e6, 3.5e6, 3.5e6),
    tyre_damping_ns_m=(1.0e3, 2.0e3, 2.0e3),
)

# A representative two-axle rigid vehicle for the half-car model.
DEFAULT_HALF_CAR = dict(
    body_mass_kg=12000.0,
    pitch_inertia_kgm2=4.0e4,
    axle_spacings_m=(4.0,),
    cg_from_front_m=2.4,
    unsprung_masses_kg=(600.0, 1000.0),
    suspension_stiffness_n_m=(5.0e5, 1.0e6),
    suspension_damping_ns_m=(8.0e3, 1.5e4),
    tyre_stiffness_n_m=(1.75e6, 3.5e6),
    tyre_damping_ns_m=(1.0e3, 2.0e3),
)
