// The traffic panel: simulate a stream of traffic over a weigh-in-motion installation (the wim preset,
// editable as JSON) or upload a record, weigh it (a wim job), and read the answer: the record's timeline
// (a downsampled envelope computed by the job, with the events and vehicles marked), the vehicle table
// (sortable, filtered by lane and kind, overloads highlighted), a truck's identified forces, static weights
// and their 95 % intervals, and the report's histograms.
import {api, resultUrl} from "./api.js";
import {drawHistogram, purge} from "./charts.js";
import {RunStatus, runJob} from "./jobs.js";
import {binned, drawAxleForces, drawTimeline, range} from "./traffic-charts.js";
import {fmt, h} from "./util.js";

const KN = 1000;
/** The report's histograms (report.md's bins: gross 50 kN, axle loads 10 kN, speed 2 m/s). */
const HISTOGRAMS = [
  ["gross", "gross vehicle weight (kN)", range(0, 600, 50), (vs) => vs.map((v) => v.gross_weight_n / KN)],
  ["axle", "axle load (kN)", range(0, 200, 10), (vs) => vs.flatMap((v) => v.axle_loads_n.map((a) => a / KN))],
  ["speed", "speed (m/s)", range(0, 40, 2), (vs) => vs.map((v) => v.speed_m_s)],
];
/** Shown at most (the rest are counted: filter to narrow). */
const MAX_ROWS = 1000;
const maxAxle = (v) => (v.axle_loads_n?.length ? Math.max(...v.axle_loads_n) : null);
/** The table's columns: key, header, sort value, cell text. */
const COLUMNS = [
  ["arrival", "arrival (s)", (r) => r.arrival_s, (r) => fmt(r.arrival_s, 2)],
  ["lane", "lane", (r) => r.lane, (r) => String(r.lane)],
  ["kind", "kind", (r) => r.kind, (r) => r.kind],
  ["speed", "speed (m/s)", (r) => r.speed_m_s, (r) => fmt(r.speed_m_s, 1)],
  ["lateral", "lateral (m)", (r) => r.lateral_position_m, (r) => fmt(r.lateral_position_m, 2)],
  ["axles", "axles", (r) => r.axle_loads_n?.length, (r) => (r.axle_loads_n ? String(r.axle_loads_n.length) : "—")],
  ["gross", "gross (kN)", (r) => kn(r.gross_weight_n), (r) => fmt(kn(r.gross_weight_n), 1)],
  ["interval", "gross 95 % (kN)", (r) => (r.gross_weight_interval_n ? r.gross_weight_interval_n[1] - r.gross_weight_interval_n[0] : null),
   (r) => (r.gross_weight_interval_n ? r.gross_weight_interval_n.map((x) => fmt(x / KN, 1)).join(" – ") : "—")],
  ["max_axle", "heaviest axle (kN)", (r) => kn(maxAxle(r)), (r) => fmt(kn(maxAxle(r)), 1)],
  ["residual", "residual (%)", (r) => r.residual_percent, (r) => fmt(r.residual_percent, 2)],
  ["warnings", "warnings", (r) => r.warnings?.length ?? 0, (r) => (r.warnings?.length ? String(r.warnings.length) : "")],
];
function kn(v) {
  return v === null || v === undefined ? null : v / KN;
}

function numberInput(testid, value, attrs = {}) {
  return h("input", {type: "number", testid, value: String(value), ...attrs});
}

export class TrafficPanel {
  /** @param root the panel's section (its contents are made here) @param {{onSubmitted?: Function}} hooks */
  constructor(root, {onSubmitted} = {}) {
    this.root = root;
    this.onSubmitted = onSubmitted;
    this.sort = {key: "arrival", dir: 1};
    this.stream = null;  // the stream job whose record the Weigh button weighs
    this.doc = null;  // the shown weighing: vehicles.json
    this.build();
  }

