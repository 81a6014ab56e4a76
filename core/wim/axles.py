"""Axles, speed and lane of each vehicle: from detector hits, or from the bridge's own records.

**With axle detectors** (``installation.kinematics == "detectors"``) the record carries hits that
name only their lane, the detector's position ``x`` and the time (:mod:`core.wim.record`). In
each lane, vehicles never overtake each other and axles keep their order, so the hits at two
detectors ``d`` metres apart are the same axles in the same order, each ``d / v`` later at the
second:

1. *axle tracks*: the hits of each pair of consecutive detectors are aligned by dynamic
   programming, order kept: a pair may match only if its travel time gives a speed within
   :data:`SPEED_RANGE_M_S`; the alignment minimises the number of unmatched hits (a missed or
   spurious hit costs 1) plus, between consecutive matches, the change of travel time (a cost
   rising to 0.5 at a 5 % change: consecutive axles of one vehicle travel alike, the next vehicle
   may not). Exact hits align by rank; a missed hit leaves one axle with one hit instead of
   shifting every later pair;
2. *vehicles*: consecutive tracks belong to one vehicle while the gap between them, speed × time,
   is at most :data:`MAX_AXLE_SPACING_M` and their speeds agree within :data:`SPEED_TOLERANCE`;
   a run of axles longer than one vehicle (:data:`MAX_WHEELBASE_M`) is two, split by
   :func:`split_long` (a vehicle close behind another); a short vehicle following at a smaller
   axle gap with a combined wheelbase within the limit is taken as part of the one ahead (a limit);
3. *kinematics*: each vehicle's hits go through :func:`core.field.detectors.estimate`, one linear
   least-squares problem (speed, acceleration with three or more detectors, axle spacings).

**Without detectors** (``"records"``): :mod:`core.wim.record_axles`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import CaseError
from ..field.detectors import DetectorHits, estimate
from .installation import Installation

#: Speeds a vehicle may have (m/s): hits implying another speed do not belong to one axle.
SPEED_RANGE_M_S = (2.0, 50.0)
#: Largest distance between consecutive axles of one vehicle (m).
MAX_AXLE_SPACING_M = 10.0
#: Longest wheelbase of one vehicle, front axle to rear axle (m): a longer run of axles is two
#: vehicles, one close behind the other (EU articulated vehicles and road trains stay below it).
MAX_WHEELBASE_M = 16.0
#: Least distance from a vehicle's front (steer) axle to its next (m): closer axles are a tandem
#: or tridem of one vehicle (1.3–1.4 m), never a vehicle's front (twin steer axles are 1.9 m or more apart).
MIN_FRONT_SPACING_M = 1.8
#: Largest relative speed difference between consecutive axles of one vehicle.
SPEED_TOLERANCE = 0.1
#: Tolerance on a hit's detector position (m).
POSITION_TOLERANCE_M = 1e-6

_GAP_COST, _JUMP_COST, _JUMP_SCALE, _MAX_SKIP = 1.0, 0.5, 0.05, 3


@dataclass(frozen=True)
class AxleKinematics:
    """One vehicle's axles and motion: constant acceleration, never reversing.

    The front axle is at ``x_ref_m + v·τ + ½·α·τ²`` (``τ = t − t_ref_s``), axle ``a`` ``offsets_m[a]``
    behind it.

    Attributes
    ----------
    lane : int
    t_ref_s, x_ref_m : float
        Reference time (s, record clock) and the front axle's x then (m).
    speed_m_s, acceleration_m_s2 : float
        At ``t_ref_s``.
    offsets_m : ndarray (n_axles,)
        Distance of each axle behind the front axle (m), 0 first.
    source : {"detectors", "records"}
    misfit : float
        RMS misfit of the estimate: of the hits in position (m, detectors), of the records (% of
        their RMS, records).
    hit_index : ndarray of int or None
        Rows of the record's hits table that are this vehicle's (detectors).
    """

    lane: int
    t_ref_s: float
    x_ref_m: float
    speed_m_s: float
    acceleration_m_s2: float
    offsets_m: np.ndarray
    source: str
    misfit: float = 0.0
    hit_index: np.ndarray | None = None

    @property
    def n_axles(self) -> int:
        return int(self.offsets_m.size)

    @property
    def spacings_m(self) -> np.ndarray:
        """Distances between consecutive axles, front to rear (m)."""
        return np.diff(self.offsets_m)

    def _tau(self, time_s) -> np.ndarray:
        tau = np.asarray(time_s, dtype=float) - self.t_ref_s
        if self.acceleration_m_s2 < 0:  # it stops at the turning point of the fitted parabola
            tau = np.minimum(tau, -self.speed_m_s / self.acceleration_m_s2)
        return tau

    def front_position_m(self, time_s) -> np.ndarray:
        tau = self._tau(time_s)
        return self.x_ref_m + self.speed_m_s * tau + 0.5 * self.acceleration_m_s2 * tau**2

    def positions(self, time_s) -> np.ndarray:
        """x of every axle at ``time_s`` (m), shape (n_t, n_axles)."""
        return self.front_position_m(time_s)[:, None] - self.offsets_m[None, :]

    def speed_at(self, time_s) -> np.ndarray:
        return self.speed_m_s + self.acceleration_m_s2 * self._tau(time_s)

    def time_at(self, x_m: float, axle: int = 0) -> float:
        """When axle ``axle`` is at ``x_m`` (s, record clock); ``inf`` if it stops before, and the
        extrapolated past time if it was there before ``t_ref_s``."""
        d = float(x_m) + float(self.offsets_m[axle]) - self.x_ref_m
        v, a = self.speed_m_s, self.acceleration_m_s2
        disc = v * v + 2.0 * a * d
        if disc < 0.0 or v + math.sqrt(max(disc, 0.0)) <= 0.0:
            return math.inf
        return self.t_ref_s + 2.0 * d / (v + math.sqrt(disc))

    @property
    def arrival_s(self) -> float:
        """When the front axle is at x = 0 (s, record clock)."""
        return self.time_at(0.0)

    def exit_s(self, length_m: float) -> float:
        """When the rear axle is at x = L (s)."""
        return self.time_at(length_m, self.n_axles - 1)


def check_hits(hits: np.ndarray, installation: Installation) -> None:
    """Refuse hits that cannot be an installation's: a lane it does not have, a position that is
    none of its detectors', a time that is not finite (CaseError naming ``hits.ROW.FIELD``)."""
    n_lanes = len(installation.lanes)
    positions = np.asarray(installation.detector_positions_m, dtype=float)
    for name in ("lane", "x_m", "t_s"):
        if name not in (hits.dtype.names or ()):
            raise CaseError("hits", f"the hits table has no {name!r} column")
    bad = np.flatnonzero((hits["lane"] < 0) | (hits["lane"] >= n_lanes))
    if bad.size:
        i = int(bad[0])
        raise CaseError(f"hits.{i}.lane", f"lane {int(hits['lane'][i])} does not exist: the installation has "
                        f"{n_lanes} lane(s), numbered 0 to {n_lanes - 1}")
    bad = np.flatnonzero(~np.isfinite(hits["t_s"]))
    if bad.size:
        raise CaseError(f"hits.{int(bad[0])}.t_s", "a hit's time must be a finite number of seconds")
    if positions.size:
        far = np.min(np.abs(hits["x_m"][:, None] - positions[None, :]), axis=1) > POSITION_TOLERANCE_M
        bad = np.flatnonzero(far | ~np.isfinite(hits["x_m"]))
        if bad.size:
            i = int(bad[0])
            raise CaseError(f"hits.{i}.x_m", f"x = {hits['x_m'][i]!r} m is not a detector's position "
                            f"({', '.join(f'{p:g}' for p in positions)} m)")
    elif hits.size:
        raise CaseError("hits", "the record has detector hits but the installation has no detectors")


