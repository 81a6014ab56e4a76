"""Work budgets: how much computing, memory and output a request may cost, checked before any work.

A small request can ask for a great deal of work (a fine mesh with hundreds of modes, a tiny time
step, hundreds of stations). Every submission is costed here from its parameters alone, with
the engine's own formulas where they exist (:func:`core.solver.crossing_duration_s`), and refused
with an :class:`InputError` that names the field and the limit (a 422 over the API). The costs:

- **time steps**: ``n_steps`` of the time loop (crossing time plus the free-vibration tail over
  the time step), at most ``max_time_steps``;
- **solver work and memory**: ``n_steps × n_modes × n_contacts`` (the solver keeps the mode
  shapes under every wheel contact at every step and half step: 32 bytes per unit), at most
  ``max_solver_work``;
- **result size**: values written per step (time, 3 per station, 3 per axle) × ``n_steps``, at
  most ``max_result_values`` (JSON: about 20 bytes a value);
- **eigen-solve**: a plate's FE degrees of freedom × modes asked, at most ``max_plate_dof_modes``;
- **plot grids** (``/api/bridges``): grid points × modes, at most ``max_grid_values``;
- **output on disk**: an estimate of the bytes a job writes (:func:`case_output_bytes`), held against
  the data directory's budget (:mod:`app.disk`) until the job ends;
- **a simulated stream's record** (``POST /api/streams``): samples × channels (duration × sample
  rate × stations, held in memory by the worker), at most ``max_result_values``.

A bridge read from a modes file states its length and modes only in the file: the steps and
work of such a case are costed by the worker once it has read the file (:func:`check_case`
with ``length_m`` and ``n_modes``), before its time loop starts.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from core import CaseError

from .errors import InputError

#: Most axles one vehicle may have.
MAX_AXLES = 30
#: Bytes a job writes per result value, at most (measured: about 35 on the paper's baseline with its
#: identification: JSON, NPZ and the record views), and the fixed part of every job's files.
OUTPUT_BYTES_PER_VALUE, OUTPUT_BASE_BYTES = 64, 256_000
#: Bytes per unit of solver work (mode shape and its slope at each contact, step and half step).
SOLVER_BYTES_PER_UNIT = 32


@dataclass(frozen=True)
class Limits:
    """The budget of one request (from :class:`~app.settings.Settings`)."""

    max_time_steps: int
    max_solver_work: int
    max_result_values: int
    max_plate_dof_modes: int
    max_grid_values: int

    @classmethod
    def of(cls, settings) -> "Limits":
        return cls(**{name: getattr(settings, name) for name in cls.__dataclass_fields__})

    def as_dict(self) -> dict:
        return asdict(self)


def _plate_dofs(bridge) -> int:
    # Kirchhoff plate elements: 3 unknowns (w, θx, θy) at each node of an nx × ny mesh.
    return 3 * (bridge.mesh.nx + 1) * (bridge.mesh.ny + 1)


def check_bridge(bridge, limits: Limits, field: str = "bridge") -> None:
    """The eigen-solve of a plate within ``max_plate_dof_modes``."""
    if getattr(bridge, "kind", None) != "plate":
        return
    cost = _plate_dofs(bridge) * bridge.n_modes
    if cost > limits.max_plate_dof_modes:
        raise InputError(f"{field}.mesh", f"{bridge.mesh.nx} × {bridge.mesh.ny} elements with {bridge.n_modes} "
                         f"modes cost {cost:,} (degrees of freedom × modes), over the limit of "
                         f"{limits.max_plate_dof_modes:,} (AXLELOAD_MAX_PLATE_DOF_MODES); use a coarser mesh "
                         "or fewer modes")


def check_grid(n_points: int, n_modes: int | None, limits: Limits, field: str = "grid") -> None:
    """A plot grid (points × modes) within ``max_grid_values``."""
    values = n_points * max(1, n_modes or 1)
    if values > limits.max_grid_values:
        raise InputError(field, f"{n_points:,} grid points × {n_modes or 1} mode(s) = {values:,} values, over the "
                         f"limit of {limits.max_grid_values:,} (AXLELOAD_MAX_GRID_VALUES); use a coarser grid")


def check_stream(duration_s: float, sample_rate_hz: float, n_channels: int, limits: Limits,
                 field: str = "duration") -> None:
    """A simulated stream's record (samples × channels) within ``max_result_values``."""
    samples = math.floor(duration_s * sample_rate_hz + 1e-9)
    values = samples * n_channels
    if values > limits.max_result_values:
        longest = limits.max_result_values / (sample_rate_hz * n_channels)
        raise InputError(field, f"{duration_s:g} s at {sample_rate_hz:g} Hz × {n_channels} channels = {values:,} record "
                         f"values, over the limit of {limits.max_result_values:,} (AXLELOAD_MAX_RESULT_VALUES): at "
                         f"most {math.floor(longest):,} s here; simulate a shorter stream or fewer stations")


