"""What a kind of job is to the service, and the registry of kinds.

A kind of job (a simulation, a sweep, Table 2, ...) is one class registered here by its ``name``,
the kind stored with each of its jobs. The service (:class:`app.service.JobService`) keeps one
instance of every registered kind, bound to it, and does the rest: storing jobs, launching work
on the runner, progress, the end of a job, cancelling, deleting, upkeep. A kind says

* how a request becomes a job (:meth:`JobKind.submit`: validate and cost it, store the job, launch
  its work with :meth:`JobKind.launch`; and :meth:`JobKind.rerun`, the same from a stored job);
* the work, a top-level function of its module taking plain data and a ``progress`` keyword (it
  pickles to a process pool and to Dask; :mod:`app.tasks` has the helpers such functions share);
* how a finished worker's value is stored (:meth:`JobKind.store_result`);
* what it serves: the parameters it was submitted with (:meth:`JobKind.submitted`) and the formats
  of its result (:attr:`JobKind.result_formats`, :attr:`JobKind.partial_result`).
"""
from __future__ import annotations

import abc
from typing import TYPE_CHECKING, ClassVar

from .. import budget, tasks
from ..errors import FilesMissing

if TYPE_CHECKING:
    from ..service import JobService
    from ..store import JobRecord

__all__ = ["JobKind", "register", "registered"]

#: Name of the file a job measured records came with (kept in its directory, so it can be rerun).
MEASUREMENTS_FILE = "measurements.csv"
#: What a job of a kind without an estimate of its own is taken to write (bytes; the disk budget).
DEFAULT_OUTPUT_BYTES = 16_000_000


class JobKind(abc.ABC):
    """One kind of job, bound to the service that runs it (``self.service``)."""

    #: The job's kind, as stored and listed (``Job.kind`` over the API).
    name: ClassVar[str]
    #: The formats ``GET /api/jobs/{id}/result`` serves (the first is the default).
    result_formats: ClassVar[tuple[str, ...]] = ("json",)
    #: Whether the result can be read before the job is successful (a file rewritten as the job goes
    #: on, kept when it fails); the format is then checked first, before the job's status.
    partial_result: ClassVar[bool] = False
    #: Files of the job's directory that serve some of :attr:`result_formats` instead of ``result.json``
    #: and ``result.npz``: format → (file name, media type).
    result_files: ClassVar[dict[str, tuple[str, str]]] = {}
    #: Files of the job's directory that are its input (kept for a rerun), not its output: kept when a job
    #: whose output outgrew its share of the disk budget has what it wrote removed.
    kept_inputs: ClassVar[tuple[str, ...]] = (MEASUREMENTS_FILE,)

    def __init__(self, service: JobService):
        self.service = service

    # -- to be given by each kind -----------------------------------------------------------------
    @abc.abstractmethod
    def submit(self, *request) -> JobRecord:
        """Validate and cost a request, store its job and launch its work; raises ``InputError``."""

    @abc.abstractmethod
    def rerun(self, job: JobRecord) -> JobRecord:
        """Submit the parameters of a stored job (``job.params``) again."""

    # -- defaults a kind may override ------------------------------------------------------------
    def submitted(self, params: dict) -> dict:
        """What ``GET /api/jobs/{id}/case`` shows of a job's stored parameters: its case."""
        return params.get("case", params)

    def format_refusal(self, fmt: str) -> str:
        """Why ``fmt`` (not among :attr:`result_formats`) is refused, for the 422."""
        return f"a {self.name} job's result is JSON only"

    def store_result(self, job_id: str, value: dict) -> dict:
        """Store what a finished worker returned (its files, when the worker did not write them) and
        return the job's summary."""
        if value.get("files"):
            tasks.store_files(value["files"], self.service.job_dir(job_id))
        return value["summary"]

    def output_bytes(self, params: dict) -> int:
        """An upper estimate of the bytes the job of ``params`` writes, held against the data directory's
        disk budget (:mod:`app.disk`) until it ends: from its case when it has one
        (:func:`app.budget.case_output_bytes`), from its presets for Table 2 (whose module is
        another's to change), else :data:`DEFAULT_OUTPUT_BYTES`; the other kinds give their own."""
        if isinstance(params.get("case"), dict):
            from ..schemas import CaseSchema

            try:
                case = CaseSchema.model_validate(params["case"])
            except ValueError:
                return DEFAULT_OUTPUT_BYTES
            return budget.case_output_bytes(case, self.service.limits)
        if self.name == "table2" and isinstance(params.get("seeds"), list):
            from core import presets

            rows = len(params.get("presets") or ()) or len(list(presets.names()))
            return budget.OUTPUT_BASE_BYTES + budget.TABLE2_ROW_BYTES * rows  # (one example run a row, any seeds)
        return DEFAULT_OUTPUT_BYTES

    def close(self) -> None:
        """The service shuts down (its runner already stopped): stop what the kind runs of its own (threads)."""

    def interrupted(self, job_id: str) -> None:
        """A job of this kind was found unfinished at start-up (its service died); it is failed now."""

    # -- for the kinds ---------------------------------------------------------------------------
    def create(self, params: dict, what: dict, output_bytes: int | None = None) -> JobRecord:
        """A new job of this kind with ``params`` (refused over the size limit, naming the largest
        part of ``what``; refused when the queue or the disk budget has no room for it, its output
        estimated at ``output_bytes``, default :meth:`output_bytes`)."""
        text = self.service.params_text(params, what)
        return self.service.admit(self.name, text, self.output_bytes(params) if output_bytes is None else output_bytes)

    def launch(self, job: JobRecord, fn, *args) -> None:
        """Run ``fn(*args)`` on the runner as the work of ``job``; its end finishes the job."""
        self.service.launch(job, fn, *args)

    def keep_measurements(self, job_id: str, csv_text: str) -> None:
        """Keep the records a job was submitted with in its directory (so that it can be rerun)."""
        directory = self.service.job_dir(job_id)
        directory.mkdir(parents=True, exist_ok=True)
        (directory / MEASUREMENTS_FILE).write_text(csv_text, encoding="utf-8")

    def measurements(self, job_id: str) -> str:
        """The records kept by :meth:`keep_measurements` (:class:`~app.errors.FilesMissing` if they are gone)."""
        try:
            return (self.service.job_dir(job_id) / MEASUREMENTS_FILE).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            raise FilesMissing(f"the records job {job_id} was submitted with ({MEASUREMENTS_FILE}) are missing or "
                               "damaged; submit them again") from None


_KINDS: dict[str, type[JobKind]] = {}


def register(cls: type[JobKind]) -> type[JobKind]:
    """Class decorator: make a kind of job known to the service under its ``name``."""
    if not getattr(cls, "name", None):
        raise TypeError(f"{cls.__name__} has no name")
    if cls.name in _KINDS and _KINDS[cls.name] is not cls:
        raise ValueError(f"a job kind named {cls.name!r} is already registered ({_KINDS[cls.name].__name__})")
    _KINDS[cls.name] = cls
    return cls


def registered() -> dict[str, type[JobKind]]:
    """Every registered kind of job, by name, in the order of registration."""
    return dict(_KINDS)
