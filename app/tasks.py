"""What job workers share (a thread, a spawned process or a Dask worker), and the plots of ``/api/bridges``.

Each kind of job has its work in its own module (:mod:`app.jobs`); the functions here are what
those functions use: progress (:class:`Throttle`), a case's modes file as bytes
(:func:`materialised`), the modes cache (:func:`bridge_model`), the hand-over of a result's files
(:func:`hand_over`, :func:`deliver`). Every function run on a worker is top-level and takes plain
data, so it pickles to any executor. Workers never touch the job store: they report through the
``progress`` callable their runner gives them (:mod:`app.runner`), which raises
:class:`~app.runner.JobCancelled` once the job is no longer wanted. Results are either written
atomically under ``out_dir`` (workers that share the service's disk) or, with ``out_dir=None``,
returned as file contents for the service to store (a Dask worker that sees neither the database
nor the data directory).
"""
from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import time
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path

from .errors import OutputOverBudget
from .runner import JobCancelled  # noqa: F401 - re-exported: the service's name for a dismissed job

#: What the task of this thread may write: (bytes its job's directory may hold, or None; that directory).
ALLOWANCE: ContextVar[tuple[int | None, str] | None] = ContextVar("axleload_allowance", default=None)

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # tiny matrices in time loops: a threaded BLAS only slows them


class Throttle:
    """The engine's progress callback: passes a fraction on at most every 0.2 s or 2 %.

    The engine's loop maps to 0–95 %: identification and writing the result come after it, and
    100 % is set only when the job is recorded successful.
    """

    def __init__(self, progress, start: float = 0.0, span: float = 0.95):
        self.progress, self.start, self.span = progress, start, span
        self._last_t, self._last_f = 0.0, -1.0

    def __call__(self, fraction: float) -> None:
        if self.progress is None:
            return
        value = self.start + self.span * float(fraction)
        now = time.monotonic()
        if value - self._last_f < 0.02 and now - self._last_t < 0.2 and fraction < 1.0:
            return
        self._last_t, self._last_f = now, value
        self.progress(value)


def started(progress) -> None:
    """Tell the service the job has a worker (the service marks it running, or cancels it)."""
    if progress is not None:
        progress(0.0)


def _summary(result: dict) -> dict:
    """Per-axle errors and weights of a result document: what a job listing shows (a simulated run's
    :meth:`core.SimulationResult.summary`, for results that exist only as JSON, measured ones say)."""
    from core import SUMMARY_SCORES

    axles = []
    for ax in result["axles"]:
        row = {"vehicle": ax["vehicle"], "axle": ax["axle"], "static_load": ax.get("static_load")}
        for key in SUMMARY_SCORES:
            if key in ax:
                row[key] = ax[key]
        true = ax.get("true_force")
        if true:
            row["max_force"] = max(true)
        axles.append(row)
    stations = {name: {"max_deflection": max(st["deflection"]) if st.get("deflection") else None}
                for name, st in result.get("stations", {}).items()}
    return {"n_steps": len(result["time"]), "axles": axles, "stations": stations}


def result_files(result: dict, stem: str = "result") -> dict[str, bytes]:
    """A result's files: ``<stem>.json`` (strict JSON) and ``<stem>.npz`` (its arrays)."""
    import io

    import numpy as np

    from core import result_arrays

    buf = io.BytesIO()
    np.savez_compressed(buf, **result_arrays(result))
    return {f"{stem}.npz": buf.getvalue(), f"{stem}.json": json.dumps(result, allow_nan=False).encode()}


def within_allowance(allowance: int | None, job_dir: str, fn, *args, progress=None, **kwargs):
    """Run a job's work ``fn(*args)`` with its writes held to ``allowance`` bytes under ``job_dir`` (its share of
    the disk budget: :func:`check_room`, before every result write)."""
    token = ALLOWANCE.set((allowance, job_dir))
    try:
        return fn(*args, **kwargs) if progress is None else fn(*args, progress=progress, **kwargs)
    finally:
        ALLOWANCE.reset(token)


