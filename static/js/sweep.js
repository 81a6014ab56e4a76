// Sweeps: one parameter of the current case over a list of values (optionally × Monte-Carlo seeds),
// submitted as one job (POST /api/sweeps); its table (axleload.sweep/1) and a chart of the error
// against the swept value; any finished case opens in the results view. While a sweep runs, its
// table is fetched again as its cases finish (no more often than the jobs panel refreshes), the
// rows not done yet marked pending.
import {api, FINISHED, resultUrl} from "./api.js";
import {drawSweepChart, purge} from "./charts.js";
import {RunStatus} from "./jobs.js";
import {caseSetting} from "./labels.js";
import {csvButtons, statsSection} from "./sweep-stats.js";
import {describeValues} from "./results.js";
import {fmt, formatTime, getPath, h, tidy} from "./util.js";

// The parameters a sweep can vary: [pattern of the dotted path, text, unit, how to read the values,
// example, the values it takes (for labels), the case's value per value shown (0.01: typed and shown in %,
// as the form does; the case, the API and the CSV files keep the fraction)].
const PARAMETERS = [
  [/^vehicles\.(\d+)\.speed$/, (m) => `Vehicle ${+m[1] + 1} speed`, "m/s", "number", "5, 10, 15, 20"],
  [/^vehicles\.(\d+)\.lateral_position$/, (m) => `Vehicle ${+m[1] + 1} lateral position y`, "m", "number", "1, 2, 3, 4"],
  [/^vehicles\.(\d+)\.start_position$/, (m) => `Vehicle ${+m[1] + 1} start position x`, "m", "number", "-10, -5, 0"],
  [/^vehicles\.(\d+)\.acceleration$/, (m) => `Vehicle ${+m[1] + 1} acceleration`, "m/s²", "number", "-1, 0, 1"],
  [/^vehicles\.(\d+)\.mass$/, (m) => `Vehicle ${+m[1] + 1} mass`, "kg", "number", "2500, 5000, 10000"],
  [/^vehicles\.(\d+)\.stiffness$/, (m) => `Vehicle ${+m[1] + 1} stiffness`, "N/m", "number", "5e5, 1e6, 2e6"],
  [/^vehicles\.(\d+)\.load$/, (m) => `Vehicle ${+m[1] + 1} load`, "N", "number", "20000, 49050, 80000"],
  [/^road\.roughness$/, () => "Road roughness", "label", "mixed", "smooth, good, average, poor",
   "smooth, good, average, poor, an ISO 8608 class A–H, or Φ(n0) in m³/cycle"],
  [/^identification\.noise\.level$/, () => "Noise level E", "%", "number", "0, 2, 5, 10", "in %, as in the form", 0.01],
  [/^identification\.method$/, () => "Identification method", "", "text", "paper, moses, crossing",
   "paper, moses or crossing"],
  [/^identification\.regularization$/, () => "Regularization", "rule or λ", "mixed", "gcv, lcurve, 1e-6",
   "auto, gcv, lcurve, or a weight λ ≥ 0"],
  [/^identification\.response$/, () => "Response used", "", "text", "deflection, strain", "deflection or strain"],
  [/^bridge\.n_modes$/, () => "Bridge modes kept", "count", "number", "4, 8, 12"],
  [/^bridge\.damping_ratio$/, () => "Bridge damping ratio", "%", "number", "0, 2, 5", "in %, as in the form", 0.01],
  [/^identification\.model\.(stiffness|mass)_factor$/, (m) => `Model ${m[1]} factor`, "× the bridge's", "number",
   "0.9, 0.95, 1, 1.05"],
  [/^identification\.model\.damping_ratio$/, () => "Model damping ratio", "%", "number", "1, 2, 3", "in %", 0.01],
  [/^stations\.(\d+)\.(x|y)$/, (m) => `Station ${+m[1] + 1} position ${m[2]}`, "m", "number", "2, 4, 6"],
  [/^solver\.time_step$/, () => "Solver time step", "s", "number", "0.002, 0.001, 0.0005"],
  [/^seed$/, () => "Seed", "", "number", ""],
];

