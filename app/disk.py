"""The data directory's disk budget: what it holds, what queued jobs will write, and eviction.

``AXLELOAD_MAX_DATA_BYTES`` bounds the bytes under the data directory (job files, uploads, the
modes cache, the job store). Every submission states an estimate of what its job will write
(:meth:`app.jobs.base.JobKind.output_bytes`, from its request: result values × bytes per value, see
:func:`app.budget.case_output_bytes`); the estimate is held for the job until it has finished.
When the directory's use plus the estimates held plus the new one would exceed the budget (or the
file system's free space), the oldest finished jobs are deleted (files and records, oldest
``finished_at`` first) until it fits; when even that is not enough, the submission is refused
with :class:`DataBudgetFull` (a 507 naming the budget and the figures). A job whose estimate alone
is over the budget is refused at once.

The directory's use is measured by walking it (sizes of regular files, links not followed) at
most every :data:`SCAN_S` seconds; between walks the estimates of newly accepted jobs are added.
"""
from __future__ import annotations

import logging
import os
import shutil
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

from .errors import DataBudgetFull

if TYPE_CHECKING:
    from .service import JobService

log = logging.getLogger(__name__)

#: Longest time (s) a measured use of the data directory is trusted before it is walked again.
SCAN_S = 5.0
#: Free space kept on the file system beyond every estimate (bytes): the job store's own writes.
FREE_MARGIN_BYTES = 8_000_000
#: Most finished jobs deleted to make room for one submission.
MAX_EVICTIONS = 500


def tree_bytes(root: Path) -> int:
    """Bytes of the regular files under ``root`` (links not followed; files gone meanwhile skipped)."""
    total, stack = 0, [str(root)]
    while stack:
        top = stack.pop()
        try:
            with os.scandir(top) as entries:
                for entry in entries:
                    try:
                        if entry.is_dir(follow_symlinks=False):
                            stack.append(entry.path)
                        elif entry.is_file(follow_symlinks=False):
                            total += entry.stat(follow_symlinks=False).st_size
                    except OSError:
                        continue
        except OSError:
            continue
    return total


def size_text(n: float) -> str:
    return f"{n / 1e6:,.1f} MB" if abs(n) < 1e10 else f"{n / 1e9:,.2f} GB"


def check_written(out_dir: str | Path | None, what: str) -> None:
    """In a job's work, right after it closed files it wrote itself into its directory ``out_dir`` (the engine's
    record, the dashboard's views: not through :func:`app.tasks.store_files`): raise
    :class:`~app.errors.OutputOverBudget` when the directory now holds more than the job's allowance (the
    estimate the disk budget held for it, :data:`app.tasks.ALLOWANCE`), or the file system keeps less than
    :data:`FREE_MARGIN_BYTES` free. The job then fails saying so, and what it wrote is removed
    (:meth:`DiskBudget.discard_outputs`). Without ``out_dir`` (files that travel back to the service, as on
    Dask) nothing is on disk yet: the service counts them when it stores them."""
    if out_dir is None:
        return
    from . import tasks

    allowance, job_dir = tasks.ALLOWANCE.get() or (None, None)
    check_output(Path(job_dir or out_dir), allowance, what=what)


def check_output(directory: Path, allowance: int | None, files: dict[str, bytes] | None = None,
                 what: str = "its result") -> None:
    """Refuse (:class:`~app.errors.OutputOverBudget`) a job's directory holding more than ``allowance`` bytes
    once ``files`` (name → bytes, replacing those of the same names) are written, or the file system then
    keeping less than :data:`FREE_MARGIN_BYTES` free."""
    from .errors import OutputOverBudget

    files = files or {}
    adding = sum(len(data) for data in files.values())
    replaced = 0
    for name in files:
        try:
            replaced += (directory / name).stat().st_size
        except OSError:
            pass
    if allowance is not None:
        held = tree_bytes(directory) - replaced + adding
        if held > allowance:
            raise OutputOverBudget(
                f"the job's output outgrew its estimate: {what} brought its directory to {size_text(held)} against "
                f"the {size_text(allowance)} the disk budget (AXLELOAD_MAX_DATA_BYTES) held for it; what it wrote "
                "was removed")
    try:
        free = shutil.disk_usage(directory).free
    except OSError:
        return
    if free - max(0, adding - replaced) < FREE_MARGIN_BYTES:
        raise OutputOverBudget(f"the job's files ({what}) leave less than {size_text(FREE_MARGIN_BYTES)} free in the "
                               "service's data directory; delete finished jobs (DELETE /api/jobs/{id}) to free space, "
                               "then run it again")