  build() {
    const $ = (id) => this.root.querySelector(`[data-testid="${id}"]`);
    this.duration = numberInput("traffic-duration", 30, {min: 5, max: 14400, step: 1, id: "traffic-duration"});
    this.seed = numberInput("traffic-seed", 1, {min: 0, step: 1, id: "traffic-seed"});
    this.grossLimit = numberInput("traffic-gross-limit", 400, {min: 1, step: 10, id: "traffic-gross-limit"});
    this.axleLimit = numberInput("traffic-axle-limit", 115, {min: 1, step: 5, id: "traffic-axle-limit"});
    this.caseEditor = h("textarea", {testid: "traffic-case", rows: 14, spellcheck: "false", id: "traffic-case",
                                     "aria-label": "Installation case (JSON)"});
    this.file = h("input", {type: "file", testid: "traffic-record-file", id: "traffic-record-file",
                            accept: ".csv,.h5,.hdf5,text/csv"});
    this.simulateButton = h("button", {type: "button", class: "primary small", testid: "traffic-simulate",
                                       onclick: () => this.simulate()}, "Simulate a stream");
    this.weighButton = h("button", {type: "button", class: "primary small", testid: "traffic-weigh", disabled: true,
                                    onclick: () => this.weighStream()}, "Weigh the simulated record");
    this.uploadButton = h("button", {type: "button", class: "small", testid: "traffic-upload",
                                     onclick: () => this.weighUpload()}, "Weigh this record");
    const card = h("div", {class: "run-card", testid: "traffic-run-card", hidden: true, "aria-live": "polite"},
      h("div", {class: "progress", testid: "traffic-progress", role: "progressbar", "aria-label": "Traffic job progress",
                "aria-valuemin": 0, "aria-valuemax": 100, "aria-valuenow": 0}, h("div", {class: "progress-fill"})),
      h("p", {class: "run-status", testid: "traffic-status"}),
      h("p", {class: "run-error", testid: "traffic-error", role: "alert", hidden: true}));
    const limits = () => this.renderWeighing();
    this.grossLimit.addEventListener("change", limits);
    this.axleLimit.addEventListener("change", limits);
    this.root.replaceChildren(
      h("div", {class: "block-head"}, h("h2", {id: "traffic-title"}, "Traffic: weigh-in-motion"),
        h("span", {class: "meta"}, "A continuous record: every vehicle found, weighed and reported")),
      h("p", {class: "field-hint"}, "Simulate traffic over the installation below (Poisson arrivals in two lanes, trucks "
        + "and cars, sensor noise, offsets and drift), or upload a record of your own (measurements CSV with "
        + "'# hit,LANE,X_M,TIME_S' lines, or HDF5: docs/measurements-format.md); then weigh it. Trucks are weighed, "
        + "cars counted."),
      h("div", {class: "controls"},
        h("label", {for: "traffic-duration"}, "Duration (s)"), this.duration,
        h("label", {for: "traffic-seed"}, "Seed"), this.seed, this.simulateButton, this.weighButton),
      h("p", {class: "field-hint", testid: "traffic-stream", role: "status"}),
      h("div", {class: "controls"},
        h("label", {for: "traffic-record-file"}, "or a record (.csv, .h5)"), this.file, this.uploadButton),
      h("div", {class: "controls"},
        h("label", {for: "traffic-gross-limit"}, "Overload: gross above (kN)"), this.grossLimit,
        h("label", {for: "traffic-axle-limit"}, "or an axle above (kN)"), this.axleLimit),
      h("details", {class: "json-details", testid: "traffic-case-details"},
        h("summary", {}, "The installation (JSON): bridge, stations, lanes, kinematics, traffic, noise"),
        h("p", {class: "field-hint"}, "From the wim preset (GET /api/presets/wim); its bridge is the identification "
          + "model when weighing. Edit it here (SI units)."), this.caseEditor,
        h("p", {class: "json-error", testid: "traffic-case-error", role: "alert", hidden: true})),
      card,
      h("div", {testid: "traffic-view"}, h("p", {class: "hint"}, "Simulate a stream and weigh it, upload a record, or "
        + "open a finished wim job from the jobs panel.")));
    this.view = $("traffic-view");
    this.caseError = $("traffic-case-error");
    this.status = new RunStatus(card, {prefix: "traffic", noun: "Job"});
  }

