"""A continuous record's files: the measurements CSV with unlabelled hits, and HDF5 for long records.

**CSV** (``docs/measurements-format.md``): the measurements CSV as ``axleload identify`` reads it
(header ``time [s]`` then ``STATION.CHANNEL [unit]``, units converted to SI, a uniform step), with
detector hits that name only where and when: ``# hit,LANE,X_M,TIME_S`` (lane from 0, in the order of
the installation's lanes). The header, rows and time checks are those of
:mod:`core.cases.measurements`; rows are parsed in blocks, so a long file never holds its text in
memory.

**HDF5** (``.h5``/``.hdf5``): attributes ``format = "axleload.stream/1"``, ``t0_s``, ``dt_s``,
``channels`` (names) and ``units`` (SI); a dataset ``samples`` (n_samples, n_channels) float64
stored in row blocks, so a window of time is one contiguous read; a dataset ``hits`` of
:data:`~core.wim.record.HIT_DTYPE`. The clock is ``t0_s + i·dt_s``: there is no time column.

Either is read whole (:func:`read_stream`) or in windows of bounded memory (:func:`iter_windows`).
Refused, with a :class:`~core.errors.CaseError` naming the row (CSV line), sample or hit: a
non-uniform time column (a gap), a value that is not a finite number, a hit out of time order
(hits must be listed as they happened; the writers sort them), a lane that the installation does
not have, and a channel whose station is not one of the installation's.
"""
from __future__ import annotations

import csv
import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..cases.measurements import (CHANNELS, HIT_PREFIX, _text_lines, check_finite, check_time, parse_header,
                                  parse_rows)
from ..errors import CaseError
from .installation import Installation
from .record import HIT_DTYPE, StreamRecord, hits_array

FORMAT = "axleload.stream/1"
#: Rows parsed (CSV) or read (HDF5) at a time.
BLOCK_ROWS = 16384
_FIELD = "measurements"


def installation_channels(installation: Installation) -> tuple[str, ...]:
    """The channel each station of an installation records, in station order: ``NAME.acceleration``
    for an accelerometer, ``NAME.<response>`` (strain or deflection) for every other station."""
    return tuple(f"{st.name}.acceleration" if st.name in installation.accelerometers
                 else f"{st.name}.{installation.response}" for st in installation.stations)


def format_of(path) -> str:
    """``"h5"`` or ``"csv"``: by the suffix, else by the file's first bytes."""
    suffix = Path(path).suffix.lower()
    if suffix in (".h5", ".hdf5"):
        return "h5"
    if suffix == ".csv":
        return "csv"
    try:
        with open(path, "rb") as fh:
            return "h5" if fh.read(8) == b"\x89HDF\r\n\x1a\n" else "csv"
    except OSError as exc:
        raise CaseError(_FIELD, f"cannot read {path}: {exc.strerror}") from None


# ---- checks shared by both formats ---------------------------------------------------------------

def _check_channels(names, installation: Installation | None) -> None:
    if installation is None:
        return
    known = {st.name for st in installation.stations}
    for name in names:
        station = name.rsplit(".", 1)[0]
        if station not in known:
            raise CaseError(_FIELD, f"channel {name!r}: the installation has no station {station!r} "
                            f"(stations: {', '.join(sorted(known))})")


def _check_hits(hits: np.ndarray, where, installation: Installation | None) -> None:
    """Finite, in time order, lanes of the installation; ``where(k)`` names hit ``k`` (a row or index)."""
    ok = np.isfinite(hits["x_m"]) & np.isfinite(hits["t_s"]) & (hits["lane"] >= 0)
    if not ok.all():
        k = int(np.flatnonzero(~ok)[0])
        raise CaseError(_FIELD, f"{where(k)}: a hit needs a lane ≥ 0 and a finite x and time")
    back = np.flatnonzero(np.diff(hits["t_s"]) < 0)
    if back.size:
        k = int(back[0]) + 1
        raise CaseError(_FIELD, f"{where(k)}: hit at t = {hits['t_s'][k]:g} s listed after one at "
                        f"t = {hits['t_s'][k - 1]:g} s; hits must be in time order")
    if installation is not None and hits.size:
        n_lanes = len(installation.lanes)
        bad = np.flatnonzero(hits["lane"] >= n_lanes)
        if bad.size:
            k = int(bad[0])
            raise CaseError(_FIELD, f"{where(k)}: lane {int(hits['lane'][k])} does not exist (the installation has "
                            f"{n_lanes} lane(s), numbered from 0)")


# ---- CSV -----------------------------------------------------------------------------------------

