"""A seeded population of heavy trucks for accuracy studies (gross weights, axle loads, speeds, lanes).

Four configurations, documented in ``docs/accuracy.md`` (spacings in m, shares of the gross weight):

========  ===================================  ====================  =========================
code      what                                 axle spacings         groups (axles)
========  ===================================  ====================  =========================
``11``    2-axle rigid: steer + drive          4.8 ± 0.4             single, single
``12``    3-axle rigid: steer + tandem         4.2 ± 0.3, 1.35       single, tandem
``112``   4-axle articulated: tractor + tandem 3.6 ± 0.2, 6.9 ± 0.4,  single, single, tandem
          semi-trailer                         1.31
``113``   5-axle articulated: tractor +        3.6 ± 0.2, 7.0 ± 0.4,  single, single, tridem
          tridem semi-trailer                  1.31, 1.31
========  ===================================  ====================  =========================

Gross weights are a two-component mixture per configuration (part-loaded/empty and loaded,
normal, truncated at ±2.5 σ), the share of each group a normal draw about its mean, renormalised;
within a tandem or tridem the load is shared equally up to a small spread (load-sharing
suspensions). Speeds are normal (mean 20 m/s, 2.5 m/s σ, within 12..27 m/s); two lanes (the slow
lane takes 70 %), with lateral wander of 0.15 m σ; each truck has its own road-profile seed.

Each truck becomes a rigid-body vehicle (bounce, pitch, one unsprung mass per axle) whose springs
are sized so that its static axle loads are exactly the drawn ones: every suspension has the same
static deflection (from a drawn body-bounce frequency) and every tyre the same static deflection,
with the centre of gravity at the centroid of the sprung loads, so the body sits level.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class Configuration:
    """One truck configuration of the population.

    Attributes
    ----------
    code : str
        Short name (number of axles per group of the tractor/trailer, e.g. "113").
    description : str
    spacings_m : tuple of (mean, std) per spacing (m)
    groups : tuple of tuple of int
        Axle indices of each group (single, tandem, tridem), front to rear.
    group_share_mean, group_share_std : tuple of float
        Share of the gross weight carried by each group.
    gvw_empty_t, gvw_loaded_t : (mean, std) in tonnes
    loaded_fraction : float
        Probability that a truck of this configuration is loaded.
    frequency : float
        Share of the configuration in the traffic.
    """

    code: str
    description: str
    spacings_m: tuple[tuple[float, float], ...]
    groups: tuple[tuple[int, ...], ...]
    group_share_mean: tuple[float, ...]
    group_share_std: tuple[float, ...]
    gvw_empty_t: tuple[float, float]
    gvw_loaded_t: tuple[float, float]
    loaded_fraction: float
    frequency: float

    @property
    def n_axles(self) -> int:
        return len(self.spacings_m) + 1


CONFIGURATIONS: tuple[Configuration, ...] = (
    Configuration("11", "2-axle rigid (steer + drive)", ((4.8, 0.4),), ((0,), (1,)),
                  (0.38, 0.62), (0.04, 0.04), (8.0, 1.0), (16.5, 1.5), 0.6, 0.20),
    Configuration("12", "3-axle rigid (steer + tandem)", ((4.2, 0.3), (1.35, 0.0)), ((0,), (1, 2)),
                  (0.30, 0.70), (0.03, 0.03), (12.0, 1.2), (24.0, 2.0), 0.6, 0.20),
    Configuration("112", "4-axle articulated (tractor + tandem semi-trailer)",
                  ((3.6, 0.2), (6.9, 0.4), (1.31, 0.0)), ((0,), (1,), (2, 3)),
                  (0.20, 0.35, 0.45), (0.02, 0.03, 0.03), (14.0, 1.5), (32.0, 2.5), 0.65, 0.15),
    Configuration("113", "5-axle articulated (tractor + tridem semi-trailer)",
                  ((3.6, 0.2), (7.0, 0.4), (1.31, 0.0), (1.31, 0.0)), ((0,), (1,), (2, 3, 4)),
                  (0.17, 0.28, 0.55), (0.02, 0.03, 0.03), (15.0, 1.5), (38.0, 2.5), 0.7, 0.45),
)
BY_CODE = {c.code: c for c in CONFIGURATIONS}
#: Lateral position of each lane's centre line on the baseline 8 m deck (m), and the lanes' shares.
LANES_Y_M = (2.0, 6.0)
LANE_SHARES = (0.7, 0.3)
TRACK_M = 1.8
SPEED_MEAN_M_S, SPEED_STD_M_S, SPEED_RANGE_M_S = 20.0, 2.5, (12.0, 27.0)
WANDER_STD_M = 0.15
#: Spread of the load share between the axles of one group (fraction of the group's mean axle load).
GROUP_SPREAD = 0.03


@dataclass(frozen=True)
class Truck:
    """One drawn truck: its static axle loads, groups and where and how fast it goes.

    Attributes
    ----------
    index : int
    configuration : str
        :attr:`Configuration.code`.
    axle_loads_n : tuple of float
        Static axle loads (N).
    spacings_m : tuple of float
    groups : tuple of tuple of int
    speed_m_s, lateral_position_m : float
    lane : int
        0 (slow lane) or 1.
    road_seed : int
    vehicle : dict
        The case-file vehicle entry (kind "truck") whose static axle loads are ``axle_loads_n``.
    """

    index: int
    configuration: str
    axle_loads_n: tuple[float, ...]
    spacings_m: tuple[float, ...]
    groups: tuple[tuple[int, ...], ...]
    speed_m_s: float
    lateral_position_m: float
    lane: int
    road_seed: int
    vehicle: dict = field(repr=False)

    @property
    def gross_weight_n(self) -> float:
        return float(sum(self.axle_loads_n))

    def core_vehicle(self):
        """The engine's :class:`~core.vehicles.vehicle.RigidBodyVehicle` of this truck."""
        return core_vehicle(self.vehicle)

    def to_dict(self) -> dict:
        return {"index": self.index, "configuration": self.configuration, "axle_loads_n": list(self.axle_loads_n),
                "spacings_m": list(self.spacings_m), "groups": [list(g) for g in self.groups],
                "speed_m_s": self.speed_m_s, "lateral_position_m": self.lateral_position_m, "lane": self.lane,
                "road_seed": self.road_seed, "gross_weight_n": self.gross_weight_n}


