"""From a record to the vehicle table: find the vehicles, weigh each event, collect the answer.

:func:`weigh_record` takes a record in memory; :func:`weigh_file` reads a record file (CSV or
HDF5) in overlapping windows so that a long record is weighed in bounded memory. Both return the
dictionary that :func:`core.wim.report.write_wim_outputs` writes as ``vehicles.json``,
``vehicles.csv`` and ``report.md``.

Every vehicle of an event, cars included, is identified together (a car on the span loads the
bridge too: leaving it out would put its weight on the trucks); only trucks are reported as
weighed, cars are counted.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..errors import CaseError
from .events import LIGHT_GROSS_N, Event, FindSettings, find_vehicles
from .installation import Installation
from .record import StreamRecord
from .stiffness_tracking import event_frequency, stiffness_factors
from .weigh import EventVehicle, scaled_weights, weigh_event

#: Default window and overlap (s) of :func:`weigh_file`: an event shorter than half the overlap is
#: always whole in one window and taken from exactly one.
WINDOW_S = 300.0
OVERLAP_S = 30.0
#: The free vibration used to track the stiffness starts this long (s) after the last vehicle's exit;
#: an event is weighed with the median of the frequencies found within this time (s) of it.
TAIL_DELAY_S, TRACK_SPAN_S = 0.05, 150.0


def _vehicle_entry(veh, weights, event_index: int, residual: float, warnings: list[str]) -> dict:
    return {
        "arrival_s": float(veh.arrival_s), "lane": int(veh.lane), "lateral_position_m": float(veh.lateral_position_m),
        "speed_m_s": float(veh.speed_m_s), "acceleration_m_s2": float(veh.acceleration_m_s2),
        "axle_spacings_m": [float(s) for s in veh.spacings_m], "kind": veh.kind, "event": event_index,
        "axle_loads_n": weights.axle_loads_n.tolist(), "axle_load_interval_n": weights.axle_load_interval_n.tolist(),
        "group_loads_n": weights.group_loads_n.tolist(), "group_sizes": [len(g) for g in weights.groups],
        "group_load_interval_n": weights.group_load_interval_n.tolist(),
        "gross_weight_n": float(weights.gross_weight_n),
        "gross_weight_interval_n": [float(v) for v in weights.gross_weight_interval_n],
        "moses_axle_loads_n": weights.moses_axle_loads_n.tolist(),
        "moses_gross_weight_n": float(weights.moses_gross_weight_n),
        "residual_percent": None if not np.isfinite(residual) else float(residual), "warnings": list(warnings),
    }


def weigh_events(events: list[Event], installation: Installation, model, model_uncertainty: float = 0.0,
                 first_index: int = 0, keep_forces: bool = False,
                 progress: Callable[[float], None] | None = None, light_gross_n: float = LIGHT_GROSS_N) -> dict:
    """Weigh found events; returns the partial result (``vehicles``, ``cars``, ``car_list``, ``events``).

    ``keep_forces`` adds each weighed vehicle's time-varying forces (``forces_n``, per axle) and its
    window's time axis to its entry (for plots; not written to ``vehicles.json``).

    A vehicle found as a truck whose weighed gross weight is below ``light_gross_n`` is counted as a
    car after all: the kind was first told from the lateral fit's rough loads, which a heavy truck
    beside a car can lend it; the weighing, every vehicle of the event together, is the better estimate.
    """
    vehicles, cars, event_rows = [], [], []
    tracked = _tracked_factors(events, installation) if installation.tracks_stiffness else None
    for k, ev in enumerate(events):
        index = first_index + k
        trucks = [i for i, v in enumerate(ev.vehicles) if v.kind == "truck"]
        for v in ev.vehicles:
            if v.kind == "car":
                cars.append({"arrival_s": float(v.arrival_s), "lane": int(v.lane), "event": index})
        row = {"index": index, "start_s": float(ev.start_s), "end_s": float(ev.end_s),
               "lanes": sorted({int(v.lane) for v in ev.vehicles}), "vehicles": [],
               "trucks": len(trucks), "cars": len(ev.vehicles) - len(trucks),
               "multiple_presence": len(trucks) > 1, "warnings": list(ev.warnings)}
        if trucks:
            try:
                weighed = weigh_event(model, installation.stations, ev.record,
                                      [EventVehicle(paths=v.axle_paths, axle_spacings_m=v.spacings_m,
                                                     kinematics_from_records=v.kinematics.source == "records")
                                       for v in ev.vehicles],
                                      response=installation.response, weigh_stations=installation.weigh_stations,
                                      accelerometers=installation.accelerometers, model_uncertainty=model_uncertainty)
            except CaseError as exc:  # an event the records cannot resolve: say so, go on with the rest
                row["warnings"].append(f"not weighed: {exc}")
                weighed = None
            if weighed is not None and installation.compensates_temperature:
                # the deck's stiffness at the event's middle, from its measured temperature
                factor = installation.stiffness_factor(0.5 * (ev.start_s + ev.end_s))
                weighed = replace(weighed, vehicles=[scaled_weights(w, factor) for w in weighed.vehicles])
                row.update(deck_temperature_c=installation.deck_temperature_at(0.5 * (ev.start_s + ev.end_s)),
                           stiffness_factor=factor)
            if weighed is not None and installation.tracks_stiffness:
                factor, n_tails = tracked[k]
                if factor is None:
                    row["warnings"].append(f"no free vibration long enough within {TRACK_SPAN_S:g} s to track the "
                                           "deck's stiffness: weighed as calibrated")
                else:
                    weighed = replace(weighed, vehicles=[scaled_weights(w, factor) for w in weighed.vehicles])
                    row.update(stiffness_factor=factor, stiffness_tails=n_tails)
            if weighed is not None:
                row["residual_percent"] = weighed.residual_percent
                light = [i for i in trucks if weighed.vehicles[i].gross_weight_n < light_gross_n]
                for i in light:
                    v = ev.vehicles[i]
                    cars.append({"arrival_s": float(v.arrival_s), "lane": int(v.lane), "event": index})
                trucks = [i for i in trucks if i not in light]
                row.update(trucks=len(trucks), cars=len(ev.vehicles) - len(trucks), multiple_presence=len(trucks) > 1)
                for i in trucks:
                    row["vehicles"].append(len(vehicles))
                    entry = _vehicle_entry(ev.vehicles[i], weighed.vehicles[i], index, weighed.residual_percent,
                                           list(ev.warnings) + weighed.warnings)
                    if keep_forces:
                        entry["forces_n"] = weighed.vehicles[i].forces_n
                        entry["time_s"] = weighed.time_s
                    vehicles.append(entry)
        event_rows.append(row)
        if progress is not None:
            progress((k + 1) / max(len(events), 1))
    return {"vehicles": vehicles, "cars": len(cars), "car_list": cars, "events": event_rows}


def _tracked_factors(events: list[Event], installation: Installation) -> list[tuple[float | None, int]]:
    """Each event's stiffness over the calibrated one, from the free vibration of the events within
    :data:`TRACK_SPAN_S` of it (the median of their first frequencies,
    :mod:`core.wim.stiffness_tracking`), and how many tails gave one."""
    f_ref = installation.reference_frequency_hz
    times, estimates = [], []
    for ev in events:
        if ev.vehicles:
            tail = max(v.kinematics.exit_s(ev.length_m) for v in ev.vehicles) + TAIL_DELAY_S
            f = event_frequency(ev.record, installation.accelerometers, tail, f_ref)
            if f is not None:
                times.append(0.5 * (ev.start_s + ev.end_s))
                estimates.append(f)
    times_a, out = np.asarray(times), []
    for ev in events:
        near = [f for t, f in zip(times_a, estimates) if abs(t - 0.5 * (ev.start_s + ev.end_s)) <= TRACK_SPAN_S]
        out.append((stiffness_factors(near, f_ref), len(near)))
    return out


def _model(installation: Installation, model):
    if model is not None:
        return model
    from ..bridge.cache import modal_model

    return modal_model(installation.bridge)


def weigh_record(record: StreamRecord, installation: Installation, model=None,
                 settings: FindSettings = FindSettings(), model_uncertainty: float = 0.0,
                 model_label: str = "the installation's bridge model", keep_forces: bool = False,
                 progress: Callable[[float], None] | None = None) -> dict:
    """Find and weigh every vehicle of a record held in memory (see the module docstring)."""
    model = _model(installation, model)
    events = find_vehicles(record, installation, model, settings)
    out = weigh_events(events, installation, model, model_uncertainty, keep_forces=keep_forces, progress=progress,
                       light_gross_n=settings.light_gross_n)
    out.update(record={"start_s": float(record.t0_s), "duration_s": float(record.duration_s),
                       "channels": sorted(record.channels)},
               kinematics=installation.kinematics, model=model_label, **_compensation(installation))
    return out


def _compensation(installation: Installation) -> dict:
    """The result's note of the temperature compensation (nothing when there is none)."""
    if installation.tracks_stiffness:
        return {"stiffness_tracking": {"reference_frequency_hz": installation.reference_frequency_hz}}
    if not installation.compensates_temperature:
        return {}
    return {"temperature_compensation": {"stiffness_per_kelvin": installation.stiffness_per_kelvin,
                                         "reference_c": installation.reference_temperature_c}}