def _align(a: np.ndarray, b: np.ndarray, tau_min: float, tau_max: float) -> list[tuple[int, int]]:
    """Order-keeping matches between hit times ``a`` (one detector) and ``b`` (the next one).

    ``cost[i, j]``: the cheapest alignment of ``a[:i+1]``, ``b[:j+1]`` ending with the match
    ``(i, j)``; ``restart[i, j]``: the least ``cost[i', j'] − gap·(i' + j')`` over ``i' < i, j' < j``
    (a match after any earlier one, at the full jump cost)."""
    n, m = a.size, b.size
    if n == 0 or m == 0:
        return []
    tau = b[None, :] - a[:, None]
    allowed = (tau >= tau_min) & (tau <= tau_max)
    cost = np.full((n, m), math.inf)
    back: dict[tuple[int, int], tuple[int, int] | None] = {}
    restart = np.full((n + 1, m + 1), math.inf)
    restart_at: dict[tuple[int, int], tuple[int, int]] = {}
    for i in range(n + 1):
        for j in range(m + 1):
            if i and j:
                options = ((restart[i - 1, j], restart_at.get((i - 1, j))), (restart[i, j - 1], restart_at.get((i, j - 1))),
                           (cost[i - 1, j - 1] - _GAP_COST * (i + j - 2), (i - 1, j - 1)))
                restart[i, j], at = min(options, key=lambda o: o[0])
                if math.isfinite(restart[i, j]):
                    restart_at[(i, j)] = at
            if i == n or j == m or not allowed[i, j]:
                continue
            c, prev = _GAP_COST * (i + j), None  # start here: everything before unmatched
            for i2 in range(max(0, i - _MAX_SKIP - 1), i):
                for j2 in range(max(0, j - _MAX_SKIP - 1), j):
                    if math.isfinite(cost[i2, j2]):
                        jump = (tau[i, j] - tau[i2, j2]) / (_JUMP_SCALE * tau[i, j])
                        trial = (cost[i2, j2] + _GAP_COST * (i - i2 - 1 + j - j2 - 1)
                                 + _JUMP_COST * min(1.0, jump * jump))
                        if trial < c:
                            c, prev = trial, (i2, j2)
            if math.isfinite(restart[i, j]) and restart[i, j] + _GAP_COST * (i + j - 2) + _JUMP_COST < c:
                c, prev = restart[i, j] + _GAP_COST * (i + j - 2) + _JUMP_COST, restart_at[(i, j)]
            cost[i, j], back[(i, j)] = c, prev
    total = cost + _GAP_COST * ((n - 1 - np.arange(n))[:, None] + (m - 1 - np.arange(m))[None, :])
    if not np.isfinite(total).any() or total.min() >= _GAP_COST * (n + m):
        return []
    end = np.unravel_index(int(np.argmin(total)), total.shape)
    pairs, at = [], (int(end[0]), int(end[1]))
    while at is not None:
        pairs.append(at)
        at = back[at]
    return pairs[::-1]


