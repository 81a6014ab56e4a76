// The paper in the page: Table 2 reproduced as a job (ours beside the paper's numbers), and a row's
// case and force chart on request; or the same presets in realistic setting 2 ("field", paper-field.js).
// The settings are the API's (the request's `setting` enum in /openapi.json).
import {api} from "./api.js";
import {drawLines, purge} from "./charts.js";
import {RunStatus} from "./jobs.js";
import {fieldTable2View} from "./paper-field.js";
import {meanStd} from "./sweep-stats.js";
import {csvLines, fmt, h, saveText} from "./util.js";

/** Why our Table 2 differs from the paper's (docs/accuracy.md, "Where our numbers differ from the paper's"). */
const DIFFERENCES = [
  ["Strain", "the paper formed strain from three nodal deflections (its eq. 22); here it is the element's own curvature, "
    + "with the static response of the truncated modes in the records (solver.strain_formula \"three_node\" does it the paper's way)."],
  ["No inertia", "the error is the bridge's own vibration over influence values that vanish at the supports, so it swings "
    + "with the road realisation (8.7 % to 32.2 % over our five seeds); the paper reports one realisation of unknown seed."],
  ["Station", "our influence surfaces and inertia term come from the simulating model itself; the paper's came from "
    + "another program (ANSYS), whose mismatch would grow away from mid-span."],
  ["Noise", "the paper does not define its noise; the form's \"std\" model (R + E·σ(R)·N) is harsher than \"proportional\"."],
  ["Two vehicles, strain", "instants with one vehicle at a support leave the per-step 2×2 system nearly singular; the "
    + "whole-crossing method couples them to their neighbours."],
  ["Not given by the paper", "where the vehicles start (here 10 m before the bridge) and the bridge's damping (2 %)."],
];

/** What each setting runs (the hint under the controls) and the first seed of its count (as the CLI's). */
const SETTINGS = {
  paper: {label: "paper (idealised)", first: 1,
          hint: "Every case of the paper's Table 2 (and one extra row), deflection and strain, identified with the "
            + "paper's method and with the whole-crossing method; each value is the mean over the seeds. A row opens "
            + "its case in the form and its force chart below."},
  field: {label: "field (realistic setting 2)", first: 6,
          hint: "Every preset (or the one chosen) on a truth with partly fixed supports and a softened zone, "
            + "identified through the nominal pinned slab before calibration and after the scale and the shape "
            + "calibrations, deflection; seeds from 6 (beside docs/accuracy.md's realistic rows). About 13 s a case "
            + "and seed: one case and one seed is a quick look."},
};

