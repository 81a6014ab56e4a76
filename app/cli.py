"""The ``axleload`` command line.

Every command validates the case with the same schema as the web API (:mod:`app.schemas`) and
calls the same engine entry points (:mod:`core`). Bad input prints one line per problem, naming the
field, and exits with status 2; outputs are written atomically (never half-written).
"""
from __future__ import annotations

import argparse
import gc
import json
import logging
import re
import sys
import time
from pathlib import Path

import numpy as np
from pydantic import ValidationError

from core import CaseError
from core import write_json_atomic

from .cli_calibrate import cmd_calibrate
from .errors import InputError

EXIT_BAD_INPUT = 2
DESCRIPTION = ("axleload: simulate vehicles crossing a bridge and identify the axle loads from the "
               "bridge's response. Bad input is reported one line per problem, naming the field, with "
               "exit status 2; nothing is written then.")


def _field_path(loc) -> str:
    return ".".join(str(p) for p in loc)


def format_validation_error(err: ValidationError) -> str:
    from .schemas import clean_loc

    lines = []
    for e in err.errors():
        loc = list(clean_loc(e["loc"]))
        msg = e["msg"].removeprefix("Value error, ")
        # Cross-field checks say which field they concern as "name: ..."; fold it into the path.
        match = re.match(r"^([a-z_][a-z0-9_.]*): (.*)$", msg, flags=re.S)
        if match:
            loc = [*loc, match.group(1)]
            msg = match.group(2)
        lines.append(f"{_field_path(loc) or '(case)'}: {msg}")
    return "\n".join(lines)


