"""``axleload stream``: continuous records of traffic over a weigh-in-motion installation.

``axleload stream simulate CASE --duration S --seed N -o DIR`` simulates a traffic stream over the
installation of CASE (a case file of :class:`app.schemas.wim.WimCaseSchema`, e.g. ``axleload presets
show wim``) and writes ``DIR/record.csv`` or ``DIR/record.h5`` (the record), ``DIR/truth.json`` (every
vehicle: kind, configuration, lane, lateral position, speed, arrival, spacings, static axle loads)
and ``DIR/forces.npz`` (each axle's force while on the deck). Everything is validated and simulated
before the first file is written; each file is written atomically.
"""
from __future__ import annotations

import time
from pathlib import Path

from core import CaseError

from .errors import InputError

#: The longest record simulated (s): the record is held in memory (an hour of 12 channels at 500 Hz is 173 MB).
MAX_DURATION_S = 14400.0
#: ``--format auto`` writes CSV up to this duration (s), HDF5 beyond (a CSV hour is ~0.5 GB of text).
CSV_UP_TO_S = 600.0


def add_parsers(sub) -> None:
    """Register ``stream`` and its subcommands on the CLI's subparsers."""
    p = sub.add_parser("stream", help="continuous records of traffic over a weigh-in-motion installation")
    actions = p.add_subparsers(dest="stream_command", required=True)
    s = actions.add_parser("simulate", help="simulate a traffic stream over an installation: record and truth")
    s.add_argument("case", help="installation case file with a traffic block (e.g. `axleload presets show wim`)")
    s.add_argument("--duration", type=float, help="record length (s); default: the case's traffic.duration")
    s.add_argument("--seed", type=int, help="seed of the traffic and the noise; default: the case's traffic.seed")
    s.add_argument("--format", choices=["auto", "csv", "h5"], default="auto",
                   help=f"record format: measurements CSV or HDF5; auto (default): CSV up to {CSV_UP_TO_S:g} s, "
                        "HDF5 beyond")
    s.add_argument("-o", "--output", required=True, help="directory for record.csv|h5, truth.json, forces.npz")
    s.set_defaults(func=_cmd_simulate)


def load_wim_case(path):
    """Read and validate an installation case file (:class:`app.schemas.wim.WimCaseSchema`)."""
    from .cli import load_case_file
    from .schemas.wim import WimCaseSchema

    return load_case_file(path, WimCaseSchema)


def _cmd_simulate(args) -> int:
    from core import simulate_stream, write_forces, write_json_atomic, write_stream

    from .cli import _Progress

    case = load_wim_case(args.case)
    duration = case.traffic.duration if args.duration is None else args.duration
    if not (0 < duration <= MAX_DURATION_S):
        raise InputError(None, f"--duration: must be within 0..{MAX_DURATION_S:g} s, got {duration:g}")
    seed = case.traffic.seed if args.seed is None else args.seed
    if seed < 0:
        raise InputError(None, f"--seed: must be ≥ 0, got {seed}")
    fmt = args.format if args.format != "auto" else ("csv" if duration <= CSV_UP_TO_S else "h5")
    installation = case.to_installation()
    traffic = case.traffic.to_core(seed=seed)
    noise = case.noise.to_core(seed, case.kinematics)
    out_dir = Path(args.output)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(None, f"-o: {out_dir} exists and is not a directory")
    started = time.perf_counter()
    bridge = _model(case)
    progress = _Progress(f"{duration:g} s of traffic")
    try:
        record, truth = simulate_stream(bridge, installation, traffic, duration, sample_rate_hz=case.sample_rate,
                                        settings=case.solver.to_core(), noise=noise, progress=progress,
                                        temperature=case.temperature.to_core())
    finally:
        progress.close()
    elapsed = time.perf_counter() - started
    record_path = out_dir / f"record.{fmt}"
    write_stream(record, record_path)
    doc = truth.to_dict()
    doc["record"] = record_path.name
    write_json_atomic(doc, out_dir / "truth.json")
    write_forces(truth, out_dir / "forces.npz")
    lanes = ", ".join(f"lane {k}: {sum(v['lane'] == k and v['kind'] == 'truck' for v in doc['vehicles'])} trucks "
                      f"{sum(v['lane'] == k and v['kind'] == 'car' for v in doc['vehicles'])} cars"
                      for k in range(len(installation.lanes)))
    print(f"simulated {duration:g} s of traffic in {elapsed:.1f} s: {doc['trucks']} trucks, {doc['cars']} cars "
          f"({lanes}); {doc['clusters']} groups of vehicles on the bridge together, simulated in "
          f"{doc['segments']} pieces")
    print(f"record: {len(record.channels)} channels at {case.sample_rate:g} Hz ({record.n_samples} samples), "
          f"{record.hits.size} detector hits")
    print(f"written: {record_path}, {out_dir / 'truth.json'}, {out_dir / 'forces.npz'}")
    return 0


def _model(case):
    """The bridge's modes; a bad modes file is bad input naming bridge.file."""
    from core import modal_model

    try:
        return modal_model(case.bridge.to_core())
    except ValueError as exc:
        if isinstance(exc, CaseError):
            raise
        raise InputError(None, f"bridge.file: {exc}") from None
