"""The accuracy study's tables: one row per truck as CSV (:func:`study_csv`) and the COST 323 table of
both methods as markdown (:func:`study_markdown`), from the ``accuracy.json`` dictionary of
:func:`core.studies.accuracy.run_study`."""
from __future__ import annotations

import csv
import io

import numpy as np


def study_csv(study: dict) -> str:
    """One row per truck: configuration, speed, lane, gross weight and the errors of both methods."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["truck", "configuration", "speed_m_s", "lane", "gross_weight_kn", "gross_error_best_percent",
                "gross_error_moses_percent", "max_axle_error_best_percent", "max_axle_error_moses_percent",
                "mean_dynamic_error_best_percent", "mean_dynamic_error_moses_percent", "residual_percent"])
    for r in study["trucks"]:
        t = r["truck"]
        w.writerow([t["index"], t["configuration"], f"{t['speed_m_s']:.3f}", t["lane"],
                    f"{t['gross_weight_n'] / 1e3:.2f}", f"{r['best']['gross_percent']:.3f}",
                    f"{r['moses']['gross_percent']:.3f}",
                    f"{max(abs(v) for v in r['best']['axle_percent']):.3f}",
                    f"{max(abs(v) for v in r['moses']['axle_percent']):.3f}",
                    f"{np.mean(r['best']['dynamic_percent']):.3f}", f"{np.mean(r['moses']['dynamic_percent']):.3f}",
                    f"{r['residual_percent']:.3f}"])
    return buf.getvalue()


def study_markdown(study: dict, command: str = "") -> str:
    """The study's COST 323 table (best method and Moses) as markdown."""
    s = study["setting"]
    lines = [f"# Accuracy study: {s['trucks']} trucks, seed {s['seed']}", ""]
    if command:
        lines += [f"Regenerate: `{command}`", ""]
    kin = s["kinematics"]
    if isinstance(kin, dict):
        kin = (f"axle detectors at x = {', '.join(f'{x:g}' for x in kin['positions_m'])} m, resolution "
               f"{1e3 * kin['resolution_s']:g} ms, jitter {1e3 * kin['jitter_s']:g} ms")
    lines += [f"Setting: {s['description']}", f"Model: {s['model']}", f"Kinematics: {kin}",
              f"COST 323 test conditions {s['test_conditions']}, environment {s['environment']}.", "",
              "| Criterion | n | best: mean % | std % | class | Moses: mean % | std % | class |",
              "|---|---|---|---|---|---|---|---|"]
    for c in ("gross_vehicle_weight", "group_of_axles", "single_axle", "axle_of_group"):
        b, m = study["cost323"][c], study["moses"]["cost323"][c]

        def f(v):
            return "–" if v is None else f"{v:.2f}"

        lines.append(f"| {c.replace('_', ' ')} | {b['n']} | {f(b['mean_percent'])} | {f(b['std_percent'])} | "
                     f"{_class_text(b)} | {f(m['mean_percent'])} | {f(m['std_percent'])} | {_class_text(m)} |")
    db, dm = study["dynamic_error_percent"], study["moses"]["dynamic_error_percent"]
    ob, om = study["cost323"]["overall"], study["moses"]["cost323"]["overall"]
    lines += ["", f"Overall class: best {ob or 'not classified'}, Moses {om or 'not classified'}"
              + (f" ({study['cost323']['overall_not_classified']})."
                 if study["cost323"].get("overall_not_classified") else "."),
              (f"Time-varying axle-force error (eq. 28, full crossing): best mean {db['mean']:.2f} % "
               f"(median {db['median']:.2f}, 95th percentile {db['p95']:.2f}); Moses mean {dm['mean']:.2f} %."),
              f"Identifications with a residual warning: {study['warnings_count']} of {s['trucks']}."]
    lines += _skill_lines(study)
    if study.get("calibration"):
        c = study["calibration"]
        damping = "not seen" if c["damping_ratio"] is None else f"{100 * c['damping_ratio']:.2f} %"
        lines.append(f"Calibration: stiffness × {c['stiffness_factor']:.4f}, mass × {c['mass_factor']:.4f}, "
                     f"damping {damping}, residual {c['residual_percent']:.2f} %.")
        up = c.get("support_update")
        if up:
            lines.append(f"Supports updated first: {100 * up['moment_reduction']:.1f} % of a central load's mid-span "
                         f"moment taken by the ends (k_r = {up['support_rotational_stiffness']:.4g} N·m/rad per m), "
                         + ("" if not up.get("segment") else "and a stiffness segment {start_m:g}–{end_m:g} m × "
                            "{factor:.3f}, ".format(**up["segment"]))
                         + f"residual {up['residual_before_percent']:.2f} % pinned → {up['residual_percent']:.2f} %.")
    return "\n".join(lines) + "\n"


def _skill_lines(study: dict) -> list[str]:
    """The dynamic skill (best method) by single axle and group total, overall and by truck class, and the
    lateral positions used."""
    sk = study.get("dynamic_skill")
    if not sk:
        return []

    def cell(b):
        return "–" if not b["n"] else f"{b['mean']:.2f} / {b['median']:.2f} ({b['n']})"

    out = ["", ("Dynamic skill 1 − E_identified / E_constant (eq. 28; E_constant: a constant equal to the true "
                "static load), best method, mean / median (n):"), "",
           "| trucks | single axles | group totals | every axle |", "|---|---|---|---|",
           f"| all | {cell(sk['single_axle'])} | {cell(sk['group_total'])} | {cell(sk['axle'])} |"]
    out += [f"| {c} | {cell(b['single_axle'])} | {cell(b['group_total'])} | {cell(b['axle'])} |"
            for c, b in sk["by_class"].items()]
    cov = study.get("coverage") or {}
    if cov.get("gross_weight") is not None:
        groups = (f"{100 * cov['group']:.0f} % of groups ({cov['n']['group']}), " if cov.get("group") is not None
                  else "")
        out += ["", (f"95 % intervals on the static weights hold the truth for {100 * cov['gross_weight']:.0f} % of "
                     f"gross weights ({cov['n']['gross_weight']}), {groups}{100 * cov['axle']:.0f} % of axle loads "
                     f"({cov['n']['axle']}).")]
    if cov.get("samples") is not None:
        out += ["", (f"95 % bands on the time-varying forces hold the true force at {100 * cov['samples']:.1f} % of the "
                     f"axles' samples ({cov['n']['samples']})" + (f", {100 * cov['group_samples']:.1f} % of the group "
                     f"totals' ({cov['n']['group_samples']})" if cov.get("group_samples") is not None else "") + ".")]
    lat = study.get("lateral_error_m") or {}
    if lat.get("n"):
        out += ["", (f"Lateral position given to the identification: {study['setting']['lateral'].replace('_', ' ')} "
                     f"(RMS error {lat['rms_error_m']:.3f} m, largest {lat['max_abs_error_m']:.3f} m).")]
    return out


def _class_text(row: dict) -> str:
    """A criterion's class for a table: the class, "not classified (n = 3 weighings, at least 10 needed)",
    or "–" when nothing was weighed."""
    if row.get("class"):
        return row["class"]
    return f"not classified ({row['not_classified']})" if row.get("n") else "–"
