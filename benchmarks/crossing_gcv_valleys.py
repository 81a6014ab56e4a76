"""Where the whole-crossing method's GCV has its valleys on the coarse α grid, and whether the
downhill walk from the grid's middle finds the same α as scoring every grid point.

``python benchmarks/crossing_gcv_valleys.py [--seeds 1,2,...] [--json PATH]`` identifies every case of
``benchmarks/crossing_trace.py`` (every preset idealised, deflection and strain, the baseline at 2 %
noise, and four realistic cases after calibration, whose calibration runs are identified too) at the
given road/noise seeds with every coarse grid point scored (factors of 100, α = 1e-8 … 1e16), and
prints per identification: the index of the full scan's minimum, that of the walk from the middle,
the local minima, and the GCV of a second valley relative to the main one.
"""
from __future__ import annotations

import argparse
import copy
import json
import os
import sys
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

HERE = Path(__file__).resolve()
sys.path.insert(0, str(HERE.parent.parent))
sys.path.insert(0, str(HERE.parent))

import numpy as np  # noqa: E402

import crossing_trace  # noqa: E402
from core.cases.case import run_case  # noqa: E402
from core.identification import crossing  # noqa: E402

COARSE = np.logspace(-8, 16, 13)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="1,2,3,4,5,6,7,8,9,10,11,12")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    scored: list[tuple[float, float]] = []
    original_scores, original_downhill = crossing._Normal.scores, crossing._downhill

    def scores(self, alpha, beta, want_trace=False):
        out = original_scores(self, alpha, beta, want_trace)
        m = self.sys.A.indptr.size - 1
        scored.append((float(alpha), m * out[0] / max(m - out[2], 1.0) ** 2))
        return out

    def every_point(score, n, start):  # the full scan, so that every coarse GCV value is known
        values = [score(i) for i in range(n)]
        return int(np.argmin(values))

    crossing._Normal.scores, crossing._downhill = scores, every_point
    Case = crossing_trace._case_class()
    rows = []
    try:
        for label, setting, _, case in crossing_trace._cases():
            for seed in seeds:
                c = copy.deepcopy(case)
                c["road"]["seed"] = seed
                c["identification"]["noise"]["seed"] = seed
                scored.clear()
                run_case(Case.model_validate(c).to_core())
                for start in range(len(scored) - COARSE.size + 1):  # each identification's coarse scan
                    block = scored[start:start + COARSE.size]
                    if not all(a == float(g) for (a, _), g in zip(block, COARSE)):
                        continue
                    gcv = np.array([v for _, v in block])
                    full = int(np.argmin(gcv))
                    walk = original_downhill(lambda i: float(gcv[i]), gcv.size, gcv.size // 2)
                    minima = [i for i in range(gcv.size) if (i == 0 or gcv[i] < gcv[i - 1])
                              and (i == gcv.size - 1 or gcv[i] <= gcv[i + 1])]
                    other = [float(gcv[i] / gcv[full]) for i in minima if i != full]
                    rows.append({"case": label, "setting": setting, "seed": seed, "full": full, "walk": walk,
                                 "minima": minima, "other_valley_relative_gcv": other})
                    print(f"{label} [{setting}] seed {seed}: full scan {full}, walk {walk}, minima {minima}"
                          + (f", other valley at {min(other):.3g}x the minimum" if other else ""), flush=True)
    finally:
        crossing._Normal.scores, crossing._downhill = original_scores, original_downhill
    differ = [r for r in rows if r["full"] != r["walk"]]
    two = [r for r in rows if r["other_valley_relative_gcv"]]
    print(f"{len(rows)} identifications: the walk differs from the full scan in {len(differ)}; "
          f"{len(two)} have a second valley, its GCV {min((min(r['other_valley_relative_gcv']) for r in two), default=float('nan')):.3g}"
          f"x the minimum's or more")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
