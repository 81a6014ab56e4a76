// The accuracy study truck by truck: a sortable table (configuration, speed, lane, lateral position, weights
// and errors of both methods), its CSV built here from the study's own result, and plots of the error
// against speed, gross weight or configuration. Nothing is recomputed: every number is the job's.
import {drawScatter} from "./charts.js";
import {csvLines, fmt, h, saveText} from "./util.js";

const mean = (xs) => (xs.length ? xs.reduce((a, b) => a + b, 0) / xs.length : null);
const maxAbs = (xs) => (xs.length ? xs.reduce((m, v) => (Math.abs(v) > Math.abs(m) ? v : m), xs[0]) : null);
/** An identified weight from its true value and relative error (%), as the study measured it. */
const weighed = (trueN, errPercent) => (typeof errPercent === "number" ? trueN * (1 + errPercent / 100) : null);

/** One flat row per truck (SI for the CSV; the table shows kN and km/h where it says so). */
export function truckRows(study) {
  return (study.trucks || []).map((r, i) => {
    const t = r.truck;
    const row = {truck: i + 1, configuration: t.configuration, axles: t.axle_loads_n.length, speed_m_s: t.speed_m_s,
                 lane: t.lane, lateral_position_m: t.lateral_position_m, gross_weight_kn: t.gross_weight_n / 1000,
                 axle_loads_kn: t.axle_loads_n.map((v) => v / 1000), residual_percent: r.residual_percent,
                 warnings: (r.warnings || []).length, speed_error_percent: r.speed_error_percent ?? null};
    for (const m of ["best", "moses"]) {
      const e = r[m];
      row[`${m}_gross_kn`] = weighed(t.gross_weight_n, e.gross_percent) / 1000;
      row[`${m}_gross_error_percent`] = e.gross_percent;
      row[`${m}_axle_kn`] = t.axle_loads_n.map((v, a) => weighed(v, e.axle_percent?.[a]) / 1000);
      row[`${m}_axle_error_percent`] = e.axle_percent || [];
      row[`${m}_worst_axle_error_percent`] = maxAbs(e.axle_percent || []);
      row[`${m}_dynamic_mean_percent`] = mean(e.dynamic_percent || []);
    }
    return row;
  });
}

/** The columns of the table and the CSV: key, heading, digits (null: text), and the method it belongs to. */
const COLUMNS = [
  ["truck", "Truck", 0], ["configuration", "Configuration", null], ["speed_m_s", "Speed (m/s)", 2],
  ["lane", "Lane", 0], ["lateral_position_m", "Lateral position (m)", 2], ["gross_weight_kn", "Gross weight, true (kN)", 1],
  ...["best", "moses"].flatMap((m) => [
    [`${m}_gross_kn`, "Gross, identified (kN)", 1, m], [`${m}_gross_error_percent`, "Gross error (%)", 2, m],
    [`${m}_worst_axle_error_percent`, "Worst axle error (%)", 2, m],
    [`${m}_dynamic_mean_percent`, "Mean force error, eq. 28 (%)", 2, m]]),
  ["residual_percent", "Residual (%)", 2],
];

/** The trucks as CSV text: every column of the table at full precision, and each axle's load, weight and error. */
export function trucksCsv(rows, method) {
  const keys = ["truck", "configuration", "axles", "speed_m_s", "lane", "lateral_position_m", "gross_weight_kn",
                "axle_loads_kn", ...["best", "moses"].flatMap((m) => [`${m}_gross_kn`, `${m}_gross_error_percent`,
                  `${m}_axle_kn`, `${m}_axle_error_percent`, `${m}_worst_axle_error_percent`, `${m}_dynamic_mean_percent`]),
                "residual_percent", "speed_error_percent", "warnings"];
  const head = keys.map((k) => k.replace(/^best_/, `${method}_`));
  return csvLines(head, rows.map((r) => keys.map((k) => r[k])));
}

const X_AXES = {speed_m_s: "speed (m/s)", gross_weight_kn: "gross weight, true (kN)", configuration: "configuration (axle groups)"};
const Y_ERRORS = {gross_error_percent: "gross weight error (%)", worst_axle_error_percent: "worst axle error (%)",
                  dynamic_mean_percent: "mean force error, eq. 28 (%)"};

export class TruckTable {
  /**
   * @param {object} study the study's result (axleload accuracy JSON)
   * @param {{label: string, caption: string, jobId: string}} info the setting's label and the export caption
   */
  constructor(study, {label, caption, jobId}) {
    this.rows = truckRows(study);
    this.method = study.setting.method;
    this.label = label;
    this.caption = caption;
    this.jobId = jobId;
    this.sortKey = "truck";
    this.ascending = true;
  }

