"""The calibrated model's static influence lines against the truth's, realistic setting 2 ("field").

For the accuracy study's calibration (population seed ``--seed``: the calibration truck's road seed
``seed + 10 000``, its noise the setting's (seed 1001), as ``axleload study accuracy --setting field``), each of
three calibrations of the nominal pinned slab — the scale factors alone, the supports' rotational
stiffness then the factors, the supports and a stiffness segment then the factors
(:func:`core.field.updating.update_support`) — and the truth's own shape on the model's mesh: the
deflection at S1, S2, S4 and S5 under an axle (two wheels 1.8 m apart) in the slow lane (y = 2 m,
where the calibration truck drove) and in the fast lane (y = 6 m), peak and area against the truth's
(%). The issue's target: within 2 % at every station.

Run with ``python benchmarks/field_lines.py [--seed 1]`` (about a minute); prints a markdown table.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from core.bridge.cache import modal_model
from core.bridge.perturb import ModelError
from core.field.model import (
    IdentificationModel,
    build_model,
    calibrate,
    calibration_runs,
)
from core.field.updating import update_support
from core.responses.influence import influence_matrix, influence_surface
from core.studies import field_setting as fs
from core.studies.accuracy import field_setting
from core.vehicles.roughness import RoughnessSpec

LANES_Y_M = (2.0, 6.0)
TRACK_M = 1.8


def axle_line(model, station, x, y_centre):
    surf = influence_surface(model, station, "deflection")
    y = np.r_[np.full(x.size, y_centre - 0.5 * TRACK_M), np.full(x.size, y_centre + 0.5 * TRACK_M)]
    return influence_matrix([surf], np.r_[x, x], y).reshape(2, -1).sum(axis=0)


def line_errors(truth, model, stations) -> dict:
    """{(lane y, station): (peak %, area %)} of ``model`` against ``truth``."""
    x = np.linspace(0.01, truth.length_m - 0.01, 600)
    out = {}
    for y in LANES_Y_M:
        for st in stations:
            a, b = axle_line(truth, st, x, y), axle_line(model, st, x, y)
            out[(y, st.name)] = (100.0 * (b.max() / a.max() - 1.0), 100.0 * (b.sum() / a.sum() - 1.0))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    seed = parser.parse_args().seed
    s = field_setting()
    truth = modal_model(s.bridge)
    runs = calibration_runs(truth, s.model.calibration.vehicles, RoughnessSpec(phi0_m3=s.roughness_m3, seed=seed + 10_000),
                            s.stations, s.solver, s.settings, s.kinematics, s.model.calibration.free_vibration_s)
    runs = fs.noisy_calibration_runs(runs, s.settings.response, s.sensor_noise)
    nominal = s.model.bridge
    supports = update_support(nominal, s.stations, s.settings, runs, segments=False)
    shape = update_support(nominal, s.stations, s.settings, runs)
    true_shape = dataclasses.replace(nominal, support_rotational_stiffness=s.bridge.support_rotational_stiffness,
                                     softened_zone=s.bridge.softened_zone)
    used = [st for st in s.stations if st.name in s.settings.stations]
    rows = []
    for label, spec, up in (("scale factors only", nominal, None), ("supports, then factors", supports.spec, supports),
                            ("supports and a segment, then factors", shape.spec, shape),
                            ("the truth's shape on the model's mesh, then factors", true_shape, None)):
        c = calibrate(modal_model(spec), ModelError(), s.stations, s.settings, runs)
        model = build_model(IdentificationModel(bridge=spec), s.bridge, error=c.error)
        err = line_errors(truth, model, used)
        worst = {y: max(max(abs(p), abs(a)) for (yy, _), (p, a) in err.items() if yy == y) for y in LANES_Y_M}
        found = "" if up is None else (f"r = {up.moment_reduction:.3f}" + (
            "" if up.segment is None else f", {up.segment.start_m:g}–{up.segment.end_m:g} m × {up.segment.factor:.3f}"))
        cells = " | ".join(f"{err[(y, st.name)][0]:+.2f} / {err[(y, st.name)][1]:+.2f}" for y in LANES_Y_M for st in used)
        rows.append(f"| {label} | {found} | {c.stiffness_factor:.3f} | {c.residual_percent:.2f} | {cells} | "
                    f"{worst[LANES_Y_M[0]]:.2f} | {worst[LANES_Y_M[1]]:.2f} |")
    head = " | ".join(f"y = {y:g}: {st.name}" for y in LANES_Y_M for st in used)
    print(f"Calibration of population seed {seed} (road seed {seed + 10_000}); peak / area error %.\n")
    print(f"| calibration | found | stiffness × | residual % | {head} | worst, slow lane | worst, fast lane |")
    print("|---" * (6 + len(used) * len(LANES_Y_M)) + "|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