def core_vehicle(v: dict):
    """A case-file truck entry (as :func:`truck_vehicle` writes it) as a :class:`~core.vehicles.vehicle.RigidBodyVehicle`."""
    from .vehicle import RigidBodyVehicle

    return RigidBodyVehicle(
        body_mass_kg=v["body_mass"], pitch_inertia_kgm2=v["pitch_inertia"], axle_spacings_m=tuple(v["axle_spacings"]),
        cg_from_front_m=v["cg_from_front"], unsprung_masses_kg=tuple(v["unsprung_masses"]),
        suspension_stiffness_n_m=tuple(v["suspension_stiffness"]),
        suspension_damping_ns_m=tuple(v["suspension_damping"]), tyre_stiffness_n_m=tuple(v["tyre_stiffness"]),
        tyre_damping_ns_m=tuple(v["tyre_damping"]), speed_m_s=v["speed"], lateral_position_m=v["lateral_position"],
        start_position_m=v.get("start_position", 0.0), track_m=v.get("track"))


def _truncated_normal(rng: np.random.Generator, mean: float, std: float, width: float = 2.5) -> float:
    if std <= 0.0:
        return float(mean)
    while True:
        z = rng.standard_normal()
        if abs(z) <= width:
            return float(mean + std * z)


def truck_vehicle(axle_loads_n, spacings_m, speed_m_s: float, lateral_position_m: float,
                  start_position_m: float = -10.0, body_frequency_hz: float = 1.8,
                  tyre_deflection_m: float = 0.012, track_m: float | None = TRACK_M) -> dict:
    """A case-file rigid-body truck whose static axle loads are exactly ``axle_loads_n``.

    Parameters
    ----------
    axle_loads_n : sequence of float
        Target static axle loads (N), front to rear.
    spacings_m : sequence of float
        Axle spacings (m).
    body_frequency_hz : float
        Body bounce frequency that sets the common static suspension deflection g/(2πf)² (Hz).
    tyre_deflection_m : float
        Common static tyre deflection (m); the unsprung masses follow from an axle-hop
        frequency of about 11 Hz.
    """
    loads = np.asarray(axle_loads_n, dtype=float)
    offsets = np.concatenate([[0.0], np.cumsum(spacings_m)])
    k_tyre = loads / tyre_deflection_m
    # Unsprung mass from an axle-hop frequency of ~11 Hz on the tyre, at most a third of the axle load.
    m_unsprung = np.minimum(k_tyre / (2 * math.pi * 11.0) ** 2, loads / (3 * GRAVITY_M_S2))
    sprung = loads - m_unsprung * GRAVITY_M_S2
    deflection = GRAVITY_M_S2 / (2 * math.pi * body_frequency_hz) ** 2
    k_susp = sprung / deflection
    body_mass = float(sprung.sum() / GRAVITY_M_S2)
    cg = float(np.sum(sprung * offsets) / sprung.sum())
    wheelbase = float(offsets[-1])
    # Pitch: suspension dampers at 10 % of critical per axle (against its share of the body mass).
    c_susp = 2 * 0.10 * np.sqrt(k_susp * sprung / GRAVITY_M_S2)
    return {"kind": "truck", "axle_spacings": [float(s) for s in spacings_m], "body_mass": body_mass,
            "pitch_inertia": body_mass * (0.3 * wheelbase) ** 2, "cg_from_front": cg,
            "unsprung_masses": m_unsprung.tolist(), "suspension_stiffness": k_susp.tolist(),
            "suspension_damping": c_susp.tolist(), "tyre_stiffness": k_tyre.tolist(),
            "tyre_damping": (0.02 * 2 * np.sqrt(k_tyre * m_unsprung)).tolist(),
            "speed": float(speed_m_s), "lateral_position": float(lateral_position_m),
            "start_position": float(start_position_m), "track": track_m}


