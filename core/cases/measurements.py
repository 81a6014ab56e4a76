"""Measured records as CSV, and identification from them (what a field installation does).

Format (``docs/measurements-format.md``): comment lines start with ``#``; the first other line is
the header, ``time`` (s) then one column per channel named ``STATION.CHANNEL`` with an optional
unit in brackets, e.g. ``S5.deflection [m]``. Channels: ``deflection`` (m, downward positive),
``strain`` (bottom fibre, tension positive, dimensionless), ``acceleration`` (m/s², downward
positive). A unit in brackets is checked: the SI unit, or one of a few others that are converted
(:data:`UNITS`). The time step must be uniform (the whole-crossing method differences in time).
"""
from __future__ import annotations

import csv
import io
import logging
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import CaseError
from ..identification import IdentificationSettings, Measurements, identify, measurements_from_simulation
from ..identification.layout import check_before_run
from ..vehicles.kinematics import axle_paths, on_span, span_interval_s
from ..simulation.results import SimulationResult
from ..responses.stations import check_layout

log = logging.getLogger(__name__)

CHANNELS = {"deflection": "m", "strain": "-", "acceleration": "m/s2"}
#: Units accepted in a header's brackets, per column kind, with the factor to the SI unit.
#: The first entry of each is the SI unit; a column without brackets is taken in it.
UNITS = {
    "time": {"s": 1.0},
    "deflection": {"m": 1.0, "mm": 1e-3, "µm": 1e-6, "um": 1e-6},
    "strain": {"-": 1.0, "": 1.0, "1": 1.0, "m/m": 1.0, "µε": 1e-6, "ue": 1e-6, "microstrain": 1e-6},
    "acceleration": {"m/s2": 1.0, "m/s^2": 1.0, "m/s²": 1.0, "g": 9.80665},
}
_HEADER = re.compile(r"^\s*([^.\[\]]+)\.(deflection|strain|acceleration)\s*(?:\[([^\]]*)\])?\s*$")
_TIME_HEADER = re.compile(r"^\s*time\s*(?:\[([^\]]*)\])?\s*$")


@dataclass(frozen=True)
class Records:
    """Measured channels on one time axis: ``channels[(station, channel)]`` → (n_t,).

    ``hits`` are the axle detectors' hit times, one :class:`~core.field.detectors.DetectorHits` per vehicle
    (``# hit,VEHICLE,AXLE,X_M,TIME_S`` lines in the CSV).
    """

    time_s: np.ndarray
    channels: Mapping[tuple[str, str], np.ndarray]
    hits: tuple = ()

    def measurements(self, settings: IdentificationSettings) -> Measurements:
        """The channels an identification needs, checked to exist."""
        responses = {}
        for name in settings.stations:
            key = (name, settings.response)
            if key not in self.channels:
                raise CaseError("measurements", f"no column {name}.{settings.response} for station {name!r}")
            responses[name] = self.channels[key]
        accelerations = {}
        for name in settings.accelerometers:
            key = (name, "acceleration")
            if key not in self.channels:
                raise CaseError("measurements", f"no column {name}.acceleration for accelerometer {name!r}")
            accelerations[name] = self.channels[key]
        return Measurements(time_s=self.time_s, responses=responses, accelerations=accelerations)


def _unit_factor(column: str, kind: str, unit: str | None) -> float:
    """The factor from a header's unit to the SI unit of ``kind``; refuses any other unit."""
    if unit is None:
        return 1.0
    known = UNITS[kind]
    key = unit.strip().replace("\u03bc", "\u00b5")  # Greek mu → micro sign
    if key not in known:
        accepted = ", ".join(f"[{u}]" for u in known)
        raise CaseError("measurements", f"column {column!r}: unit [{unit}] is not accepted for {kind}; "
                        f"expected [{next(iter(known))}] (accepted: {accepted})")
    return known[key]


def _text_lines(source) -> list[str]:
    if isinstance(source, (str, Path)):
        try:
            text = Path(source).read_bytes().decode("utf-8")
        except OSError as exc:
            raise CaseError("measurements", f"cannot read {source}: {exc.strerror}") from None
        except UnicodeDecodeError as exc:
            raise CaseError("measurements", f"{source} is not UTF-8 text (byte {exc.start})") from None
    else:
        text = source.read()
    text = text.removeprefix("\ufeff")  # a byte-order mark, as some spreadsheets write
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