def check_stream_study(duration_s: float, sample_rate_hz: float, limits: Limits, field: str = "duration") -> None:
    """A stream study's record held to ``max_time_steps`` samples: the study weighs its record twice
    after simulating it (about a second of one core per truck without detectors)."""
    samples = math.floor(duration_s * sample_rate_hz + 1e-9)
    if samples > limits.max_time_steps:
        raise InputError(field, f"{duration_s:g} s at {sample_rate_hz:g} Hz = {samples:,} samples, over the limit of "
                         f"{limits.max_time_steps:,} (AXLELOAD_MAX_TIME_STEPS) for a study: at most "
                         f"{limits.max_time_steps / sample_rate_hz:g} s here; run a longer one with "
                         "`axleload study stream`")


def _n_axles(vehicle) -> int:
    spacings = getattr(vehicle, "axle_spacings", None)
    if spacings is not None:
        return len(spacings) + 1
    return 2 if getattr(vehicle, "kind", "") == "half_car" else 1


def check_case(case, limits: Limits, length_m: float | None = None, n_modes: int | None = None,
               prefix: str = "") -> None:
    """Refuse a case (a validated :class:`~app.schemas.Case`) that costs more than ``limits``.

    ``length_m`` and ``n_modes`` default to the case's own (beam, plate); for a modes-file bridge
    they are known after reading the file, and without them only the parts that do not need them
    are costed. ``prefix`` goes before every field name (``"base."`` for a sweep's base).
    """
    for i, veh in enumerate(case.vehicles):
        if _n_axles(veh) > MAX_AXLES:
            raise InputError(f"{prefix}vehicles.{i}.axle_spacings",
                             f"{_n_axles(veh)} axles, over the limit of {MAX_AXLES} per vehicle")
    check_bridge(case.bridge, limits, f"{prefix}bridge")
    length_m = length_m if length_m is not None else getattr(case.bridge, "length", None)
    n_modes = n_modes if n_modes is not None else getattr(case.bridge, "n_modes", None)
    if length_m is None:
        return
    model = None if case.identification is None else getattr(case.identification, "model", None)
    calibration = getattr(model, "calibration", None)
    for i, vehicle in enumerate(getattr(calibration, "vehicles", None) or []):
        # Each calibration vehicle crosses alone, followed by its free vibration.
        tail = max(case.solver.free_vibration_time, calibration.free_vibration)
        n = _steps([vehicle], length_m, tail, case.solver.time_step)
        if n is not None and n > limits.max_time_steps:
            raise InputError(f"{prefix}solver.time_step", f"calibration vehicle {i}: {_count(n)} time steps exceed "
                             f"the limit of {limits.max_time_steps} (AXLELOAD_MAX_TIME_STEPS)")
    n_steps = time_steps(case, length_m)
    if n_steps is None:
        return  # the engine names the field when the job runs (a vehicle that never crosses, say)
    if n_steps > limits.max_time_steps:
        raise InputError(f"{prefix}solver.time_step",
                         f"{_count(n_steps)} time steps exceed the limit of {limits.max_time_steps} "
                         "(AXLELOAD_MAX_TIME_STEPS); use a larger time step or a shorter free_vibration_time")
    n_steps = int(n_steps)
    vehicles = [v.to_core() for v in case.vehicles]
    contacts = sum(_n_axles(s) * len(v.wheel_y_m()) for s, v in zip(case.vehicles, vehicles))
    if n_modes is not None:
        work = n_steps * n_modes * contacts
        if work > limits.max_solver_work:
            raise InputError(
                f"{prefix}solver.time_step",
                f"{n_steps:,} steps × {n_modes} modes × {contacts} wheel contacts = {work:,}, over the solver "
                f"limit of {limits.max_solver_work:,} (AXLELOAD_MAX_SOLVER_WORK, about "
                f"{limits.max_solver_work * SOLVER_BYTES_PER_UNIT / 1e9:.1f} GB); use a larger time step, fewer "
                "modes or fewer vehicles")
    n_axles = sum(_n_axles(v) for v in case.vehicles)
    values = _result_values(case, n_steps)
    if values > limits.max_result_values:
        raise InputError(f"{prefix}stations",
                         f"{len(case.stations)} stations and {n_axles} axles over {n_steps:,} steps make "
                         f"{values:,} result values, over the limit of {limits.max_result_values:,} "
                         "(AXLELOAD_MAX_RESULT_VALUES); use fewer stations or a larger time step")


def _result_values(case, n_steps: int) -> int:
    """Values a run writes per its result: time, 3 per station and 3 per axle at every step."""
    return n_steps * (1 + 3 * len(case.stations) + 3 * sum(_n_axles(v) for v in case.vehicles))