  async init() {
    try {
      this.caseEditor.value = JSON.stringify(await api.preset("wim"), null, 2);
    } catch (err) {
      this.fail(`Could not load the wim preset: ${err.message}`);
    }
  }

  /** The installation in the editor, or null with the reason shown. */
  installation() {
    try {
      const c = JSON.parse(this.caseEditor.value);
      this.caseError.hidden = true;
      return c;
    } catch (err) {
      this.caseError.textContent = `Not valid JSON: ${err.message}`;
      this.caseError.hidden = false;
      this.root.querySelector('[data-testid="traffic-case-details"]').open = true;
      return null;
    }
  }

  options() {
    return {limits: {gross: Number(this.grossLimit.value) || 400, single_axle: Number(this.axleLimit.value) || 115}};
  }

  fail(text) {
    this.status.root.hidden = false;
    this.status.showError(text);
  }

  /** Submit, watch, and return the finished job (null: refused or not successful, the reason shown). */
  run(button, submit, what) {
    return runJob(button, this.status, submit, what, this.onSubmitted);
  }

  async simulate() {
    const duration = Number(this.duration.value);
    const seed = Number(this.seed.value);
    if (!(duration > 0 && duration <= 14400)) return this.fail("Duration: a number of seconds, 0 to 14400.");
    if (!Number.isInteger(seed) || seed < 0) return this.fail("Seed: a whole number ≥ 0.");
    const c = this.installation();
    if (!c) return null;
    const done = await this.run(this.simulateButton, () => api.submitStream({case: c, duration, seed}), "stream");
    if (done) await this.openStream(done);
    return done;
  }

  async weighStream() {
    const c = this.installation();
    if (!c || !this.stream) return;
    const body = {case: c, stream: this.stream.id, options: this.options()};
    const done = await this.run(this.weighButton, () => api.submitWim(body), "weighing");
    this.weighButton.disabled = !this.stream;
    if (done) await this.openWeighing(done);
  }

  async weighUpload() {
    const file = this.file.files[0];
    if (!file) return this.fail("Choose a record file (.csv or .h5) first.");
    const c = this.installation();
    if (!c) return;
    const done = await this.run(this.uploadButton, () => api.weighRecord(c, file, this.options()), "weighing");
    if (done) await this.openWeighing(done);
  }

  /** A finished job from the jobs panel: a stream (ready to weigh) or a weighing (shown). */
  async open(job) {
    if (job.kind === "stream") await this.openStream(job);
    else await this.openWeighing(job);
  }

  async openStream(job) {
    const line = this.root.querySelector('[data-testid="traffic-stream"]');
    try {
      const s = await api.result(job.id);
      this.stream = job;
      this.weighButton.disabled = false;
      const lanes = s.lanes.map((l) => `lane ${l.lane}: ${l.trucks} trucks, ${l.cars} cars`).join("; ");
      line.replaceChildren(`Stream ${job.id.slice(0, 8)}: ${fmt(s.duration_s, 0)} s, seed ${s.seed}, `
        + `${s.trucks} trucks and ${s.cars} cars (${lanes}); ${s.record.channels.length} channels at `
        + `${fmt(1 / s.record.dt_s, 0)} Hz. `,
      h("a", {href: s.links.record, testid: "traffic-stream-record"}, `record (${s.record.format})`), " · ",
      h("a", {href: s.links.truth, target: "_blank", rel: "noopener", testid: "traffic-stream-truth"}, "truth"), " · ",
      h("a", {href: s.links.forces}, "force histories (NPZ)"));
      line.dataset.jobId = job.id;
    } catch (err) {
      line.textContent = `Could not open stream ${job.id.slice(0, 8)}: ${err.message}`;
    }
  }