def write_stream_csv(record: StreamRecord, path) -> Path:
    """Write a record as a measurements CSV with ``# hit,LANE,X_M,TIME_S`` lines, atomically (full precision)."""
    from ..fileio import atomic_write

    names = list(record.channels)

    def write(fh):
        head = ["# axleload measurements/1: time in s; deflection m (down +), strain (tension +), "
                "acceleration m/s2 (down +)",
                "# stream record: detector hits as '# hit,LANE,X_M,TIME_S' (lane from 0)"]
        head += [f"{HIT_PREFIX}{int(h['lane'])},{float(h['x_m'])!r},{float(h['t_s'])!r}" for h in record.hits]
        head.append(",".join(["time [s]"] + [f"{n} [{CHANNELS[n.rsplit('.', 1)[1]]}]" for n in names]))
        fh.write(("\n".join(head) + "\n").encode())
        cols = [np.asarray(record.channels[n], dtype=float) for n in names]
        for start in range(0, record.n_samples, BLOCK_ROWS):
            stop = min(record.n_samples, start + BLOCK_ROWS)
            block = np.column_stack([record.time_s(start, stop)] + [c[start:stop] for c in cols])
            fh.write(("\n".join(",".join(map(repr, row)) for row in block.tolist()) + "\n").encode())

    return atomic_write(path, write)


class _CsvSource:
    """A stream CSV read in blocks: header, hits (a first pass over the comment lines), then rows."""

    def __init__(self, path, installation: Installation | None):
        self.path = path
        self.installation = installation
        lanes, xs, ts, lines = [], [], [], []
        header = None
        for n, line in self._lines():
            if line.startswith(HIT_PREFIX):
                lane, x, t = self._hit(n, line)
                lanes.append(lane)
                xs.append(x)
                ts.append(t)
                lines.append(n)
            elif header is None and line.strip() and not line.startswith("#"):
                header = (n, [h.strip() for h in next(csv.reader([line]))])
        if header is None:
            raise CaseError(_FIELD, "needs a header and at least 3 rows of data")
        self.header_line, self.header = header
        keys, self.factors = parse_header(self.header)
        self.names = [f"{s}.{c}" for s, c in keys]
        _check_channels(self.names, installation)
        hits = np.empty(len(ts), dtype=HIT_DTYPE)
        hits["lane"], hits["x_m"], hits["t_s"] = lanes, xs, ts
        _check_hits(hits, lambda k: f"row {lines[k]}", installation)
        self.hits = hits
        self.t0 = self.dt = None

    def _lines(self):
        if isinstance(self.path, (str, Path)):
            try:
                fh = open(self.path, encoding="utf-8", newline="")
            except OSError as exc:
                raise CaseError(_FIELD, f"cannot read {self.path}: {exc.strerror}") from None
            with fh:
                try:
                    for n, line in enumerate(fh, start=1):
                        line = line.rstrip("\r\n").replace("\r", "")
                        yield n, line.removeprefix("\ufeff") if n == 1 else line
                except UnicodeDecodeError as exc:
                    raise CaseError(_FIELD, f"{self.path} is not UTF-8 text (byte {exc.start} of a block)") from None
        else:  # an open text file: read whole once (small files, tests)
            if not isinstance(self.path, _Lines):
                self.path = _Lines(_text_lines(self.path))
            yield from enumerate(self.path.lines, start=1)

    @staticmethod
    def _hit(n: int, line: str) -> tuple[int, float, float]:
        parts = [p.strip() for p in line[len(HIT_PREFIX):].split(",")]
        if len(parts) == 4:
            raise CaseError(_FIELD, f"row {n}: '# hit,VEHICLE,AXLE,X_M,TIME_S' names a vehicle and an axle; a "
                            "continuous record's hits name only where and when: '# hit,LANE,X_M,TIME_S'")
        try:
            if len(parts) != 3:
                raise ValueError
            lane, x, t = int(parts[0]), float(parts[1]), float(parts[2])
        except ValueError:
            raise CaseError(_FIELD, f"row {n}: a hit line is '# hit,LANE,X_M,TIME_S', got {line.strip()!r}") from None
        return lane, x, t

    def blocks(self) -> Iterator[tuple[int, np.ndarray]]:
        """(index of the first sample, samples (m, n_channels) in SI units), block by block."""
        factors = np.asarray(self.factors)
        pending: list[tuple[int, str]] = []
        start = 0
        last = None  # (line, time) of the last row of the previous block
        for n, line in self._lines():
            if n <= self.header_line or not line.strip() or line.startswith("#"):
                continue
            pending.append((n, line))
            if len(pending) == BLOCK_ROWS:
                data = self._parse(pending, factors, last)
                yield start, data[:, 1:]
                start += data.shape[0]
                last = (pending[-1][0], data[-1, 0])
                pending = []
        if pending:
            data = self._parse(pending, factors, last)
            yield start, data[:, 1:]
            start += data.shape[0]
        if start < 3:
            raise CaseError(_FIELD, "needs a header and at least 3 rows of data")

    def _parse(self, pending, factors, last) -> np.ndarray:
        width = len(self.header)
        try:
            data = np.loadtxt([line for _, line in pending], delimiter=",", ndmin=2, dtype=float)
            if data.shape[1] != width:
                raise ValueError
        except ValueError:  # name the row: the identify reader's own checks
            data, _ = parse_rows([(n, next(csv.reader([line]))) for n, line in pending], self.header)
        line_of = np.array([n for n, _ in pending], dtype=np.int64)
        if not np.isfinite(data).all():
            check_finite(data, line_of, self.header, [(n, next(csv.reader([line]))) for n, line in pending])
        data *= factors
        time, lines = data[:, 0], line_of
        if last is not None:
            time, lines = np.concatenate([[last[1]], time]), np.concatenate([[last[0]], line_of])
        if self.t0 is None:
            if time.size < 2:
                raise CaseError(_FIELD, "needs a header and at least 3 rows of data")
            self.t0, self.dt = float(time[0]), float(time[1] - time[0])
        check_time(time, lines, step=self.dt)
        return data