/** What a dotted path of a case means: {text, unit, type, example}; unknown paths describe themselves. */
export function describeParameter(path) {
  for (const [pattern, text, unit, type, example, accepted, scale = 1] of PARAMETERS) {
    const m = pattern.exec(path);
    if (m) return {path, text: text(m), unit, type, example, accepted, scale};
  }
  return {path, text: path, unit: "", type: "mixed", example: "", scale: 1};
}

const clean = (v) => Number(v.toPrecision(12));
/** A case's value of `path` as the sweep shows it (a fraction as %), and back. */
export const shownValue = (path, v) => (typeof v === "number" ? clean(v / describeParameter(path).scale) : v);
const caseValue = (path, v) => (typeof v === "number" ? clean(v * describeParameter(path).scale) : v);

const titleOf = (p) => (p.unit ? `${p.text} (${p.unit})` : p.text);

/** The parameters of this case a sweep can vary, grouped for the select. */
function candidates(c) {
  const groups = [];
  const vehicles = Array.isArray(c?.vehicles) ? c.vehicles : [];
  vehicles.forEach((v, i) => {
    const keys = ["speed", "lateral_position", "start_position", "acceleration"];
    if (v?.kind === "sdof") keys.push("mass", "stiffness");
    if (v?.kind === "force") keys.push("load");
    groups.push([`Vehicle ${i + 1}`, keys.map((k) => `vehicles.${i}.${k}`)]);
  });
  groups.push(["Road", ["road.roughness"]]);
  const stations = Array.isArray(c?.stations) ? c.stations : [];
  if (stations.length) groups.push(["Stations", stations.flatMap((_, i) => [`stations.${i}.x`, `stations.${i}.y`])]);
  if (c?.identification) {
    groups.push(["Identification", ["identification.noise.level", "identification.method",
                                    "identification.regularization", "identification.response"]]);
    const model = c.identification.model;
    if (model && typeof model === "object" && !model.file) {  // the model's own factors (a file's are its own)
      const keys = ["identification.model.stiffness_factor", "identification.model.mass_factor",
                    "identification.model.damping_ratio"].filter((k) => getPath(c, k) !== undefined);
      if (keys.length) groups.push(["Identification model", keys]);
    }
  }
  const bridge = c?.bridge?.kind === "modal" ? [] : ["bridge.n_modes", "bridge.damping_ratio"];
  groups.push(["Bridge and solver", [...bridge, "solver.time_step"]]);
  return groups;
}

/** "5, 10, 15" → [5, 10, 15] as the parameter wants them; {error} when a value cannot be read. */
export function parseValues(text, type) {
  const tokens = String(text).split(/[,;]/).map((t) => t.trim()).filter((t) => t !== "");
  if (!tokens.length) return {error: "Enter at least one value (comma-separated)."};
  const values = [];
  for (const token of tokens) {
    const number = Number(token);
    const numeric = token !== "" && !Number.isNaN(number);
    if (type === "number") {
      if (!numeric) return {error: `“${token}” is not a number.`};
      values.push(number);
    } else if (type === "mixed") {
      values.push(numeric ? number : token);
    } else {
      values.push(token);
    }
  }
  return {values};
}

/** Shortest interval between two fetches of a running sweep's table (ms): the jobs panel's refresh. */
export const TABLE_POLL_MS = 1500;

const showValue = (v) => (typeof v === "number" ? tidy(v) : v === null || v === undefined ? "—" : String(v));
const axleKey = (a) => `${a.vehicle}:${a.axle}`;
const axleName = (a) => `Vehicle ${a.vehicle + 1} · axle ${a.axle + 1}`;
const METRICS = {
  error: {key: "error_percent", label: "error (%)", title: "identification error (%), eq. 28"},
  trimmed: {key: "error_percent_trimmed", label: "trimmed error (%)",
            title: "trimmed error (%): without the ends of the span"},
};

/**
 * The chart's series from a sweep table: x the first swept parameter, one series per axle (and per
 * combination of the other parameters); the seeds of a grid point are averaged, their range kept.
 */
