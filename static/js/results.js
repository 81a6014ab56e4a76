// The results view: true vs identified forces per axle, the error table, station responses, downloads.
import {caseResultUrl, resultUrl} from "./api.js";
import {drawForceChart, drawStationChart, purge, QUANTITIES} from "./charts.js";
import {fmt, formatTime, h, tidy} from "./util.js";

/** The span (m): the result's own bridge (results carry it), else the case that ran, else where the
 * identified force exists (results from before the bridge was recorded). */
function inferSpan(result, caseFile) {
  const fromResult = result.bridge?.length;
  if (typeof fromResult === "number") return fromResult;
  const length = caseFile?.bridge?.length;
  if (typeof length === "number") return length;
  for (const axle of result.axles || []) {
    if (!Array.isArray(axle.identified_force)) continue;
    let max = null;
    axle.identified_force.forEach((v, i) => {
      if (v !== null) max = Math.max(max ?? -Infinity, axle.position_x[i]);
    });
    if (max !== null) return max;
  }
  return null;
}

/** "vehicles.0.speed = 15, seed = 2" for a sweep case's values. */
export function describeValues(values) {
  return Object.entries(values || {}).map(([k, v]) => `${k} = ${typeof v === "number" ? tidy(v) : v}`).join(", ");
}

export class ResultsView {
  constructor(root) {
    this.root = root;
    this.axis = "position";
    this.quantity = "deflection";
    this.station = null;
    this.clear();
  }

  clear(message = "Run a case, or open a finished job from the jobs panel, to see its results here.") {
    for (const div of this.root.querySelectorAll(".plot")) purge(div);
    this.job = null;
    this.result = null;
    this.root.replaceChildren(h("p", {class: "hint", testid: "results-empty"}, message));
  }

  /**
   * @param job the job record (for a sweep case: the sweep's)
   * @param result its axleload.result/1
   * @param caseFile the case, if known
   * @param sweepCase for one case of a sweep: {index, values} (its row of the sweep table)
   */
  show(job, result, caseFile, sweepCase = null) {
    for (const div of this.root.querySelectorAll(".plot")) purge(div);
    this.job = job;
    this.result = result;
    this.caseFile = caseFile || null;
    this.sweepCase = sweepCase;
    this.span = inferSpan(result, caseFile);
    const names = Object.keys(result.stations || {});
    const identStations = result.identification?.stations || [];
    if (!this.station || !(this.station === "__all__" || names.includes(this.station))) {
      this.station = identStations.find((n) => names.includes(n)) || names[0] || null;
    }
    this.root.replaceChildren(
      this.header(job, result),
      this.identificationSummary(result),
      this.errorTable(result),
      this.grossTable(result),
      this.forceSection(result),
      this.stationSection(result, names),
    );
    this.drawForces();
    this.drawStations();
  }

  header(job, result) {
    const id = job.id;
    const sc = this.sweepCase;
    const steps = result.time?.length ?? 0;
    const dt = steps > 1 ? result.time[1] - result.time[0] : null;
    const freqs = (result.modes?.frequencies_hz || []).slice(0, 4).map((f) => f.toFixed(2)).join(", ");
    const b = result.bridge;
    const deck = typeof b?.length === "number"
      ? ` · span ${tidy(b.length)} m${typeof b.width === "number" ? ` × ${tidy(b.width)} m` : ""}` : "";
    const url = (format) => (sc ? caseResultUrl(id, sc.index, format) : resultUrl(id, format));
    const file = `axleload-${id.slice(0, 8)}${sc ? `-${sc.index}` : ""}`;
    return h("div", {class: "results-head"},
      h("div", {},
        h("h3", {testid: "results-job"},
          sc ? `Sweep ${id.slice(0, 8)} · case ${sc.index}` : `Job ${id.slice(0, 8)} · ${job.kind}`),
        sc ? h("p", {class: "meta sweep-case", testid: "results-sweep-case"}, describeValues(sc.values),
          " · ", h("a", {href: "#sweep-section", testid: "back-to-sweep"}, "back to the sweep table")) : null,
        h("p", {class: "meta"},
          `${steps} steps${dt ? ` of ${fmt(dt * 1000, 3)} ms` : ""}`, deck,
          freqs ? ` · bridge frequencies ${freqs}${result.modes.frequencies_hz.length > 4 ? " …" : ""} Hz` : "",
          job.finished ? ` · finished ${formatTime(job.finished)}` : "")),
      h("div", {class: "downloads"},
        h("a", {class: "button small", href: url("csv"), download: `${file}.csv`, testid: "download-csv"},
          "Download CSV"),
        h("a", {class: "button small", href: url("npz"), download: `${file}.npz`, testid: "download-npz"},
          "Download NPZ"),
        h("a", {class: "button small ghost", href: url(), target: "_blank", rel: "noopener",
                testid: "download-json"}, "JSON")));
  }

