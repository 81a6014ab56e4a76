"""Where each axle is and when it is on the span: the one home of the axle kinematics.

A vehicle moves along +x with a constant acceleration from ``start_position_m`` (its front axle at
t = 0) and never reverses (:class:`~core.vehicles.vehicle.Vehicle`); axle ``a`` rides ``offset_a`` metres
behind the front axle. Everything here follows from those two facts, so the solver (how long to
simulate), the identification (which axles are loaded, how many at once) and the field workflow
(whether records cover a crossing at all) share one answer.

Two regions of the deck's x axis are distinguished:

* the **deck** ``0 ≤ x ≤ L`` (closed): where a wheel load acts on the bridge model;
* the **span** ``0 < x < L`` (open): where an axle load produces a response. A load exactly over a
  support goes into the support and no station sees it, so the identification counts an axle as
  present only on the span (:func:`on_span`).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import CaseError
from .vehicle import LinearVehicle, Vehicle

__all__ = ["AxlePath", "axle_paths", "axle_entry_exit_s", "crossing_duration_s", "max_axles_on_span",
           "on_span", "span_interval_s"]


@dataclass(frozen=True)
class AxlePath:
    """Where an axle is over time (known to a B-WIM installation: speed, lane, entry, spacing).

    Attributes
    ----------
    vehicle, axle : int
        Vehicle index in the case, and axle number within the vehicle (0 = front).
    position_x_m : ndarray (n_t,)
        x of the axle at each record sample (m).
    wheel_y_m : tuple of float
        Lateral position of each wheel (m): one, or two for an axle with a track; the axle load is
        shared equally between them.
    """

    vehicle: int
    axle: int
    position_x_m: np.ndarray
    wheel_y_m: tuple[float, ...]


def _offsets(vehicle: Vehicle, model: LinearVehicle | None = None) -> np.ndarray:
    return (model or vehicle.linear_model()).axle_offsets_m


def axle_paths(vehicles: Sequence[Vehicle], time_s: np.ndarray) -> list[AxlePath]:
    """Every axle's path over ``time_s``, vehicle by vehicle, front axle first.

    Parameters
    ----------
    vehicles : sequence of Vehicle
    time_s : ndarray (n_t,)
        Sample times (s), t = 0 being when each front axle is at its ``start_position_m``.
    """
    paths = []
    for iv, veh in enumerate(vehicles):
        wheels = veh.wheel_y_m()
        front = veh.front_position_m(time_s)
        for a, off in enumerate(_offsets(veh)):
            paths.append(AxlePath(vehicle=iv, axle=a, position_x_m=front - off, wheel_y_m=wheels))
    return paths


def on_span(position_x_m, length_m: float) -> np.ndarray:
    """Boolean mask of the axle positions on the span, ``0 < x < L`` (see the module docstring)."""
    x = np.asarray(position_x_m, dtype=float)
    return (x > 0.0) & (x < length_m)


def axle_entry_exit_s(vehicle: Vehicle, offset_m: float, length_m: float) -> tuple[float, float]:
    """When the axle ``offset_m`` behind the front axle reaches x = 0 and x = L (s).

    A time is 0 when the axle is already past that point at t = 0, and ``inf`` when the vehicle
    stops before reaching it.
    """
    x0 = vehicle.start_position_m - float(offset_m)
    return vehicle.time_to_travel(-x0), vehicle.time_to_travel(length_m - x0)


def crossing_duration_s(vehicles: Sequence[Vehicle], length_m: float,
                        models: Sequence[LinearVehicle] | None = None) -> float:
    """Time (s) until the last axle of every vehicle has left the deck (x > L).

    ``models`` are the vehicles' linear forms when the caller has them already.

    Raises
    ------
    CaseError
        A vehicle that starts beyond the bridge, or one that stops on it.
    """
    end = 0.0
    for i, veh in enumerate(vehicles):
        rear = float(_offsets(veh, None if models is None else models[i])[-1])
        rear_start = veh.start_position_m - rear
        if rear_start >= length_m:
            raise CaseError(f"vehicles.{i}.start_position",
                            f"the vehicle starts beyond the bridge (rear axle at x = {rear_start:g} m "
                            f"≥ length {length_m:g} m) and never crosses it")
        t = axle_entry_exit_s(veh, rear, length_m)[1]
        if not math.isfinite(t):
            raise CaseError(f"vehicles.{i}.acceleration",
                            "the vehicle stops before its last axle has left the bridge")
        end = max(end, t)
    return end


def max_axles_on_span(vehicles: Sequence[Vehicle], length_m: float) -> int:
    """Most axles on the span (0 < x < L) at the same time during a crossing.

    Counted from each axle's entry and exit times, so it costs nothing however fine the time step.
    """
    events = []
    for veh in vehicles:
        for off in _offsets(veh):
            if veh.start_position_m - float(off) >= length_m:
                continue
            t_in, t_out = axle_entry_exit_s(veh, off, length_m)
            if t_in < t_out:
                events += [(t_in, 1), (t_out, -1)]
    count = best = 0
    for _, step in sorted(events):  # at a tie the exit (−1) sorts first: the span is open
        count += step
        best = max(best, count)
    return best


def span_interval_s(vehicle: Vehicle, length_m: float) -> tuple[float, float] | None:
    """From the front axle's entry to the rear axle's exit (s): when some axle is on the span.

    None when the vehicle never is (it starts beyond the bridge or stops before reaching it).
    """
    offsets = _offsets(vehicle)
    rear = float(np.max(offsets, initial=0.0))
    if vehicle.start_position_m - rear >= length_m:
        return None
    t_in = axle_entry_exit_s(vehicle, 0.0, length_m)[0]
    if not np.isfinite(t_in):
        return None
    return t_in, axle_entry_exit_s(vehicle, rear, length_m)[1]