def check_room(directory: Path, n_bytes: int) -> None:
    """Refuse (:class:`OutputOverBudget`) to write ``n_bytes`` more when the job's directory would then hold more
    than its allowance (:data:`ALLOWANCE`), or the file system would keep less than its margin free."""
    from .disk import FREE_MARGIN_BYTES, size_text, tree_bytes

    allowance, job_dir = ALLOWANCE.get() or (None, None)
    if allowance is not None:
        held = tree_bytes(Path(job_dir))
        if held + n_bytes > allowance:
            raise OutputOverBudget(
                f"the job's output outgrew its estimate: {size_text(held + n_bytes)} against the "
                f"{size_text(allowance)} the disk budget (AXLELOAD_MAX_DATA_BYTES) held for it; nothing of its "
                "result was written")
    free = shutil.disk_usage(directory).free
    if n_bytes > free - FREE_MARGIN_BYTES:
        raise OutputOverBudget(f"the job's result ({size_text(n_bytes)}) does not fit in the {size_text(free)} free in "
                               "the service's data directory; delete finished jobs (DELETE /api/jobs/{id}) to free "
                               "space, then run it again")


def store_files(files: dict[str, bytes], directory: Path) -> None:
    """Write result files atomically (the JSON last: its presence means the result is complete), once
    :func:`check_room` has found room for all of them."""
    from core import atomic_write

    Path(directory).mkdir(parents=True, exist_ok=True)
    check_room(Path(directory), sum(len(data) for data in files.values()))
    for name in sorted(files, key=lambda n: n.endswith(".json")):
        atomic_write(Path(directory) / name, lambda fh, data=files[name]: fh.write(data))


def hand_over(summary: dict, files: dict[str, bytes], out_dir: str | None) -> dict:
    """Files written under ``out_dir``, or returned with the summary for the service to store."""
    if out_dir is None:
        return {"summary": summary, "files": files}
    store_files(files, Path(out_dir))
    return {"summary": summary}


def deliver(result: dict, out_dir: str | None, stem: str, extra: dict[str, bytes] | None = None) -> dict:
    """A result document handed over: its summary, ``<stem>.json`` and ``<stem>.npz`` (and ``extra``)."""
    return hand_over(_summary(result), {**result_files(result, stem), **(extra or {})}, out_dir)


class _Views:
    """Where the dashboard's extra files are written: the job's directory, or a private temporary one
    whose files then travel with the result (``files``)."""

    def __init__(self, path: str):
        self.path, self.files = path, {}


@contextmanager
def views_dir(out_dir: str | None):
    """Where a worker writes the dashboard's extra files of a result (see :class:`_Views`)."""
    if out_dir is not None:
        yield _Views(out_dir)
        return
    with tempfile.TemporaryDirectory(prefix="axleload-views-") as tmp:
        views = _Views(tmp)
        yield views
        views.files = {p.name: p.read_bytes() for p in Path(tmp).iterdir() if p.is_file()}


@contextmanager
def materialised(case_data: dict, attachments: dict[str, bytes] | None):
    """The case with its modes file written to a private temporary directory, when it came as bytes.

    (A Dask worker does not see the service's modes directory: the service ships the file.)
    """
    if not attachments:
        yield case_data
        return
    with tempfile.TemporaryDirectory(prefix="axleload-") as tmp:
        bridge = dict(case_data["bridge"])
        name = Path(bridge["file"]).name
        (Path(tmp) / name).write_bytes(attachments[bridge["file"]])
        bridge["file"] = str(Path(tmp) / name)
        yield {**case_data, "bridge": bridge}


