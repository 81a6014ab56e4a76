"""``axleload wim``: weigh the traffic of a continuous record.

``axleload wim CASE --measurements RECORD -o DIR`` finds every vehicle in RECORD (a measurements
CSV with unlabelled detector hits, or an HDF5 record: docs/measurements-format.md), weighs each
event through the installation of CASE (:class:`app.schemas.wim.WimCaseSchema`; its bridge is the
identification model) and writes ``DIR/vehicles.json``, ``DIR/vehicles.csv`` and ``DIR/report.md``.
The record is read in overlapping windows, so its length is bounded by the disk, not the memory.
Nothing is written when the case or the record is refused.
"""
from __future__ import annotations

import time
from pathlib import Path

from .errors import InputError


def add_parsers(sub) -> None:
    """Register ``wim`` on the CLI's subparsers."""
    p = sub.add_parser("wim", help="weigh the traffic of a continuous record: vehicle table and traffic report")
    p.add_argument("case", help="installation case file (e.g. `axleload presets show wim`); its vehicles are not used")
    p.add_argument("--measurements", required=True, help="the record: measurements CSV or HDF5 (.h5)")
    p.add_argument("-o", "--output", required=True, help="directory for vehicles.json, vehicles.csv, report.md")
    p.add_argument("--window", type=float, default=300.0, help="seconds of record processed at once (default 300)")
    p.add_argument("--overlap", type=float, default=30.0, help="overlap of consecutive windows (s, default 30)")
    p.add_argument("--model-uncertainty", type=float, default=0.0,
                   help="relative standard uncertainty of the model's scale added to each interval (e.g. 0.01)")
    p.add_argument("--gross-limit", type=float, default=400.0, help="legal gross weight (kN, default 400)")
    p.add_argument("--axle-limit", type=float, default=115.0, help="legal single-axle load (kN, default 115)")
    from .cli import add_executor_options

    add_executor_options(p)
    p.set_defaults(func=_cmd_wim)


def _cmd_wim(args) -> int:
    from core import LegalLimits, modal_model, weigh_file, write_wim_outputs

    from .cli import _Progress, cli_runner
    from .cli_stream import load_wim_case

    case = load_wim_case(args.case)
    record = Path(args.measurements)
    if not record.is_file():
        raise InputError(None, f"--measurements: no such file {record}")
    for name, value, lo in (("--window", args.window, 1.0), ("--overlap", args.overlap, 0.0)):
        if not (value == value and lo <= value < 1e6):
            raise InputError(None, f"{name}: must be within {lo:g}..1e6 s, got {value:g}")
    if args.overlap >= args.window:
        raise InputError(None, f"--overlap: must be shorter than the window ({args.window:g} s), got {args.overlap:g}")
    if not (0.0 <= args.model_uncertainty <= 0.5):
        raise InputError(None, f"--model-uncertainty: must be within 0..0.5, got {args.model_uncertainty:g}")
    out_dir = Path(args.output)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(None, f"-o: {out_dir} exists and is not a directory")
    installation = case.to_installation()
    runner = cli_runner(args)
    started = time.perf_counter()
    progress = _Progress("weighing")
    try:
        if runner is None:
            model = modal_model(installation.bridge)
            result = weigh_file(record, installation, model, model_uncertainty=args.model_uncertainty,
                                model_label="the case's bridge", window_s=args.window, overlap_s=args.overlap)
        else:
            result = _weigh_on(runner, case, record, args, progress)
    finally:
        progress.close()
        if runner is not None:
            runner.shutdown()
    elapsed = time.perf_counter() - started
    limits = LegalLimits(single_axle_n=args.axle_limit * 1e3, gross_n=args.gross_limit * 1e3)
    paths = write_wim_outputs(result, out_dir, limits)
    n_multi = sum(1 for e in result["events"] if e["multiple_presence"])
    print(f"weighed {result['record']['duration_s']:.0f} s of record in {elapsed:.1f} s: {len(result['vehicles'])} "
          f"truck(s), {result['cars']} car(s) counted, {len(result['events'])} event(s) ({n_multi} with several trucks)")
    print("written: " + ", ".join(str(p) for p in paths))
    return 0


def _weigh_on(runner, case, record: Path, args, progress) -> dict:
    """The record weighed in ranges of windows on ``runner`` (``--workers`` / ``--dask``): the same result."""
    from .jobs.wim_chunks import weigh_file_chunked
    from .schemas.streams import WimOptionsSchema

    options = WimOptionsSchema(window=args.window, overlap=args.overlap, model_uncertainty=args.model_uncertainty)
    data = {"case": case.model_dump(mode="json"), "options": options.model_dump(mode="json"), "stream": None}
    attachments = None
    if not runner.shares_disk:  # a cluster's workers get the record (and a modes file) as bytes
        file = data["case"]["bridge"].get("file")
        attachments = {file: Path(file).read_bytes()} if file else None
    source = str(record) if runner.shares_disk else (record.suffix, record.read_bytes())
    expected = _expected_s(record, case.to_installation())
    return weigh_file_chunked(runner, data, source, expected, None if runner.shares_disk else False, attachments,
                              progress=progress)


def _expected_s(record: Path, installation) -> float | None:
    from .jobs.wim import check_record

    try:
        return check_record(record, installation, "--measurements")
    except InputError:
        return None  # the weighing says what is wrong with it


def study_stream(args) -> int:
    """``axleload study stream [CASE] --duration S --seed N -o DIR``: simulate a stream, weigh it with
    and without detectors, score both (``DIR/stream_accuracy.json`` and ``.md``)."""
    from core import IDEALISED_STREAM, StreamSetting, presets, run_stream_study, stream_markdown, write_json_atomic

    from .cli import _Progress
    from .cli_stream import load_wim_case

    if args.case is None:
        from .schemas.wim import WimCaseSchema

        case = WimCaseSchema.model_validate(presets.preset("wim"))
    else:
        case = load_wim_case(args.case)
    if not (10.0 <= args.duration <= 14400.0):
        raise InputError(None, f"--duration: must be within 10..14400 s, got {args.duration:g}")
    if args.seed < 0:
        raise InputError(None, f"--seed: must be ≥ 0, got {args.seed}")
    out_dir = Path(args.output)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(None, f"-o: {out_dir} exists and is not a directory")
    installation = case.to_installation()
    kinds = ("detectors", "records") if installation.kinematics == "detectors" else ("records",)
    setting = StreamSetting() if args.setting == "realistic" else IDEALISED_STREAM
    progress = _Progress(f"{args.duration:g} s stream")
    try:
        study = run_stream_study(installation, case.traffic.to_core(seed=args.seed), args.duration, seed=args.seed,
                                 noise=case.noise.to_core(args.seed, case.kinematics), setting=setting,
                                 kinematics=kinds, progress=progress, temperature=case.temperature.to_core())
    finally:
        progress.close()
    from core import atomic_write

    out_dir.mkdir(parents=True, exist_ok=True)
    command = " ".join(f"axleload study stream {args.case or ''} --duration {args.duration:g} --seed {args.seed} "
                       f"--setting {args.setting} -o {args.output}".split())
    md = stream_markdown(study) + f"\nReproduce: `{command}`\n"
    write_json_atomic(study, out_dir / "stream_accuracy.json")
    atomic_write(out_dir / "stream_accuracy.md", lambda fh: fh.write(md.encode()))
    print(md)
    print(f"written: {out_dir / 'stream_accuracy.json'}, {out_dir / 'stream_accuracy.md'}")
    return 0
