"""The paper's Table 2 reproduced (and the data behind its figures): a study that returns data.

Every row of the paper's Table 2 is a preset (:mod:`core.cases.presets`), run for deflection and for
strain, identified with the paper's method and with the project's best one (``"crossing"``). A
single road realisation makes the no-inertia error in particular swing by a factor of three from
seed to seed, so each row is the **mean over several road and noise seeds** (``seeds``); the
per-seed values are kept. Simulations are shared between the rows that differ only in the
identification (station, noise, inertia), and modes and influence surfaces are cached; the
simulations can be shared among forked worker processes (``workers``).

:func:`table2` returns the rows and figure data; :func:`table2_csv`, :func:`table2_markdown` and
:func:`write_outputs` export them (the CLI's ``axleload reproduce table2`` and the service's job).
The same presets in realistic setting 2 ("field") are :func:`table2_field` (``axleload reproduce
table2 --setting field``, :mod:`core.studies.table2_field`).
"""
from __future__ import annotations

import copy
import csv
import io
import json
import logging
import multiprocessing
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..cases import presets
from ..bridge.cache import modal_model
from ..cases.case import identify_simulated
from ..fileio import atomic_write, write_json_atomic
from ..responses.influence import influence_surface
from ..simulation.metrics import axle_errors, dynamic_skill
from ..vehicles.kinematics import on_span
from ..simulation.results import KINEMATICS_EXACT, MODEL_NOT_GIVEN
from ..responses.rows import inertia_response
from ..simulation.solver import simulate
# realistic setting 2 ("field"), the same presets: axleload reproduce table2 --setting field
from .table2_field import FIELD_SEEDS, table2_field, table2_field_markdown, write_field_outputs  # noqa: F401

log = logging.getLogger(__name__)

BEST_METHOD = "crossing"
DEFAULT_SEEDS = (1, 2, 3, 4, 5)
#: Extra rows (not in the paper): the baseline with the inertia term from three accelerometers.
EXTRA_ROWS = {"baseline-sensors": ("baseline", {"identification.inertia": "sensors",
                                                "identification.accelerometers": ["S1", "S2", "S4"]})}


def _case_dict(name: str) -> dict:
    if name in EXTRA_ROWS:
        base, overrides = EXTRA_ROWS[name]
        case = presets.preset(base)
        for path, value in overrides.items():
            presets.set_path(case, path, value)
        return case
    return presets.preset(name)


def _seeded(case: dict, seed: int) -> dict:
    case = copy.deepcopy(case)
    case["road"]["seed"] = seed
    case["identification"].setdefault("noise", {})["seed"] = seed
    return case


def _simulation_key(case: dict) -> str:
    """Cases that differ only in ``identification`` share one simulation."""
    return json.dumps({k: v for k, v in case.items() if k != "identification"}, sort_keys=True)