class _Lines:
    """An open text file that has been read: its lines, kept for the second pass."""

    def __init__(self, lines):
        self.lines = lines


# ---- HDF5 ----------------------------------------------------------------------------------------

def _h5py():
    try:
        import h5py
    except ImportError:  # pragma: no cover - a dependency
        raise CaseError(_FIELD, "HDF5 records need the h5py package (pip install h5py)") from None
    return h5py


def write_stream_h5(record: StreamRecord, path) -> Path:
    """Write a record as HDF5 (module docstring), atomically."""
    from ..fileio import atomic_path

    h5py = _h5py()
    names = list(record.channels)
    n = record.n_samples
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        f.attrs["format"] = FORMAT
        f.attrs["t0_s"] = float(record.t0_s)
        f.attrs["dt_s"] = float(record.dt_s)
        f.attrs["channels"] = np.array(names, dtype=h5py.string_dtype())
        f.attrs["units"] = np.array([CHANNELS[c.rsplit(".", 1)[1]] for c in names], dtype=h5py.string_dtype())
        ds = f.create_dataset("samples", shape=(n, len(names)), dtype="f8",
                              chunks=(max(1, min(n, 4096)), max(1, len(names))) if n and names else None)
        for start in range(0, n, BLOCK_ROWS):
            stop = min(n, start + BLOCK_ROWS)
            ds[start:stop] = np.column_stack([np.asarray(record.channels[c], float)[start:stop] for c in names])
        f.create_dataset("hits", data=np.asarray(record.hits, dtype=HIT_DTYPE))
    return Path(path)


class _H5Source:
    def __init__(self, path, installation: Installation | None):
        h5py = _h5py()
        self.path = path
        try:
            self.file = h5py.File(path, "r")
        except OSError as exc:
            raise CaseError(_FIELD, f"cannot read {path} as HDF5: {exc}") from None
        f = self.file
        try:
            if f.attrs.get("format") != FORMAT:
                raise CaseError(_FIELD, f"{path}: attribute format must be {FORMAT!r}, got {f.attrs.get('format')!r}")
            for key in ("t0_s", "dt_s", "channels"):
                if key not in f.attrs:
                    raise CaseError(_FIELD, f"{path}: attribute {key} is missing")
            self.t0, self.dt = float(f.attrs["t0_s"]), float(f.attrs["dt_s"])
            if not (math.isfinite(self.t0) and math.isfinite(self.dt) and self.dt > 0):
                raise CaseError(_FIELD, f"{path}: t0_s must be finite and dt_s > 0, got {self.t0!r}, {self.dt!r}")
            self.names = [c.decode() if isinstance(c, bytes) else str(c) for c in f.attrs["channels"]]
            if "samples" not in f or f["samples"].ndim != 2 or f["samples"].shape[1] != len(self.names):
                raise CaseError(_FIELD, f"{path}: dataset samples must be (n_samples, {len(self.names)} channels)")
            for name in self.names:
                if name.count(".") < 1 or name.rsplit(".", 1)[1] not in CHANNELS:
                    raise CaseError(_FIELD, f"{path}: channel {name!r}: expected STATION.deflection, STATION.strain "
                                    "or STATION.acceleration")
            if len(set(self.names)) != len(self.names):
                raise CaseError(_FIELD, f"{path}: duplicate channel names")
            _check_channels(self.names, installation)
            raw = f["hits"][()] if "hits" in f else np.empty(0, dtype=HIT_DTYPE)
            if raw.dtype.names is None or not set(HIT_DTYPE.names) <= set(raw.dtype.names):
                raise CaseError(_FIELD, f"{path}: dataset hits must have fields lane, x_m, t_s")
            hits = np.empty(raw.size, dtype=HIT_DTYPE)
            for k in HIT_DTYPE.names:
                hits[k] = raw[k]
            _check_hits(hits, lambda k: f"hits[{k}]", installation)
            self.hits = hits
            self.n_samples = int(f["samples"].shape[0])
        except BaseException:
            self.file.close()
            raise

    def blocks(self) -> Iterator[tuple[int, np.ndarray]]:
        ds = self.file["samples"]
        for start in range(0, self.n_samples, BLOCK_ROWS):
            block = ds[start:min(self.n_samples, start + BLOCK_ROWS)]
            if not np.isfinite(block).all():
                i, j = np.argwhere(~np.isfinite(block))[0]
                k = start + int(i)
                raise CaseError(_FIELD, f"sample {k} (t = {self.t0 + k * self.dt:g} s) of channel "
                                f"{self.names[j]!r}: values must be finite numbers")
            yield start, block

    def close(self):
        self.file.close()