def draw_trucks(n: int, seed: int = 0, configurations=CONFIGURATIONS, lanes_y_m=LANES_Y_M,
                lane_shares=LANE_SHARES, start_position_m: float = -10.0) -> list[Truck]:
    """Draw ``n`` trucks from the population (reproducible for a seed).

    Parameters
    ----------
    n : int
        Number of trucks (≥ 1).
    seed : int
        Seed of the generator (every draw of the population comes from it).
    configurations : sequence of Configuration
    lanes_y_m, lane_shares : sequences of float
        Lane centre lines (m) and the share of the traffic in each.
    start_position_m : float
        Where every truck's front axle starts (m; negative = on the approach).
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"trucks: must be a positive integer, got {n!r}")
    rng = np.random.default_rng(seed)
    freq = np.array([c.frequency for c in configurations], dtype=float)
    freq /= freq.sum()
    shares = np.asarray(lane_shares, dtype=float) / np.sum(lane_shares)
    out = []
    for i in range(int(n)):
        cfg = configurations[int(rng.choice(len(configurations), p=freq))]
        loaded = rng.random() < cfg.loaded_fraction
        mean, std = cfg.gvw_loaded_t if loaded else cfg.gvw_empty_t
        gvw_n = _truncated_normal(rng, mean, std) * 1000.0 * GRAVITY_M_S2
        g_share = np.array([max(_truncated_normal(rng, m, s), 0.05)
                            for m, s in zip(cfg.group_share_mean, cfg.group_share_std)])
        g_share /= g_share.sum()
        loads = np.zeros(cfg.n_axles)
        for group, share in zip(cfg.groups, g_share):
            w = np.array([max(1.0 + GROUP_SPREAD * rng.standard_normal(), 0.5) for _ in group])
            loads[list(group)] = gvw_n * share * w / w.sum()
        spacings = tuple(_truncated_normal(rng, m, s) for m, s in cfg.spacings_m)
        speed = float(np.clip(rng.normal(SPEED_MEAN_M_S, SPEED_STD_M_S), *SPEED_RANGE_M_S))
        lane = int(rng.choice(len(lanes_y_m), p=shares))
        y = float(lanes_y_m[lane] + np.clip(rng.normal(0.0, WANDER_STD_M), -0.4, 0.4))
        body_f = _truncated_normal(rng, 1.8, 0.2)
        road_seed = int(rng.integers(0, 2**31 - 1))
        vehicle = truck_vehicle(loads, spacings, speed, y, start_position_m=start_position_m,
                                body_frequency_hz=body_f)
        out.append(Truck(index=i, configuration=cfg.code, axle_loads_n=tuple(float(v) for v in loads),
                         spacings_m=spacings, groups=cfg.groups, speed_m_s=speed, lateral_position_m=y, lane=lane,
                         road_seed=road_seed, vehicle=vehicle))
    return out


#: The documented calibration truck: the project's default 3-axle truck (steer axle + tandem,
#: spacings 4.2 and 1.3 m, gross ≈ 22.9 t), whose static axle loads are taken as weighed.
CALIBRATION_TRUCK = "truck"