def weigh_file(path, installation: Installation, model=None, settings: FindSettings = FindSettings(),
               model_uncertainty: float = 0.0, model_label: str = "the installation's bridge model",
               window_s: float = WINDOW_S, overlap_s: float = OVERLAP_S, keep_forces: bool = False,
               progress: Callable[[float], None] | None = None) -> dict:
    """Find and weigh every vehicle of a record file, window by window (bounded memory);
    ``progress`` is called with the seconds of record weighed so far; ``keep_forces`` as in
    :func:`weigh_events` (the forces of every weighed vehicle are then held until the end).

    Windows of ``window_s`` overlap by ``overlap_s``; each event is taken from the window in whose
    own part (the window less half the overlap at each inner edge) it starts, so no event is
    counted twice, and one longer than half the overlap is reported with a warning (it may have
    been cut).

    The windows are weighed independently of each other: :func:`weigh_windows` weighs a range of
    them (on another process, say) and :func:`merge_windows` joins the ranges into this function's
    result, the same to the last bit.
    """
    part = weigh_windows(path, installation, model, settings, model_uncertainty, window_s, overlap_s, keep_forces,
                         progress=progress)
    return merge_windows([part], installation, model_label)


def weigh_windows(path, installation: Installation, model=None, settings: FindSettings = FindSettings(),
                  model_uncertainty: float = 0.0, window_s: float = WINDOW_S, overlap_s: float = OVERLAP_S,
                  keep_forces: bool = False, first: int = 0, stop: int | None = None,
                  progress: Callable[[float], None] | None = None) -> dict:
    """Weigh windows ``first`` .. ``stop - 1`` (None: to the record's end) of :func:`weigh_file`'s windows.

    A window's events depend only on the window and on whether it is the record's first or last
    (which sets its own part), so ranges of windows can be weighed anywhere, in any order. The
    windows before ``first`` are read and skipped. ``progress`` is called with the seconds of record
    weighed so far (counted from the range's first window). Returns the range for
    :func:`merge_windows`: its windows' partial results (events numbered from 0 in each window),
    ``start_s`` (the record's), ``end_s`` (of the range's last window; None when the record ended
    before ``first``), ``n_windows`` weighed and ``last`` (whether the record ends in this range).
    """
    from .formats import iter_windows

    model = _model(installation, model)
    windows = iter_windows(path, window_s, overlap_s, installation)
    parts, start, end, k, last = [], None, None, 0, True
    try:
        current = next(windows, None)
        while current is not None:
            start = current.t0_s if start is None else start
            if stop is not None and k >= stop:
                last = False
                break
            following = next(windows, None)
            if k >= first:
                end = current.t0_s + current.duration_s
                parts.append(_weigh_window(current, start, following is not None, installation, model, settings,
                                           model_uncertainty, overlap_s, keep_forces))
                if progress is not None:
                    progress(end - parts[0]["t0_s"])
            current, k = following, k + 1
    finally:
        windows.close()
    return {"windows": parts, "start_s": start, "end_s": end, "n_windows": len(parts), "last": last}


