// A sweep's numbers per value: the mean ± standard deviation over the Monte-Carlo seeds of each axle's
// errors and static weight (one row per swept value), and the sweep as CSV files (its cases, and these
// statistics), built in the page from the sweep's own table.
import {csvLines, fmt, h, saveText, tidy} from "./util.js";

const axleKey = (a) => `${a.vehicle}:${a.axle}`;
const QUANTITIES = [["error_percent", "Error (%)", 1], ["error_percent_trimmed", "Trimmed (%)", 1],
                    ["static_weight", "Static weight (kN)", 1e-3]];

/** Mean and sample standard deviation (n − 1; null for one value) of numbers. */
export function meanStd(values) {
  const n = values.length;
  if (!n) return {n, mean: null, std: null};
  const mean = values.reduce((a, b) => a + b, 0) / n;
  const std = n > 1 ? Math.sqrt(values.reduce((a, v) => a + (v - mean) ** 2, 0) / (n - 1)) : null;
  return {n, mean, std};
}

/** Every axle the sweep's rows name, in order of appearance. */
function axlesOf(rows) {
  const axles = [];
  for (const row of rows) for (const a of row.axles || []) if (!axles.some((b) => axleKey(b) === axleKey(a))) axles.push(a);
  return axles;
}

/** The successful cases grouped by their swept values other than the seed: [{values, rows, stats}]. */
export function valueGroups(table) {
  const params = (table.parameters || []).filter((p) => p !== "seed");
  const rows = (table.rows || []).filter((r) => r.status === "successful");
  const axles = axlesOf(rows);
  const groups = new Map();
  for (const row of rows) {
    const key = JSON.stringify(params.map((p) => row.values?.[p]));
    if (!groups.has(key)) groups.set(key, {values: Object.fromEntries(params.map((p) => [p, row.values?.[p]])), rows: []});
    groups.get(key).rows.push(row);
  }
  for (const g of groups.values()) {
    g.stats = axles.map((a) => Object.fromEntries(QUANTITIES.map(([q, , scale]) => [q, meanStd(g.rows
      .map((r) => (r.axles || []).find((b) => axleKey(b) === axleKey(a))?.[q])
      .filter((v) => typeof v === "number").map((v) => v * scale))])));
  }
  return {params, axles, groups: [...groups.values()]};
}

const pm = (s) => (s.mean === null ? "—" : s.std === null ? fmt(s.mean) : `${fmt(s.mean)} ± ${fmt(s.std)}`);
const axleName = (a) => `Vehicle ${a.vehicle + 1} · axle ${a.axle + 1}`;

/** The table of mean ± std per value (only when some value has more than one case: seeds); `shown(path, v)`
 * is a value as the sweep shows it (a fraction in %). */
export function statsSection(table, titleOf, shown = (p, v) => v) {
  const {params, axles, groups} = valueGroups(table);
  if (!groups.some((g) => g.rows.length > 1)) return null;
  return h("div", {class: "table-wrap"},
    h("table", {class: "data sweep", testid: "sweep-stats"},
      h("caption", {}, "Per value: the mean ± standard deviation (n − 1) over its seeds; n: the cases that finished"),
      h("thead", {},
        h("tr", {}, params.map((p) => h("th", {rowspan: 2, scope: "col"}, titleOf(p))), h("th", {rowspan: 2, scope: "col", class: "num"}, "n"),
          axles.map((a) => h("th", {colspan: QUANTITIES.length, scope: "colgroup", class: "group"}, axleName(a)))),
        h("tr", {}, axles.map(() => QUANTITIES.map(([, text], i) => h("th", {scope: "col", class: `num${i ? "" : " group-start"}`}, text))))),
      h("tbody", {}, groups.map((g) => h("tr", {testid: "sweep-stats-row"},
        params.map((p) => h("th", {scope: "row", class: typeof g.values[p] === "number" ? "num" : null},
          typeof g.values[p] === "number" ? tidy(shown(p, g.values[p])) : String(g.values[p]))),
        h("td", {class: "num"}, String(g.rows.length)),
        g.stats.map((s) => QUANTITIES.map(([q], i) => h("td", {class: `num${i ? "" : " group-start"}`, "data-quantity": q},
          pm(s[q])))))))));
}

/** The sweep's cases as CSV: each case's values, status and each axle's errors (%) and static weight (N). */
export function casesCsv(table) {
  const params = table.parameters || [];
  const axles = axlesOf(table.rows || []);
  const tag = (a) => `v${a.vehicle}.a${a.axle}`;
  const head = ["case", ...params, "status", ...axles.flatMap((a) => [`${tag(a)}.error_percent`,
    `${tag(a)}.error_percent_trimmed`, `${tag(a)}.static_weight_n`]), "error"];
  return csvLines(head, (table.rows || []).map((r) => [r.index, ...params.map((p) => r.values?.[p]), r.status,
    ...axles.flatMap((a) => {
      const x = (r.axles || []).find((b) => axleKey(b) === axleKey(a)) || {};
      return [x.error_percent, x.error_percent_trimmed, x.static_weight];
    }), r.error ?? ""]));
}

/** The per-value statistics as CSV (mean, std, n of each axle's quantities; static weight in kN). */
export function statsCsv(table) {
  const {params, axles, groups} = valueGroups(table);
  const tag = (a) => `v${a.vehicle}.a${a.axle}`;
  const names = {error_percent: "error_percent", error_percent_trimmed: "error_percent_trimmed", static_weight: "static_weight_kn"};
  const head = [...params, "n", ...axles.flatMap((a) => QUANTITIES.flatMap(([q]) => [`${tag(a)}.${names[q]}.mean`,
    `${tag(a)}.${names[q]}.std`]))];
  return csvLines(head, groups.map((g) => [...params.map((p) => g.values[p]), g.rows.length,
    ...g.stats.flatMap((s) => QUANTITIES.flatMap(([q]) => [s[q].mean, s[q].std]))]));
}

/** The CSV buttons of a sweep. */
export function csvButtons(getTable, jobId) {
  const name = (what) => `axleload-sweep-${jobId.slice(0, 8)}-${what}.csv`;
  return [h("button", {type: "button", class: "small", testid: "sweep-csv",
                       onclick: () => saveText(casesCsv(getTable()), name("cases"))}, "Cases (CSV)"),
          h("button", {type: "button", class: "small", testid: "sweep-stats-csv",
                       onclick: () => saveText(statsCsv(getTable()), name("per-value"))}, "Mean ± std per value (CSV)")];
}