  async openWeighing(job) {
    try {
      const [doc, timeline] = await Promise.all([api.result(job.id), api.wimTimeline(job.id)]);
      this.job = job;
      this.doc = doc;
      this.timeline = timeline;
      this.selected = null;
      this.renderWeighing();
    } catch (err) {
      this.view.replaceChildren(h("p", {class: "error"}, `Could not open weighing ${job.id.slice(0, 8)}: ${err.message}`));
    }
  }

  overloaded(v) {
    const {gross, single_axle: axle} = this.options().limits;
    return v.kind === "truck" && (v.gross_weight_n > gross * KN || v.axle_loads_n.some((a) => a > axle * KN));
  }

  /** Trucks (weighed, with their index into vehicles.json) and cars (counted) as table rows. */
  rows() {
    const trucks = this.doc.vehicles.map((v, index) => ({...v, index}));
    const cars = (this.timeline.cars || []).map((c) => ({...c, kind: "car", index: null}));
    return [...trucks, ...cars];
  }

  renderWeighing() {
    if (!this.doc) return;
    for (const div of this.view.querySelectorAll(".js-plotly-plot")) purge(div);
    const doc = this.doc;
    const lanes = [...new Set(this.rows().map((r) => r.lane))].sort((a, b) => a - b);
    this.laneFilter = h("select", {testid: "traffic-filter-lane", "aria-label": "Lane"},
      h("option", {value: ""}, "every lane"), ...lanes.map((l) => h("option", {value: String(l)}, `lane ${l}`)));
    this.kindFilter = h("select", {testid: "traffic-filter-kind", "aria-label": "Kind"},
      h("option", {value: ""}, "trucks and cars"), h("option", {value: "truck"}, "trucks"),
      h("option", {value: "car"}, "cars"));
    this.laneFilter.addEventListener("change", () => this.renderTable());
    this.kindFilter.addEventListener("change", () => this.renderTable());
    this.table = h("div", {class: "table-wrap", testid: "traffic-table-wrap"});
    this.detail = h("div", {testid: "traffic-vehicle"}, h("p", {class: "hint"}, "Click a truck (in the table or on the "
      + "timeline) to see its identified forces."));
    this.timelineChart = h("div", {class: "plot", testid: "traffic-timeline", role: "img",
                                   "aria-label": "The record's strain channels over time, events and vehicles marked"});
    const multi = doc.events.filter((e) => e.multiple_presence).length;
    const over = doc.vehicles.filter((v) => this.overloaded(v)).length;
    const url = (fmtName) => resultUrl(this.job.id, fmtName);
    const hist = HISTOGRAMS.map(([key, title]) => h("figure", {class: "chart"},
      h("figcaption", {}, title), h("div", {class: "plot", testid: `traffic-hist-${key}`})));
    this.view.replaceChildren(
      h("p", {class: "meta", testid: "traffic-job"}, `Weighing ${this.job.id.slice(0, 8)} · ${fmt(doc.record.duration_s, 0)} s `
        + `of record · kinematics from ${doc.kinematics} · model: ${doc.model}`),
      h("dl", {class: "summary", testid: "traffic-summary"},
        h("dt", {}, "trucks weighed"), h("dd", {testid: "traffic-trucks"}, String(doc.vehicles.length)),
        h("dt", {}, "cars counted"), h("dd", {testid: "traffic-cars"}, String(doc.cars)),
        h("dt", {}, "events"), h("dd", {}, String(doc.events.length)),
        h("dt", {}, "several trucks on the span"), h("dd", {}, String(multi)),
        h("dt", {}, "overloaded"), h("dd", {testid: "traffic-overloads"}, String(over))),
      h("div", {class: "downloads"},
        h("a", {class: "button small", href: url("json"), target: "_blank", rel: "noopener", testid: "traffic-json"},
          "vehicles.json"),
        h("a", {class: "button small", href: url("csv"), testid: "traffic-csv"}, "vehicles.csv"),
        h("a", {class: "button small", href: url("md"), testid: "traffic-report"}, "report.md")),
      h("p", {class: "field-hint"}, `Timeline: each channel's minimum and maximum per ${fmt(this.timeline.bucket_s, 3)} s `
        + `(${this.timeline.t.length} buckets, offsets removed); bands: events; ▼ trucks (red: overloaded), ● cars.`),
      this.timelineChart,
      h("div", {class: "controls"}, h("label", {}, "Show "), this.kindFilter, h("label", {}, "in "), this.laneFilter,
        h("span", {class: "meta", testid: "traffic-shown"})),
      this.table, this.detail,
      h("h3", {}, "The report's histograms"), h("div", {class: "charts", testid: "traffic-histograms"}, hist));
    for (const div of this.view.querySelectorAll(".plot")) this.caption(div);
    drawTimeline(this.timelineChart, this.timeline, {vehicles: doc.vehicles, events: doc.events,
                                                      overloaded: (v) => this.overloaded(v)},
                 (i) => this.select(i));
    this.renderTable();
    this.renderHistograms();
  }