  element() {
    this.body = h("tbody", {});
    const group = (m, text) => h("th", {colspan: 4, scope: "colgroup", class: "group", "data-method": m}, text);
    this.heads = COLUMNS.map(([key, text, , m]) => {
      const button = h("button", {type: "button", class: "sort", testid: `truck-sort-${key}`,
                                  onclick: () => this.sortBy(key)}, text);
      return h("th", {scope: "col", "data-key": key, "data-method": m || null, "aria-sort": "none"}, button);
    });
    const download = h("button", {type: "button", class: "small", testid: "study-trucks-csv",
                                  onclick: () => saveText(trucksCsv(this.rows, this.method),
                                                          `axleload-study-${this.jobId.slice(0, 8)}-trucks.csv`)},
    "Download the trucks (CSV)");
    this.xSelect = h("select", {testid: "truck-plot-x", "aria-label": "Error against",
                                onchange: () => this.drawPlot()},
    ...Object.entries(X_AXES).map(([k, w]) => h("option", {value: k}, w)));
    this.ySelect = h("select", {testid: "truck-plot-y", "aria-label": "Error plotted", onchange: () => this.drawPlot()},
      ...Object.entries(Y_ERRORS).map(([k, w]) => h("option", {value: k}, w)));
    this.plot = h("div", {class: "plot", testid: "truck-plot", role: "img", "data-export-name": `study-${this.jobId.slice(0, 8)}-errors`,
                          "aria-label": "Each truck's error, both methods, against the chosen quantity"});
    this.plot.exportLabel = this.label;
    this.plot.exportCaption = () => this.caption;
    const el = h("section", {class: "block", testid: "study-trucks-section"},
      h("div", {class: "block-head"}, h("h3", {}, `The ${this.rows.length} trucks one by one`), download),
      h("p", {class: "field-hint"}, "Static weights; worst axle: the axle error of largest size; mean force error: "
        + "eq. 28 over the crossing, averaged over the axles. A heading sorts by its column (again: the other way)."),
      h("div", {class: "table-wrap"},
        h("table", {class: "data traffic trucks", testid: "study-trucks-table"},
          h("caption", {}, "Each truck: its true weights, both methods' identified weights and errors"),
          h("thead", {},
            h("tr", {}, h("td", {colspan: 6}), group("best", `${this.method} (best)`), group("moses", "Moses"), h("td", {})),
            h("tr", {}, this.heads)),
          this.body)),
      h("div", {class: "controls"}, h("label", {}, "Plot ", this.ySelect), h("label", {}, " against ", this.xSelect)),
      this.plot);
    this.renderBody();
    return el;
  }

  sortBy(key) {
    this.ascending = this.sortKey === key ? !this.ascending : true;
    this.sortKey = key;
    this.renderBody();
  }

  renderBody() {
    const k = this.sortKey;
    const sign = this.ascending ? 1 : -1;
    const rows = [...this.rows].sort((a, b) => {
      const [x, y] = [a[k], b[k]];
      if (x === y) return a.truck - b.truck;
      if (x === null || x === undefined) return 1;
      if (y === null || y === undefined) return -1;
      return sign * (typeof x === "number" && typeof y === "number" ? x - y : String(x).localeCompare(String(y)));
    });
    for (const th of this.heads) {
      th.setAttribute("aria-sort", th.dataset.key === k ? (this.ascending ? "ascending" : "descending") : "none");
    }
    this.body.replaceChildren(...rows.map((r) => h("tr", {testid: "study-truck", "data-truck": r.truck},
      ...COLUMNS.map(([key, , digits, m], j) => {
        const v = r[key];
        const text = digits === null ? String(v) : fmt(v, digits);
        return j === 0 ? h("th", {scope: "row"}, text) : h("td", {class: digits === null ? null : "num", "data-key": key,
                                                                   "data-method": m || null}, text);
      }))));
  }

  drawPlot() {
    const xKey = this.xSelect.value;
    const yKey = this.ySelect.value;
    const categorical = xKey === "configuration";
    const series = [["best", `${this.method} (best)`, "#16803c"], ["moses", "Moses (B-WIM)", "#e0660f"]].map(([m, name, color]) => ({
      name, color, x: this.rows.map((r) => r[xKey]), y: this.rows.map((r) => r[`${m}_${yKey}`]),
      text: this.rows.map((r) => `truck ${r.truck} · ${r.configuration} · ${fmt(r.speed_m_s, 1)} m/s`)}));
    return drawScatter(this.plot, series, {xTitle: X_AXES[xKey], yTitle: Y_ERRORS[yKey], categorical});
  }
}