def table2(seeds: Sequence[int] = DEFAULT_SEEDS, progress: Callable[[float], None] | None = None,
           workers: int | str = 1) -> dict:
    """Run every row; returns ``{"rows": [...], "runtime_s": ..., ...}`` and the figure data.

    Parameters
    ----------
    seeds : sequence of int
        Road and noise seeds; each row is the mean over them.
    progress : callable, optional
        Called with the fraction of (row, seed) pairs done, 0..1.
    workers : int or "auto"
        Processes to share the simulations among. With more than one (and where processes can be
        forked), the first row's simulation and identifications run here, which loads what every
        run needs once (modes, compiled loops, static fields); the other simulations then go to
        forked copies of this process. ``"auto"``: this process plus as many as the machine left
        idle while that first row ran (at most :data:`MAX_AUTO_WORKERS`; on a shared machine a
        worker without a free core only adds work). Every simulation and identification is the
        same computation either way, so the numbers do not depend on ``workers``.
    """
    started = time.perf_counter()
    if workers != "auto" and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"workers: must be a positive integer or 'auto', got {workers!r}")
    ticks = _cpu_ticks() if workers == "auto" else None
    names = presets.names() + list(EXTRA_ROWS)
    items = [(name, seed, _seeded(_case_dict(name), seed)) for name in names for seed in seeds]
    parallel = _parallel(workers, len(items))  # tasks planned for workers (run here if none are idle)
    # Cases that differ only in their identification share one simulation: one task per simulation.
    groups: dict = {}
    for index, (name, _, case_dict) in enumerate(items):
        key = _simulation_key(case_dict)
        if parallel and name in EXTRA_ROWS:
            # An extra row may need what no paper row does (the accelerometer estimate's filters, a
            # large import): all its seeds in one task, so that one worker alone loads it.
            key = ("row", name)
        groups.setdefault(key, []).append(index)
    common = next(i for i, item in enumerate(items) if item[:2] == ("baseline", seeds[0]))
    members = list(groups.values())
    if parallel and len(members[0]) > 1:
        # Only the first row of the first simulation runs before the workers are forked (the rest of
        # its rows are a task of their own, simulated again: cheaper than keeping a core idle).
        members[:1] = [members[0][:1], members[0][1:]]
    tasks = [([(i, *items[i]) for i in group], seeds[0], common if common in group else None) for group in members]

    outcomes: dict[int, tuple] = {}
    common_figures = None
    done = 0

    def collect(result) -> None:
        nonlocal common_figures, done
        per_item, figures_common = result
        for index, *outcome in per_item:
            outcomes[index] = outcome
        if figures_common is not None:
            common_figures = figures_common
        done += len(per_item)
        if progress is not None:
            progress(done / len(items))

    collect(_run_task(tasks[0]))
    rest = tasks[1:]
    if workers == "auto":
        workers = _idle_workers(ticks, _cpu_ticks())
        log.info("table 2: %d process(es) for the other rows (from the cores left idle so far)", workers)
    if parallel and workers > 1 and len(rest) > 1:
        context = multiprocessing.get_context("fork")
        # The longest tasks first (an extra row's, which loads its own modules, then by size), so
        # that no worker is left with a long one at the end.
        rest = sorted(rest, key=lambda task: (task[0][0][1] not in EXTRA_ROWS, -len(task[0])))
        with context.Pool(min(int(workers), len(rest))) as pool:
            for result in pool.imap_unordered(_run_task, rest):
                collect(result)
    else:
        for task in rest:
            collect(_run_task(task))

    rows, figures = [], {}
    for name in names:
        per_row: dict[tuple, dict[str, list]] = {}
        for index in (i for i, item in enumerate(items) if item[0] == name):
            errors, item_figures = outcomes[index]
            for response, a, method, full, trimmed, skill in errors:
                bucket = per_row.setdefault((response, a), {})
                bucket.setdefault(method, []).append(full)
                bucket.setdefault(method + "_trimmed", []).append(trimmed)
                bucket.setdefault(method + "_skill", []).append(skill)
            if item_figures:
                figures[name] = item_figures
        for (response, axle), vals in per_row.items():
            rows.append({
                "id": name, "response": response, "axle": axle,
                "error_percent": float(np.mean(vals["paper"])),
                "paper_percent": presets.paper_value(name, response, axle) if name in presets.names() else None,
                "best_error_percent": float(np.mean(vals[BEST_METHOD])),
                "best_method": BEST_METHOD,
                "error_percent_trimmed": float(np.mean(vals["paper_trimmed"])),
                "best_error_percent_trimmed": float(np.mean(vals[BEST_METHOD + "_trimmed"])),
                "error_percent_per_seed": [float(v) for v in vals["paper"]],
                "best_error_percent_per_seed": [float(v) for v in vals[BEST_METHOD]],
                "dynamic_skill": _mean_finite(vals["paper_skill"]),
                "best_dynamic_skill": _mean_finite(vals[BEST_METHOD + "_skill"]),
                "best_dynamic_skill_per_seed": [None if not np.isfinite(v) else float(v)
                                                for v in vals[BEST_METHOD + "_skill"]],
            })
    figures["_common"] = common_figures
    return {"rows": rows, "seeds": list(seeds), "runtime_s": time.perf_counter() - started,
            "figures": figures}


