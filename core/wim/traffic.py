"""A traffic stream on an installation's lanes: who arrives when, where and how fast (no dynamics).

Per lane, vehicles arrive as a Poisson stream thinned by a minimum headway: the gaps between
consecutive front axles are ``h_min + Exp(3600/q − h_min)`` (q the lane's total flow, vehicles/h),
so the mean flow is exactly q and no two vehicles come closer than ``h_min``. Each arrival is a
truck with probability ``q_trucks / q``, otherwise a car.

* **Trucks** come from the population of :mod:`core.vehicles.traffic` (configuration, static axle
  loads, spacings, suspension); their speed and lateral position are drawn here.
* **Cars** (counted, never weighed) are light two-axle rigid bodies: gross mass normal
  (:data:`CAR_MASS_T`, truncated), 55–60 % on the front axle, wheelbase :data:`CAR_WHEELBASE_M`,
  track 1.5 m, body bounce about 1.3 Hz; their springs are sized as the trucks' are
  (:func:`~core.vehicles.traffic.truck_vehicle`).
* **Speeds**: normal per kind, clipped to ``speed_range_m_s``. A vehicle that would close in on
  its leader within the simulated stretch drives at the leader's speed (car following).
* **Headways**: besides ``min_headway_s`` the front axle keeps ``(leader's wheelbase + 3 m) / v``
  behind the leader's front axle (no overlap); a vehicle closer than that is pushed back.
* **Lateral position**: the lane centre plus a normal wander (``wander_std_m``, truncated at
  2.5 σ, and kept on the deck).
* **Multiple presence**: ``platoon_share`` is the share of trucks placed relative to another
  truck instead of at their own Poisson time: with two or more lanes half of them side by side
  (arriving 0–1 s after a truck of another lane), the others close behind a truck of their own
  lane (0–1.5 s beyond the minimum headway, at its speed). Their own lane and flow are unchanged.

Everything is drawn from ``numpy.random.default_rng`` seeded by :attr:`TrafficSpec.seed` (one
independent stream per purpose), so a seed gives the same traffic on every machine.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import CaseError
from ..vehicles.roughness import roughness_coefficient
from ..vehicles.traffic import GRAVITY_M_S2, draw_trucks, truck_vehicle
from ..vehicles.vehicle import RigidBodyVehicle

#: Cars: gross mass (mean, std) in t, truncated to CAR_MASS_RANGE_T; wheelbase (mean, std) in m.
CAR_MASS_T, CAR_MASS_RANGE_T = (1.4, 0.25), (0.9, 2.2)
CAR_WHEELBASE_M, CAR_WHEELBASE_RANGE_M = (2.65, 0.15), (2.3, 3.0)
CAR_FRONT_SHARE = (0.55, 0.60)
CAR_TRACK_M = 1.5
CAR_BODY_HZ = (1.3, 0.1)
CAR_TYRE_DEFLECTION_M = 0.02
#: A follower keeps this clear distance (m) behind its leader's rear axle, besides the minimum headway.
CLEAR_GAP_M = 3.0
#: Past the bridge the road is simulated this far (m) beyond the longest wheelbase: where a follower
#: must not have caught up with its leader.
STRETCH_BEYOND_M = 5.0
_PURPOSES = {"arrivals": 1, "trucks": 2, "speeds": 3, "wander": 4, "platoons": 5, "cars": 6, "road": 7}


def _sub_seed(seed: int, purpose: str, lane: int = 0) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), _PURPOSES[purpose], int(lane)]))


def _per_lane(values, n_lanes: int, name: str) -> tuple[float, ...]:
    vals = (float(values),) * n_lanes if np.isscalar(values) else tuple(float(v) for v in values)
    if len(vals) != n_lanes:
        raise CaseError(f"traffic.{name}", f"one value per lane: the installation has {n_lanes} lane(s), got "
                        f"{len(vals)}")
    return vals


@dataclass(frozen=True)
class TrafficSpec:
    """The traffic of a simulated stream.

    Parameters
    ----------
    trucks_per_h, cars_per_h : tuple of float (one per lane of the installation), or one for all
        Flows (vehicles/h). The default is 300 trucks/h in all (70 % in the slow lane 0) and
        800 cars/h.
    truck_speed_m_s, car_speed_m_s : (mean, std)
        Speed distributions (m/s), clipped to ``speed_range_m_s``.
    min_headway_s : float or tuple of float (per lane)
        Least time between two front axles in one lane (s).
    wander_std_m : float
        Standard deviation of the lateral position about the lane centre (m).
    road : str or float
        Road class ("smooth", ISO 8608 "A".."H", "good", "average", "poor", or Φ(n0) in m³/cycle).
    platoon_share : float
        Share of trucks placed side by side with or close behind another truck (0..1): the knob
        that raises the share of multiple presence (module docstring).
    run_up_m : float
        Rough road each vehicle crosses before the bridge (m): vehicles wait at rest on a smooth
        road before it, so a vehicle's motion does not depend on when a simulation started.
    seed : int
    """

    trucks_per_h: tuple[float, ...] | float = (210.0, 90.0)
    cars_per_h: tuple[float, ...] | float = (300.0, 500.0)
    truck_speed_m_s: tuple[float, float] = (20.0, 2.5)
    car_speed_m_s: tuple[float, float] = (24.0, 3.0)
    speed_range_m_s: tuple[float, float] = (12.0, 33.0)
    min_headway_s: tuple[float, ...] | float = 1.0
    wander_std_m: float = 0.15
    road: str | float = "good"
    platoon_share: float = 0.05
    run_up_m: float = 30.0
    seed: int = 0

    def __post_init__(self):
        for name in ("trucks_per_h", "cars_per_h", "min_headway_s"):
            vals = getattr(self, name)
            vals = (vals,) if np.isscalar(vals) else tuple(vals)
            if not vals or not all(math.isfinite(float(v)) and float(v) >= 0 for v in vals):
                raise CaseError(f"traffic.{name}", f"must be finite and ≥ 0, got {getattr(self, name)!r}")
        for name in ("truck_speed_m_s", "car_speed_m_s", "speed_range_m_s"):
            a, b = (float(v) for v in getattr(self, name))
            if not (math.isfinite(a) and math.isfinite(b) and a > 0 and b >= 0):
                raise CaseError(f"traffic.{name}", f"must be two finite numbers, the first > 0, got "
                                f"{getattr(self, name)!r}")
        lo, hi = self.speed_range_m_s
        if lo > hi:
            raise CaseError("traffic.speed_range_m_s", f"the lower bound exceeds the upper, got {lo}..{hi}")
        if not (0.0 <= self.platoon_share <= 1.0):
            raise CaseError("traffic.platoon_share", f"must be within 0..1, got {self.platoon_share}")
        if not (math.isfinite(self.wander_std_m) and 0.0 <= self.wander_std_m <= 1.0):
            raise CaseError("traffic.wander_std_m", f"must be within 0..1 m, got {self.wander_std_m}")
        if not (math.isfinite(self.run_up_m) and 5.0 <= self.run_up_m <= 500.0):
            raise CaseError("traffic.run_up_m", f"must be within 5..500 m, got {self.run_up_m}")
        try:
            roughness_coefficient(self.road)
        except ValueError as exc:
            raise CaseError("traffic.road", str(exc)) from None

    def flows(self, n_lanes: int) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """(trucks/h, cars/h, minimum headway s) per lane, checked against the number of lanes."""
        return (_per_lane(self.trucks_per_h, n_lanes, "trucks_per_h"), _per_lane(self.cars_per_h, n_lanes, "cars_per_h"),
                _per_lane(self.min_headway_s, n_lanes, "min_headway_s"))


@dataclass(frozen=True)
class StreamVehicle:
    """One vehicle of a stream: what it is, and where it is when (front axle at x = 0 at ``arrival_s``).

    Attributes
    ----------
    index : int
        Order of arrival in the stream (from 0).
    kind : {"truck", "car"}
    configuration : str
        The truck configuration code (:mod:`core.vehicles.traffic`) or ``"car"``.
    groups : tuple of tuple of int
        Axle indices of each group.
    lane : int
    lateral_position_m, speed_m_s, arrival_s : float
    spacings_m : tuple of float
    static_axle_loads_n : tuple of float
        The vehicle model's static axle loads (N).
    vehicle : RigidBodyVehicle
        The dynamic model (its ``start_position_m`` is its front axle's x at t = 0 on the record's clock).
    platoon : str
        ``""``, ``"side"`` or ``"follow"``: placed by ``platoon_share``.
    """

    index: int
    kind: str
    configuration: str
    groups: tuple[tuple[int, ...], ...]
    lane: int
    lateral_position_m: float
    speed_m_s: float
    arrival_s: float
    spacings_m: tuple[float, ...]
    static_axle_loads_n: tuple[float, ...]
    vehicle: RigidBodyVehicle = field(repr=False)
    platoon: str = ""

    @property
    def wheelbase_m(self) -> float:
        return float(sum(self.spacings_m))

    def axle_offsets_m(self) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(self.spacings_m)])

    def time_at(self, x_m: float, offset_m: float = 0.0) -> float:
        """When the axle ``offset_m`` behind the front one is at ``x_m`` (s, the record's clock)."""
        return self.arrival_s + (x_m + offset_m) / self.speed_m_s

    def at(self, start_position_m: float) -> RigidBodyVehicle:
        """The dynamic model with its front axle at ``start_position_m`` when a simulation starts."""
        from dataclasses import replace

        return replace(self.vehicle, start_position_m=float(start_position_m))


def _car_draw(rng: np.random.Generator) -> dict:
    """A car's gross mass (t), front-axle share, wheelbase (m) and body bounce frequency (Hz)."""
    return {"mass_t": float(np.clip(rng.normal(*CAR_MASS_T), *CAR_MASS_RANGE_T)),
            "front": float(rng.uniform(*CAR_FRONT_SHARE)),
            "wb": float(np.clip(rng.normal(*CAR_WHEELBASE_M), *CAR_WHEELBASE_RANGE_M)),
            "body_hz": float(np.clip(rng.normal(*CAR_BODY_HZ), 1.0, 1.6))}


def _car(car: dict, speed: float, y: float) -> dict:
    """The case-file entry of a drawn car (:func:`_car_draw`): springs sized as the trucks' are."""
    weight = car["mass_t"] * 1000.0 * GRAVITY_M_S2
    loads = (weight * car["front"], weight * (1.0 - car["front"]))
    return truck_vehicle(loads, (car["wb"],), speed, y, body_frequency_hz=car["body_hz"],
                         tyre_deflection_m=CAR_TYRE_DEFLECTION_M, track_m=CAR_TRACK_M)


def _rigid(entry: dict, kind: str) -> RigidBodyVehicle:
    return RigidBodyVehicle(
        body_mass_kg=entry["body_mass"], pitch_inertia_kgm2=entry["pitch_inertia"],
        axle_spacings_m=tuple(entry["axle_spacings"]), cg_from_front_m=entry["cg_from_front"],
        unsprung_masses_kg=tuple(entry["unsprung_masses"]), suspension_stiffness_n_m=tuple(entry["suspension_stiffness"]),
        suspension_damping_ns_m=tuple(entry["suspension_damping"]), tyre_stiffness_n_m=tuple(entry["tyre_stiffness"]),
        tyre_damping_ns_m=tuple(entry["tyre_damping"]), speed_m_s=entry["speed"],
        lateral_position_m=entry["lateral_position"], start_position_m=0.0, track_m=entry["track"], kind=kind)


def _speed(rng, mean_std, limits) -> float:
    return float(np.clip(rng.normal(*mean_std), *limits))


def draw_traffic(traffic: TrafficSpec, lanes_y_m, duration_s: float, bridge_length_m: float,
                 deck_width_m: float) -> list[StreamVehicle]:
    """The vehicles arriving (front axle at x = 0) during ``0 ≤ t < duration_s``, in order of arrival.

    Parameters
    ----------
    traffic : TrafficSpec
    lanes_y_m : sequence of float
        Lane centre lines (m); lane index = position.
    duration_s : float
    bridge_length_m, deck_width_m : float
        The span (for the car-following check over the simulated stretch) and the deck width (wheels
        are kept on it).
    """
    n_lanes = len(lanes_y_m)
    trucks_h, cars_h, headway = traffic.flows(n_lanes)
    seed = traffic.seed
    rows = []  # dicts: lane, t, kind
    for lane in range(n_lanes):
        rng = _sub_seed(seed, "arrivals", lane)
        q = trucks_h[lane] + cars_h[lane]
        if q <= 0:
            continue
        mean_gap = 3600.0 / q
        if headway[lane] >= mean_gap:
            raise CaseError("traffic.min_headway_s", f"lane {lane}: a minimum headway of {headway[lane]:g} s leaves "
                            f"no room for {q:g} vehicles/h (mean headway {mean_gap:.3g} s)")
        t = rng.exponential(mean_gap)  # a stationary start: the first gap from the last vehicle before t = 0
        p_truck = trucks_h[lane] / q
        while t < duration_s:
            rows.append({"lane": lane, "t": t, "kind": "truck" if rng.random() < p_truck else "car"})
            t += headway[lane] + rng.exponential(mean_gap - headway[lane])
    rng_speed = _sub_seed(seed, "speeds")
    rng_wander = _sub_seed(seed, "wander")
    rng_cars = _sub_seed(seed, "cars")
    for lane in range(n_lanes):
        lane_trucks = [r for r in rows if r["lane"] == lane and r["kind"] == "truck"]
        if lane_trucks:
            drawn = draw_trucks(len(lane_trucks), seed=int(_sub_seed(seed, "trucks", lane).integers(2**31 - 1)),
                                lanes_y_m=(lanes_y_m[lane],), lane_shares=(1.0,))
            for r, truck in zip(lane_trucks, drawn):
                r["truck"] = truck
    for r in rows:  # speeds and wander in arrival order within each lane: independent of the other lanes
        r["v"] = _speed(rng_speed, traffic.truck_speed_m_s if r["kind"] == "truck" else traffic.car_speed_m_s,
                        traffic.speed_range_m_s)
        r["dy"] = float(np.clip(rng_wander.normal(0.0, traffic.wander_std_m), -2.5 * traffic.wander_std_m,
                                2.5 * traffic.wander_std_m)) if traffic.wander_std_m > 0 else 0.0
        if r["kind"] == "car":
            r["car"] = _car_draw(rng_cars)
        r["platoon"] = ""
    _platoons(rows, traffic.platoon_share, n_lanes, _sub_seed(seed, "platoons"))
    stretch = bridge_length_m + STRETCH_BEYOND_M
    out = []
    for lane in range(n_lanes):
        lane_rows = sorted((r for r in rows if r["lane"] == lane), key=lambda r: r["t"])
        for prev, r in zip([None] + lane_rows[:-1], lane_rows):
            _follow(prev, r, headway[lane], stretch)
        out += [r for r in lane_rows if r["t"] < duration_s]
    out.sort(key=lambda r: (r["t"], r["lane"]))
    return [_vehicle(i, r, lanes_y_m, deck_width_m) for i, r in enumerate(out)]


def _wheelbase(r) -> float:
    return float(sum(r["truck"].spacings_m)) if r["kind"] == "truck" else r["car"]["wb"]


def _platoons(rows, share: float, n_lanes: int, rng) -> None:
    """Re-time ``share`` of the trucks beside or behind another truck (module docstring)."""
    trucks = [r for r in rows if r["kind"] == "truck"]
    if share <= 0 or len(trucks) < 2:
        return
    chosen = [r for r in trucks if rng.random() < share]
    anchors = [r for r in trucks if not any(r is c for c in chosen)]
    for r in chosen:
        side = n_lanes > 1 and rng.random() < 0.5
        pool = [a for a in anchors if (a["lane"] != r["lane"]) == side]
        if not pool:
            continue
        a = pool[int(rng.integers(len(pool)))]
        if side:
            r["t"] = a["t"] + rng.uniform(0.0, 1.0)
            r["platoon"] = "side"
        else:
            r["t"] = a["t"] + rng.uniform(0.0, 1.5)  # the minimum headway is added when the lane is ordered
            r["v"] = a["v"]
            r["platoon"] = "follow"


def _follow(prev, r, headway_s: float, stretch_m: float) -> None:
    """Keep ``r`` behind its leader ``prev``: the minimum headway, no overlap, no catching up."""
    r["wb"] = _wheelbase(r)
    if prev is None:
        return
    def least_gap(v):
        return max(headway_s, (prev["wb"] + CLEAR_GAP_M) / v)
    if r["platoon"] == "follow":
        r["t"] = max(r["t"], prev["t"]) + least_gap(r["v"])
    r["t"] = max(r["t"], prev["t"] + least_gap(r["v"]))
    # Headway where the follower's front axle reaches the end of the stretch (constant speeds).
    x_end = stretch_m + r["wb"]
    if (r["t"] + x_end / r["v"]) - (prev["t"] + x_end / prev["v"]) < least_gap(r["v"]):
        r["v"] = min(r["v"], prev["v"])
        r["t"] = max(r["t"], prev["t"] + least_gap(r["v"]))


def _vehicle(index: int, r: dict, lanes_y_m, width_m: float) -> StreamVehicle:
    if r["kind"] == "truck":
        tr = r["truck"]
        entry = dict(tr.vehicle)
        track = entry.get("track") or 0.0
        y = _on_deck(lanes_y_m[r["lane"]] + r["dy"], track, width_m)
        entry.update(speed=r["v"], lateral_position=y)
        model = _rigid(entry, "truck")
        config, groups, spacings = tr.configuration, tr.groups, tuple(tr.spacings_m)
    else:
        y = _on_deck(lanes_y_m[r["lane"]] + r["dy"], CAR_TRACK_M, width_m)
        entry = _car(r["car"], r["v"], y)
        spacings = (r["car"]["wb"],)
        model = _rigid(entry, "car")
        config, groups = "car", ((0,), (1,))
    loads = tuple(float(v) for v in model.linear_model().static_loads_n)
    return StreamVehicle(index=index, kind=r["kind"], configuration=config, groups=tuple(tuple(g) for g in groups),
                         lane=r["lane"], lateral_position_m=y, speed_m_s=r["v"], arrival_s=float(r["t"]),
                         spacings_m=spacings, static_axle_loads_n=loads, vehicle=model, platoon=r["platoon"])


def _on_deck(y: float, track_m: float, width_m: float) -> float:
    margin = 0.5 * track_m + 0.05
    if width_m <= 2 * margin:
        return float(y)
    return float(np.clip(y, margin, width_m - margin))