def _chunks(times: np.ndarray, gap_s: float) -> list[np.ndarray]:
    """Indices of ``times`` (sorted) split where consecutive times are more than ``gap_s`` apart."""
    if times.size == 0:
        return []
    cuts = np.flatnonzero(np.diff(times) > gap_s) + 1
    return np.split(np.arange(times.size), cuts)


def _tracks(lane_hits: np.ndarray, rows: np.ndarray, positions: np.ndarray,
            speed_range: tuple[float, float]) -> list[np.ndarray]:
    """Axle tracks of one lane: each an array (n_detectors,) of hit rows (−1: no hit at that detector)."""
    v_lo, v_hi = speed_range
    by_det = []
    for p in positions:
        sel = np.abs(lane_hits["x_m"] - p) <= POSITION_TOLERANCE_M
        order = np.argsort(lane_hits["t_s"][sel], kind="stable")
        by_det.append(rows[sel][order])
    t_of = {int(r): float(t) for r, t in zip(rows, lane_hits["t_s"])}
    tracks: list[np.ndarray] = []
    current = {int(r): len(tracks) + i for i, r in enumerate(by_det[0])}
    for r in by_det[0]:
        track = np.full(positions.size, -1, dtype=np.int64)
        track[0] = r
        tracks.append(track)
    for k in range(positions.size - 1):
        d = positions[k + 1] - positions[k]
        a_rows, b_rows = by_det[k], by_det[k + 1]
        a_t = np.array([t_of[int(r)] for r in a_rows])
        b_t = np.array([t_of[int(r)] for r in b_rows])
        matched_b: dict[int, int] = {}
        # Align chunk by chunk: hits more than the slowest travel time apart cannot be one axle's.
        merged = np.concatenate([a_t, b_t])
        side = np.concatenate([np.zeros(a_t.size, int), np.ones(b_t.size, int)])
        index = np.concatenate([np.arange(a_t.size), np.arange(b_t.size)])
        order = np.argsort(merged, kind="stable")
        for chunk in _chunks(merged[order], d / v_lo):
            ia = np.sort(index[order][chunk][side[order][chunk] == 0])
            ib = np.sort(index[order][chunk][side[order][chunk] == 1])
            for i, j in _align(a_t[ia], b_t[ib], d / v_hi, d / v_lo):
                matched_b[int(ib[j])] = int(ia[i])
        nxt = {}
        for j, r in enumerate(b_rows):
            i = matched_b.get(j)
            owner = current.get(int(a_rows[i])) if i is not None else None
            if owner is None:
                track = np.full(positions.size, -1, dtype=np.int64)
                tracks.append(track)
                owner = len(tracks) - 1
            tracks[owner][k + 1] = r
            nxt[int(r)] = owner
        current = nxt
    return tracks