def _mean_finite(values) -> float | None:
    """The mean of the finite values (None when there is none: a constant true force has no skill)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else None


def _parallel(workers: int | str, n_tasks: int) -> bool:
    """Whether workers may be forked: asked for, something to share, and a platform that forks."""
    return (workers == "auto" or workers > 1) and n_tasks > 1 and "fork" in multiprocessing.get_all_start_methods()


#: At most this many processes with ``workers="auto"``.
MAX_AUTO_WORKERS = 4


def _cpu_ticks() -> tuple[int, int] | None:
    """The machine's idle and total CPU time so far, summed over its CPUs (clock ticks), or None
    where ``/proc/stat`` does not tell (not Linux)."""
    try:
        with open("/proc/stat", encoding="ascii") as fh:
            values = [int(v) for v in fh.readline().split()[1:9]]  # user nice system idle iowait irq softirq steal
    except (OSError, ValueError):
        return None
    if len(values) < 5:
        return None
    return values[3] + values[4], sum(values)


def _idle_workers(before: tuple[int, int] | None, after: tuple[int, int] | None, cpus: int | None = None,
                  limit: int = MAX_AUTO_WORKERS) -> int:
    """This process plus the cores left idle between two :func:`_cpu_ticks` readings, 1..``limit``.

    The process itself kept one core busy meanwhile, so the idle share is what the others left.
    """
    if before is None or after is None or after[1] <= before[1]:
        return 1
    if cpus is None:
        try:
            cpus = len(os.sched_getaffinity(0))
        except AttributeError:  # (not on Linux; /proc/stat is not there either)
            cpus = os.cpu_count() or 1
    idle_cores = (os.cpu_count() or cpus) * (after[0] - before[0]) / (after[1] - before[1])
    return max(1, min(int(limit), int(cpus), 1 + int(idle_cores + 0.5)))


def _run_task(task) -> tuple[list, dict | None]:
    """The simulations and identifications of some rows; rows that share a simulation share it here.

    ``task`` is ``(items, first_seed, common)`` with ``items`` a list of ``(index, name, seed,
    case_dict)`` and ``common`` the index of the item whose simulation the common figures use (or
    None). Returns ``([(index, errors, figures), ...], common_figures)``: ``errors`` a list of
    ``(response, axle, method, error %, trimmed error %, dynamic skill)`` in the order they were computed
    (the skill :func:`~core.simulation.metrics.dynamic_skill` over the steps on the span), ``figures``
    the item's figure data (first seed only, else empty), ``common_figures`` those of
    :func:`_common_figures` (None unless ``common`` is given).
    """
    items, first_seed, common = task
    sims: dict[str, tuple] = {}
    out, figures_common = [], None
    for index, _name, seed, case_dict in items:
        case = presets.case_from_dict(case_dict)
        key = _simulation_key(case_dict)
        if key not in sims:
            bridge = modal_model(case.bridge)
            sims[key] = (bridge, simulate(bridge, case.vehicles, case.road, case.stations, case.settings))
        bridge, sim = sims[key]
        errors, figs = [], {}
        for response in ("deflection", "strain"):
            for method in ("paper", BEST_METHOD):
                ident_settings = replace(case.identification, response=response, method=method)
                ident = identify_simulated(bridge, replace(case, identification=ident_settings), sim)
                for a, ax in enumerate(sim.axles):
                    full, trimmed = axle_errors(ax.position_x_m, ident.axles[a].identified_force_n,
                                                ax.true_force_n, bridge.length_m)
                    skill = dynamic_skill(ident.axles[a].identified_force_n, ax.true_force_n, ax.static_load_n,
                                          on_span(ax.position_x_m, bridge.length_m))
                    errors.append((response, a, method, full, trimmed, skill))
                    if seed == first_seed:
                        fig = figs.setdefault(response, {"time": sim.time_s.tolist()})
                        fig[f"axle{a}_true"] = ax.true_force_n.tolist()
                        fig[f"axle{a}_static"] = ax.static_load_n
                        fig[f"axle{a}_{method}"] = _json_list(ident.axles[a].identified_force_n)
        out.append((index, errors, figs))
        if index == common:
            figures_common = _common_figures(bridge, sim, first_seed)
    return out, figures_common


def _json_list(values) -> list:
    """Floats as a JSON-ready list, None where not finite (no time step identified there)."""
    arr = np.asarray(values, dtype=float)
    out = arr.tolist()
    for i in np.flatnonzero(~np.isfinite(arr)):
        out[i] = None
    return out


def _common_figures(bridge, sim, seed: int) -> dict:
    """Figures 3–5: the road profile, the response decomposition and S5's influence surface.

    ``bridge`` and ``sim`` are the baseline's at ``seed``.
    """
    case = presets.case_from_dict(_seeded(presets.preset("baseline"), seed))
    s5 = next(s for s in case.stations if s.name == "S5")
    x = np.linspace(presets.APPROACH_M, bridge.length_m, 600)
    total = sim.stations["S5"].deflection_m
    inertia = inertia_response(bridge, s5, sim.modal_acceleration)
    return {
        "road_profile": {"x": x.tolist(), "elevation": sim.road.elevation(x).tolist()},
        "decomposition_S5_deflection": {"time": sim.time_s.tolist(), "total": total.tolist(),
                                        "inertia": inertia.tolist(), "interaction": (total - inertia).tolist()},
        "influence_surface_S5_deflection": influence_surface(bridge, s5).on_grid(49, 33),
    }


def write_outputs(result: dict, out_dir: str | Path) -> list[Path]:
    """``table2.json``, ``table2.csv``, ``table2.md`` and ``figures.json`` in ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures = result["figures"]
    summary = {k: v for k, v in result.items() if k != "figures"}
    paths = [write_json_atomic(summary, out / "table2.json"), write_json_atomic(figures, out / "figures.json")]
    paths.append(atomic_write(out / "table2.csv", lambda fh: fh.write(table2_csv(result).encode())))
    paths.append(atomic_write(out / "table2.md", lambda fh: fh.write(table2_markdown(result).encode())))
    return paths