#: A cell as the format has it: an ASCII decimal number (``-1.5e-3``), or nan/inf (refused as not finite
#: by :func:`check_finite`); Python's ``float`` also reads full-width digits and ``1_000``, which are not.
_NUMBER = re.compile(r"\s*[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|(?i:nan|inf|infinity))\s*")


def _is_number(text: str) -> bool:
    return _NUMBER.fullmatch(text) is not None


def read_records(source: str | Path | io.TextIOBase) -> Records:
    """Read a measurements CSV (path or open text file); errors name the column or row.

    Rows are numbered as the lines of the file (from 1, comment and blank lines included). Values
    are converted to SI units from the units in the header (:data:`UNITS`).
    """
    lines = _text_lines(source)
    hits = _read_hits(lines)
    rows = [(n, row) for n, line in enumerate(lines, start=1)
            if line.strip() and not line.startswith("#") for row in csv.reader([line])]
    if len(rows) < 4:
        raise CaseError("measurements", "needs a header and at least 3 rows of data")
    header = [h.strip() for h in rows[0][1]]
    keys, factors = parse_header(header)
    data, line_of = parse_rows(rows[1:], header)
    check_finite(data, line_of, header, rows[1:])
    data *= np.asarray(factors)
    time = data[:, 0]
    check_time(time, line_of)
    return Records(time_s=time, channels={k: data[:, j + 1] for j, k in enumerate(keys)}, hits=hits)


def parse_header(header: Sequence[str]) -> tuple[list[tuple[str, str]], list[float]]:
    """The channels ``(station, channel)`` of a header row (``time`` first) and each column's factor to SI."""
    time_match = _TIME_HEADER.match(header[0]) if header else None
    if not time_match:
        raise CaseError("measurements", "the first column must be 'time' (s)")
    factors = [_unit_factor(header[0], "time", time_match.group(1))]
    keys = []
    for h in header[1:]:
        m = _HEADER.match(h)
        if not m:
            raise CaseError("measurements", f"column {h!r}: expected STATION.deflection, STATION.strain or "
                            "STATION.acceleration (optional unit in brackets)")
        key = (m.group(1).strip(), m.group(2))
        if key in keys:
            raise CaseError("measurements", f"duplicate column {key[0]}.{key[1]}")
        keys.append(key)
        factors.append(_unit_factor(h, m.group(2), m.group(3)))
    return keys, factors


