"""Vehicle events in a continuous record, and the vehicles of each: :func:`find_vehicles`.

The chain, for a record (:class:`~core.wim.record.StreamRecord`) and its installation:

1. **Baseline**: offsets and drift tracked between events and removed (:mod:`core.wim.baseline`).
2. **Activity**: the sum of the weigh stations (the line of gauges across mid-span), averaged over
   20 ms, above :data:`~core.wim.baseline.THRESHOLD_SIGMA` (6) times its own noise level (robust,
   from second differences of the record itself); gaps shorter than 0.5 s are closed, so the
   zero crossings of the bridge's free vibration after a vehicle do not split it.
3. **Vehicles**: with detectors, every vehicle of the record from its hits
   (:func:`~core.wim.axles.assign_hits`); without, each active stretch's vehicles from the records
   (:func:`~core.wim.record_axles.axles_from_records`).
4. **Events**: each active stretch, and with detectors each vehicle's time on the span (front axle
   at x = 0 to rear axle at x = L), widened by :attr:`FindSettings.pre_s` before and
   :attr:`FindSettings.post_s` after; windows that overlap or touch are one event. Overlapping
   vehicles (side by side, or following) are therefore one event, and an event **starts with the
   bridge at rest**: its first ``pre_s`` seconds are quiet (below the threshold, no vehicle on the
   span), so the identification may start its inertia and damping terms from rest (``q = q̇ = 0``,
   the state the accelerometer option integrates from). It ends ``post_s`` after the bridge's free
   vibration has fallen below the threshold.
5. **Lateral position and kind**: all vehicles of an event together, by the transverse
   distribution across the weigh stations (:func:`~core.wim.lateral.fit_lateral`). The fit's
   static loads give each vehicle's gross-weight estimate; below :data:`LIGHT_GROSS_N` (3.5 t, the
   usual light/heavy vehicle boundary) it is a ``"car"``: counted, not weighed.

Each :class:`Event` carries its window of the corrected record and, per vehicle, the axle paths
over that window's time axis (:class:`~core.vehicles.kinematics.AxlePath`) that the identification
of the event's loads takes.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..errors import CaseError
from ..vehicles.contact import DEFAULT_PATCH, ContactPatch
from ..vehicles.kinematics import AxlePath
from . import axles as axles_mod
from .axles import AxleKinematics
from .baseline import (BLOCK_S, HOLD_S, MARGIN_S, SMOOTH_S, THRESHOLD_SIGMA, active_mask, activity_signal,
    channel_names, stretches, track_baseline)
from .installation import Installation
from .lateral import fit_lateral, lane_bands, response_tables
from .record import StreamRecord
from .record_axles import axles_from_records

GRAVITY_M_S2 = 9.81
#: Gross-weight estimate below which a vehicle is a car (N): 3.5 t.
LIGHT_GROSS_N = 3.5e3 * GRAVITY_M_S2
#: The wheels' track the axle paths and the lateral fit assume (m), as the truck population's.
TRACK_M = 1.8
KINDS = ("truck", "car")


@dataclass(frozen=True)
class FindSettings:
    """How vehicles are found in a record (defaults as documented in the modules).

    Parameters
    ----------
    threshold_sigma, smooth_s, hold_s : float
        Activity: threshold in noise levels, averaging (s), shortest quiet gap inside an event (s).
    baseline_margin_s, baseline_block_s : float
        Quiet margin around activity, and block length, of the baseline (s).
    pre_s, post_s : float
        Quiet time kept before and after each event (s).
    light_gross_n : float
        Gross-weight estimate below which a vehicle is a car (N).
    track_m : float or None
        Wheels' track of every vehicle (m); None: one wheel per axle.
    max_axle_spacing_m, speed_range_m_s, speed_tolerance
        Grouping of detector hits into vehicles (:mod:`core.wim.axles`).
    contact_patch : ContactPatch or None
        The tyre patch of the influence surfaces (as the identification assumes).
    """

    threshold_sigma: float = THRESHOLD_SIGMA
    smooth_s: float = SMOOTH_S
    hold_s: float = HOLD_S
    baseline_margin_s: float = MARGIN_S
    baseline_block_s: float = BLOCK_S
    pre_s: float = 0.5
    post_s: float = 0.5
    light_gross_n: float = LIGHT_GROSS_N
    track_m: float | None = TRACK_M
    max_axle_spacing_m: float = axles_mod.MAX_AXLE_SPACING_M
    speed_range_m_s: tuple[float, float] = axles_mod.SPEED_RANGE_M_S
    speed_tolerance: float = axles_mod.SPEED_TOLERANCE
    contact_patch: ContactPatch | None = DEFAULT_PATCH


@dataclass(frozen=True)
class WimVehicle:
    """One vehicle of an event.

    Attributes
    ----------
    lane : int
        Index into the installation's lanes.
    lateral_position_m : float
        Its centre line across the deck (m), from the transverse distribution of the responses.
    speed_m_s, acceleration_m_s2 : float
        When the front axle is at x = 0.
    spacings_m : tuple of float
        Between consecutive axles, front to rear (m).
    arrival_s : float
        When the front axle is at x = 0 (s, the record's clock).
    kind : {"truck", "car"}
        ``"car"``: gross-weight estimate below the light threshold; counted, not weighed.
    gross_weight_estimate_n : float
        The static fit's gross weight (N): what decides the kind, not the weighing.
    axle_paths : tuple of AxlePath
        Every axle's x over the event window's samples (vehicle = this vehicle's index in the event).
    kinematics : AxleKinematics
        The motion the paths come from (and the detector hits it used).
    """

    lane: int
    lateral_position_m: float
    speed_m_s: float
    acceleration_m_s2: float
    spacings_m: tuple[float, ...]
    arrival_s: float
    kind: str
    gross_weight_estimate_n: float
    axle_paths: tuple[AxlePath, ...] = field(repr=False)
    kinematics: AxleKinematics = field(repr=False)

    @property
    def n_axles(self) -> int:
        return len(self.spacings_m) + 1

    def to_dict(self) -> dict:
        return {"lane": self.lane, "lateral_position_m": self.lateral_position_m, "speed_m_s": self.speed_m_s,
                "acceleration_m_s2": self.acceleration_m_s2, "n_axles": self.n_axles,
                "axle_spacings_m": list(self.spacings_m), "arrival_s": self.arrival_s, "kind": self.kind,
                "gross_weight_estimate_n": self.gross_weight_estimate_n, "kinematics": self.kinematics.source}


@dataclass(frozen=True)
class Event:
    """Vehicles on the bridge together, and the record while they were.

    Attributes
    ----------
    index : int
        Position in the record's list of events.
    start_s, end_s : float
        The window (s, the record's clock; end exclusive). The bridge is at rest at its start.
    record : StreamRecord
        The window of the baseline-corrected record (its channels are views), with the hits of the
        event's vehicles.
    vehicles : tuple of WimVehicle
        In order of arrival.
    length_m : float
        The span (m): a vehicle is on it from its front axle's arrival at x = 0 to its rear axle's
        exit at x = L.
    warnings : tuple of str
    """

    index: int
    start_s: float
    end_s: float
    record: StreamRecord = field(repr=False)
    vehicles: tuple[WimVehicle, ...]
    length_m: float
    warnings: tuple[str, ...] = ()

    @property
    def time_s(self) -> np.ndarray:
        """The window's sample times (s): the time axis of every vehicle's axle paths."""
        return self.record.time_s()

    @property
    def lanes(self) -> tuple[int, ...]:
        """The lanes loaded during the event."""
        return tuple(sorted({v.lane for v in self.vehicles}))

    @property
    def multiple_presence(self) -> bool:
        """Whether two vehicles were on the span at the same time."""
        spans = sorted((v.arrival_s, v.kinematics.exit_s(self.length_m)) for v in self.vehicles)
        end = -math.inf
        for t_in, t_out in spans:
            if t_in < end:
                return True
            end = max(end, t_out)
        return False

    def paths(self, kinds: Sequence[str] = KINDS) -> list[AxlePath]:
        """The axle paths of the event's vehicles of those kinds, numbered 0.. in that selection."""
        out = []
        for k, v in enumerate(x for x in self.vehicles if x.kind in kinds):
            out += [AxlePath(vehicle=k, axle=p.axle, position_x_m=p.position_x_m, wheel_y_m=p.wheel_y_m)
                    for p in v.axle_paths]
        return out

    def to_dict(self) -> dict:
        return {"index": self.index, "start_s": self.start_s, "end_s": self.end_s, "lanes": list(self.lanes),
                "multiple_presence": self.multiple_presence, "vehicles": [v.to_dict() for v in self.vehicles],
                "warnings": list(self.warnings)}


def _check_record(record: StreamRecord, channels: Sequence[str]) -> None:
    for name in channels:
        bad = np.flatnonzero(~np.isfinite(np.asarray(record.channels[name], dtype=float)))
        if bad.size:
            raise CaseError(f"measurements.{name}", f"sample {int(bad[0])} (t = {record.t0_s + bad[0] * record.dt_s:g} s) "
                            "is not a finite number")


def _merge(windows: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Sample windows merged where they overlap or touch."""
    out: list[list[int]] = []
    for i0, i1 in sorted(windows):
        if out and i0 <= out[-1][1]:
            out[-1][1] = max(out[-1][1], i1)
        else:
            out.append([i0, i1])
    return [(a, b) for a, b in out]


def _window(record: StreamRecord, i0: int, i1: int, hit_rows: np.ndarray) -> StreamRecord:
    return StreamRecord(t0_s=record.t0_s + i0 * record.dt_s, dt_s=record.dt_s,
                        channels={k: np.asarray(v)[i0:i1] for k, v in record.channels.items()},
                        hits=record.hits[np.sort(hit_rows)] if hit_rows.size else record.hits[:0])


def find_vehicles(record: StreamRecord, installation: Installation, model=None,
                  settings: FindSettings = FindSettings()) -> list[Event]:
    """The vehicle events of a continuous record, each with its vehicles (see the module docstring).

    Parameters
    ----------
    record : StreamRecord
        The raw record: offsets and drift are removed here.
    installation : Installation
        Lanes, weigh stations, and where axles come from (detector hits or axle stations).
    model : ModalModel, optional
        The identification model (its influence surfaces and first frequency); default the
        installation's bridge, built (:func:`core.bridge.cache.modal_model`).
    settings : FindSettings

    Returns
    -------
    list of Event
        In time order. Each event's ``record`` is the corrected window; its vehicles carry lane,
        lateral position, speed, acceleration, spacings, arrival, kind and axle paths over the
        window, ready for :func:`core.identify` (``event.paths()``).

    Raises
    ------
    CaseError
        A channel the installation needs is missing or not finite (``measurements.CHANNEL``), a hit
        that is not the installation's (``hits.ROW.lane`` / ``.x_m`` / ``.t_s``).
    """
    if model is None:
        from ..bridge.cache import modal_model

        model = modal_model(installation.bridge)
    weigh = channel_names(record, installation.weigh_stations, installation.response)
    _check_record(record, list(record.channels))
    s = settings
    if installation.kinematics == "detectors":
        axles_mod.check_hits(record.hits, installation)
    baseline = track_baseline(record, weigh, s.threshold_sigma, s.smooth_s, s.hold_s, s.baseline_margin_s,
                              s.baseline_block_s)
    corrected = baseline.remove(record)
    signal, sigma = activity_signal(corrected, weigh, None, s.smooth_s)
    active = stretches(active_mask(signal, sigma, record.dt_s, s.threshold_sigma, s.hold_s))
    dt, n = record.dt_s, record.n_samples
    pre, post = int(round(s.pre_s / dt)), int(round(s.post_s / dt))
    length = float(model.length_m)
    windows = [(max(0, i0 - pre), min(n, i1 + post)) for i0, i1 in active]
    found: list[AxleKinematics] = []
    if installation.kinematics == "detectors":
        found = axles_mod.assign_hits(record.hits, installation, s.speed_range_m_s, s.max_axle_spacing_m,
                                      s.speed_tolerance)
        for kin in found:
            i0 = int(math.floor((kin.arrival_s - record.t0_s) / dt)) - pre
            i1 = int(math.ceil((kin.exit_s(length) - record.t0_s) / dt)) + post
            if i1 > 0 and i0 < n:
                windows.append((max(0, i0), min(n, i1)))
    tables = response_tables(model, [installation.station(x) for x in installation.weigh_stations],
                             installation.response, s.contact_patch)
    events = []
    for i0, i1 in _merge(windows):
        t_lo, t_hi = record.t0_s + i0 * dt, record.t0_s + i1 * dt
        warnings: list[str] = []
        if installation.kinematics == "detectors":
            mine = [k for k in found if k.arrival_s < t_hi and k.exit_s(length) > t_lo]
            if not mine:
                warnings.append("activity on the bridge with no vehicle in the detector hits: not weighed")
        else:
            mine = axles_from_records(_window(corrected, i0, i1, np.zeros(0, int)), installation, model,
                                                s.track_m, s.speed_range_m_s, s.max_axle_spacing_m, s.contact_patch)
            if not mine:
                warnings.append("activity on the bridge in which no axle was found: not weighed")
        rows = np.concatenate([k.hit_index for k in mine if k.hit_index is not None] or [np.zeros(0, int)])
        window = _window(corrected, i0, i1, rows.astype(np.int64))
        vehicles = _vehicles(window, mine, installation, model, tables, weigh, s, warnings)
        events.append(Event(index=len(events), start_s=t_lo, end_s=t_hi, record=window, vehicles=tuple(vehicles),
                            length_m=length, warnings=tuple(warnings)))
    return events


def _vehicles(window: StreamRecord, found: Sequence[AxleKinematics], installation: Installation, model, tables,
              weigh: Sequence[str], s: FindSettings, warnings: list[str]) -> list[WimVehicle]:
    """Lateral position, kind and axle paths of the vehicles of one event window."""
    if not found:
        return []
    time = window.time_s()
    records = np.stack([np.asarray(window.channels[c], dtype=float) for c in weigh], axis=1)
    lanes_y = [lane.y_m for lane in installation.lanes]
    bands = lane_bands(lanes_y, float(model.width_m))
    positions = [k.positions(time) for k in found]
    f1 = float(model.frequencies_hz[0]) if getattr(model, "n_modes", 0) else None
    fit = fit_lateral(records, window.dt_s, tables, positions, [lanes_y[k.lane] for k in found],
                      [bands[k.lane] for k in found], s.track_m, f1)
    out = []
    for iv, (kin, y, loads) in enumerate(zip(found, fit.lateral_position_m, fit.axle_loads_n)):
        y = float(y)
        if model.width_m > 0.0 and installation.lane_of(y) != kin.lane:
            warnings.append(f"vehicle {iv}: its lateral position {y:.2f} m is nearer lane "
                            f"{installation.lane_of(y)} than lane {kin.lane}, where its axles were found")
        wheels = (y,) if not s.track_m else (y - 0.5 * s.track_m, y + 0.5 * s.track_m)
        paths = tuple(AxlePath(vehicle=iv, axle=a, position_x_m=positions[iv][:, a], wheel_y_m=wheels)
                      for a in range(kin.n_axles))
        gross = float(np.sum(loads))
        out.append(WimVehicle(lane=kin.lane, lateral_position_m=y, speed_m_s=float(kin.speed_at(kin.arrival_s)),
                              acceleration_m_s2=kin.acceleration_m_s2,
                              spacings_m=tuple(float(x) for x in kin.spacings_m), arrival_s=kin.arrival_s,
                              kind="car" if gross < s.light_gross_n else "truck", gross_weight_estimate_n=gross,
                              axle_paths=paths, kinematics=kin))
    return out
