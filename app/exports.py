"""Result exports: the arrays of a result as NPZ (on disk, atomic) and as CSV (one row per step)."""
from __future__ import annotations

import io
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from core.fileio import atomic_write

UNITS = {"position_x": "m", "true_force": "N", "identified_force": "N", "deflection": "m", "strain": "-",
         "acceleration": "m/s2"}


def result_arrays(result: dict) -> dict[str, np.ndarray]:
    """Every time series of a result (schema ``axleload.result/1``) as named arrays.

    Names: ``time``, ``v{vehicle}.a{axle}.{position_x|true_force|identified_force}``,
    ``{station}.{deflection|strain|acceleration}``; missing values (off the bridge) are NaN.
    """
    out = {"time": np.asarray(result["time"], dtype=float)}
    for ax in result.get("axles", []):
        prefix = f"v{ax['vehicle']}.a{ax['axle']}"
        for key in ("position_x", "true_force", "identified_force"):
            if ax.get(key) is not None:
                out[f"{prefix}.{key}"] = np.array([np.nan if v is None else v for v in ax[key]], dtype=float)
    for name, st in result.get("stations", {}).items():
        for key in ("deflection", "strain", "acceleration"):
            if st.get(key) is not None:
                out[f"{name}.{key}"] = np.asarray(st[key], dtype=float)
    return out


def unit_of(name: str) -> str:
    return "s" if name == "time" else UNITS.get(name.rsplit(".", 1)[-1], "")


def write_npz_atomic(arrays: dict[str, np.ndarray], path: str | os.PathLike) -> Path:
    """Write arrays to ``path`` (compressed NPZ), atomically."""
    return atomic_write(path, lambda fh: np.savez_compressed(fh, **arrays))


def read_npz(path: str | os.PathLike) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def csv_rows(arrays: dict[str, np.ndarray], chunk: int = 2000) -> Iterator[str]:
    """CSV text in chunks: a header with units, then one row per time step (empty = no value)."""
    names = list(arrays)
    yield ",".join(f"{n} [{unit_of(n)}]" for n in names) + "\n"
    cols = np.column_stack([arrays[n] for n in names])
    for start in range(0, cols.shape[0], chunk):
        buf = io.StringIO()
        for row in cols[start:start + chunk]:
            buf.write(",".join("" if not np.isfinite(v) else repr(float(v)) for v in row))
            buf.write("\n")
        yield buf.getvalue()