export function sweepSeries(table, metric) {
  const params = (table.parameters || []).filter((p) => p !== "seed");
  const [xParam, ...others] = params;
  const ok = (table.rows || []).filter((r) => r.status === "successful");
  const byName = new Map();
  for (const row of ok) {
    const rest = others.map((p) => `${p} = ${showValue(shownValue(p, row.values?.[p]))}`).join(", ");
    for (const a of row.axles || []) {
      const y = a[metric];
      if (typeof y !== "number") continue;
      const name = rest ? `${axleName(a)} · ${rest}` : axleName(a);
      if (!byName.has(name)) byName.set(name, new Map());
      const points = byName.get(name);
      const x = shownValue(xParam, row.values?.[xParam]);
      const key = JSON.stringify(x);
      if (!points.has(key)) points.set(key, {x, ys: []});
      points.get(key).ys.push(y);
    }
  }
  const xs = ok.map((r) => r.values?.[xParam]);
  const numeric = xs.length > 0 && xs.every((x) => typeof x === "number");
  const series = [];
  for (const [name, points] of byName) {
    const list = [...points.values()];
    if (numeric) list.sort((a, b) => a.x - b.x);
    series.push({
      name,
      x: list.map((p) => (numeric ? p.x : showValue(p.x))),
      y: list.map((p) => p.ys.reduce((s, v) => s + v, 0) / p.ys.length),
      lo: list.map((p) => Math.min(...p.ys)),
      hi: list.map((p) => Math.max(...p.ys)),
      n: list.map((p) => p.ys.length),
    });
  }
  return {series, xParam, categorical: !numeric};
}

export class SweepPanel {
  /**
   * @param {HTMLElement} root the sweep section
   * @param {{getCase: Function, caseProblem: Function, onBaseErrors: Function, onSubmitted: Function,
   *          onFinished: Function, onOpenCase: Function}} hooks
   *   caseProblem() → why the current case cannot be sent (or null); onBaseErrors(fieldErrors) shows
   *   422 messages about the base case in the form; onOpenCase(job, row) opens one case's result.
   */
  constructor(root, hooks) {
    this.root = root;
    this.hooks = hooks;
    const $ = (id) => root.querySelector(`[data-testid="${id}"]`);
    this.param = $("sweep-param");
    this.valuesInput = $("sweep-values");
    this.seedsInput = $("sweep-seeds");
    this.button = $("sweep-run");
    this.hint = $("sweep-hint");
    this.errors = $("sweep-errors");
    this.view = $("sweep-view");
    this.status = new RunStatus($("sweep-run-card"), {prefix: "sweep", noun: "Sweep"});
    this.metric = "error";
    this.case = null;
    this.job = null;
    this.table = null;
    this.button.addEventListener("click", () => this.submit());
    this.param.addEventListener("change", () => { this.clearErrors(); this.updateHint(); });
    for (const input of [this.valuesInput, this.seedsInput]) {
      input.addEventListener("input", () => { input.removeAttribute("aria-invalid"); this.updateHint(); });
      input.addEventListener("keydown", (e) => { if (e.key === "Enter") { e.preventDefault(); this.submit(); } });
    }
    this.update(null);
    this.clear();
  }

  // ---------------------------------------------------------------------------------------------
  // The controls
  /** The case changed: offer its parameters (keeping the choice when it still exists). */
  update(caseFile) {
    this.case = caseFile;
    const previous = this.param.value;
    const groups = candidates(caseFile);
    const paths = groups.flatMap(([, list]) => list);
    if (this.extraPath && !paths.includes(this.extraPath)) groups.push(["From the opened sweep", [this.extraPath]]);
    this.param.replaceChildren(...groups.map(([label, list]) => h("optgroup", {label},
      list.map((path) => h("option", {value: path}, titleOf(describeParameter(path)))))));
    const all = [...this.param.options].map((o) => o.value);
    this.param.value = all.includes(previous) ? previous : all[0] ?? "";
    this.param.disabled = !caseFile;
    this.button.disabled = !caseFile;
    this.updateHint();
  }

  /** Fill the controls from a sweep body {base, grid, seeds} (a reopened sweep). */
  setFromSweep(sweep) {
    const [path, values] = Object.entries(sweep?.grid || {})[0] || [];
    if (path) {
      if (![...this.param.options].some((o) => o.value === path)) {
        this.extraPath = path;
        this.update(this.case);
      }
      this.param.value = path;
      this.valuesInput.value = (values || []).map((v) => showValue(shownValue(path, v))).join(", ");
    }
    this.seedsInput.value = Array.isArray(sweep?.seeds) && sweep.seeds.length ? String(sweep.seeds.length) : "";
    this.clearErrors();
    this.updateHint();
  }

