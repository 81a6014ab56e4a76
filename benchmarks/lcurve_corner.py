"""The L-curve rule (``regularization = "lcurve"``) on presets: how close its λ comes to the best one
of its grid, and how far round-off can move it.

For each preset (24×16 mesh), method (``paper``: per-step λ; ``crossing``: whole-crossing α), noise
level and noise seed, the identification runs with the L-curve rule and its curve is recorded; then
the identification runs once per grid value, giving the time-varying error (eq. 28, mean over
axles) at every λ. Printed: per method, the error at the chosen λ over the grid's smallest error
(median, 90th percentile, largest), and the largest move of the chosen λ, in grid steps, when the
curve's norms are perturbed by relative 1e-12 and 1e-8 (20 draws each).

Run with ``python benchmarks/lcurve_corner.py [seeds]`` (default seeds 4,5,6; about two minutes).
The rule's constants were chosen on seeds 1–3. These are records made by the identifying model
itself (no model error): a check of the rule, not of the method's field accuracy.
"""
from __future__ import annotations

import os
import sys
from contextlib import contextmanager
from dataclasses import replace

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

import core.identification.crossing as crossing  # noqa: E402
import core.identification.per_step as per_step  # noqa: E402
from core import presets  # noqa: E402
from core.bridge.cache import modal_model  # noqa: E402
from core.cases.case import identify_simulated, run_case  # noqa: E402
from core.identification import NoiseSpec  # noqa: E402
from core.simulation.metrics import error_percent  # noqa: E402

PRESETS = ("baseline", "inertia-no", "station-S1", "station-S2", "station-S4", "speed-5", "speed-20", "route-R1",
           "route-R3", "road-good", "road-poor", "two-vehicles-same-lane", "two-vehicles-two-lanes")
LEVELS = (0.01, 0.02, 0.05, 0.1)


@contextmanager
def recorded_lcurves():
    """Inside: every L-curve the identification methods draw is appended to the list yielded, as
    ``(grid, squared residual, squared solution norm)``; the rule itself is unchanged."""
    captured = []
    corner = per_step.lcurve_corner

    def spy(grid, res2, sol2):
        captured.append((np.array(grid), np.array(res2), np.array(sol2)))
        return corner(grid, res2, sol2)

    per_step.lcurve_corner = crossing.lcurve_corner = spy
    try:
        yield captured
    finally:
        per_step.lcurve_corner = crossing.lcurve_corner = corner


def curves(seeds) -> list[dict]:
    rows = []
    with recorded_lcurves() as captured:
        for name in PRESETS:
            data = presets.preset(name)
            data["bridge"]["mesh"] = {"nx": 24, "ny": 16}
            case = presets.case_from_dict(data)
            bridge = modal_model(case.bridge)
            res = run_case(replace(case, identification=None))

            def error(ident) -> float:
                return float(np.mean([error_percent(ident.axles[a].identified_force_n, ax.true_force_n,
                                                    (ax.position_x_m > 0) & (ax.position_x_m < bridge.length_m))
                                      for a, ax in enumerate(res.axles)]))

            methods = ("crossing",) if len(case.vehicles) > 1 else ("paper", "crossing")  # one station
            for method in methods:
                for level in LEVELS:
                    for seed in seeds:
                        ident = replace(case.identification, method=method, regularization="lcurve",
                                        noise=NoiseSpec(level=level, seed=seed))
                        captured.clear()
                        identify_simulated(bridge, replace(case, identification=ident), res)
                        (grid, res2, sol2), = captured
                        errors = [error(identify_simulated(bridge, replace(case, identification=replace(
                            ident, regularization=float(lam))), res)) for lam in grid]
                        rows.append({"preset": name, "method": method, "level": level, "seed": seed, "grid": grid,
                                     "res2": res2, "sol2": sol2, "errors": np.array(errors)})
    return rows


def worst_shift(grid, res2, sol2, rel: float, draws: int = 20) -> float:
    rng = np.random.default_rng(0)
    lam = per_step.lcurve_corner(grid, res2, sol2)
    return max(abs(np.log(per_step.lcurve_corner(grid, res2 * (1 + rel * rng.standard_normal(res2.shape)),
                                                 sol2 * (1 + rel * rng.standard_normal(sol2.shape))) / lam))
               for _ in range(draws)) / np.log(grid[1] / grid[0])


def main(argv) -> int:
    seeds = tuple(int(s) for s in argv[0].split(",")) if argv else (4, 5, 6)
    rows = curves(seeds)
    print(f"seeds {', '.join(map(str, seeds))}; noise {', '.join(f'{100 * v:g}' for v in LEVELS)} %\n")
    print("| method | L-curves | error / best on the grid: median | p90 | max | largest move (grid steps), "
          "1e-12 | 1e-8 |")
    print("|---|---|---|---|---|---|---|")
    for method in ("paper", "crossing"):
        sel = [r for r in rows if r["method"] == method]
        ratio = []
        for r in sel:
            lam = per_step.lcurve_corner(r["grid"], r["res2"], r["sol2"])
            ratio.append(r["errors"][int(np.argmin(np.abs(np.log(r["grid"] / lam))))] / np.min(r["errors"]))
        moves = [max(worst_shift(r["grid"], r["res2"], r["sol2"], rel) for r in sel) for rel in (1e-12, 1e-8)]
        print(f"| {method} | {len(sel)} | {np.median(ratio):.2f} | {np.percentile(ratio, 90):.2f} | "
              f"{np.max(ratio):.2f} | {moves[0]:.0f} | {moves[1]:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
