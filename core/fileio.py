"""Writing files so that a failure leaves nothing half-written."""
from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path


def _new_file_mode(path: Path) -> int:
    """Permissions for a file replacing ``path``: the old file's, else 0o666 less the umask."""
    try:
        return path.stat().st_mode & 0o7777
    except OSError:
        pass
    umask = None
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    umask = int(line.split()[1], 8)
                    break
    except (OSError, ValueError):
        pass
    if umask is None:  # no procfs: read it the classic way (briefly sets it)
        umask = os.umask(0o022)
        os.umask(umask)
    return 0o666 & ~umask


@contextlib.contextmanager
def atomic_path(path):
    """A temporary path in ``path``'s directory (so that :func:`os.replace` is atomic) that replaces
    ``path``, flushed to disk and with the old file's permissions, when the ``with`` block ends
    without an error, and is removed otherwise (for a library that writes files by name, e.g. HDF5)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        yield Path(tmp)
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, _new_file_mode(path))  # mkstemp creates the file private (0o600)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write(path, write) -> Path:
    """Write a file atomically: ``write(binary_file)`` fills a temporary file that replaces ``path``.

    The temporary file lives in the target directory (so that :func:`os.replace` is atomic) and
    is removed if ``write`` raises, leaving any previous ``path`` untouched.
    """
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        write(fh)
    return Path(path)


def write_json_atomic(data: dict, path: str | os.PathLike) -> Path:
    """Write ``data`` as JSON (no NaN: strict JSON) to ``path`` atomically."""
    return atomic_write(path, lambda fh: fh.write(json.dumps(data, allow_nan=False).encode()))