  seedCount() {
    const raw = this.seedsInput.value.trim();
    if (raw === "") return {n: 0};
    const n = Number(raw);
    if (!Number.isInteger(n) || n < 0) return {error: "The number of seeds is a whole number ≥ 1 (or empty)."};
    return {n};
  }

  updateHint() {
    const path = this.param.value;
    if (!this.case || !path) {
      this.hint.textContent = "Choose a preset (or reopen a job) first: a sweep varies one parameter of the current case.";
      this.valuesInput.placeholder = "";
      return;
    }
    const p = describeParameter(path);
    this.valuesInput.placeholder = p.example ? `e.g. ${p.example}` : "comma-separated";
    const current = getPath(this.case, path);
    const parsed = parseValues(this.valuesInput.value, p.type);
    const {n: seeds = 0} = this.seedCount();
    const parts = [`Current value: ${current === undefined ? "not set (the default)" : showValue(shownValue(path, current))}`
      + `${p.scale !== 1 && current !== undefined ? ` ${p.unit}` : ""}.`];
    if (p.accepted) parts.push(`Values: ${p.accepted}.`);
    if (parsed.values) {
      const cases = parsed.values.length * Math.max(seeds, 1);
      parts.push(`${parsed.values.length} value${parsed.values.length === 1 ? "" : "s"}`
        + (seeds ? ` × ${seeds} seed${seeds === 1 ? "" : "s"}` : "") + ` → ${cases} case${cases === 1 ? "" : "s"}.`);
    }
    if (seeds) parts.push(`Seeds 1…${seeds} set the road's and the noise's random seeds.`);
    this.hint.textContent = parts.join(" ");
  }

  clearErrors() {
    this.errors.replaceChildren();
    this.errors.hidden = true;
    this.valuesInput.removeAttribute("aria-invalid");
    this.seedsInput.removeAttribute("aria-invalid");
  }

  showErrors(title, lines) {
    this.errors.replaceChildren(h("p", {class: "errors-title"}, title),
      h("ul", {}, lines.map((text) => h("li", {testid: "sweep-error"}, text))));
    this.errors.hidden = false;
  }

  /** The API's 422 about a sweep: grid entries next to the values, base-case fields in the form too. */
  showApiErrors(err) {
    const lines = [];
    const base = [];
    for (const d of err.fieldErrors) {
      const loc = (Array.isArray(d.loc) ? d.loc : []).filter((p, i) => !(i === 0 && p === "body"));
      if (loc[0] === "grid") {
        this.valuesInput.setAttribute("aria-invalid", "true");
        lines.push(loc.length > 1 ? `grid entry “${loc.slice(1).join(".")}”: ${d.msg}` : `grid: ${d.msg}`);
      } else if (loc[0] === "base") {
        base.push({...d, loc: loc.slice(1)});
        lines.push(`base case, ${loc.slice(1).join(".") || "case"}: ${d.msg}`);
      } else {
        if (loc[0] === "seeds") this.seedsInput.setAttribute("aria-invalid", "true");
        lines.push(loc.length ? `${loc.join(".")}: ${d.msg}` : String(d.msg));
      }
    }
    if (!lines.length) lines.push(err.message);
    this.showErrors("The API refused the sweep; nothing was run:", lines);
    if (base.length) this.hooks.onBaseErrors?.(base);
  }

  /** The request body for the current case and controls, or null (with the reason shown). */
  body() {
    this.clearErrors();
    const problem = this.hooks.caseProblem?.();
    if (problem) {
      this.showErrors(problem, []);
      return null;
    }
    const base = this.hooks.getCase();
    const path = this.param.value;
    if (!base || !path) return null;
    const parsed = parseValues(this.valuesInput.value, describeParameter(path).type);
    if (parsed.error) {
      this.valuesInput.setAttribute("aria-invalid", "true");
      this.showErrors(parsed.error, []);
      return null;
    }
    const seeds = this.seedCount();
    if (seeds.error) {
      this.seedsInput.setAttribute("aria-invalid", "true");
      this.showErrors(seeds.error, []);
      return null;
    }
    const body = {base, grid: {[path]: parsed.values.map((v) => caseValue(path, v))}};
    if (seeds.n > 0) body.seeds = Array.from({length: seeds.n}, (_, i) => i + 1);
    return body;
  }

