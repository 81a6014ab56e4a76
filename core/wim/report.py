"""The answer a user wants from a record: the vehicle table and the traffic report.

:func:`write_wim_outputs` writes ``vehicles.json`` (schema ``axleload.wim/1``), ``vehicles.csv`` and
``report.md`` from a weighing result (:func:`core.wim.pipeline.weigh_record`'s dictionary):

* ``vehicles``: one entry per weighed truck, ``arrival_s`` (when its front axle is at x = 0 on
  the record's clock), ``lane`` (index into the installation's lanes), ``lateral_position_m``,
  ``speed_m_s``, ``axle_spacings_m``, ``axle_loads_n`` and ``axle_load_interval_n`` (95 %,
  ``[low, high]`` per axle), ``group_loads_n`` (tandems and tridems summed, single axles alone) with
  ``group_load_interval_n`` and ``group_sizes`` (axles per group),
  ``gross_weight_n`` and ``gross_weight_interval_n``, ``kind``, ``event`` (index into
  ``events``), ``residual_percent`` (the event's fit) and ``warnings``;
* ``cars``: how many light vehicles were counted and not weighed;
* ``events``: each event's window, lanes, vehicles and whether several were on the span at once.

The report gives flow per lane and hour, the speed distribution, the gross-weight histogram, the
axle and group load spectra, the vehicles above legal limits (:class:`LegalLimits`, configurable),
the multiple-presence events and the warnings.
"""
from __future__ import annotations

import csv
import io
import json
import math
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..fileio import atomic_write

WIM_SCHEMA = "axleload.wim/1"
KN = 1e3


@dataclass(frozen=True)
class LegalLimits:
    """Legal limits the report checks (N); the defaults are the EU's (Directive 96/53/EC as
    amended): 11.5 t on a single (driving) axle, 19 t on a tandem, 24 t on a tridem, 40 t gross."""

    single_axle_n: float = 115e3
    tandem_n: float = 190e3
    tridem_n: float = 240e3
    gross_n: float = 400e3

    def group_limit(self, size: int) -> float:
        return {1: self.single_axle_n, 2: self.tandem_n}.get(size, self.tridem_n)


def _round(values, digits: int = 1):
    if isinstance(values, (list, tuple, np.ndarray)):
        return [_round(v, digits) for v in values]
    return None if values is None or not math.isfinite(values) else round(float(values), digits)


def overloads(vehicle: dict, limits: LegalLimits) -> list[str]:
    """What a vehicle exceeds, in words (empty: nothing)."""
    out = []
    if vehicle["gross_weight_n"] > limits.gross_n:
        out.append(f"gross {vehicle['gross_weight_n'] / KN:.1f} kN > {limits.gross_n / KN:g} kN")
    for size, load in zip(vehicle.get("group_sizes", []), vehicle["group_loads_n"]):
        limit = limits.group_limit(size)
        if load > limit:
            what = {1: "axle", 2: "tandem"}.get(size, "tridem")
            out.append(f"{what} {load / KN:.1f} kN > {limit / KN:g} kN")
    return out


