"""Axle detectors: what a field installation knows about where each axle is (hit times → kinematics).

A B-WIM installation does not know the axle paths exactly: axle detectors (tape switches, strain
gauges under the deck soffit, "free-of-axle-detector" peaks) at a few positions along the road
report the time each axle passes them. From those hit times alone this module estimates each
vehicle's speed, acceleration (three or more detectors) and axle spacings.

Model of a vehicle's motion during the crossing: constant acceleration, so axle ``a`` is at

    x_a(t) = c_a + v·τ + ½·α·τ²,      τ = t − t_ref,

with ``c_a = x_front(t_ref) − o_a`` (``o_a`` the axle's distance behind the front axle). A hit of
axle ``a`` on the detector at ``p_k`` at time ``t_ka`` gives one equation ``p_k = c_a + v τ_ka +
½ α τ_ka²``, linear in the unknowns ``(c_0 … c_{n−1}, v, α)``: one linear least-squares problem per
vehicle, exact for exact hits. With two detectors α is not observable and is set to 0.

Hit times are rounded to the detectors' resolution (to the nearest multiple, a uniform error of
±resolution/2) and may carry Gaussian timing jitter (seeded).
"""
from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import CaseError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class DetectorSpec:
    """Axle detectors of an installation.

    Parameters
    ----------
    positions_m : tuple of float
        x of each detector (m), before or on the bridge (at least two, distinct).
    resolution_s : float
        Time resolution of the hit times (s); hits are rounded to the nearest multiple. 0: exact.
    jitter_s : float
        Standard deviation of a Gaussian timing error added to every hit before rounding (s).
    seed : int or None
        Seed of the jitter.
    """

    positions_m: tuple[float, ...]
    resolution_s: float = 0.001
    jitter_s: float = 0.0
    seed: int | None = 0

    def __post_init__(self):
        p = tuple(float(x) for x in self.positions_m)
        if len(p) < 2:
            raise CaseError("identification.kinematics.positions", "at least two axle detectors are needed "
                            f"(speed needs two, acceleration three), got {len(p)}")
        if len(set(p)) != len(p):
            raise CaseError("identification.kinematics.positions", f"detector positions must be distinct, got {p}")
        if not all(math.isfinite(x) for x in p):
            raise CaseError("identification.kinematics.positions", "detector positions must be finite")
        if not (math.isfinite(self.resolution_s) and self.resolution_s >= 0):
            raise CaseError("identification.kinematics.resolution", f"must be ≥ 0 s, got {self.resolution_s}")
        if not (math.isfinite(self.jitter_s) and self.jitter_s >= 0):
            raise CaseError("identification.kinematics.jitter", f"must be ≥ 0 s, got {self.jitter_s}")


@dataclass(frozen=True)
class DetectorHits:
    """Hit times of one vehicle: ``times_s[k, a]`` for detector ``k`` and axle ``a`` (NaN: no hit)."""

    vehicle: int
    positions_m: np.ndarray  # (n_det,)
    times_s: np.ndarray  # (n_det, n_axles)


@dataclass(frozen=True)
class KinematicsEstimate:
    """A vehicle's motion estimated from its hits.

    Attributes
    ----------
    vehicle : int
    t_ref_s : float
        Reference time (s) of the polynomial.
    speed_m_s : float
        Speed at ``t_ref_s`` (m/s).
    acceleration_m_s2 : float
    intercepts_m : ndarray (n_axles,)
        Each axle's x at ``t_ref_s`` (m).
    residual_m : float
        RMS misfit of the hits in position (m).
    """

    vehicle: int
    t_ref_s: float
    speed_m_s: float
    acceleration_m_s2: float
    intercepts_m: np.ndarray
    residual_m: float

    @property
    def spacings_m(self) -> np.ndarray:
        """Distances between consecutive axles, front to rear (m)."""
        return -np.diff(self.intercepts_m)

    def positions(self, time_s) -> np.ndarray:
        """x of every axle at ``time_s`` (m), shape (n_t, n_axles). A decelerating fit stops, never reverses."""
        tau = np.asarray(time_s, dtype=float) - self.t_ref_s
        if self.acceleration_m_s2 < 0:
            # The fitted polynomial's turning point: the vehicle stops there.
            tau = np.minimum(tau, -self.speed_m_s / self.acceleration_m_s2)
        travel = self.speed_m_s * tau + 0.5 * self.acceleration_m_s2 * tau**2
        return self.intercepts_m[None, :] + travel[:, None]

    def speed_at(self, time_s) -> np.ndarray:
        tau = np.asarray(time_s, dtype=float) - self.t_ref_s
        return self.speed_m_s + self.acceleration_m_s2 * tau

    def to_dict(self) -> dict:
        return {"vehicle": self.vehicle, "speed_m_s": self.speed_m_s, "acceleration_m_s2": self.acceleration_m_s2,
                "spacings_m": self.spacings_m.tolist(), "t_ref_s": self.t_ref_s, "residual_m": self.residual_m}