def _weigh_window(current, start: float, followed: bool, installation, model, settings, model_uncertainty,
                  overlap_s, keep_forces) -> dict:
    """One window's own events weighed (events numbered from 0)."""
    end = current.t0_s + current.duration_s
    own_lo = current.t0_s + (0.5 * overlap_s if current.t0_s > start else 0.0)
    own_hi = end - 0.5 * overlap_s if followed else np.inf
    events = [ev if ev.end_s - ev.start_s <= 0.5 * overlap_s else replace(ev, warnings=ev.warnings + (
                  (f"this event lasts {ev.end_s - ev.start_s:.1f} s, longer than half the windows' overlap "
                   f"({overlap_s:g} s): it may have been cut at a window's edge"),))
              for ev in find_vehicles(current, installation, model, settings) if own_lo <= ev.start_s < own_hi]
    part = weigh_events(events, installation, model, model_uncertainty, keep_forces=keep_forces,
                        light_gross_n=settings.light_gross_n)
    part["t0_s"] = float(current.t0_s)
    return part


def merge_windows(ranges: list[dict], installation: Installation,
                  model_label: str = "the installation's bridge model") -> dict:
    """:func:`weigh_file`'s result from the :func:`weigh_windows` ranges that cover the record, in
    window order: events and vehicles numbered through, the record's start and length."""
    out = {"vehicles": [], "cars": 0, "car_list": [], "events": []}
    start = end = None
    for piece in ranges:
        start = piece["start_s"] if start is None else start
        for part in piece["windows"]:
            events0, vehicles0 = len(out["events"]), len(out["vehicles"])
            for row in part["events"]:
                out["events"].append({**row, "index": row["index"] + events0,
                                      "vehicles": [i + vehicles0 for i in row["vehicles"]]})
            out["vehicles"] += [{**v, "event": v["event"] + events0} for v in part["vehicles"]]
            out["car_list"] += [{**c, "event": c["event"] + events0} for c in part["car_list"]]
            out["cars"] += part["cars"]
        end = piece["end_s"] if piece["end_s"] is not None else end
    if start is None or end is None:
        raise CaseError("measurements", "the record holds no samples")
    out.update(record={"start_s": float(start), "duration_s": float(end - start)},
               kinematics=installation.kinematics, model=model_label, **_compensation(installation))
    return out