def vehicles_csv(result: dict) -> str:
    """The vehicle table as CSV (one row per weighed vehicle; loads in kN, lists joined by ';')."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["arrival_s", "lane", "lateral_position_m", "speed_m_s", "kind", "axles", "axle_spacings_m",
                "axle_loads_kn", "axle_load_low_kn", "axle_load_high_kn", "group_loads_kn", "gross_weight_kn",
                "gross_low_kn", "gross_high_kn", "event", "residual_percent", "warnings"])

    def joined(values, scale=1.0):
        return ";".join(f"{v / scale:.2f}" for v in values)

    for v in result["vehicles"]:
        iv = np.asarray(v["axle_load_interval_n"], dtype=float).reshape(-1, 2)
        w.writerow([f"{v['arrival_s']:.3f}", v["lane"], f"{v['lateral_position_m']:.2f}", f"{v['speed_m_s']:.2f}",
                    v["kind"], len(v["axle_loads_n"]), joined(v["axle_spacings_m"]), joined(v["axle_loads_n"], KN),
                    joined(iv[:, 0], KN), joined(iv[:, 1], KN), joined(v["group_loads_n"], KN),
                    f"{v['gross_weight_n'] / KN:.2f}", f"{v['gross_weight_interval_n'][0] / KN:.2f}",
                    f"{v['gross_weight_interval_n'][1] / KN:.2f}", v["event"],
                    "" if v["residual_percent"] is None else f"{v['residual_percent']:.2f}",
                    " | ".join(v["warnings"])])
    return buf.getvalue()


def _histogram(values, edges, unit: str, label: str) -> list[str]:
    if not len(values):
        return [f"No {label}."]
    counts, _ = np.histogram(values, bins=edges)
    below, above = int(np.sum(np.asarray(values) < edges[0])), int(np.sum(np.asarray(values) >= edges[-1]))
    lines = [f"| {label} ({unit}) | count |", "|---|---|"]
    if below:
        lines.append(f"| < {edges[0]:g} | {below} |")
    lines += [f"| {lo:g}–{hi:g} | {c} |" for lo, hi, c in zip(edges[:-1], edges[1:], counts) if c]
    if above:
        lines.append(f"| ≥ {edges[-1]:g} | {above} |")
    return lines


def report_markdown(result: dict, limits: LegalLimits = LegalLimits()) -> str:
    """The traffic report (markdown) of a weighing result."""
    vehicles = result["vehicles"]
    rec = result.get("record", {})
    start = float(rec.get("start_s", 0.0))
    lines = ["# Traffic report", ""]
    lines.append(f"Record: {rec.get('duration_s', 0.0):.0f} s from t = {start:g} s; "
                 f"{len(vehicles)} truck(s) weighed, {result.get('cars', 0)} car(s) counted, "
                 f"{len(result.get('events', []))} event(s). Kinematics from {result.get('kinematics', '?')}; "
                 f"identification model: {result.get('model', '?')}.")
    lines += ["", "## Flow per lane and hour", ""]
    hours = Counter((v["lane"], int((v["arrival_s"] - start) // 3600)) for v in vehicles)
    cars = Counter((c["lane"], int((c["arrival_s"] - start) // 3600)) for c in result.get("car_list", []))
    keys = sorted(set(hours) | set(cars))
    if keys:
        lines += ["| lane | hour | trucks | cars |", "|---|---|---|---|"]
        lines += [f"| {lane} | {h} | {hours.get((lane, h), 0)} | {cars.get((lane, h), 0)} |" for lane, h in keys]
    else:
        lines.append("No vehicle.")
    lines += ["", "## Speed", ""]
    lines += _histogram([v["speed_m_s"] for v in vehicles], np.arange(0.0, 42.0, 2.0), "m/s", "speed")
    lines += ["", "## Gross vehicle weight", ""]
    lines += _histogram([v["gross_weight_n"] / KN for v in vehicles], np.arange(0.0, 650.0, 50.0), "kN",
                        "gross weight")
    lines += ["", "## Axle load spectrum", ""]
    lines += _histogram([a / KN for v in vehicles for a in v["axle_loads_n"]], np.arange(0.0, 210.0, 10.0), "kN",
                        "axle load")
    lines += ["", "## Group load spectrum (tandems and tridems)", ""]
    lines += _histogram([g / KN for v in vehicles for g, n in zip(v["group_loads_n"], v.get("group_sizes", []))
                         if n > 1], np.arange(0.0, 420.0, 20.0), "kN", "group load")
    lines += ["", "## Above the legal limits", "",
              f"Limits: single axle {limits.single_axle_n / KN:g} kN, tandem {limits.tandem_n / KN:g} kN, tridem "
              f"{limits.tridem_n / KN:g} kN, gross {limits.gross_n / KN:g} kN (configurable).", ""]
    over = [(i, v, overloads(v, limits)) for i, v in enumerate(vehicles)]
    over = [o for o in over if o[2]]
    if over:
        lines += ["| vehicle | arrival (s) | lane | what |", "|---|---|---|---|"]
        lines += [f"| {i} | {v['arrival_s']:.2f} | {v['lane']} | {'; '.join(what)} |" for i, v, what in over]
    else:
        lines.append("None.")
    multi = [e for e in result.get("events", []) if e.get("multiple_presence")]
    lines += ["", "## Multiple presence", "", f"{len(multi)} event(s) with more than one truck on the span."]
    if multi:
        lines += ["", "| event | start (s) | end (s) | lanes | trucks |", "|---|---|---|---|---|"]
        lines += [f"| {e['index']} | {e['start_s']:.2f} | {e['end_s']:.2f} | {', '.join(map(str, e['lanes']))} | "
                  f"{len(e['vehicles'])} |" for e in multi]
    warned = [(i, v) for i, v in enumerate(vehicles) if v["warnings"]]
    lines += ["", "## Warnings", "", f"{len(warned)} vehicle(s) with warnings."]
    for i, v in warned[:50]:
        lines.append(f"- vehicle {i} (t = {v['arrival_s']:.2f} s): " + " ".join(v["warnings"]))
    if len(warned) > 50:
        lines.append(f"- … and {len(warned) - 50} more (vehicles.json lists them all)")
    lines.append("")
    return "\n".join(lines)


def to_json(result: dict) -> dict:
    """The ``vehicles.json`` document (schema ``axleload.wim/1``): numbers rounded to what they mean."""
    vehicles = []
    for v in result["vehicles"]:
        vehicles.append({
            "arrival_s": _round(v["arrival_s"], 3), "lane": int(v["lane"]),
            "lateral_position_m": _round(v["lateral_position_m"], 3), "speed_m_s": _round(v["speed_m_s"], 3),
            "axle_spacings_m": _round(v["axle_spacings_m"], 3), "axle_loads_n": _round(v["axle_loads_n"]),
            "axle_load_interval_n": _round(v["axle_load_interval_n"]), "group_loads_n": _round(v["group_loads_n"]),
            "group_load_interval_n": _round(v.get("group_load_interval_n")), "group_sizes": v.get("group_sizes"),
            "gross_weight_n": _round(v["gross_weight_n"]),
            "gross_weight_interval_n": _round(v["gross_weight_interval_n"]), "kind": v["kind"],
            "event": int(v["event"]), "residual_percent": _round(v["residual_percent"], 3),
            "warnings": list(v["warnings"]),
            "moses_gross_weight_n": _round(v.get("moses_gross_weight_n")),
        })
    doc = {"schema": WIM_SCHEMA, "vehicles": vehicles, "cars": int(result.get("cars", 0)),
           "events": result.get("events", []), "record": result.get("record", {}),
           "kinematics": result.get("kinematics"), "model": result.get("model")}
    # How the weights were corrected for the deck's stiffness, when they were (absent otherwise: the same bytes).
    doc.update({key: result[key] for key in ("temperature_compensation", "stiffness_tracking") if key in result})
    return doc


def write_wim_outputs(result: dict, out_dir, limits: LegalLimits = LegalLimits()) -> list[Path]:
    """Write ``vehicles.json``, ``vehicles.csv`` and ``report.md`` into ``out_dir`` (each atomically)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = {"vehicles.json": json.dumps(to_json(result), indent=1) + "\n", "vehicles.csv": vehicles_csv(result),
             "report.md": report_markdown(result, limits)}
    paths = []
    for name, text in files.items():
        path = out / name
        atomic_write(path, lambda fh, text=text: fh.write(text.encode()))
        paths.append(path)
    return paths