def simulate_hits(vehicles: Sequence, spec: DetectorSpec) -> list[DetectorHits]:
    """Hit times each vehicle's axles would produce on the detectors.

    ``vehicles`` are :class:`core.vehicles.vehicle.Vehicle` objects; an axle that never reaches a detector
    (a vehicle that stops before it) has no hit (NaN).
    """
    rng = np.random.default_rng(spec.seed)
    pos = np.asarray(spec.positions_m, dtype=float)
    out = []
    for iv, veh in enumerate(vehicles):
        offsets = np.asarray(veh.linear_model().axle_offsets_m, dtype=float)
        times = np.full((pos.size, offsets.size), np.nan)
        for k, p in enumerate(pos):
            for a, o in enumerate(offsets):
                # Axle a is at p when the front axle has advanced p + o − start (negative: passed already at t=0).
                d = p + o - veh.start_position_m
                if d < 0:
                    continue
                times[k, a] = veh.time_to_travel(d)
        times[~np.isfinite(times)] = np.nan
        if spec.jitter_s > 0:
            times = times + spec.jitter_s * rng.standard_normal(times.shape)
        if spec.resolution_s > 0:
            times = np.round(times / spec.resolution_s) * spec.resolution_s
        out.append(DetectorHits(vehicle=iv, positions_m=pos.copy(), times_s=times))
    return out


def estimate(hits: DetectorHits) -> KinematicsEstimate:
    """Speed, acceleration and axle intercepts of one vehicle from its hits (linear least squares)."""
    pos = np.asarray(hits.positions_m, dtype=float)
    t = np.asarray(hits.times_s, dtype=float)
    n_det, n_ax = t.shape
    ok = np.isfinite(t)
    per_axle = ok.sum(axis=0)
    if np.any(per_axle < 1):
        raise CaseError("identification.kinematics", f"vehicle {hits.vehicle}: axle(s) "
                        f"{np.flatnonzero(per_axle < 1).tolist()} hit no detector")
    use_acc = len(np.unique(pos[ok.any(axis=1)])) >= 3
    if int(ok.sum()) < n_ax + 1 + int(use_acc) or not np.any(per_axle >= 2):
        raise CaseError("identification.kinematics", f"vehicle {hits.vehicle}: too few detector hits "
                        f"({int(ok.sum())}) to estimate its speed and axle spacings")
    t_ref = float(np.nanmean(t))
    rows, rhs = [], []
    for k in range(n_det):
        for a in range(n_ax):
            if not ok[k, a]:
                continue
            tau = t[k, a] - t_ref
            row = np.zeros(n_ax + 2)
            row[a] = 1.0
            row[n_ax] = tau
            row[n_ax + 1] = 0.5 * tau**2
            rows.append(row)
            rhs.append(pos[k])
    A, b = np.array(rows), np.array(rhs)
    if not use_acc:
        A = A[:, :-1]
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    resid = float(np.sqrt(np.mean((A @ sol - b) ** 2)))
    acc = float(sol[n_ax + 1]) if use_acc else 0.0
    return KinematicsEstimate(vehicle=hits.vehicle, t_ref_s=t_ref, speed_m_s=float(sol[n_ax]),
                              acceleration_m_s2=acc, intercepts_m=np.asarray(sol[:n_ax], dtype=float),
                              residual_m=resid)


def expected_speed_error(speed_m_s: float, positions_m: Sequence[float], resolution_s: float,
                         jitter_s: float = 0.0) -> float:
    """Standard error of the speed estimate (m/s) for hits with rounding and jitter, constant speed.

    Rounding to ``s`` is a uniform error of variance s²/12; with the axles' hits at the detectors'
    passing times ``p_k / v``, the least-squares slope's error is σ_t·v² / √(n_axles·Σ(p_k − p̄)²)
    per axle, here for one axle (a bound for more).
    """
    p = np.asarray(positions_m, dtype=float)
    sigma_t = math.sqrt(resolution_s**2 / 12.0 + jitter_s**2)
    return sigma_t * speed_m_s**2 / math.sqrt(float(np.sum((p - p.mean()) ** 2)))