def parse_rows(rows: Sequence[tuple[int, list[str]]], header: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """Data rows ``(line number, values)`` as numbers (n_rows, n_columns) and their line numbers;
    a row of the wrong length or with a value that is no number is refused naming its line."""
    data = np.empty((len(rows), len(header)))
    line_of = np.array([n for n, _ in rows], dtype=np.int64)
    for i, (n, row) in enumerate(rows):
        if len(row) != len(header):
            raise CaseError("measurements", f"row {n}: {len(row)} values, the header has {len(header)}")
        try:
            if not all(v.isascii() and "_" not in v for v in row):  # (fast: the strict look only when needed)
                raise ValueError
            data[i] = [float(v) for v in row]
        except ValueError:
            j = next(j for j, v in enumerate(row) if not _is_number(v))
            raise CaseError("measurements", f"row {n}: not a number in column {header[j]!r}: "
                            f"{row[j].strip()[:40]!r} (ASCII decimal numbers only)") from None
    check_normal(data, line_of, header, rows)
    return data, line_of


def check_normal(data: np.ndarray, line_of: np.ndarray, header: Sequence[str],
                 rows: Sequence[tuple[int, list[str]]]) -> None:
    """Refuse subnormal values (0 < |x| < 2.2e-308: no sensor records them, and they turn into
    infinities when divided), naming the first row and column."""
    tiny = np.argwhere((data != 0) & (np.abs(data) < np.finfo(float).tiny))
    if tiny.size:
        i, j = tiny[0]
        raise CaseError("measurements", f"row {line_of[i]}: column {header[j]!r}: {rows[i][1][j].strip()[:40]} is a "
                        f"subnormal number; use 0 or a magnitude of at least {np.finfo(float).tiny:.4g}")


def check_finite(data: np.ndarray, line_of: np.ndarray, header: Sequence[str],
                 rows: Sequence[tuple[int, list[str]]]) -> None:
    """Refuse NaN and infinities, naming the first row and column (``rows`` as :func:`parse_rows` had them)."""
    bad = np.argwhere(~np.isfinite(data))
    if bad.size:
        i, j = bad[0]
        raise CaseError("measurements", f"row {line_of[i]}: values must be finite numbers "
                        f"(column {header[j]!r}: {rows[i][1][j].strip()!r})")


def check_time(time: np.ndarray, line_of: np.ndarray, step: float | None = None) -> None:
    """Refuse a time column that does not increase strictly with a uniform step, naming the row.

    The step is the mean step of ``time`` unless ``step`` is given (a file read in parts: its
    first step); each step may differ from it by 1e-6 of it plus 1e-9 s.
    """
    dt = np.diff(time)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        i = bad[0] + 1
        raise CaseError("measurements", f"row {line_of[i]}: time must increase strictly "
                        f"(t = {time[i]:g} s after {time[i - 1]:g} s)")
    if not dt.size:
        return
    ref = dt.mean() if step is None else step
    first = dt[0] if step is None else step
    tol = 1e-6 * ref + 1e-9
    if np.any(np.abs(dt - ref) > tol):
        # Name the first row whose step differs from the first step (a gap or a jitter).
        differ = np.flatnonzero(np.abs(dt - first) > tol)
        i = (differ[0] if differ.size else int(np.argmax(np.abs(dt - ref)))) + 1
        raise CaseError("measurements", f"row {line_of[i]}: the time step must be uniform (step "
                        f"{dt[i - 1]:g} s here, {first:g} s at the start); resample the records first")


#: A detector hit in a measurements file: ``# hit,VEHICLE,AXLE,X_M,TIME_S``.
HIT_PREFIX = "# hit,"


def _read_hits(lines: Sequence[str]) -> tuple:
    """Detector hits from ``# hit,`` comment lines, grouped per vehicle (vehicles numbered from 0)."""
    from ..field.detectors import DetectorHits

    found: dict[int, list[tuple[int, float, float]]] = {}
    for n, line in enumerate(lines, start=1):
        if not line.startswith(HIT_PREFIX):
            continue
        parts = [p.strip() for p in line[len(HIT_PREFIX):].split(",")]
        if len(parts) == 3:
            raise CaseError("measurements", f"row {n}: '# hit,LANE,X_M,TIME_S' is an unlabelled hit of a continuous "
                            "record (axleload wim weighs those); here each hit names its vehicle and axle: "
                            "'# hit,VEHICLE,AXLE,X_M,TIME_S'")
        try:
            vehicle, axle = int(parts[0]), int(parts[1])
            x, t = float(parts[2]), float(parts[3])
        except (IndexError, ValueError):
            raise CaseError("measurements", f"row {n}: a hit line is '# hit,VEHICLE,AXLE,X_M,TIME_S', got "
                            f"{line.strip()!r}") from None
        if vehicle < 0 or axle < 0 or not (np.isfinite(x) and np.isfinite(t)):
            raise CaseError("measurements", f"row {n}: vehicle and axle must be ≥ 0, x and time finite")
        found.setdefault(vehicle, []).append((axle, x, t))
    if found and sorted(found) != list(range(len(found))):
        raise CaseError("measurements", f"detector hits name vehicles {sorted(found)}; number them 0, 1, ... in the "
                        "case's order")
    out = []
    for v in sorted(found):
        entries = found[v]
        xs = sorted({x for _, x, _ in entries})
        n_ax = max(a for a, _, _ in entries) + 1
        times = np.full((len(xs), n_ax), np.nan)
        for a, x, t in entries:
            times[xs.index(x), a] = t
        out.append(DetectorHits(vehicle=v, positions_m=np.array(xs), times_s=times))
    return tuple(out)


def write_records(records: Records, path: str | Path) -> Path:
    """Write a measurements CSV atomically (full precision)."""
    from ..fileio import atomic_write

    def write(fh):  # a binary file handle
        keys = list(records.channels)
        lines = ["# axleload measurements/1: time in s; deflection m (down +), strain (tension +), "
                 "acceleration m/s2 (down +)",
                 ",".join(["time [s]"] + [f"{s}.{c} [{CHANNELS[c]}]" for s, c in keys])]
        for h in records.hits:
            for k, x in enumerate(np.asarray(h.positions_m, dtype=float)):
                for a, t in enumerate(np.asarray(h.times_s, dtype=float)[k]):
                    if np.isfinite(t):
                        lines.insert(-1, f"{HIT_PREFIX}{h.vehicle},{a},{float(x)!r},{float(t)!r}")
        cols = [records.time_s] + [records.channels[k] for k in keys]
        lines += [",".join(repr(float(v)) for v in row) for row in zip(*cols)]
        fh.write(("\n".join(lines) + "\n").encode())

    return atomic_write(path, write)


def records_from_simulation(result: SimulationResult, settings: IdentificationSettings, hits=()) -> Records:
    """What the sensors of a simulated run would have recorded, noise included (seeded).

    ``hits``: the axle detectors' hits (:func:`core.field.detectors.simulate_hits`), kept with the records.
    """
    meas = measurements_from_simulation(result, settings)
    channels = {(n, settings.response): v for n, v in meas.responses.items()}
    channels.update({(n, "acceleration"): v for n, v in meas.accelerations.items()})
    return Records(time_s=result.time_s, channels=channels, hits=tuple(hits))


def _check_coverage(paths: Sequence, vehicles: Sequence, time_s: np.ndarray, length_m: float) -> None:
    """Refuse records during which no axle is ever on the span (0 < x < L)."""
    if any(np.any(on_span(p.position_x_m, length_m)) for p in paths):
        return
    where = []
    for i, veh in enumerate(vehicles):
        span = span_interval_s(veh, length_m)
        where.append(f"vehicle {i} never is" if span is None else
                     f"vehicle {i} is on it at t = {span[0]:.4g}..{span[1]:.4g} s")
    raise CaseError("vehicles", f"no axle is on the span (0 < x < {length_m:g} m) at any time of the records "
                    f"(t = {time_s[0]:g}..{time_s[-1]:g} s); {', '.join(where)}. t = 0 is when each front axle "
                    "is at its start_position: shift the time column, or set start_position to where the "
                    "front axle was at t = 0")


def _check_names(stations: Sequence, settings: IdentificationSettings, bridge) -> None:
    names = {st.name for st in stations}
    for field, used in (("identification.stations", settings.stations),
                        ("identification.accelerometers", settings.accelerometers)):
        for name in used:
            if name not in names:
                raise CaseError(field, f"no station named {name!r} in the case")
    if settings.response == "strain" and not bridge.gives_strain(settings.strain_formula):
        raise CaseError("identification.response", bridge.no_strain_reason())


def identify_records(bridge, stations, vehicles, records: Records, settings: IdentificationSettings,
                     kinematics=None, influence_lines: dict | None = None):
    """Identify the axle loads from measured records; returns (IdentificationResult, paths).

    Makes the checks ``run`` makes on the layout (:func:`check_layout`) and refuses records during
    which no axle is on the span. ``settings.strain_formula`` should say how strain records were
    formed (see :func:`identify_case_records`). With ``kinematics`` from detectors the axle paths
    come from the records' detector hits; with ``influence_lines`` the identification goes through
    those calibrated lines alone (no modes).
    """
    if settings.inertia == "full":
        raise CaseError("identification.inertia", "'full' needs the whole bridge's accelerations, which measured "
                        "data does not have; use 'sensors' with accelerometer columns, or 'none'")
    check_layout(bridge, vehicles, stations)
    _check_names(stations, settings, bridge)
    for text in check_before_run(bridge, stations, (), settings):  # the accelerometers, before any work
        log.warning("layout, before the identification: %s", text)
    measurements = records.measurements(settings)
    if kinematics is not None and kinematics.source == "detectors":
        from ..field.model import detector_paths

        if not records.hits:
            raise CaseError("identification.kinematics", "detector kinematics need detector hits in the records "
                            "('# hit,VEHICLE,AXLE,X_M,TIME_S' lines, docs/measurements-format.md)")
        if len(records.hits) != len(vehicles):
            raise CaseError("identification.kinematics", f"the records hold detector hits of {len(records.hits)} "
                            f"vehicle(s), the case has {len(vehicles)}")
        paths, _ = detector_paths(vehicles, records.time_s, records.hits)
    else:
        paths = axle_paths(vehicles, records.time_s)
    _check_coverage(paths, vehicles, records.time_s, bridge.length_m)
    if influence_lines is not None:
        from ..field.model import identify_with_lines

        return identify_with_lines(bridge.length_m, bridge.width_m, stations, measurements, paths, settings,
                                   influence_lines), paths
    return identify(bridge, stations, measurements, paths, settings), paths


def identify_case_records(bridge, case, records: Records):
    """Identify a case's axle loads from measured records, as :func:`core.cases.case.identify_simulated`
    does from a simulation: the case's ``solver.strain_formula`` says how strains are formed."""
    if case.identification is None:
        raise CaseError("identification", "the case needs an 'identification' block")
    settings = replace(case.identification, strain_formula=case.settings.strain_formula)
    lines = None if case.identification_model is None else case.identification_model.influence_lines
    return identify_records(bridge, case.stations, case.vehicles, records, settings, kinematics=case.kinematics,
                            influence_lines=lines)


#: The model and axle paths of an identification from measured records, in words (there is no
#: simulation to compare them with: not "the simulating model" nor "exact paths").
MEASURED_MODEL = "the case's bridge model (measured records: its error is not known)"
MEASURED_PATHS = "axle paths from the case's vehicles (speeds, spacings and entry times as given)"
#: Why a result from measured records has no noise settings.
NOISE_NOTE = "not applied: measured records carry their own noise"


def measured_result_dict(bridge, records: Records, ident, paths, vehicles) -> dict:
    """Result JSON (schema ``axleload.result/1``) for an identification from measured data.

    The identification block's ``noise`` is null (the case's noise block is not applied to
    measured records), with ``noise_note`` saying so.
    """
    from ..simulation.results import RESULT_SCHEMA, identification_summary

    axles = [{"vehicle": p.vehicle, "axle": p.axle, "position_x": p.position_x_m.tolist(),
              "lateral_position": float(vehicles[p.vehicle].lateral_position_m)} for p in paths]
    stations: dict = {}
    for (name, channel), values in records.channels.items():
        stations.setdefault(name, {})[channel] = values.tolist()
    out = {"schema": RESULT_SCHEMA, "time": records.time_s.tolist(),
           "modes": {"frequencies_hz": np.asarray(bridge.frequencies_hz).tolist()},
           "bridge": {"length": float(bridge.length_m), "width": float(bridge.width_m)}, "axles": axles,
           "stations": stations}
    block = identification_summary(ident, None, bridge.length_m, axles)
    block["noise"] = None
    block["noise_note"] = NOISE_NOTE
    out["identification"] = block
    return out


def identify_case(case, records: Records, cache_dir=None) -> dict:
    """A case's axle loads from measured records, as a result dictionary (``axleload.result/1``).

    The one path the CLI (``axleload identify``) and the web service's identify jobs share.
    """
    from ..bridge.cache import modal_model

    if case.identification is None:  # before the modes are built
        raise CaseError("identification", "the case needs an 'identification' block")
    from ..field.model import build_model, kinematics_report, model_label

    # Measured data has no simulated truth: the case's bridge, with the identification model's
    # changes if any, is the model.
    model = case.identification_model
    if model is not None and model.influence_lines is not None:
        from ..field.model import SpanOnly

        spec_bridge = modal_model(case.bridge, cache_dir=cache_dir)
        bridge = SpanOnly(spec_bridge.length_m, spec_bridge.width_m)
    else:
        bridge = build_model(model, case.bridge, cache_dir=cache_dir)
    ident, paths = identify_case_records(bridge, case, records)
    out = measured_result_dict(bridge, records, ident, paths, case.vehicles)
    block = out["identification"]
    # Measured records have no simulating model to be (or not be): the label says what the model is.
    label = MEASURED_MODEL if model is None or model.is_simulating_model else model_label(model)
    block["model"] = {"label": label, "simulating_model": None,
                      "note": "measured records: the model is the case's bridge" + (
                          "" if model is None else " with identification.model applied")}
    block["kinematics"] = {"source": "given", "label": MEASURED_PATHS}
    if case.kinematics is not None and case.kinematics.source == "detectors":
        from ..field.detectors import estimate

        block["kinematics"] = kinematics_report(case.vehicles, [estimate(h) for h in records.hits], case.kinematics,
                                                true_known=False)
    return out
