// Table 2 in realistic setting 2 ("field": POST /api/reproductions/table2 with setting "field", as
// `axleload reproduce table2 --setting field`): each preset on a truth with partly fixed supports and a
// softened zone, identified through the nominal pinned slab before calibration and after the scale and
// the shape calibrations. The rows are core.table2.table2_field's.
import {meanStd} from "./sweep-stats.js";
import {csvLines, fmt, h, saveText} from "./util.js";

/** The columns of a field row: [key, heading] (the model, then the method). */
export const FIELD_COLUMNS = [
  ["before_crossing", "before calibration, whole-crossing (%)"],
  ["scale_crossing", "scale calibration, whole-crossing (%)"],
  ["shape_crossing", "shape calibration, whole-crossing (%)"],
  ["shape_paper", "shape calibration, paper's method (%)"],
];

/** The shape calibrations of a row's seeds: mean end share r, the segments, the residual before → after. */
function calibrationText(row) {
  const ups = (row.calibration_per_seed || []).map((c) => c?.shape?.update).filter(Boolean);
  if (!ups.length) return {share: "", segments: "", residual: ""};
  const mean = (key) => ups.reduce((s, u) => s + u[key], 0) / ups.length;
  return {
    share: fmt(mean("moment_reduction")),
    segments: ups.map((u) => (u.segment ? `${fmt(u.segment.start_m)}–${fmt(u.segment.end_m)} m × ${fmt(u.segment.factor)}`
      : "none")).join("; "),
    residual: `${fmt(mean("residual_before_percent"))} → ${fmt(mean("residual_percent"))}`,
  };
}

/** The field Table 2 as CSV: each column's mean and per-seed errors, the skill and the calibrations. */
export function fieldTable2Csv(t) {
  const head = ["case", "response", "axle"];
  for (const [key] of FIELD_COLUMNS) head.push(`${key}_percent`, `${key}_percent_std`, `${key}_percent_per_seed`);
  head.push("shape_crossing_skill", "end_share_r", "segments", "residual_percent_pinned_to_shape", "seeds");
  return csvLines(head, t.rows.map((r) => {
    const cal = calibrationText(r);
    const cells = [r.id, r.response, r.axle + 1];
    for (const [key] of FIELD_COLUMNS) {
      cells.push(r[`${key}_percent`], meanStd(r[`${key}_percent_per_seed`] || []).std, r[`${key}_percent_per_seed`]);
    }
    return [...cells, r.shape_crossing_skill, cal.share, cal.segments, cal.residual, t.seeds];
  }));
}

/** The view of a finished field Table 2 job (the elements the paper panel shows). */
export function fieldTable2View(t, job) {
  const rows = t.rows.map((r) => {
    const cal = calibrationText(r);
    return h("tr", {testid: "table2-field-row", "data-id": r.id, "data-axle": r.axle},
      h("th", {scope: "row"}, r.id), h("td", {class: "num"}, String(r.axle + 1)),
      ...FIELD_COLUMNS.map(([key]) => h("td", {class: "num", testid: `field-${key}`}, fmt(r[`${key}_percent`]))),
      h("td", {class: "num", testid: "field-skill"}, r.shape_crossing_skill == null ? "—" : fmt(r.shape_crossing_skill)),
      h("td", {class: "num"}, cal.share), h("td", {}, cal.segments), h("td", {class: "num"}, cal.residual));
  });
  return [
    h("p", {class: "meta run-label", testid: "table2-setting-label", "data-setting": "field"},
      h("strong", {}, "field-realistic (realistic setting 2)"),
      `: job ${job.id.slice(0, 8)} · mean over seeds ${t.seeds.join(", ")} · ${t.runtime_s.toFixed(1)} s. `
      + "The truth: the preset's slab with partly fixed supports (20 % off a central load's mid-span moment) and a "
      + "softened zone; the model: the nominal pinned slab, coarser, fewer modes; axle paths from detectors; "
      + "inertia from accelerometers S1, S2, S4. Error: eq. 28 (%), deflection, whole time on the span."),
    h("div", {class: "table-wrap"},
      h("table", {class: "data", testid: "table2-field"},
        h("caption", {}, "Table 2 in realistic setting 2: identification error (%) before and after calibration"),
        h("thead", {}, h("tr", {}, h("th", {}, "Case"), h("th", {}, "Axle"),
          ...FIELD_COLUMNS.map(([, label]) => h("th", {}, label)), h("th", {}, "dynamic skill, shape calibration"),
          h("th", {}, "end share r"), h("th", {}, "softened segment found"), h("th", {}, "residual % (pinned → shape)"))),
        h("tbody", {}, rows))),
    h("div", {class: "controls"}, h("button", {type: "button", class: "small", testid: "table2-csv",
      onclick: () => saveText(fieldTable2Csv(t), `axleload-table2-field-${job.id.slice(0, 8)}.csv`)}, "Table 2 (CSV)"),
    h("span", {class: "field-hint"}, "scale: the stiffness, mass and damping factors from one crawl run; shape: the "
      + "supports' rotational stiffness and a stiffness segment, then those factors (docs/accuracy.md). Skill: "
      + "1 − the identified force's error / a constant static load's.")),
  ];
}