def table2_csv(result: dict) -> str:
    """The rows as CSV text (errors in %, four decimals)."""
    cols = ["id", "response", "axle", "error_percent", "paper_percent", "best_error_percent", "best_method",
            "error_percent_trimmed", "best_error_percent_trimmed"]
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(cols)
    for r in result["rows"]:
        w.writerow([r[c] if not isinstance(r[c], float) else f"{r[c]:.4f}" for c in cols])
    return buf.getvalue()


def table2_markdown(result: dict) -> str:
    """The rows as a markdown table beside the paper's values."""
    seeds = result["seeds"]
    lines = [
        "# Table 2, reproduced",
        "",
        f"Identification error (eq. 28, %, whole time on the bridge), mean over road/noise seeds {seeds}. "
        "'paper' is the paper's method (per-step Tikhonov, λ by GCV); 'best' is the whole-crossing method. "
        "Inertia 'full' uses the simulation's whole-bridge accelerations (the paper's idealisation).",
        "",
        f"Identification model: {MODEL_NOT_GIVEN}; axle paths: {KINEMATICS_EXACT}. The field-realistic "
        "setting is benchmarks/field_accuracy.py (docs/accuracy.md).",
        "",
        "| Case | Axle | Deflection: paper's value | ours, paper's method | ours, best | Strain: paper's value | ours, paper's method | ours, best |",
        "|---|---|---|---|---|---|---|---|",
    ]
    by = {(r["id"], r["axle"], r["response"]): r for r in result["rows"]}
    seen = []
    for r in result["rows"]:
        if (r["id"], r["axle"]) not in seen:
            seen.append((r["id"], r["axle"]))
    fmt = lambda v: "–" if v is None else f"{v:.2f}"  # noqa: E731
    for name, axle in seen:
        d, s = by[(name, axle, "deflection")], by[(name, axle, "strain")]
        lines.append(f"| {name} | {axle} | {fmt(d['paper_percent'])} | {fmt(d['error_percent'])} | "
                     f"{fmt(d['best_error_percent'])} | {fmt(s['paper_percent'])} | {fmt(s['error_percent'])} | "
                     f"{fmt(s['best_error_percent'])} |")
    lines += ["", ("Dynamic skill 1 − E / E_constant (eq. 28; E_constant: a constant equal to the true static load; "
                   "1 is the true force, 0 no better than the static load), mean over the seeds:"), "",
              "| Case | Axle | Deflection: paper's method | best | Strain: paper's method | best |",
              "|---|---|---|---|---|---|"]
    for name, axle in seen:
        d, s = by[(name, axle, "deflection")], by[(name, axle, "strain")]
        lines.append(f"| {name} | {axle} | {fmt(d.get('dynamic_skill'))} | {fmt(d.get('best_dynamic_skill'))} | "
                     f"{fmt(s.get('dynamic_skill'))} | {fmt(s.get('best_dynamic_skill'))} |")
    lines += ["", f"Runtime: {result['runtime_s']:.2f} s.", ""]
    return "\n".join(lines)