def load_case_file(path: str | Path, schema=None):
    """Read and validate a case file; returns the pydantic :class:`app.schemas.CaseSchema` (or ``schema``'s)."""
    from .schemas import CaseSchema

    schema = schema or CaseSchema
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(None, f"cannot read case file {path}: {exc.strerror}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(None, f"{path}: not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None
    try:
        case = schema.model_validate(data)
    except ValidationError as exc:
        raise InputError(None, format_validation_error(exc)) from None
    file = getattr(case.bridge, "file", None)
    if file is not None and not Path(file).is_absolute():
        case.bridge.file = str(path.parent / file)  # a modes file is named relative to its case file
    return case


def _cmd_run(args) -> int:
    from core import run_case

    case = load_case_file(args.case)
    started = time.perf_counter()
    progress = _Progress("simulating")
    try:
        result = run_case(_to_core(case), progress=progress)
    finally:
        progress.close()
    elapsed = time.perf_counter() - started
    data = result.to_dict()
    write_json_atomic(data, args.output)
    print(_summary(result, elapsed, args.output, data))
    return 0


def _identification_lines(data: dict) -> list[str]:
    """Identified loads in a result dictionary, one line per axle and per weighed vehicle."""
    block = data["identification"]
    lines = [f"identified by '{block['method']}' from {block['response']} at {', '.join(block['stations'])} "
             f"(inertia: {block['inertia']}; noise {100 * block['noise']['level']:g} % {block['noise']['model']})"
             if block.get("noise") else f"identified by '{block['method']}' from {block['response']}"]
    for ax in data["axles"]:
        text = f"  vehicle {ax['vehicle']} axle {ax['axle']}:"
        if "error_percent" in ax:
            text += f" error {ax['error_percent']:.2f} % (trimmed {ax['error_percent_trimmed']:.2f} %)"
        if "static_weight" in ax:
            text += f", static weight {ax['static_weight'] / 1e3:.2f} kN"
            if "static_weight_error_percent" in ax:
                text += f" ({ax['static_weight_error_percent']:+.2f} %)"
        lines.append(text)
    for v in block.get("vehicles", []):
        text = f"  vehicle {v['vehicle']} gross weight {v['gross_weight'] / 1e3:.2f} kN"
        if "error_percent" in v:
            text += f" ({v['error_percent']:+.2f} %, COST 323 class {v['cost323_class'] or 'none'})"
        lines.append(text)
    lines += _field_lines(block)
    return lines


def _field_lines(block: dict) -> list[str]:
    """Model, kinematics, residual and warnings of an identification block."""
    lines = []
    if "model" in block:
        lines.append(f"  model: {block['model']['label']}")
        calib = block["model"].get("calibration")
        if calib:
            lines.append(f"  calibration: stiffness × {calib['stiffness_factor']:.4f}, mass × "
                         f"{calib['mass_factor']:.4f}, residual {calib['residual_percent']:.2f} %")
    kin = block.get("kinematics")
    if kin:
        lines.append(f"  kinematics: {kin['label']}")
        for v in kin.get("vehicles", []):
            text = f"    vehicle {v['vehicle']}: speed {v['speed_m_s']:.3f} m/s"
            if "true_speed_m_s" in v:
                text += f" (true {v['true_speed_m_s']:.3f})"
            if v["spacings_m"]:
                text += ", spacings " + ", ".join(f"{x:.3f}" for x in v["spacings_m"]) + " m"
                if "true_spacings_m" in v:
                    text += " (true " + ", ".join(f"{x:.3f}" for x in v["true_spacings_m"]) + ")"
            lines.append(text)
    res = block.get("residual")
    if res:
        ratio = res.get("noise_ratio")
        lines.append(f"  residual: {res['relative_percent']:.3g} % of the records"
                     + ("" if ratio is None else f", {ratio:.3g} × the noise level"))
    return lines + _warning_lines(block)


def _warning_lines(block: dict) -> list[str]:
    """The identification's warnings, one line each."""
    return [f"warning: {w}" for w in block.get("warnings") or []]


def _summary(result, elapsed_s: float, output, data: dict | None = None) -> str:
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
    if data is not None and "identification" in data:
        lines += _identification_lines(data)
    lines.append(f"result written to {output}")
    return "\n".join(lines)


def _cmd_modes(args) -> int:
    from core import modal_model

    case = load_case_file(args.case)
    model = modal_model(case.to_core().bridge)
    write_json_atomic({"frequencies_hz": np.asarray(model.frequencies_hz).tolist()}, args.output)
    print("frequencies (Hz): " + ", ".join(f"{f:.3f}" for f in model.frequencies_hz))
    return 0


def _cmd_presets(args) -> int:
    from core import presets

    if args.action == "show":
        if args.name not in presets.all_names():
            raise InputError(None, f"unknown preset {args.name!r}; known: {', '.join(presets.all_names())}")
        print(json.dumps(presets.preset(args.name), indent=2))
        return 0
    width = max(len(n) for n in presets.all_names())
    for name in presets.all_names():
        print(f"{name:<{width}}  {presets.describe(name)}")
    return 0


def _cmd_reproduce(args) -> int:
    from core import table2

    seeds = tuple(range(1, args.seeds + 1))
    workers = args.workers
    if workers != "auto":
        try:
            workers = int(workers)
        except ValueError:
            raise InputError(None, f"--workers: must be an integer or 'auto', got {workers!r}") from None
        if workers < 1:
            raise InputError(None, f"--workers: must be at least 1, got {workers}")
    progress = _Progress("table 2")
    field = args.setting == "field"  # realistic setting 2: seeds from 6, beside the realistic rows
    try:
        if field:
            first = table2.FIELD_SEEDS[0]
            result = table2.table2_field(seeds=tuple(range(first, first + args.seeds)), progress=progress)
        else:
            result = table2.table2(seeds=seeds, progress=progress, workers=workers)
    finally:
        progress.close()
    paths = (table2.write_field_outputs if field else table2.write_outputs)(result, args.output)
    print((Path(args.output) / ("table2_field.md" if field else "table2.md")).read_text())
    print("written: " + ", ".join(str(p) for p in paths))
    return 0


class _Progress:
    """A progress callback (fraction done, 0..1) drawing a tqdm bar on stderr."""

    def __init__(self, label: str, enabled: bool | None = None):
        self.bar = None
        if sys.stderr.isatty() if enabled is None else enabled:
            from tqdm import tqdm  # (only for a bar that shows)

            # No monitor thread (the bar is refreshed by every call): `reproduce` forks workers, and
            # a process that forks should have no other thread.
            tqdm.monitor_interval = 0
            self.bar = tqdm(total=100, desc=label, unit="%", bar_format="{desc} {bar} {n:.0f}% [{elapsed}]")

    def __call__(self, fraction: float) -> None:
        if self.bar is not None:
            self.bar.n = min(100.0, 100.0 * float(fraction))
            self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _cmd_identify(args) -> int:
    from core import identify_case, read_records

    case = load_case_file(args.case)
    out = identify_case(_to_core(case), read_records(args.measurements))
    write_json_atomic(out, args.output)
    for entry in out["axles"]:
        weight = entry.get("static_weight")
        text = f"vehicle {entry['vehicle']} axle {entry['axle']}"
        if weight is not None:
            text += f": static weight {weight / 1e3:.2f} kN"
        print(text)
    for line in _field_lines(out["identification"]):
        print(line)
    print(f"result written to {args.output}")
    return 0


def _to_core(case):
    """The engine's case; a bad calibrated model file is bad input naming identification.model.file."""
    try:
        return case.to_core()
    except ValueError as exc:
        if isinstance(exc, CaseError):
            raise
        raise InputError(None, f"identification.model.file: {exc}") from None


def _cmd_study(args) -> int:
    if args.what == "stream":
        if args.setting not in ("realistic", "idealised"):
            raise InputError(None, f"--setting: the stream study has 'realistic' or 'idealised', got {args.setting!r} "
                                   "('field' is the accuracy study's realistic setting 2)")
        if args.lateral is not None or args.calibration is not None:
            raise InputError(None, f"--{'lateral' if args.lateral is not None else 'calibration'}: an option of the "
                                   "accuracy study only (the stream study estimates lateral positions from the records "
                                   "and calibrates as its setting says)")
        if args.workers is not None or args.dask is not None:
            raise InputError(None, f"--{'workers' if args.workers is not None else 'dask'}: the accuracy study's option; "
                                   "the stream study runs in this process")
        from .cli_wim import study_stream

        return study_stream(args)
    from dataclasses import replace

    from core import run_study, setting_from_case, study_csv, study_markdown
    from core import study as accuracy_study

    case = None if args.case is None else load_case_file(args.case)
    if args.trucks < 2 or args.trucks > 10000:
        raise InputError(None, f"--trucks: must be 2..10000, got {args.trucks}")
    if case is None:
        setting = accuracy_study.named_setting(args.setting, args.lateral, args.calibration or "scale")
    elif args.setting != "realistic":
        raise InputError(None, f"--setting {args.setting}: a case file gives its own setting (bridge, model, noise)")
    else:
        setting = replace(setting_from_case(case.to_core()), lateral=args.lateral or "lane_centre",
                          update_support=args.calibration == "supports")
    out_dir = Path(args.output)
    runner = cli_runner(args)
    progress = _Progress(f"{args.trucks} trucks")
    try:
        if runner is None:
            study = run_study(setting, args.trucks, args.seed, progress=progress)
        else:
            from .jobs.study import run_study_chunked

            study = run_study_chunked(runner, setting, args.trucks, args.seed, progress=progress,
                                      cache_dir=None if runner.shares_disk else False)
    finally:
        progress.close()
        if runner is not None:
            runner.shutdown()
    out_dir.mkdir(parents=True, exist_ok=True)
    command = (f"axleload study accuracy {args.case or ''} --setting {args.setting}"
               f"{'' if args.lateral is None else ' --lateral ' + args.lateral}"
               f"{'' if args.calibration is None else ' --calibration ' + args.calibration} --trucks {args.trucks} "
               f"--seed {args.seed} -o {args.output}")
    command = " ".join(command.split())
    write_json_atomic(study, out_dir / "accuracy.json")
    from core import atomic_write

    atomic_write(out_dir / "accuracy.csv", lambda fh: fh.write(study_csv(study).encode()))
    md = study_markdown(study, command)
    atomic_write(out_dir / "accuracy.md", lambda fh: fh.write(md.encode()))
    print(md)
    print(f"written: {out_dir / 'accuracy.json'}, accuracy.csv, accuracy.md")
    return 0


def add_executor_options(p) -> None:
    """``--workers N`` and ``--dask ADDRESS``: where a study's trucks or a record's windows run."""
    p.add_argument("--workers", type=int, default=None,
                   help="split the work over N local worker processes (the same result as one process)")
    p.add_argument("--dask", metavar="ADDRESS", default=None,
                   help="split the work over the Dask cluster at ADDRESS (tcp://host:8786), e.g. a `dask scheduler` "
                        "with `dask worker` processes that have axleload installed")


def cli_runner(args):
    """The runner ``--workers`` or ``--dask`` asks for (None: run in this process)."""
    from .runner import DaskRunner, ProcessRunner

    workers, dask = getattr(args, "workers", None), getattr(args, "dask", None)
    if workers is not None and dask is not None:
        raise InputError(None, "--dask: give either --workers or --dask, not both")
    if workers is not None:
        if not 1 <= workers <= 256:
            raise InputError(None, f"--workers: must be within 1..256, got {workers}")
        return ProcessRunner(workers)
    if dask is not None:
        if not re.fullmatch(r"(tcp|tls|inproc|ucx)://\S+", dask):
            raise InputError(None, f"--dask: must be a scheduler address such as tcp://host:8786, got {dask!r}")
        try:
            return DaskRunner(dask)
        except (OSError, TimeoutError) as exc:
            raise InputError(None, f"--dask: no Dask scheduler answers at {dask} ({exc})") from None
    return None


def _cmd_serve(args) -> int:
    import uvicorn

    from .main import create_app
    from .settings import Settings

    try:
        settings = Settings()
    except ValidationError as exc:
        raise InputError(None, format_validation_error(exc)) from None
    url = f"http://{'127.0.0.1' if args.host in ('0.0.0.0', '::') else args.host}:{args.port}"
    print(f"axleload serving at {url} (API docs {url}/docs); data in {settings.data_dir.resolve()}, "
          f"executor {settings.executor}", flush=True)
    uvicorn.run(create_app(settings), host=args.host, port=args.port, workers=1, log_level="info")
    return 0


def _cmd_sweep(args) -> int:
    from .schemas import SweepSchema
    from .service import JobService
    from .settings import Settings

    try:
        sweep = SweepSchema.model_validate(json.loads(Path(args.grid).read_text()))
    except OSError as exc:
        raise InputError(None, f"cannot read sweep file {args.grid}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise InputError(None, f"{args.grid}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except ValidationError as exc:
        raise InputError(None, format_validation_error(exc)) from None
    if args.keep_results:
        sweep = sweep.model_copy(update={"case_results": "stored"})
    try:
        settings = Settings(data_dir=args.data_dir, executor="process", max_workers=args.workers)
    except ValidationError as exc:
        raise InputError(None, format_validation_error(exc).replace("max_workers", "--workers")) from None
    service = JobService(settings)
    try:
        job = service.submit("sweep", sweep)  # an InputError names the grid entry
        progress = _Progress(f"sweep of {job.params['n_cases']} cases")
        while not (record := service.get(job.id)).finished:
            progress(record.progress / 100.0)
            time.sleep(0.1)
        progress(record.progress / 100.0)
        progress.close()
    finally:
        service.close()
    if record.status != "successful" and not service.result_file(job.id).exists():
        raise InputError(None, f"sweep failed: {record.error}")
    table = json.loads(service.result_file(job.id).read_text())  # (a sweep with failed cases has its table)
    write_json_atomic(table, args.output)
    failed = [r for r in table["rows"] if r["status"] != "successful"]
    where = (f"each case's result under {service.job_dir(job.id) / 'cases'}" if sweep.case_results == "stored"
             else "the table has each case's summary (--keep-results writes every case's full result too)")
    print(f"{len(table['rows'])} cases, {len(failed)} failed; table written to {args.output}; {where}")
    for r in failed:
        print(f"case {r['index']} {r['values']}: {r['error']}")
    return 0 if not failed else 1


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
    p = sub.add_parser("serve", help="start the web service (API and dashboard)")
    p.add_argument("--host", default="127.0.0.1", help="interface to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8000, help="port (default 8000)")
    p.set_defaults(func=_cmd_serve)
    p = sub.add_parser("sweep", help="run a grid of cases (same format as POST /api/sweeps)")
    p.add_argument("grid", help='sweep file: {"base": CASE, "grid": {"vehicles.0.speed": [5, 10]}, "seeds": [...]}')
    p.add_argument("-o", "--output", required=True, help="table of per-case results to write (JSON)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    p.add_argument("--data-dir", default="data", help="where job results are kept (default ./data)")
    p.add_argument("--keep-results", action="store_true",
                   help="write every case's full result (time histories, record views) under the data directory, "
                        "not only the table of summaries (slower; the sweep file's \"case_results\": \"stored\")")
    p.set_defaults(func=_cmd_sweep)
    p = sub.add_parser("presets", help="the paper's case studies as case files")
    p.add_argument("action", nargs="?", choices=["list", "show"], default="list")
    p.add_argument("name", nargs="?", help="preset to show")
    p.set_defaults(func=_cmd_presets)
    p = sub.add_parser("reproduce", help="reproduce the paper's results")
    p.add_argument("what", choices=["table2"])
    p.add_argument("-o", "--output", required=True, help="directory for table2.json/.csv/.md and figures.json")
    p.add_argument("--seeds", type=int, default=5, help="road/noise seeds averaged per row (default 5: seeds 1-5; "
                                                         "6-10 with --setting field)")
    p.add_argument("--setting", choices=["paper", "field"], default="paper",
                   help="paper (default): the idealised rows (table2.json/.csv/.md, figures.json); field: every "
                        "preset in realistic setting 2, before and after the scale and shape calibrations "
                        "(table2_field.json/.md; docs/accuracy.md; runs in this process)")
    p.add_argument("--workers", default="auto",
                   help="processes sharing the simulations, or 'auto' (default): this one plus as many as "
                        "cores stay idle, at most 4; the numbers do not depend on it")
    p.set_defaults(func=_cmd_reproduce)
    p = sub.add_parser("identify", help="identify axle loads from measured records (CSV)")
    p.add_argument("case", help="case file with bridge, vehicles (speeds, lanes, entry), stations, identification")
    p.add_argument("--measurements", required=True, help="measurements CSV (docs/measurements-format.md)")
    p.add_argument("-o", "--output", required=True, help="result file to write (JSON)")
    p.set_defaults(func=_cmd_identify)
    p = sub.add_parser("calibrate", help="calibrate the identification model with known (weighed) trucks")
    p.add_argument("case", help="case file: bridge, stations, road, identification (with the model to calibrate in "
                                "identification.model); its vehicles are the weighed trucks")
    p.add_argument("--records", help="measurements CSV of the calibration crossing (default: simulate each "
                                     "vehicle alone on the case's bridge)")
    p.add_argument("-o", "--output", required=True, help="calibrated model file to write (JSON)")
    p.set_defaults(func=cmd_calibrate)
    p = sub.add_parser("study", help="accuracy study over simulated traffic (COST 323)")
    p.add_argument("what", choices=["accuracy", "stream"],
                   help="accuracy: trucks crossing alone; stream: a continuous two-lane record weighed as an "
                        "installation does it (CASE: an installation case with a traffic block, default the wim "
                        "preset)")
    p.add_argument("case", nargs="?", help="case giving the bridge, stations, road and identification settings "
                                           "(default: the baseline bridge in the realistic setting of docs/accuracy.md)")
    p.add_argument("--trucks", type=int, default=100, help="accuracy: number of trucks (default 100)")
    p.add_argument("--seed", type=int, default=1, help="seed of the truck population or traffic (default 1)")
    p.add_argument("--duration", type=float, default=600.0, help="stream: record length (s, default 600)")
    p.add_argument("--setting", choices=["realistic", "field", "idealised"], default="realistic",
                   help="the truth and model (default realistic: model error, calibrated); accuracy also 'field', "
                        "realistic setting 2 (partly fixed supports, a softened zone, the nominal pinned model, "
                        "absolute sensor noise; docs/accuracy.md)")
    p.add_argument("--lateral", choices=["lane_centre", "estimated", "true"], default=None,
                   help="accuracy: the lateral position the identification is given: the lane's centre (default), "
                        "the estimate from a line of strain gauges across the span (setting 'field'), or the "
                        "truth, wander included (to compare with the idealised problem; refused by 'field')")
    p.add_argument("--calibration", choices=["scale", "supports"], default=None,
                   help="accuracy: calibrate the model's stiffness, mass and damping factors (default 'scale'), or "
                        "first its shape by model updating ('supports': the supports' rotational stiffness and, "
                        "where it lowers the residual, one segment's stiffness), then those factors")
    p.add_argument("-o", "--output", required=True, help="directory for accuracy.json, accuracy.csv, accuracy.md "
                                                         "(stream: stream_accuracy.json, stream_accuracy.md)")
    add_executor_options(p)
    p.set_defaults(func=_cmd_study)
    from . import cli_stream, cli_wim

    cli_stream.add_parsers(sub)
    cli_wim.add_parsers(sub)
    return parser


#: Commands that do one bounded piece of work and end. The cyclic garbage collector is off while
#: they run: their start-up imports a few hundred modules (numba's first compiled call another
#: hundred), and walking those long-lived objects again and again was about a tenth of a whole
#: `run`; what little cyclic garbage the work makes is freed with the process.
_ONE_SHOT = {"_cmd_run", "_cmd_modes", "_cmd_presets", "_cmd_reproduce", "_cmd_identify"}


def main(argv: list[str] | None = None) -> int:
    collecting = gc.isenabled()
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.func.__name__ in _ONE_SHOT:
            gc.disable()
        return _dispatch(args)
    finally:
        if collecting:
            gc.enable()  # as it was, for a caller that runs main() in its own process


def entry() -> int:
    """The ``axleload`` program (console script and ``python -m app.cli``): :func:`main`, then ready
    to end. The objects still alive are frozen (``gc.freeze``) so that the interpreter's final
    collection does not walk them all once more just before the process frees them anyway (about a
    tenth of a whole ``run``)."""
    code = main()
    gc.freeze()
    return code


def _dispatch(args) -> int:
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
    sys.exit(entry())