  renderTable() {
    const lane = this.laneFilter.value;
    const kind = this.kindFilter.value;
    const col = COLUMNS.find((c) => c[0] === this.sort.key) || COLUMNS[0];
    const value = (r) => col[2](r);
    const rows = this.rows().filter((r) => (lane === "" || String(r.lane) === lane) && (!kind || r.kind === kind))
      .sort((a, b) => {
        const [x, y] = [value(a), value(b)];
        if (x === y) return a.arrival_s - b.arrival_s;
        if (x === null || x === undefined) return 1;  // missing values last, either way
        if (y === null || y === undefined) return -1;
        return (x < y ? -1 : 1) * this.sort.dir;
      });
    const head = COLUMNS.map(([key, text]) => {
      const on = key === this.sort.key;
      return h("th", {scope: "col", "aria-sort": on ? (this.sort.dir > 0 ? "ascending" : "descending") : "none"},
        h("button", {type: "button", class: "sort", testid: `traffic-sort-${key}`,
                     onclick: () => this.sortBy(key)}, text, on ? (this.sort.dir > 0 ? " ▲" : " ▼") : ""));
    });
    const shown = rows.slice(0, MAX_ROWS);
    const body = shown.map((r) => {
      const over = this.overloaded(r);
      const tr = h("tr", {testid: "traffic-row", "data-index": r.index ?? "", "data-kind": r.kind, "data-lane": r.lane,
                          "data-overload": over ? "true" : "false",
                          class: [over ? "overload" : "", r.kind === "truck" ? "pickable" : "",
                                  r.index !== null && r.index === this.selected ? "selected" : ""].join(" ").trim(),
                          title: over ? "above the legal limits" : r.kind === "car" ? "counted, not weighed" : ""},
        ...COLUMNS.map(([key, , , text]) => h("td", {class: key === "kind" || key === "warnings" ? "" : "num",
                                                      "data-col": key}, text(r))));
      if (r.kind === "truck") tr.addEventListener("click", () => this.select(r.index));
      return tr;
    });
    this.table.replaceChildren(h("table", {class: "data traffic", testid: "traffic-table"},
      h("thead", {}, h("tr", {}, head)),
      h("tbody", {}, body.length ? body : h("tr", {}, h("td", {colspan: COLUMNS.length, class: "hint"}, "No vehicle.")))));
    this.root.querySelector('[data-testid="traffic-shown"]').textContent = rows.length > MAX_ROWS
      ? `first ${MAX_ROWS} of ${rows.length} (filter to narrow)` : `${rows.length} shown`;
  }

  sortBy(key) {
    this.sort = key === this.sort.key ? {key, dir: -this.sort.dir} : {key, dir: 1};
    this.renderTable();
  }

  renderHistograms() {
    const trucks = this.doc.vehicles;
    for (const [key, title, edges, values] of HISTOGRAMS) {
      const bins = binned(values(trucks), edges);
      const div = this.root.querySelector(`[data-testid="traffic-hist-${key}"]`);
      drawHistogram(div, [{name: "trucks", ...bins, color: "#1d3f7a"}], {xTitle: title, height: 260});
      div.dataset.outside = String(bins.outside);
    }
  }

