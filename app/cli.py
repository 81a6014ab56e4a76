"""The ``axleload`` command line.

Every command validates the case with the same schema as the web API (:mod:`app.schemas`) and
calls the same engine entry points (:mod:`core`). Bad input prints one line per problem, naming the
field, and exits with status 2; outputs are written atomically (never half-written).
"""
from __future__ import annotations

import argparse
import json
import logging
import re
import sys
import time
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from core.errors import CaseError
from core.results import write_json_atomic

EXIT_BAD_INPUT = 2
DESCRIPTION = ("axleload: simulate vehicles crossing a bridge and identify the axle loads from the "
               "bridge's response. Bad input is reported one line per problem, naming the field, with "
               "exit status 2; nothing is written then.")


class InputError(Exception):
    """Bad user input; the message is shown as is."""


def _field_path(loc) -> str:
    return ".".join(str(p) for p in loc)


def format_validation_error(err: ValidationError) -> str:
    lines = []
    for e in err.errors():
        loc = [p for p in e["loc"] if not (isinstance(p, str) and p in {"beam", "plate", "modal", "force",
               "sdof", "quarter_car", "half_car", "truck", "function-after[_check()]"})]
        msg = e["msg"].removeprefix("Value error, ")
        # Cross-field checks say which field they concern as "name: ..."; fold it into the path.
        match = re.match(r"^([a-z_][a-z0-9_.]*): (.*)$", msg, flags=re.S)
        if match:
            loc = [*loc, match.group(1)]
            msg = match.group(2)
        lines.append(f"{_field_path(loc) or '(case)'}: {msg}")
    return "\n".join(lines)


def load_case_file(path: str | Path):
    """Read and validate a case file; returns the pydantic :class:`app.schemas.Case`."""
    from .schemas import Case

    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"cannot read case file {path}: {exc.strerror}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None
    try:
        case = Case.model_validate(data)
    except ValidationError as exc:
        raise InputError(format_validation_error(exc)) from None
    file = getattr(case.bridge, "file", None)
    if file is not None and not Path(file).is_absolute():
        case.bridge.file = str(path.parent / file)  # a modes file is named relative to its case file
    return case


def _cmd_run(args) -> int:
    from core.case import run_case

    case = load_case_file(args.case)
    started = time.perf_counter()
    result = run_case(case.to_core())
    elapsed = time.perf_counter() - started
    write_json_atomic(result.to_dict(), args.output)
    print(_summary(result, elapsed, args.output))
    return 0


def _summary(result, elapsed_s: float, output) -> str:
    lines = [f"simulated {result.time_s.size} steps ({result.time_s[-1]:.3f} s) in {elapsed_s:.3f} s",
             "bridge frequencies (Hz): " + ", ".join(f"{f:.2f}" for f in result.frequencies_hz[:6])
             + (" …" if result.frequencies_hz.size > 6 else "")]
    for ax in result.axles:
        # On the span as identification and the metrics count it: over a support the span feels nothing.
        on = (ax.position_x_m > 0.0) & (ax.position_x_m < result.bridge_length_m)
        f = ax.true_force_n[on] if on.any() else ax.true_force_n
        lines.append(f"vehicle {ax.vehicle} axle {ax.axle}: static {ax.static_load_n / 1e3:.2f} kN, "
                     f"on the bridge {f.min() / 1e3:.2f}..{f.max() / 1e3:.2f} kN")
    for name, st in result.stations.items():
        text = f"station {name}: max deflection {np.max(st.deflection_m) * 1e3:.4f} mm"
        if st.strain is not None:
            text += f", max strain {np.max(st.strain) * 1e6:.2f} µε"
        lines.append(text)
    lines.append(f"result written to {output}")
    return "\n".join(lines)


def _cmd_modes(args) -> int:
    from core.bridge.cache import modal_model

    case = load_case_file(args.case)
    model = modal_model(case.to_core().bridge)
    write_json_atomic({"frequencies_hz": np.asarray(model.frequencies_hz).tolist()}, args.output)
    print("frequencies (Hz): " + ", ".join(f"{f:.3f}" for f in model.frequencies_hz))
    return 0