# ---- reading -------------------------------------------------------------------------------------

def _source(path, installation):
    if not isinstance(path, (str, Path)):
        return _CsvSource(path, installation)
    return _H5Source(path, installation) if format_of(path) == "h5" else _CsvSource(path, installation)


def read_stream(path, installation: Installation | None = None) -> StreamRecord:
    """A whole record file (CSV or HDF5), checked (module docstring); with ``installation`` also its
    channels' stations and its hits' lanes."""
    src = _source(path, installation)
    try:
        parts = [block for _, block in src.blocks()]
    finally:
        getattr(src, "close", lambda: None)()
    data = np.concatenate(parts) if parts else np.zeros((0, len(src.names)))
    t0 = src.t0 if src.t0 is not None else 0.0
    return StreamRecord(t0_s=t0, dt_s=src.dt, channels={n: np.ascontiguousarray(data[:, j])
                                                        for j, n in enumerate(src.names)}, hits=src.hits)


def write_stream(record: StreamRecord, path) -> Path:
    """Write a record as CSV or HDF5 (by the suffix: ``.h5``/``.hdf5`` is HDF5), atomically."""
    return write_stream_h5(record, path) if format_of_name(path) == "h5" else write_stream_csv(record, path)


def format_of_name(path) -> str:
    return "h5" if Path(path).suffix.lower() in (".h5", ".hdf5") else "csv"


def iter_windows(path, window_s: float, overlap_s: float = 0.0,
                 installation: Installation | None = None) -> Iterator[StreamRecord]:
    """A record file in windows of ``window_s`` starting every ``window_s − overlap_s``, with their hits.

    Memory is bounded by a window plus one block of rows (:data:`BLOCK_ROWS`), however long the
    file. The last window may be shorter; a bad value is refused when its block is read.
    """
    if not (math.isfinite(window_s) and window_s > 0):
        raise CaseError("window_s", f"must be > 0 s, got {window_s!r}")
    if not (math.isfinite(overlap_s) and 0 <= overlap_s < window_s):
        raise CaseError("overlap_s", f"must be within 0 s and the window ({window_s:g} s), got {overlap_s!r}")
    src = _source(path, installation)
    try:
        buf: list[np.ndarray] = []
        buf_start = 0  # sample index of buf's first row
        buf_len = 0
        next_start = 0
        last_end = 0
        win = step = None
        for start, block in src.blocks():
            if win is None:
                win = max(1, int(round(window_s / src.dt)))
                step = max(1, int(round((window_s - overlap_s) / src.dt)))
            buf.append(block)
            buf_len += block.shape[0]
            while buf_start + buf_len >= next_start + win:
                data = np.concatenate(buf) if len(buf) > 1 else buf[0]
                buf, buf_len = [data], data.shape[0]
                i = next_start - buf_start
                yield _window(src, next_start, data[i:i + win])
                last_end = next_start + win
                next_start += step
                drop = next_start - buf_start
                if drop > 0:
                    buf, buf_start, buf_len = [data[drop:]], buf_start + drop, buf_len - drop
        if buf_start + buf_len > last_end and buf_len:
            data = np.concatenate(buf)
            i = max(0, next_start - buf_start)
            yield _window(src, buf_start + i, data[i:])
    finally:
        getattr(src, "close", lambda: None)()


def _window(src, start: int, data: np.ndarray) -> StreamRecord:
    t0 = src.t0 + start * src.dt
    t1 = t0 + data.shape[0] * src.dt
    hits = src.hits[(src.hits["t_s"] >= t0) & (src.hits["t_s"] < t1)]
    return StreamRecord(t0_s=t0, dt_s=src.dt, channels={n: data[:, j].copy() for j, n in enumerate(src.names)},
                        hits=hits)


__all__ = ["FORMAT", "installation_channels", "iter_windows", "read_stream", "write_stream", "write_stream_csv",
           "write_stream_h5", "format_of", "hits_array"]