def split_long(offsets_m, max_wheelbase_m: float = MAX_WHEELBASE_M) -> list[np.ndarray]:
    """Indices of the axles of each vehicle in a run of axles (``offsets_m`` behind the first, in
    order) longer than one vehicle can be (:data:`MAX_WHEELBASE_M`): two vehicles, one close
    behind the other.

    It is cut where both parts have two axles at least and a wheelbase within the limit, and the
    rear part starts with a steer axle (:data:`MIN_FRONT_SPACING_M` at least to its next axle: not
    inside a tandem or tridem); of those cuts, at the largest gap. Without such a cut, at the
    largest gap leaving two axles either side. Each part is split again while it is too long."""
    offsets = np.asarray(offsets_m, dtype=float)
    index = np.arange(offsets.size)
    if offsets.size < 4 or offsets[-1] - offsets[0] <= max_wheelbase_m:
        return [index]
    cuts = np.arange(2, offsets.size - 1)  # axles [0, k) and [k, n), two at least each
    gaps = offsets[cuts] - offsets[cuts - 1]
    ok = ((offsets[cuts - 1] - offsets[0] <= max_wheelbase_m) & (offsets[-1] - offsets[cuts] <= max_wheelbase_m)
          & (offsets[cuts + 1] - offsets[cuts] >= MIN_FRONT_SPACING_M))
    k = int(cuts[ok][np.argmax(gaps[ok])] if ok.any() else cuts[np.argmax(gaps)])
    front, rear = index[:k], index[k:]
    return ([front[sub] for sub in split_long(offsets[:k] - offsets[0], max_wheelbase_m)]
            + [rear[sub] for sub in split_long(offsets[k:] - offsets[k], max_wheelbase_m)])


def _track_motion(track: np.ndarray, hits: np.ndarray, positions: np.ndarray) -> tuple[float, float]:
    """(time at the first detector, speed) of one axle track; speed NaN with a single hit."""
    ok = track >= 0
    t = hits["t_s"][track[ok]]
    p = positions[ok]
    if t.size >= 2:
        v, c = np.polyfit(t, p, 1)
        return float((positions[0] - c) / v), float(v)
    return float(t[0]), math.nan