class DiskBudget:
    """The data directory's use against ``max_data_bytes`` (None: only the file system's free space)."""

    def __init__(self, service: JobService):
        self.service = service
        self.root = Path(service.settings.data_dir)
        self.max_bytes = service.settings.max_data_bytes
        self._lock = threading.Lock()
        self._held: dict[str, int] = {}  # job id -> estimate, while the job has not finished
        self._scanned, self._scanned_at = 0, -float("inf")

    # -- measuring ------------------------------------------------------------------------------
    def _rescan(self) -> None:
        self._scanned, self._scanned_at = tree_bytes(self.root), time.monotonic()
        if self._held:  # the estimates of jobs that have finished (or gone) are no longer held
            unfinished = self.service.store.unfinished_among(list(self._held))
            self._held = {k: v for k, v in self._held.items() if k in unfinished}

    def _current(self, fresh: bool = False) -> tuple[int, int]:
        if fresh or time.monotonic() - self._scanned_at > SCAN_S:
            self._rescan()
        return self._scanned, sum(self._held.values())

    def free_bytes(self) -> int:
        return shutil.disk_usage(self.root).free

    def status(self) -> dict:
        """The data directory's use, the estimates held for unfinished jobs, the budget and the free space."""
        with self._lock:
            used, held = self._current()
        out = {"data_bytes": used, "held_bytes": held, "budget_bytes": self.max_bytes,
               "free_bytes": self.free_bytes()}
        out["budget_used"] = None if self.max_bytes is None else round((used + held) / self.max_bytes, 4)
        return out

    # -- admitting a job ------------------------------------------------------------------------
    def _shortfall(self, estimate: int) -> tuple[int, str | None]:
        used, held = self._current()
        short, why = 0, None
        if self.max_bytes is not None and used + held + estimate > self.max_bytes:
            short = used + held + estimate - self.max_bytes
            why = (f"the data directory holds {size_text(used)} and its queued and running jobs are estimated to "
                   f"write {size_text(held)} more; this job's output, estimated at {size_text(estimate)}, does not fit "
                   f"in the budget of {size_text(self.max_bytes)} (AXLELOAD_MAX_DATA_BYTES)")
        free = self.free_bytes() - held - FREE_MARGIN_BYTES
        if estimate > free and estimate - free > short:
            short = estimate - free
            why = (f"the data directory's file system has {size_text(self.free_bytes())} free, and queued and "
                   f"running jobs are estimated to write {size_text(held)}; this job's output, estimated at "
                   f"{size_text(estimate)}, does not fit")
        return short, why

    def admit(self, estimate: int) -> None:
        """Make room for a job whose output is estimated at ``estimate`` bytes, evicting the oldest finished
        jobs if need be; :class:`DataBudgetFull` if it cannot be made. Call :meth:`hold` once it is stored."""
        if self.max_bytes is not None and estimate > self.max_bytes:
            raise DataBudgetFull(f"this job's output is estimated at {size_text(estimate)}, over the whole budget of "
                                 f"the data directory ({size_text(self.max_bytes)}, AXLELOAD_MAX_DATA_BYTES); ask for "
                                 "a smaller one (fewer stations, a larger time step, fewer cases)")
        with self._lock:
            short, why = self._shortfall(estimate)
            if short > 0 and time.monotonic() - self._scanned_at > 0.5:
                self._rescan()  # a refusal or an eviction is decided on fresh figures
                short, why = self._shortfall(estimate)
            if short <= 0:
                return
            evicted = self._evict(short)
            short, why = self._shortfall(estimate) if evicted else (short, why)
            if short > 0:
                raise DataBudgetFull(f"{why}, even after deleting {evicted} finished job(s); delete jobs "
                                     "(DELETE /api/jobs/{id}) or wait for queued ones to finish")

    def hold(self, job_id: str, estimate: int) -> None:
        """Hold ``estimate`` bytes for a stored job until it has finished."""
        with self._lock:
            self._held[job_id] = int(estimate)

    def allowance(self, job_id: str) -> int | None:
        """What a job's directory may hold, with a budget set: the estimate held for it (None without one)."""
        with self._lock:
            return None if self.max_bytes is None else self._held.get(job_id)

    def discard_outputs(self, job_id: str, keep: tuple[str, ...] = ()) -> None:
        """Remove what a job that outgrew its allowance wrote (its directory's files but ``keep``)."""
        directory = self.service.job_dir(job_id)
        for path in directory.iterdir() if directory.is_dir() else ():
            if path.name not in keep:
                shutil.rmtree(path, ignore_errors=True) if path.is_dir() else path.unlink(missing_ok=True)

    def release(self, job_id: str) -> None:
        """A job has ended (or is deleted): its estimate is no longer held (its files are counted instead)."""
        with self._lock:
            if self._held.pop(job_id, None) is not None:
                self._scanned_at = -float("inf")

    def _evict(self, need: int) -> int:
        """Delete the oldest finished jobs (files first, then records) until ``need`` bytes are freed."""
        service, freed, evicted = self.service, 0, 0
        for job_id in service.store.oldest_finished(MAX_EVICTIONS):
            if freed >= need:
                break
            directory = service.job_dir(job_id)
            size = tree_bytes(directory) if directory.is_dir() else 0
            shutil.rmtree(directory, ignore_errors=True)
            service.store.delete(job_id)
            freed += size
            evicted += 1
        if evicted:
            log.warning("disk budget: deleted the %d oldest finished job(s), %s, to make room", evicted,
                        size_text(freed))
            self._rescan()
        return evicted


def evict_lru(directory: Path, max_bytes: int) -> int:
    """Delete the least recently used ``*.npz`` entries until the directory holds at most ``max_bytes``.

    Recency is the file's modification time: workers touch an entry each time they use it.
    """
    if not directory.is_dir():
        return 0
    entries = []
    for path in directory.glob("*.npz"):
        try:
            st = path.stat()
        except FileNotFoundError:
            continue
        entries.append((st.st_mtime, st.st_size, path))
    total = sum(size for _, size, _ in entries)
    evicted = 0
    for _, size, path in sorted(entries, key=lambda e: e[0]):
        if total <= max_bytes:
            break
        path.unlink(missing_ok=True)
        total -= size
        evicted += 1
    return evicted