  async submit() {
    const body = this.body();
    if (!body) return;
    this.button.disabled = true;
    let job;
    try {
      job = await api.submitSweep(body);
    } catch (err) {
      this.button.disabled = !this.case;
      if (err.status === 422) this.showApiErrors(err);
      else this.showErrors(`Could not submit the sweep: ${err.message}`, []);
      return;
    }
    this.button.disabled = !this.case;
    this.clear("The sweep is running; its rows appear here as its cases finish.");
    this.hooks.onSubmitted?.(job);
    const finished = await this.follow(job, body);
    this.hooks.onFinished?.(finished || job);
  }

  /**
   * Watch a running sweep: its progress, and its table as rows arrive (fetched at most every
   * TABLE_POLL_MS; the server rewrites it about once a second, and an unchanged one costs a 304);
   * at the end its final table. The sweep's record once it finished, or null when another watch
   * took over.
   */
  async follow(job, sweep) {
    let fetched = -Infinity;
    let fetching = false;
    const refresh = async (record) => {
      // (its table exists once it runs)
      if (fetching || record.status !== "running" || performance.now() - fetched < TABLE_POLL_MS) return;
      fetching = true;
      fetched = performance.now();
      try {
        const table = await api.result(job.id);
        const same = this.isShowing(job.id) && this.table?.n_done === table.n_done;  // (no new row: leave it be)
        // (the watch may have ended, or another sweep been opened, while this was in flight)
        if (!same && this.status.bar.dataset.jobId === job.id && !FINISHED.includes(this.status.bar.dataset.status)) {
          this.show(record, table, sweep);
        }
      } finally {
        fetching = false;
      }
    };
    const onUpdate = (record) => { refresh(record).catch((err) => this.showTableError(job, err)); };
    onUpdate(job);
    const finished = await this.status.watch(job, onUpdate);
    if (!finished) return null;
    await this.open(finished, sweep);
    return finished;
  }

  showTableError(job, err) {
    this.status.showError(`Could not fetch the table of sweep ${job.id.slice(0, 8)}: ${err.message}`);
  }

  // ---------------------------------------------------------------------------------------------
  // The view
  clear(message = "Run a sweep, or open a finished sweep from the jobs panel, to see its table and chart here.") {
    for (const div of this.view.querySelectorAll(".plot")) purge(div);
    this.job = null;
    this.table = null;
    this.view.replaceChildren(h("p", {class: "hint", testid: "sweep-empty"}, message));
  }

  /** Show a sweep: fetch its record and table (the sweep body is for the caption); a running one is
   * followed as it goes on. */
  async open(job, sweep) {
    // Opening another sweep ends the watch of the running one (the jobs panel still follows it).
    if (this.status.bar.dataset.jobId !== job.id) this.status.stop();
    let record;
    try {
      record = await api.job(job.id);
      if (!FINISHED.includes(record.status)) {
        this.status.set(record);
        if (!this.isShowing(job.id)) this.clear("The sweep is running; its rows appear here as its cases finish.");
        this.follow(record, sweep);  // (not awaited: it lasts as long as the sweep)
        return record;
      }
      const table = await api.result(job.id);
      this.status.set(record);
      this.show(record, table, sweep);
    } catch (err) {
      this.clear(`Could not open sweep ${job.id.slice(0, 8)}: ${err.message}`);
    }
    return record;
  }

  show(job, table, sweep) {
    const again = this.job?.id === job.id;  // a running sweep's newer table: keep the open case marked
    for (const div of this.view.querySelectorAll(".plot")) purge(div);
    this.job = job;
    this.table = table;
    this.sweep = sweep || (again ? this.sweep : null);
    if (!again) this.openIndex = null;
    this.view.replaceChildren(...[this.header(job, table), this.chartSection(table),
      statsSection(table, (p) => (p === "seed" ? "Seed" : titleOf(describeParameter(p))), shownValue),
      this.tableSection(job, table)].filter(Boolean));
    this.drawChart();
    if (this.openIndex !== null) this.markOpen(this.openIndex);
  }

