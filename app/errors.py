"""The errors of the web and command-line layers, and what a user is told of a failed job.

:class:`InputError` is the one error for input the user must fix (a 422); :class:`ServiceUnavailable`
work that cannot be done now (a 503). :func:`error_text` says why a job failed, through a
:class:`Redactor` that keeps server paths and file contents out of it.
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

from pydantic import ValidationError

from core import CaseError

from .runner import WorkerDied

#: Longest error text kept with a job or shown in a 422.
MAX_ERROR_CHARS = 600


def encodable(text: str) -> str:
    """``text`` as UTF-8 can carry it: a lone surrogate (``"\\ud800"``, valid in JSON text but in no
    Unicode string) written as its escape, so that an error quoting it can still be sent and stored."""
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return text.encode("utf-8", "backslashreplace").decode("utf-8")
    return text


class InputError(ValueError):
    """Input that is well-formed enough to read but cannot be run; shown to the user as is.

    Parameters
    ----------
    field : str or None
        Dotted path of the offending part (``"grid.vehicles.0.speed"``), or None for a problem
        with a whole file (unreadable, not JSON).
    message : str
        What is wrong and, where there is one, the limit that was broken.
    loc : tuple, optional
        The field as a path of keys for an API error location (default: ``field`` split at its
        dots); a sweep's grid entry keeps its dotted key whole: ``("grid", "vehicles.0.speed")``.

    The CLI prints ``str(error)`` (``field: message``) and exits with status 2; the API answers 422
    with ``loc`` and ``message``. Engine errors are :class:`core.CaseError`, handled the same way.
    """

    def __init__(self, field: str | None, message: str, loc: tuple | None = None):
        self.field, self.message = field, message
        self.loc = tuple(loc) if loc is not None else (tuple(field.split(".")) if field else ())
        super().__init__(f"{field}: {message}" if field else message)

    def __reduce__(self):  # picklable: it may come back from a worker process or a Dask cluster
        return type(self), (self.field, self.message, self.loc)


class FilesMissing(LookupError):
    """Files a job keeps (its records, its result) are missing or damaged on disk: a 404 saying so."""


class QueueFull(RuntimeError):
    """Too many jobs wait to run (``AXLELOAD_MAX_QUEUED_JOBS``): a 429 with ``Retry-After``, submit later."""


class DataBudgetFull(RuntimeError):
    """A job's estimated output does not fit in the data directory's disk budget (``AXLELOAD_MAX_DATA_BYTES``)
    or its free space, even after the oldest finished jobs were deleted: a 507 saying so, with the figures."""


class OutputOverBudget(ValueError):
    """A job's files would outgrow what the disk budget holds for it (its estimate, ``AXLELOAD_MAX_DATA_BYTES``)
    or the file system's free space: checked before each result write, so the job fails saying so and
    nothing of those files is written."""


class TooManyQueued(QueueFull):
    """One client has ``AXLELOAD_MAX_QUEUED_PER_CLIENT`` jobs waiting to run: a 429 with ``Retry-After``."""


class ServiceUnavailable(RuntimeError):
    """The work could not be done now (a worker died, or it took too long): a 503, try again."""


class Redactor:
    """Error texts without server paths or file contents.

    Paths inside the data directory are shown relative to it, any other absolute path as
    ``<path>``, and quoted excerpts (a cell of a file, say) longer than a few characters cut. A quote
    opens where no letter or digit stands before it and closes where none follows, so that apostrophes
    ("the bridge's modes", "the lanes' axles") are not taken for quotes (nor one between letters inside
    an excerpt).
    """

    _QUOTED = re.compile(r"(?<!\w)'((?:[^'\n]|(?<=\w)'(?=\w)){24,}?)'(?!\w)")
    _NOT_A_NUMBER = re.compile(r"could not convert string to float: (?:'[^'\n]*'|\"[^\"\n]*\"|\S*)")
    _ABS_PATH = re.compile(r"(?<![\w.>])/(?:[\w.+-]+/)*[\w.+-]+")
    #: numpy scalars as their repr shows them (``np.float64(0.5)``): the number alone.
    _NUMPY_SCALAR = re.compile(r"\bnp\.(?:float|int|uint|complex|bool_?|str_)\d*\(([^()]*)\)")
    #: Python's advice on its integer digit limit, which is the service's business, not the user's.
    _DIGITS_HINT = re.compile(r";? ?use sys\.set_int_max_str_digits\(\) to increase the limit")

    def __init__(self, *roots: Path):
        self.roots = sorted({str(r.resolve()) for r in roots} | {str(r) for r in roots}, key=len, reverse=True)

    def __call__(self, text: str) -> str:
        for root in self.roots:
            text = text.replace(root + "/", "").replace(root, ".")
        text = self._ABS_PATH.sub("<path>", text)
        text = self._NUMPY_SCALAR.sub(r"\1", text)
        text = self._DIGITS_HINT.sub("", text)
        text = self._QUOTED.sub(lambda m: "'" + m.group(1)[:20] + "…'", text)
        text = self._NOT_A_NUMBER.sub("a value is not a number", text)  # (the value is the file's content)
        text = encodable(text)
        return text if len(text) <= MAX_ERROR_CHARS else text[:MAX_ERROR_CHARS - 1] + "…"


def too_many_digits() -> str:
    """What a user is told of an integer longer than Python reads (its digit limit, without its advice)."""
    return (f"not valid JSON here: a number has too many digits (at most {sys.get_int_max_str_digits()} digits "
            "in an integer)")


#: What a user is told when the data directory's disk is full (a job's end, a 507).
DISK_FULL = ("no space left in the service's data directory; delete finished jobs (DELETE /api/jobs/{id}) to free "
             "space, then run it again")


def disk_full(exc: BaseException) -> bool:
    """Whether ``exc`` says the disk is full: ENOSPC or EDQUOT, or SQLite's "database or disk is full"."""
    import errno

    if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return True
    return "database or disk is full" in str(exc)


def store_busy(exc: BaseException) -> bool:
    """Whether ``exc`` is the job store being locked or unreachable for now (SQLite locked by another process)."""
    return type(exc).__name__ == "OperationalError" and not disk_full(exc)


def error_text(exc: BaseException, redact=lambda s: s) -> str:
    """What a user is told about a failed job: the field and the reason, no class names or tracebacks."""
    if isinstance(exc, (CaseError, InputError)):
        return redact(f"{exc.field}: {exc.message}")
    if isinstance(exc, ValidationError):
        err = exc.errors()[0]
        from .schemas import clean_loc  # (the schemas import this module)

        return redact(f"{'.'.join(str(p) for p in clean_loc(err['loc']))}: {err['msg']}")
    if isinstance(exc, (ValueError, WorkerDied, ServiceUnavailable)):
        return redact(str(exc))
    if isinstance(exc, MemoryError):
        return "the worker ran out of memory"
    if disk_full(exc):
        return DISK_FULL
    return redact(f"unexpected error in the worker ({str(exc) or type(exc).__name__}); the service log has "
                  "the details")