def case_output_bytes(case, limits: Limits) -> int:
    """An upper estimate of the bytes a one-case job writes (``result.json``, ``result.npz``, the record
    views): :data:`OUTPUT_BYTES_PER_VALUE` per result value plus :data:`OUTPUT_BASE_BYTES`. A bridge whose
    length is known only from its modes file is estimated at the result limit (``max_result_values``),
    which its worker enforces once the file is read."""
    length_m = getattr(case.bridge, "length", None)
    n_steps = None if length_m is None else time_steps(case, length_m)
    if n_steps is None or not math.isfinite(n_steps):
        values = limits.max_result_values
    else:
        values = min(_result_values(case, int(n_steps)), limits.max_result_values)
    return OUTPUT_BASE_BYTES + OUTPUT_BYTES_PER_VALUE * values


#: Bytes per value of a record file (a CSV cell with its separator: measured 21.5 on the wim preset; HDF5 8), per
#: vehicle of a stream (its forces and truth: measured 6.4 kB at 500 Hz), per truck of a study's rows (3.1 kB),
#: per preset of Table 2 (0.31 MB, with 1 or 3 seeds alike), per second of a weighed record's timeline (3.5 kB at 500 Hz and 12
#: channels): each about twice what was measured, so that the estimate stays above what the job writes.
RECORD_BYTES_PER_VALUE = {"csv": 24, "h5": 9}
STREAM_VEHICLE_BYTES, STUDY_TRUCK_BYTES, TABLE2_ROW_BYTES, TIMELINE_BYTES_PER_SAMPLE = 16_000, 8_000, 640_000, 16


def _flows(flow, n_lanes: int) -> float:
    """Vehicles per hour of a traffic's flow (one per lane, or one for every lane)."""
    return float(sum(flow)) if isinstance(flow, list) else float(flow) * n_lanes


def stream_vehicles(case: dict, duration_s: float) -> float:
    """How many vehicles a simulated stream of ``duration_s`` over ``case`` (a WIM case as JSON) has, about."""
    traffic, lanes = case.get("traffic") or {}, len(case.get("lanes") or [None])
    per_h = _flows(traffic.get("trucks_per_h", [210.0, 90.0]), lanes) + _flows(traffic.get("cars_per_h", [300.0, 500.0]),
                                                                                 lanes)
    return duration_s / 3600.0 * per_h


def stream_output_bytes(case: dict, duration_s: float, fmt: str) -> int:
    """A stream job's files: its record (samples × (stations + time) values), each vehicle's forces and truth."""
    rate = float(case.get("sample_rate", 500.0))
    values = math.floor(duration_s * rate + 1e-9) * (len(case.get("stations") or ()) + 1)
    return OUTPUT_BASE_BYTES + RECORD_BYTES_PER_VALUE.get(fmt, 24) * values \
        + int(STREAM_VEHICLE_BYTES * max(1.0, rate / 500.0) * stream_vehicles(case, duration_s))


def record_output_bytes(duration_s: float | None, sample_rate_hz: float, n_channels: int) -> int | None:
    """A weighing's files (vehicle table, report, forces, the timeline's envelope) from its record's length."""
    if duration_s is None or not math.isfinite(duration_s):
        return None
    samples = duration_s * sample_rate_hz * max(1.0, n_channels / 12.0)
    return OUTPUT_BASE_BYTES + int(TIMELINE_BYTES_PER_SAMPLE * samples + 2_000 * duration_s)


def measured_output_bytes(case, csv_text: str, limits: Limits) -> int:
    """A job on measured records (identify, calibrate): the records kept, and a result over their samples or
    over the case's crossing, whichever is longer (:func:`case_output_bytes`)."""
    rows = min(csv_text.count("\n") + 1, limits.max_result_values)
    values = min(_result_values(case, rows), limits.max_result_values)
    return len(csv_text.encode("utf-8", "replace")) + max(case_output_bytes(case, limits),
                                                          OUTPUT_BASE_BYTES + OUTPUT_BYTES_PER_VALUE * values)


def _count(n: float) -> str:
    return f"{n:.3g}" if n > 1e12 else f"{int(n):,}"


def time_steps(case, length_m: float) -> float | None:
    """Time steps the engine will take (as it counts them), or None when it will refuse the case.

    ``math.inf`` when the count is astronomically large (a tiny time step).
    """
    return _steps(case.vehicles, length_m, case.solver.free_vibration_time, case.solver.time_step)


def _steps(vehicles, length_m: float, tail_s: float, dt_s: float) -> float | None:
    from core import crossing_duration_s

    try:
        duration = crossing_duration_s([v.to_core() for v in vehicles], length_m)
    except (CaseError, ValueError, ArithmeticError):
        return None
    ratio = (duration + tail_s) / dt_s
    if not math.isfinite(ratio) or ratio > 1e15:
        return math.inf
    return math.ceil(ratio - 1e-9) + 1


def check_model(case, limits: Limits, model) -> None:
    """In a worker, after a modes file was read: the costs that needed its length and modes.

    Raises :class:`CaseError` (the engine's error, so the job fails naming the field).
    """
    try:
        check_case(case, limits, length_m=model.length_m, n_modes=model.n_modes)
    except InputError as exc:
        raise CaseError(exc.field, exc.message) from None