def assign_hits(hits: np.ndarray, installation: Installation, speed_range: tuple[float, float] = SPEED_RANGE_M_S,
                max_axle_spacing_m: float = MAX_AXLE_SPACING_M,
                speed_tolerance: float = SPEED_TOLERANCE,
                max_wheelbase_m: float = MAX_WHEELBASE_M) -> list[AxleKinematics]:
    """Every vehicle the record's detector hits show, lane by lane (see the module docstring).

    Parameters
    ----------
    hits : ndarray of :data:`core.wim.record.HIT_DTYPE`
    installation : Installation
        Its lanes and ``detector_positions_m``.

    Returns
    -------
    list of AxleKinematics
        Sorted by arrival (front axle at x = 0).

    Raises
    ------
    CaseError
        Hits that are not the installation's (:func:`check_hits`), or a vehicle whose hits give no
        speed.
    """
    check_hits(hits, installation)
    positions = np.sort(np.asarray(installation.detector_positions_m, dtype=float))
    out = []
    for lane in range(len(installation.lanes)):
        rows = np.flatnonzero(hits["lane"] == lane)
        if rows.size == 0:
            continue
        tracks = _tracks(hits[rows], rows, positions, speed_range)
        motion = np.array([_track_motion(tr, hits, positions) for tr in tracks]).reshape(-1, 2)
        order = np.argsort(motion[:, 0], kind="stable")
        tracks, motion = [tracks[i] for i in order], motion[order]
        speeds = motion[:, 1].copy()
        known = np.isfinite(speeds)
        if not known.any():
            raise CaseError(f"hits.{int(rows[0])}", f"lane {lane}: no axle was seen by two detectors, "
                            "so no speed can be measured")
        # an axle seen once takes the speed of the nearest axle seen twice
        speeds[~known] = np.interp(motion[~known, 0], motion[known, 0], speeds[known])
        groups: list[list[int]] = [[0]]
        for i in range(1, len(tracks)):
            prev = groups[-1][-1]
            v = 0.5 * (speeds[i] + speeds[prev])
            gap = v * (motion[i, 0] - motion[prev, 0])
            alike = abs(speeds[i] - speeds[prev]) <= speed_tolerance * max(speeds[prev], 1e-9)
            if gap <= max_axle_spacing_m and alike:
                groups[-1].append(i)
            else:
                groups.append([i])
        for group in groups:
            kin = _vehicle_from_tracks(lane, [tracks[i] for i in group], hits, positions, len(out))
            parts = split_long(kin.offsets_m, max_wheelbase_m)
            out += [kin] if len(parts) == 1 else [
                _vehicle_from_tracks(lane, [tracks[group[a]] for a in part], hits, positions, len(out) + k)
                for k, part in enumerate(parts)]
    return sorted(out, key=lambda k: k.arrival_s)


def _vehicle_from_tracks(lane: int, tracks: list[np.ndarray], hits: np.ndarray, positions: np.ndarray,
                         number: int) -> AxleKinematics:
    """Vehicle ``number``'s kinematics from its axles' tracks (:func:`core.field.detectors.estimate`)."""
    times = np.full((positions.size, len(tracks)), np.nan)
    index = []
    for a, track in enumerate(tracks):
        ok = track >= 0
        times[ok, a] = hits["t_s"][track[ok]]
        index += track[ok].tolist()
    est = estimate(DetectorHits(vehicle=number, positions_m=positions, times_s=times))
    c = np.asarray(est.intercepts_m, dtype=float)
    return AxleKinematics(lane=lane, t_ref_s=est.t_ref_s, x_ref_m=float(c[0]), speed_m_s=est.speed_m_s,
                          acceleration_m_s2=est.acceleration_m_s2, offsets_m=c[0] - c, source="detectors",
                          misfit=est.residual_m, hit_index=np.sort(np.asarray(index, dtype=np.int64)))