def _cmd_presets(args) -> int:
    from core import presets

    if args.action == "show":
        if args.name not in presets.names():
            raise InputError(f"unknown preset {args.name!r}; known: {', '.join(presets.names())}")
        print(json.dumps(presets.preset(args.name), indent=2))
        return 0
    width = max(len(n) for n in presets.names())
    for name in presets.names():
        print(f"{name:<{width}}  {presets.describe(name)}")
    return 0


def _cmd_reproduce(args) -> int:
    from .reproduce import table2, write_outputs

    seeds = tuple(range(1, args.seeds + 1))
    result = table2(seeds=seeds, progress=_progress_bar("table 2") if sys.stderr.isatty() else None)
    paths = write_outputs(result, args.output)
    print((Path(args.output) / "table2.md").read_text())
    print("written: " + ", ".join(str(p) for p in paths))
    return 0


def _progress_bar(label: str):
    """A progress callback (fraction done) that draws on stderr."""
    def show(fraction: float) -> None:
        filled = int(30 * fraction)
        sys.stderr.write(f"\r{label} [{'#' * filled}{'.' * (30 - filled)}] {100 * fraction:5.1f} %")
        if fraction >= 1.0:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return show


def _cmd_identify(args) -> int:
    from core.bridge.cache import modal_model
    from core.measurements import identify_case_records, measured_result_dict, read_records

    case = load_case_file(args.case)
    if case.identification is None:
        raise InputError("identification: the case needs an 'identification' block")
    core_case = case.to_core()
    records = read_records(args.measurements)
    bridge = modal_model(core_case.bridge)
    ident, paths = identify_case_records(bridge, core_case, records)
    out = measured_result_dict(bridge, records, ident, paths, core_case.vehicles)
    write_json_atomic(out, args.output)
    for entry in out["axles"]:
        weight = entry.get("static_weight")
        text = f"vehicle {entry['vehicle']} axle {entry['axle']}"
        if weight is not None:
            text += f": static weight {weight / 1e3:.2f} kN"
        print(text)
    print(f"result written to {args.output}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="axleload", description=DESCRIPTION)
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="simulate a case file and write the result JSON")
    p.add_argument("case", help="case file (JSON)")
    p.add_argument("-o", "--output", required=True, help="result file to write (JSON)")
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("modes", help="compute the bridge's natural frequencies")
    p.add_argument("case", help="case file (JSON)")
    p.add_argument("-o", "--output", required=True, help="file to write ({\"frequencies_hz\": [...]})")
    p.set_defaults(func=_cmd_modes)
    p = sub.add_parser("presets", help="the paper's case studies as case files")
    p.add_argument("action", nargs="?", choices=["list", "show"], default="list")
    p.add_argument("name", nargs="?", help="preset to show")
    p.set_defaults(func=_cmd_presets)
    p = sub.add_parser("reproduce", help="reproduce the paper's results")
    p.add_argument("what", choices=["table2"])
    p.add_argument("-o", "--output", required=True, help="directory for table2.json/.csv/.md and figures.json")
    p.add_argument("--seeds", type=int, default=5, help="road/noise seeds averaged per row (default 5)")
    p.set_defaults(func=_cmd_reproduce)
    p = sub.add_parser("identify", help="identify axle loads from measured records (CSV)")
    p.add_argument("case", help="case file with bridge, vehicles (speeds, lanes, entry), stations, identification")
    p.add_argument("--measurements", required=True, help="measurements CSV (docs/measurements-format.md)")
    p.add_argument("-o", "--output", required=True, help="result file to write (JSON)")
    p.set_defaults(func=_cmd_identify)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return args.func(args)
    except InputError as exc:
        _report(str(exc))
    except CaseError as exc:
        _report(f"{exc.field}: {exc.message}")
    except OSError as exc:
        _report(str(exc))
    return EXIT_BAD_INPUT


def _report(text: str) -> None:
    """Print an error on stderr, every line (one per problem) starting with ``error: ``."""
    for line in text.splitlines() or [""]:
        print(f"error: {line}", file=sys.stderr)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
