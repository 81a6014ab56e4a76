"""The user's own modes files: upload one into ``<data_dir>/modes/`` (checked first), list them.

A case names an uploaded file as its bridge with ``{"kind": "modal", "file": "<name>"}``.
"""
from __future__ import annotations

import logging
import math
import os
import re
import stat
import tempfile
import zipfile
from pathlib import Path

from fastapi import APIRouter, File, Form, HTTPException, UploadFile
from fastapi.exceptions import RequestValidationError

from core import CaseError

from ..api_models import ERRORS, Problem
from ..dashboard import inspect_modes_file
from ..deps import ServiceDep, SettingsDep
from . import FieldLocRoute

log = logging.getLogger(__name__)
router = APIRouter(prefix="/api/modes", tags=["modes files"], route_class=FieldLocRoute,
                   responses={**ERRORS, 409: {"model": Problem, "description": "Another file has that name"}})

SUFFIXES = (".npz", ".json", ".csv")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")


def _refuse(field: str, msg: str):
    return RequestValidationError([{"loc": ("body", field), "msg": msg, "type": "value_error"}])


def _checked_name(name: str) -> str:
    name = name.strip()
    if not _NAME.match(name) or ".." in name:
        raise _refuse("name", "use 1–100 letters, digits, '.', '_' or '-', starting with a letter or digit")
    if Path(name).suffix.lower() not in SUFFIXES:
        raise _refuse("name", f"the extension must be one of {', '.join(SUFFIXES)} (it says the format)")
    return name


_described: dict[tuple, dict] = {}  # (path, size, mtime) → its description: a listing reads each file once


def _inspect(path: Path, suffix: str) -> dict:
    """:func:`inspect_modes_file`, with every way a file can fail to read as a :class:`ValueError` (a
    damaged archive, JSON nested too deeply for the parser, a truncated array ...)."""
    try:
        return inspect_modes_file(path)
    except CaseError as exc:
        raise ValueError(f"{exc.field.removeprefix('bridge.modes.')}: {exc.message}") from None
    except RecursionError:
        raise ValueError("nested too deeply to read") from None
    except (ValueError, OSError):
        raise
    except Exception:  # noqa: BLE001 - a parser's own error on a damaged file (BadZipFile, EOFError, ...)
        raise ValueError(f"the file cannot be read as {suffix.lstrip('.').upper()} (damaged or truncated)") from None


def _cost(path: Path, suffix: str, limit: int) -> None:
    """Refuse a file holding more than ``limit`` numbers, counted before it is read: an NPZ from its
    arrays' headers (shape, dtype: a few hundred bytes each, nothing unpacked), JSON and CSV from their
    separators (every number but one is followed by one). A 200 kB NPZ can unpack to gigabytes."""
    if suffix == ".npz":
        import numpy as np

        values = 0
        try:
            with zipfile.ZipFile(path) as archive:
                for info in archive.infolist():
                    if not info.filename.endswith(".npy"):
                        continue
                    with archive.open(info) as fh:
                        version = np.lib.format.read_magic(fh)
                        reader = np.lib.format.read_array_header_1_0 if version == (1, 0) else \
                            np.lib.format.read_array_header_2_0
                        shape, _, dtype = reader(fh, max_header_size=10_000)
                    if dtype.hasobject:
                        raise ValueError(f"{info.filename}: arrays of Python objects are not read")
                    values += math.prod(shape) * max(1, dtype.itemsize // 8)
        except (zipfile.BadZipFile, EOFError, OSError) as exc:
            raise ValueError(f"the file cannot be read as NPZ (damaged or truncated: {exc})") from None
    else:
        with open(path, "rb") as fh:
            data = fh.read()
        values = data.count(b",") + data.count(b"\n")
    if values > limit:
        raise ValueError(f"it holds about {values:,} numbers, over the limit of {limit:,} (AXLELOAD_MAX_MODES_VALUES); "
                         "use fewer modes or a coarser grid")


def _describe(path: Path, redact=str) -> dict:
    stat = path.stat()
    key = (str(path), stat.st_size, stat.st_mtime_ns)
    if key not in _described:
        row = {"name": path.name, "size_bytes": stat.st_size}
        try:
            row.update(_inspect(path, path.suffix.lower()))
        except (ValueError, OSError) as exc:
            row["error"] = redact(str(exc))  # (no server paths, no file contents)
        if len(_described) > 256:
            _described.clear()
        _described[key] = row
    return dict(_described[key])


@router.get("", summary="The modes files in the service's modes directory, with their extent and frequencies")
def list_modes(service: ServiceDep) -> list[dict]:
    root = service.modes_dir
    if not root.is_dir():
        return []
    return [_describe(p, service.redact) for p in sorted(root.iterdir())
            if _regular(p) and p.suffix.lower() in SUFFIXES and not p.name.startswith(".")]


def _regular(path: Path) -> bool:
    """A regular file itself: a symbolic link (whatever it points to, a loop included), a FIFO or a
    device an operator placed in the directory is left out of the listing, with a note in the log."""
    try:
        regular = stat.S_ISREG(path.lstat().st_mode)
    except OSError:
        return False
    if not regular and path.suffix.lower() in SUFFIXES:
        log.info("modes listing: %s is not a regular file (a link, a FIFO, ...); not listed", path.name)
    return regular


def _place(tmp: str, target: Path) -> bool:
    """Move a checked upload to its name only if that name is free (False if it is taken)."""
    try:
        os.link(tmp, target)  # atomic and exclusive: one of two uploads of the same name wins
    except FileExistsError:
        return False
    except OSError:  # a file system without hard links: create exclusively and copy
        try:
            with open(target, "xb") as out, open(tmp, "rb") as src:
                out.write(src.read())
        except FileExistsError:
            return False
    return True


def _same(target: Path, raw: bytes) -> bool:
    try:
        return target.is_file() and target.read_bytes() == raw
    except OSError:
        return False


@router.post("", status_code=201, summary="Upload a modes file (NPZ, JSON or CSV; docs/modal-format.md)")
def upload_modes(service: ServiceDep, settings: SettingsDep,
                 file: UploadFile = File(description="The modes file"),
                 name: str | None = Form(None, description="Name to store it under (default: the file's name)")):
    name = _checked_name(name or Path(file.filename or "").name)
    raw = file.file.read(settings.max_upload_bytes + 1)
    if len(raw) > settings.max_upload_bytes:
        raise HTTPException(413, f"file: larger than {settings.max_upload_bytes} bytes")
    root = service.modes_dir
    root.mkdir(parents=True, exist_ok=True)
    target = root / name
    taken = HTTPException(409, f"name: a different modes file {name!r} exists; choose another name")
    if os.path.lexists(target):
        if _same(target, raw):
            return _describe(target)
        raise taken
    # Checked under a temporary name in the same directory, then linked into place whole, only if the
    # name is still free (two uploads of one name at once: one is stored, the other is a 409).
    fd, tmp = tempfile.mkstemp(prefix=".upload-", suffix=Path(name).suffix, dir=root)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw)
        try:
            _cost(Path(tmp), Path(name).suffix.lower(), settings.max_modes_values)
            info = _inspect(Path(tmp), Path(name).suffix.lower())
        except ValueError as exc:
            raise _refuse("file", service.redact(f"not a valid modes file: {exc}".replace(tmp, name))) from None
        if not _place(tmp, target):
            if _same(target, raw):
                    return _describe(target)
            raise taken
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return {"name": name, "size_bytes": len(raw), **info}
