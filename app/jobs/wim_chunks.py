"""A record weighed in ranges of windows on several workers (the ``wim`` job and ``axleload wim
--workers/--dask``).

Each task weighs a range of :func:`core.weigh_file`'s windows (:func:`wim_windows_task`: a window's
events depend only on the window and on whether it is the record's first or last, so each event is
still taken from exactly one window); ``core.merge_windows`` joins the ranges, in window order,
into the serial result. How many windows a record has is estimated from its size; the last range
runs to the record's end, whatever the estimate.
"""
from __future__ import annotations

import math

from ..tasks import bridge_model, materialised, started
from .chunks import ChunkedRun, ChunkFailed

#: Ranges of windows per worker. Each task reads the record from its start and skips the windows
#: before its range (about 12 % of the weighing's time per second of a CSV record, 0.6 % of an HDF5
#: one, measured on 60 s of the wim preset's record), so the ranges are few and long: the reading
#: skipped adds up to half the record per range.
RANGES_PER_WORKER = 2


def window_chunks(expected_s: float | None, window_s: float, overlap_s: float, workers: int) -> list[range]:
    """The ranges of windows handed to the workers (the last one runs to the record's end)."""
    n = 1 if not expected_s else max(1, math.ceil((expected_s - overlap_s) / (window_s - overlap_s)))
    size = -(-n // (max(1, workers) * RANGES_PER_WORKER))
    return [range(start, min(n, start + size)) for start in range(0, n, size)]


def wim_windows_task(data: dict, record, first: int, stop: int | None, cache_dir: str | bool | None,
                     attachments: dict[str, bytes] | None = None, keep_forces: bool = True, progress=None) -> dict:
    """Windows ``first`` .. ``stop - 1`` (None: to the end) of a record weighed (``core.weigh_windows``)."""
    from core import weigh_windows

    from ..schemas.streams import WimOptionsSchema
    from ..schemas.wim import WimCaseSchema
    from .wim import record_file

    started(progress)
    opts = WimOptionsSchema.model_validate(data["options"])
    span = None if stop is None else max(1, stop - first) * (opts.window - opts.overlap)
    with materialised(data["case"], attachments) as case_data, record_file(record) as path:
        installation = WimCaseSchema.model_validate(case_data).to_installation()
        model = bridge_model(installation.bridge, cache_dir)
        return weigh_windows(path, installation, model, model_uncertainty=opts.model_uncertainty,
                                  window_s=opts.window, overlap_s=opts.overlap, keep_forces=keep_forces,
                                  first=first, stop=stop, progress=(lambda s: progress(min(1.0, s / span)))
                                  if progress is not None and span else None)


def check_ranges(pieces: list[tuple[range, dict]]) -> list[dict]:
    """The ranges in window order, checked to cover the record once (every range but the one where the
    record ends weighed all its windows)."""
    ordered = sorted(pieces, key=lambda p: p[0].start)
    ended = False
    for chunk, piece in ordered:
        if ended and piece["n_windows"]:
            raise RuntimeError(f"windows {chunk.start}.. were weighed after the record's end")
        if not piece["last"] and piece["n_windows"] != len(chunk):
            raise RuntimeError(f"windows {chunk.start}-{chunk.stop - 1}: {piece['n_windows']} weighed")
        ended = ended or piece["last"]
    if not ended:
        raise RuntimeError("no range reached the record's end")
    return [piece for _chunk, piece in ordered]


def args_of_ranges(chunks: list[range], data: dict, record, cache_dir, attachments, keep_forces: bool):
    """The tasks' arguments of each range (the last one open-ended)."""
    last = chunks[-1]
    return lambda chunk: (data, record, chunk.start, None if chunk == last else chunk.stop, cache_dir, attachments,
                          keep_forces)


def weigh_file_chunked(runner, data: dict, record, expected_s: float | None, cache_dir=None, attachments=None,
                       keep_forces: bool = False, progress=None) -> dict:
    """A whole record weighed on ``runner`` in ranges of windows: :func:`core.weigh_file`'s result."""
    from core import merge_windows

    from ..schemas.wim import WimCaseSchema
    from ..tasks import preload

    runner.prestart(preload)
    opts = data["options"]
    chunks = window_chunks(expected_s, opts["window"], opts["overlap"], runner.workers)
    run = ChunkedRun(runner, wim_windows_task, args_of_ranges(chunks, data, record, cache_dir, attachments, keep_forces),
                     (lambda f: progress(f) is not False) if progress is not None else None)
    run.start(chunks)
    pieces = []
    try:
        while run.outstanding:
            pieces.append(run.next())
    except ChunkFailed as exc:
        raise exc.cause from None
    finally:
        run.stop()
    installation = WimCaseSchema.model_validate(data["case"]).to_installation()
    return merge_windows(check_ranges(pieces), installation, "the case's bridge")