  header(job, table) {
    const rows = table.rows || [];
    const count = (status) => rows.filter((r) => r.status === status).length;
    const ok = count("successful");
    const failed = count("failed");
    const pending = count("pending");
    const notRun = count("not_run");
    const params = (table.parameters || []).map((p) => (p === "seed" ? "seed" : titleOf(describeParameter(p))));
    const seeds = this.sweep?.seeds?.length;
    const counts = [`${ok} successful`, failed ? `${failed} failed` : null, pending ? `${pending} pending` : null,
                    notRun ? `${notRun} not run` : null].filter(Boolean).join(", ");
    return h("div", {class: "results-head"},
      h("div", {},
        h("h3", {testid: "sweep-job"}, `Sweep ${job.id.slice(0, 8)} · ${table.n_cases ?? rows.length} cases`),
        h("p", {class: "meta", testid: "sweep-counts"}, `over ${params.join(" × ")}`,
          seeds ? ` (${seeds} seeds per value)` : "", ` · ${counts}`,
          table.complete === false && !FINISHED.includes(job.status)
            ? ` · running: ${table.n_done ?? ok + failed} of ${table.n_cases ?? rows.length} done, the table fills in as cases finish`
            : "",
          job.finished ? ` · finished ${formatTime(job.finished)}` : "")),
      h("div", {class: "downloads"}, ...csvButtons(() => this.table, job.id),
        h("a", {class: "button small ghost", href: resultUrl(job.id), target: "_blank", rel: "noopener",
                testid: "sweep-json"}, "Table as JSON")));
  }

  chartSection(table) {
    const radio = (value) => {
      const id = `sweep-metric-${value}`;
      return h("label", {for: id, class: "radio"},
        h("input", {type: "radio", id, name: "sweep-metric", value, checked: this.metric === value, testid: id,
                    onchange: () => { this.metric = value; this.drawChart(); }}), METRICS[value].label);
    };
    const seeded = (table.parameters || []).includes("seed");
    return h("section", {class: "block"},
      h("div", {class: "block-head"},
        h("h3", {}, "Identification error against the swept value"),
        h("fieldset", {class: "inline"}, h("legend", {}, "Plot"), radio("error"), radio("trimmed"))),
      seeded ? h("p", {class: "field-hint"}, "Points: the mean over the seeds; bars: from the least to the largest.")
        : null,
      h("p", {class: "field-hint", testid: "sweep-chart-note", hidden: true}),
      h("div", {class: "plot", testid: "sweep-chart", role: "img", "data-export-name": "sweep",
                "aria-label": "Identification error of each axle against the swept value"}));
  }

  drawChart() {
    const div = this.view.querySelector('[data-testid="sweep-chart"]');
    if (!div || !this.table) return;
    const m = METRICS[this.metric];
    const {series, xParam, categorical} = sweepSeries(this.table, m.key);
    const note = this.view.querySelector('[data-testid="sweep-chart-note"]');
    const rows = this.table.rows || [];
    const failed = rows.filter((r) => r.status === "failed").length;
    const unfinished = rows.filter((r) => r.status === "pending" || r.status === "not_run").length;
    const notes = [];
    if (!series.length) {
      notes.push(rows.some((r) => r.status === "successful")
        ? "Nothing to plot: no case has an identification error (no identification block?)."
        : "Nothing to plot yet: no case has finished.");
    }
    if (failed) notes.push(`${failed} failed case${failed === 1 ? " is" : "s are"} left out.`);
    if (unfinished) notes.push(`${unfinished} case${unfinished === 1 ? "" : "s"} not finished ${unfinished === 1 ? "is" : "are"} left out.`);
    note.hidden = !notes.length;
    note.textContent = notes.join(" ");
    const setting = caseSetting("sweep", this.sweep?.base);
    div.exportLabel = setting ? `${setting} (the base case's model, axle paths and inertia)` : "";
    div.exportCaption = () => `Sweep ${this.job.id.slice(0, 8)} over ${(this.table.parameters || []).join(" × ")}: `
      + `${m.title}${this.sweep?.seeds?.length ? `, mean of ${this.sweep.seeds.length} seeds (bars: least to largest)` : ""}`;
    drawSweepChart(div, series, {xTitle: xParam ? titleOf(describeParameter(xParam)) : "", yTitle: m.title,
                                 categorical});
  }