  identificationSummary(result) {
    const ident = result.identification;
    if (!ident) return h("p", {class: "hint"}, "Simulation only: the case has no identification block.");
    const noise = ident.noise
      ? `${fmt(ident.noise.level * 100, 1)} % (${ident.noise.model}, seed ${ident.noise.seed ?? "random"})` : "none";
    const reg = ident.method === "moses" ? "not used by moses"
      : typeof ident.regularization === "number" ? ident.regularization.toExponential(2) : ident.regularization;
    const items = [
      ["Method", ident.method], ["Response", ident.response], ["Stations", (ident.stations || []).join(", ")],
      ["Regularization λ used", reg], ["Noise", noise], ["Influence surfaces", ident.influence],
      ["Inertia", ident.inertia_source || ident.inertia, true],
    ];
    return h("dl", {class: "summary", testid: "ident-summary"},
      items.map(([k, v, wide]) => [h("dt", {}, k), h("dd", {class: wide ? "wide" : null}, v ?? "—")]));
  }

  errorTable(result) {
    const axles = result.axles || [];
    const classOf = (a) => a.static_weight_cost323_class ?? (typeof a.static_weight === "number" ? "beyond D(25)" : "—");
    const rows = axles.map((a, i) => h("tr", {testid: `error-row-${i}`},
      h("th", {scope: "row"}, `Vehicle ${a.vehicle + 1} · axle ${a.axle + 1}`),
      h("td", {class: "num"}, fmt(a.static_load / 1000)),
      h("td", {class: "num", testid: "error-percent"}, fmt(a.error_percent)),
      h("td", {class: "num", testid: "error-percent-trimmed"}, fmt(a.error_percent_trimmed)),
      h("td", {class: "num"}, typeof a.static_weight === "number" ? fmt(a.static_weight / 1000) : "—"),
      h("td", {class: "num"}, fmt(a.static_weight_error_percent)),
      h("td", {class: "center"}, classOf(a)),
      h("td", {class: "num"}, a.contact_lost_steps ?? "0")));
    return h("div", {class: "table-wrap"},
      h("table", {class: "data", testid: "error-table"},
        h("caption", {}, "Identification error per axle (eq. 28 of the paper; trimmed: without the ends of the span)"),
        h("thead", {}, h("tr", {},
          h("th", {}, "Axle"), h("th", {}, "Static load (kN)"), h("th", {}, "Error (%)"),
          h("th", {}, "Trimmed error (%)"), h("th", {}, "Static weight (kN)"), h("th", {}, "Static weight error (%)"),
          h("th", {}, "COST 323 class (axle)"), h("th", {}, "Contact lost (steps)"))),
        h("tbody", {}, rows)));
  }