def bridge_model(spec, cache_dir):
    """The bridge's modes (from the cache); the disk entry is touched, so the cache's cap evicts the
    least recently used entries first."""
    from core import cache_key, modal_model

    model = modal_model(spec, cache_dir=cache_dir)
    if cache_dir:
        try:
            os.utime(Path(cache_dir) / f"{cache_key(spec)}.npz")
        except OSError:
            pass  # not stored on disk (a beam), or evicted meanwhile
    return model


def preload() -> None:
    """What a worker imports while it waits for its first case: the schemas, the kinds of job (their
    work) and the engine."""
    from core import run_case  # noqa: F401 - numpy, scipy, numba and the engine's modules

    from . import budget, jobs, schemas  # noqa: F401


def warm_modes(case_data: dict, cache_dir: str | bool, attachments: dict[str, bytes] | None = None,
               progress=None) -> None:
    """Build (or load) a case's bridge modes into the shared disk cache."""
    from .schemas import CaseSchema

    with materialised(case_data, attachments) as data:
        bridge_model(CaseSchema.model_validate(data).to_core().bridge, cache_dir)


def _bridge(bridge_data: dict):
    from pydantic import TypeAdapter

    from .schemas import BridgeSchema

    return TypeAdapter(BridgeSchema).validate_python(bridge_data).to_core()


def _axes(model, nx: int, ny: int):
    import numpy as np

    x = np.linspace(0.0, model.length_m, nx)
    y = np.linspace(0.0, model.width_m, ny) if model.width_m > 0 else np.zeros(1)
    return x, y


def _grid_checked(model, nx: int, ny: int, limits: dict | None) -> None:
    if limits:
        from core import CaseError

        from .budget import Limits, check_grid
        from .errors import InputError

        try:
            check_grid(nx * (ny if model.width_m > 0 else 1), model.n_modes, Limits(**limits))
        except InputError as exc:
            raise CaseError(exc.field, exc.message) from None


def modes_task(bridge_data: dict, nx: int, ny: int, limits: dict | None, cache_dir: str | bool,
               attachments: dict[str, bytes] | None = None, progress=None) -> bytes:
    """Frequencies and mode shapes of a bridge on an ``nx`` × ``ny`` grid (for plotting), as JSON."""
    import numpy as np

    started(progress)  # (its time budget counts from here: AXLELOAD_PLOT_TIME_S)

    with materialised({"bridge": bridge_data}, attachments) as data:
        model = bridge_model(_bridge(data["bridge"]), cache_dir)
    _grid_checked(model, nx, ny, limits)
    x, y = _axes(model, nx, ny)
    X, Y = np.meshgrid(x, y)
    shapes = model.shapes(X.ravel(), Y.ravel()).T.reshape(model.n_modes, y.size, x.size)
    return _json({"frequencies_hz": np.asarray(model.frequencies_hz).tolist(), "x": x.tolist(), "y": y.tolist(),
                  "shapes": shapes.tolist(), "units": "m per unit modal coordinate (mass-normalised, downward)"})


def influence_task(bridge_data: dict, station: dict, response: str, method: str, nx: int, ny: int,
                   limits: dict | None, cache_dir: str | bool, attachments: dict[str, bytes] | None = None,
                   progress=None) -> bytes:
    """A station's influence surface on a grid, as JSON; a ValueError says what is wrong with the station."""
    from core import Station, influence_surface

    started(progress)

    with materialised({"bridge": bridge_data}, attachments) as data:
        model = bridge_model(_bridge(data["bridge"]), cache_dir)
    _grid_checked(model, nx, ny, limits)
    surface = influence_surface(model, Station(station["name"], station["x"], station.get("y", 0.0)),
                                response=response, method=method)
    return _json(surface.on_grid(nx, ny))


def _finite(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, list):
        return [_finite(v) for v in value]
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    return value


def _json(value) -> bytes:
    """Strict JSON; a missing value (NaN or infinite) becomes null."""
    try:
        return json.dumps(value, allow_nan=False).encode()
    except ValueError:
        return json.dumps(_finite(value), allow_nan=False).encode()