  /** Show truck `index`: its forces (fetched), weights with their 95 % intervals, residual, warnings. */
  /** An exported chart's caption: what it shows, and the weighing's record, kinematics and model. */
  caption(div) {
    const doc = this.doc;
    const what = div.getAttribute("aria-label") || div.closest("figure")?.querySelector("figcaption")?.textContent || "";
    div.exportCaption = () => `${what}. Weighing ${this.job.id.slice(0, 8)}: ${fmt(doc.record.duration_s, 0)} s of record, `
      + `kinematics from ${doc.kinematics}, model: ${doc.model}`;
  }

  async select(index) {
    const v = this.doc.vehicles[index];
    if (!v) return;
    this.selected = index;
    for (const tr of this.table.querySelectorAll("tr[data-kind=truck]")) {
      tr.classList.toggle("selected", tr.dataset.index === String(index));
    }
    const chart = h("div", {class: "plot", testid: "traffic-force-chart", role: "img",
                            "aria-label": `Identified axle forces of truck ${index}`});
    this.caption(chart);
    const interval = (iv) => `${fmt(iv[0] / KN, 1)} – ${fmt(iv[1] / KN, 1)}`;
    const groups = v.group_loads_n.map((g, k) => [`group ${k + 1}`, g, v.group_load_interval_n?.[k]]);
    this.detail.replaceChildren(
      h("h3", {testid: "traffic-vehicle-title"}, `Truck ${index}: lane ${v.lane}, ${v.axle_loads_n.length} axles, `
        + `${fmt(v.speed_m_s, 1)} m/s, front axle at x = 0 at t = ${fmt(v.arrival_s, 2)} s (event ${v.event})`),
      chart,
      h("table", {class: "data compact", testid: "traffic-weights"},
        h("caption", {}, "Static weights (best method) and their 95 % intervals (kN)"),
        h("thead", {}, h("tr", {}, h("th", {}, ""), h("th", {class: "num"}, "weight"), h("th", {class: "num"}, "95 % interval"))),
        h("tbody", {},
          ...v.axle_loads_n.map((a, k) => h("tr", {testid: "traffic-axle-row"}, h("th", {scope: "row"}, `axle ${k + 1}`),
            h("td", {class: "num"}, fmt(a / KN, 1)), h("td", {class: "num"}, interval(v.axle_load_interval_n[k])))),
          ...(groups.length < v.axle_loads_n.length ? groups.map(([name, g, iv]) => h("tr", {}, h("th", {scope: "row"}, name),
            h("td", {class: "num"}, fmt(g / KN, 1)), h("td", {class: "num"}, iv ? interval(iv) : "—"))) : []),
          h("tr", {testid: "traffic-gross-row"}, h("th", {scope: "row"}, "gross"),
            h("td", {class: "num"}, fmt(v.gross_weight_n / KN, 1)), h("td", {class: "num"}, interval(v.gross_weight_interval_n))),
          h("tr", {}, h("th", {scope: "row"}, "gross, Moses (B-WIM)"),
            h("td", {class: "num"}, fmt(kn(v.moses_gross_weight_n), 1)), h("td", {}, "")))),
      h("p", {testid: "traffic-residual"}, `Fit residual of the event: ${fmt(v.residual_percent, 2)} %. Axle spacings `
        + `${v.axle_spacings_m.map((s) => fmt(s, 2)).join(", ")} m; lateral position ${fmt(v.lateral_position_m, 2)} m.`),
      v.warnings.length ? h("ul", {class: "field-hint error", testid: "traffic-warnings"},
        ...v.warnings.map((w) => h("li", {}, w))) : h("p", {class: "hint"}, "No warning."));
    try {
      await drawAxleForces(chart, await api.wimForces(this.job.id, index), v);
    } catch (err) {
      chart.replaceChildren(h("p", {class: "error"}, `Could not load the forces of truck ${index}: ${err.message}`));
    }
  }
}