  tableSection(job, table) {
    const rows = table.rows || [];
    const params = table.parameters || [];
    const axles = [];
    for (const row of rows) {
      for (const a of row.axles || []) if (!axles.some((b) => axleKey(b) === axleKey(a))) axles.push(a);
    }
    const perAxle = 3;
    const head1 = h("tr", {},
      h("th", {rowspan: 2, scope: "col", class: "num"}, "Case"),
      params.map((p) => h("th", {rowspan: 2, scope: "col",
                                 class: rows.every((r) => typeof r.values?.[p] === "number") ? "num" : null},
        p === "seed" ? "Seed" : titleOf(describeParameter(p)))),
      h("th", {rowspan: 2, scope: "col"}, "Status"),
      axles.map((a) => h("th", {colspan: perAxle, scope: "colgroup", class: "group"}, axleName(a))),
      h("th", {rowspan: 2, scope: "col"}, "Result"));
    const head2 = h("tr", {}, axles.map(() => [
      h("th", {scope: "col", class: "num group-start"}, "Error (%)"), h("th", {scope: "col", class: "num"}, "Trimmed (%)"),
      h("th", {scope: "col", class: "num"}, "Static weight (kN)")]));
    const body = rows.map((row) => {
      const ok = row.status === "successful";
      const cells = ok
        ? axles.map((a) => {
          const x = (row.axles || []).find((b) => axleKey(b) === axleKey(a)) || {};
          return [
            h("td", {class: "num group-start", testid: "sweep-error-percent"}, fmt(x.error_percent)),
            h("td", {class: "num", testid: "sweep-error-trimmed"}, fmt(x.error_percent_trimmed)),
            h("td", {class: "num", testid: "sweep-static-weight"},
              typeof x.static_weight === "number" ? fmt(x.static_weight / 1000) : "—")];
        })
        : row.status === "pending"
          ? [h("td", {colspan: Math.max(axles.length * perAxle, 1), class: "hint sweep-row-pending"},
            "not finished yet")]
          : row.status === "not_run"
            ? [h("td", {colspan: Math.max(axles.length * perAxle, 1), class: "hint sweep-row-pending"},
              `not run: ${row.reason || "the sweep stopped before it"}`)]
            : [h("td", {colspan: Math.max(axles.length * perAxle, 1), class: "error sweep-row-error"},
              row.error || "failed")];
      return h("tr", {testid: "sweep-row", "data-index": row.index, "data-status": row.status},
        h("th", {scope: "row", class: "num"}, String(row.index)),
        params.map((p) => h("td", {class: typeof row.values?.[p] === "number" ? "num" : null},
          showValue(shownValue(p, row.values?.[p])))),
        h("td", {}, h("span", {class: `badge ${row.status}`}, row.status === "not_run" ? "not run" : row.status)),
        cells,
        h("td", {class: "actions"},
          h("button", {type: "button", class: "small", testid: "sweep-open-case", disabled: !ok,
                       title: `Show case ${row.index} in the results view`,
                       "aria-label": `Open case ${row.index} (${describeValues(row.values)})`,
                       onclick: () => this.hooks.onOpenCase?.(job, row)}, "Open"),
          ok && row.result ? h("a", {class: "button small ghost", href: row.result, target: "_blank",
                                     rel: "noopener"}, "JSON") : null));
    });
    const weights = rows.some((r) => (r.axles || []).some((a) => typeof a.static_weight === "number"));
    return h("div", {class: "table-wrap"},
      h("table", {class: "data sweep", testid: "sweep-table"},
        h("caption", {}, "One row per case; error: eq. 28 of the paper; trimmed: without the ends of the span"
          + (weights ? "" : "; static weights come from the methods “moses” and “crossing”")),
        h("thead", {}, head1, head2),
        h("tbody", {}, body)));
  }

  /** Mark the row whose result the results view shows. */
  markOpen(index) {
    this.openIndex = index;
    for (const tr of this.view.querySelectorAll('[data-testid="sweep-row"]')) {
      tr.classList.toggle("current", Number(tr.dataset.index) === index);
    }
  }

  isShowing(jobId) {
    return this.job?.id === jobId;
  }

  /** A job's watch is over elsewhere (deleted): forget it. */
  forget(jobId, message) {
    if (this.isShowing(jobId)) this.clear(message);
    if (this.status.bar.dataset.jobId === jobId && !FINISHED.includes(this.status.bar.dataset.status)) {
      this.status.stop();
    }
  }
}