  grossTable(result) {
    const vehicles = result.identification?.vehicles || [];
    if (!vehicles.length) {
      return result.identification
        ? h("p", {class: "field-hint"}, "Static and gross weights (with COST 323 classes) come from the methods "
            + "“moses” and “crossing”.")
        : null;
    }
    return h("div", {class: "table-wrap"},
      h("table", {class: "data", testid: "gross-table"},
        h("caption", {}, "Gross vehicle weight"),
        h("thead", {}, h("tr", {},
          h("th", {}, "Vehicle"), h("th", {}, "Identified (kN)"), h("th", {}, "True (kN)"), h("th", {}, "Error (%)"),
          h("th", {}, "COST 323 class"))),
        h("tbody", {}, vehicles.map((v) => h("tr", {},
          h("th", {scope: "row"}, `Vehicle ${v.vehicle + 1}`),
          h("td", {class: "num"}, fmt(v.gross_weight / 1000)),
          h("td", {class: "num"}, fmt(v.true_gross_weight / 1000)),
          h("td", {class: "num"}, fmt(v.error_percent)),
          h("td", {class: "center", testid: "gross-class"}, v.cost323_class ?? "beyond D(25)"))))));
  }

  forceSection(result) {
    const name = "force-axis";
    const radio = (value, text) => {
      const id = `${name}-${value}`;
      return h("label", {for: id, class: "radio"},
        h("input", {type: "radio", id, name, value, checked: this.axis === value, testid: `force-axis-${value}`,
                    onchange: () => { this.axis = value; this.drawForces(); }}), text);
    };
    const charts = (result.axles || []).map((a, i) => h("figure", {class: "chart"},
      h("figcaption", {}, `Vehicle ${a.vehicle + 1} · axle ${a.axle + 1}: force (kN), static ${fmt(a.static_load / 1000)} kN`),
      h("div", {class: "plot", testid: `force-chart-${i}`})));
    return h("section", {class: "block"},
      h("div", {class: "block-head"},
        h("h3", {}, "Axle forces: true vs identified"),
        h("fieldset", {class: "inline"}, h("legend", {}, "Plot against"),
          radio("position", "axle position x (m)"), radio("time", "time t (s)"))),
      h("div", {class: "charts"}, charts));
  }

  drawForces() {
    if (!this.result) return;
    (this.result.axles || []).forEach((a, i) => {
      const div = this.root.querySelector(`[data-testid="force-chart-${i}"]`);
      if (div) drawForceChart(div, a, this.result.time, this.axis, this.span);
    });
  }

  stationSection(result, names) {
    if (!names.length) return h("p", {class: "hint"}, "The case has no stations.");
    const stationSelect = h("select", {id: "station-select", testid: "station-select",
                                       onchange: (e) => { this.station = e.target.value; this.drawStations(); }},
      names.map((n) => h("option", {value: n, selected: n === this.station}, n)),
      h("option", {value: "__all__", selected: this.station === "__all__"}, "all stations"));
    const quantitySelect = h("select", {id: "quantity-select", testid: "quantity-select",
                                        onchange: (e) => { this.quantity = e.target.value; this.drawStations(); }},
      Object.entries(QUANTITIES).map(([k, q]) => h("option", {value: k, selected: k === this.quantity}, q.label)));
    return h("section", {class: "block"},
      h("div", {class: "block-head"},
        h("h3", {}, "Station responses"),
        h("div", {class: "controls"},
          h("label", {for: "station-select"}, "Station"), stationSelect,
          h("label", {for: "quantity-select"}, "Quantity (unit)"), quantitySelect)),
      h("p", {class: "field-hint", testid: "station-note", hidden: true}),
      h("div", {class: "plot", testid: "station-chart"}));
  }

  drawStations() {
    const div = this.root.querySelector('[data-testid="station-chart"]');
    if (!div || !this.result) return;
    const names = this.station === "__all__" ? Object.keys(this.result.stations) : [this.station];
    const note = this.root.querySelector('[data-testid="station-note"]');
    const missing = names.filter((n) => !Array.isArray(this.result.stations[n]?.[this.quantity]));
    note.hidden = !missing.length;
    note.textContent = missing.length ? `No ${this.quantity} for ${missing.join(", ")} (the model gives none).` : "";
    drawStationChart(div, this.result, names, this.quantity);
  }
}