/** The request's `setting` choices and their default, from the API's schema document (null: not found). */
export function table2Settings(doc) {
  const body = doc?.paths?.["/api/reproductions/table2"]?.post?.requestBody?.content?.["application/json"]?.schema;
  const deref = (n) => (n?.$ref ? n.$ref.replace(/^#\//, "").split("/").reduce((o, k) => o?.[k], doc) : n);
  const props = deref(body)?.properties;
  const setting = deref(props?.setting);
  const presets = (deref(props?.presets)?.anyOf || []).map(deref).find((m) => m?.type === "array");
  return Array.isArray(setting?.enum) ? {choices: setting.enum, default: setting.default,
                                         presets: deref(presets?.items)?.enum || []} : null;
}

/** Mean ± std (n − 1) over the seeds of a row, and their range, as text. */
function spread(values) {
  const s = meanStd(values || []);
  if (s.std === null) return "—";
  return `± ${fmt(s.std)} (${fmt(Math.min(...values))} to ${fmt(Math.max(...values))})`;
}

/** Table 2 as CSV: each row's values and its errors per seed (";"-separated), both methods. */
export function table2Csv(t) {
  const head = ["case", "response", "axle", "paper_percent", "error_percent", "error_percent_std", "error_percent_trimmed",
                "error_percent_per_seed", "best_method", "best_error_percent", "best_error_percent_std",
                "best_error_percent_trimmed", "best_error_percent_per_seed", "seeds"];
  return csvLines(head, t.rows.map((r) => [r.id, r.response, r.axle + 1, r.paper_percent, r.error_percent,
    meanStd(r.error_percent_per_seed || []).std, r.error_percent_trimmed, r.error_percent_per_seed, r.best_method,
    r.best_error_percent, meanStd(r.best_error_percent_per_seed || []).std, r.best_error_percent_trimmed,
    r.best_error_percent_per_seed, t.seeds]));
}

export class PaperPanel {
  /**
   * @param root the paper panel
   * @param {{onOpenRow: Function, onSubmitted: Function}} hooks onOpenRow(row) loads the row's case into the form
   */
  constructor(root, {onOpenRow, onSubmitted}) {
    this.root = root;
    this.onOpenRow = onOpenRow;
    this.onSubmitted = onSubmitted;
    this.view = root.querySelector('[data-testid="table2-view"]');
    this.seeds = root.querySelector('[data-testid="table2-seeds"]');
    this.setting = root.querySelector('[data-testid="table2-setting"]');
    this.presets = root.querySelector('[data-testid="table2-presets"]');
    this.presetsLabel = root.querySelector('[data-testid="table2-presets-label"]');
    this.hint = root.querySelector('[data-testid="table2-hint"]');
    this.setting.addEventListener("change", () => this.settingChanged());
    this.button = root.querySelector('[data-testid="table2-run"]');
    this.status = new RunStatus(root.querySelector('[data-testid="table2-run-card"]'), {prefix: "table2", noun: "Table 2"});
    this.button.addEventListener("click", () => this.run());
    this.view.replaceChildren(h("p", {class: "hint"}, "Run the reproduction (a few seconds), or open a finished table2 job."));
  }

  /** The settings the API offers and the presets a field run may choose (from its schema document). */
  setSchema(doc) {
    const found = table2Settings(doc);
    if (!found) return;
    this.setting.replaceChildren(...found.choices.map((c) => h("option", {value: c}, SETTINGS[c]?.label ?? c)));
    this.setting.value = found.default ?? found.choices[0];
    this.presets.replaceChildren(h("option", {value: ""}, "every preset"),
                                 ...found.presets.map((name) => h("option", {value: name}, name)));
    this.settingChanged();
  }

  settingChanged() {
    const field = this.setting.value === "field";
    this.presets.hidden = this.presetsLabel.hidden = !field;
    if (this.hint) this.hint.textContent = (SETTINGS[this.setting.value] ?? SETTINGS.paper).hint;
  }

  async run() {
    const n = Math.round(Number(this.seeds.value));
    if (!(n >= 1 && n <= 20)) {
      this.status.root.hidden = false;
      this.status.showError("Seeds: a count from 1 to 20.");
      return;
    }
    this.button.disabled = true;
    let job;
    try {
      const setting = this.setting.value || "paper";
      const first = SETTINGS[setting]?.first ?? 1;
      const body = {seeds: Array.from({length: n}, (_, i) => i + first)};
      if (setting !== "paper") body.setting = setting;
      if (setting === "field" && this.presets.value) body.presets = [this.presets.value];
      job = await api.submitTable2(body);
    } catch (err) {
      this.status.root.hidden = false;
      this.status.showError(`Could not start the reproduction: ${err.message}`);
      this.button.disabled = false;
      return;
    }
    this.onSubmitted?.();
    const done = await this.status.watch(job);
    this.button.disabled = false;
    this.onSubmitted?.();
    if (done?.status === "successful") await this.open(done);
  }

  async open(job) {
    try {
      this.table = await api.result(job.id);
      this.job = job;
      this.render();
    } catch (err) {
      this.view.replaceChildren(h("p", {class: "error"}, `Could not load Table 2 of job ${job.id.slice(0, 8)}: ${err.message}`));
    }
  }

  render() {
    const t = this.table;
    for (const div of this.view.querySelectorAll(".plot")) purge(div);
    if (t.setting === "field") {
      this.view.replaceChildren(...fieldTable2View(t, this.job));
      return;
    }
    const rows = t.rows.map((r, i) => h("tr", {testid: "table2-row", "data-id": r.id, "data-response": r.response, "data-axle": r.axle},
      h("th", {scope: "row"}, r.id), h("td", {}, r.response), h("td", {class: "num"}, String(r.axle + 1)),
      h("td", {class: "num", testid: "paper-value"}, r.paper_percent === null ? "— (not in the paper)" : fmt(r.paper_percent)),
      h("td", {class: "num", testid: "ours-value"}, fmt(r.error_percent)),
      h("td", {class: "num", testid: "ours-spread"}, spread(r.error_percent_per_seed)),
      h("td", {class: "num"}, fmt(r.error_percent_trimmed)),
      h("td", {class: "num"}, fmt(r.best_error_percent)),
      h("td", {class: "num", testid: "best-spread"}, spread(r.best_error_percent_per_seed)),
      h("td", {}, h("button", {type: "button", class: "small", testid: "table2-open",
                               onclick: () => this.openRow(i)}, "Open"))));
    this.view.replaceChildren(
      h("p", {class: "meta"}, `Job ${this.job.id.slice(0, 8)} · mean over seeds ${t.seeds.join(", ")} · ${t.runtime_s.toFixed(1)} s. `
        + "Error: the paper's eq. 28 (%), whole time on the span; trimmed: without the first and last 10 % of the span. "
        + "Inertia “full” uses the simulation's whole-bridge accelerations (the paper's idealisation)."),
      h("div", {class: "table-wrap"},
        h("table", {class: "data", testid: "table2"},
          h("caption", {}, "Table 2: identification error (%), the paper's value beside ours"),
          h("thead", {}, h("tr", {}, h("th", {}, "Case"), h("th", {}, "Response"), h("th", {}, "Axle"),
            h("th", {}, "Paper (%)"), h("th", {}, "Ours, paper's method (%)"), h("th", {}, "spread over the seeds"),
            h("th", {}, "Ours, trimmed (%)"), h("th", {}, `Ours, ${t.rows[0]?.best_method ?? "best"} (%)`),
            h("th", {}, "spread over the seeds"), h("th", {}, ""))),
          h("tbody", {}, rows))),
      h("div", {class: "controls"}, h("button", {type: "button", class: "small", testid: "table2-csv",
        onclick: () => saveText(table2Csv(t), `axleload-table2-${this.job.id.slice(0, 8)}.csv`)}, "Table 2 (CSV)"),
      h("span", {class: "field-hint"}, "spread: ± the standard deviation (n − 1) over the seeds, and their range")),
      h("details", {class: "terms", testid: "table2-differences"},
        h("summary", {}, "Why our numbers differ from the paper's"),
        h("ul", {}, DIFFERENCES.map(([what, why]) => h("li", {}, h("strong", {}, `${what}: `), why)))),
      h("div", {testid: "table2-row-view"}));
  }

  async openRow(i) {
    const r = this.table.rows[i];
    const fig = this.table.figures?.[r.id]?.[r.response];
    const host = this.view.querySelector('[data-testid="table2-row-view"]');
    for (const div of host.querySelectorAll(".plot")) purge(div);
    host.replaceChildren(h("h3", {testid: "table2-row-title"}, `${r.id} · ${r.response} · axle ${r.axle + 1}: the case is in the form`),
      fig ? h("div", {class: "plot", testid: "table2-row-chart", role: "img", "data-export-name": `table2-${r.id}-${r.response}-axle${r.axle + 1}`,
                      "aria-label": `Forces of ${r.id}, axle ${r.axle + 1}: true, identified by both methods, static`}) : null);
    if (fig) {
      const a = r.axle;
      const div = host.querySelector('[data-testid="table2-row-chart"]');
      // The paper's setting: the simulating model and exact paths; the inertia term as the row has it.
      const inertia = r.id === "inertia-no" ? ["partly idealised", "no inertia term"]
        : r.id === "baseline-sensors" ? ["partly idealised", "inertia from accelerometers S1, S2, S4"]
          : ["idealised", "inertia from the whole bridge's accelerations"];
      div.exportLabel = `${inertia[0]}: the simulating model (no model error); exact axle paths; ${inertia[1]}`;
      div.exportCaption = () => `Table 2, case ${r.id}, ${r.response}, axle ${r.axle + 1}, seed ${this.table.seeds[0]}: `
        + `error ${fmt(r.error_percent)} % (paper's method), ${fmt(r.best_error_percent)} % (${r.best_method}); `
        + `the paper: ${r.paper_percent === null ? "not given" : `${fmt(r.paper_percent)} %`}`;
      const kn = (v) => (Array.isArray(v) ? v.map((x) => (x === null ? null : x / 1000)) : []);
      drawLines(div, fig.time, [
        {name: "true", y: kn(fig[`axle${a}_true`]), color: "#1d3f7a", width: 1.8},
        {name: "paper's method", y: kn(fig[`axle${a}_paper`]), color: "#e0660f"},
        {name: r.best_method, y: kn(fig[`axle${a}_${r.best_method}`]), color: "#16803c"},
        {name: "static", y: fig.time.map(() => fig[`axle${a}_static`] / 1000), color: "#6b7280", dash: "dash"},
      ], {xTitle: "time t (s)", yTitle: "force (kN)"});
    }
    await this.onOpenRow?.(r, this.table.seeds[0]);
  }
}
