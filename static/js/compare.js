// Compare runs: the identified forces of two or more jobs overlaid per axle with the true force, and a
// table of their settings and errors with the differences between their cases highlighted.
import {api} from "./api.js";
import {drawCompareChart, purge} from "./charts.js";
import {canonical} from "./case-form.js";
import {runCaption, runLabel} from "./labels.js";
import {fmt, h} from "./util.js";

const LETTERS = "ABCDEFGHIJKLMNOPQRSTUVWXYZ";

/** Every leaf of a case as [dotted path, value] (arrays of numbers kept whole). */
function leaves(obj, prefix = "", out = new Map()) {
  if (obj && typeof obj === "object" && !(Array.isArray(obj) && obj.every((v) => typeof v !== "object"))) {
    for (const [k, v] of Object.entries(obj)) leaves(v, prefix ? `${prefix}.${k}` : k, out);
  } else {
    out.set(prefix, obj);
  }
  return out;
}

const show = (v) => (v === undefined ? "—" : Array.isArray(v) ? v.join(", ") : v === null ? "none" : String(v));

export class CompareView {
  constructor(root) {
    this.root = root;
    this.ids = [];
    this.pinned = [];
    this.token = 0;
    this.render([]);
  }

  pin(jobId) {
    if (!this.pinned.includes(jobId)) this.pinned.push(jobId);
    return this.update();
  }

  setSelected(ids) {
    this.ids = ids;
    return this.update();
  }

  forget(jobId) {
    this.pinned = this.pinned.filter((id) => id !== jobId);
    this.ids = this.ids.filter((id) => id !== jobId);
    return this.update();
  }

  async update() {
    const ids = [...new Set([...this.pinned, ...this.ids])];
    const token = ++this.token;
    if (ids.length < 2) {
      this.render([], ids.length === 1 ? "One run chosen: tick or pin another to compare." : undefined);
      return;
    }
    let runs;
    try {
      runs = await Promise.all(ids.map(async (id) => {
        const [job, result, params] = await Promise.all([api.job(id), api.result(id), api.jobCase(id)]);
        return {id, job, result, case: params};
      }));
    } catch (err) {
      if (token === this.token) this.render([], `Could not load the runs to compare: ${err.message}`);
      return;
    }
    if (token !== this.token) return;
    runs.forEach((r, i) => {
      r.letter = LETTERS[i % LETTERS.length];
      r.label = runLabel(r.result, r.job);
    });
    this.render(runs);
  }

  render(runs, message) {
    for (const div of this.root.querySelectorAll(".plot")) purge(div);
    if (!runs.length) {
      this.root.replaceChildren(h("p", {class: "hint", testid: "compare-empty"},
        message || "Nothing to compare yet: tick two or more finished jobs in the jobs panel, or pin runs from the results."));
      return;
    }
    const nAxles = Math.max(...runs.map((r) => (r.result.axles || []).length));
    const charts = [];
    for (let a = 0; a < nAxles; a++) {
      const first = runs.find((r) => r.result.axles?.[a])?.result.axles[a];
      charts.push(h("figure", {class: "chart"},
        h("figcaption", {}, `Vehicle ${first.vehicle + 1} · axle ${first.axle + 1}: identified force of each run and the true force (kN)`),
        h("div", {class: "plot", testid: `compare-chart-${a}`, role: "img", "data-export-name": `compare-axle-${a + 1}`,
                  "aria-label": `Axle ${a + 1}: ${runs.map((r) => `${r.letter} error ${fmt(r.result.axles?.[a]?.error_percent)} %`).join(", ")}`})));
    }
    this.root.replaceChildren(
      h("p", {class: "meta"}, runs.map((r) => `${r.letter} = job ${r.id.slice(0, 8)}`).join(" · "),
        " ", h("button", {type: "button", class: "small ghost", testid: "compare-clear",
                          onclick: () => { this.pinned = []; this.onClear?.(); this.update(); }}, "Clear pins")),
      this.table(runs),
      h("div", {class: "charts"}, charts));
    for (let a = 0; a < nAxles; a++) {
      const div = this.root.querySelector(`[data-testid="compare-chart-${a}"]`);
      div.exportLabel = runs.map((r) => `${r.letter}: ${r.label.text}`).join("\n");
      div.exportCaption = () => runs.map((r) => `${r.letter}: ${runCaption(r.result, r.job)}`).join("\n");
      drawCompareChart(div, runs.map((r) => ({
        name: `${r.letter}: ${r.result.identification?.method ?? "no identification"}, ${r.label.setting} (${r.id.slice(0, 8)})`,
        axle: r.result.axles?.[a], time: r.result.time, caseKey: canonical({...r.case, identification: null}),
      })));
    }
  }

  table(runs) {
    const cases = runs.map((r) => leaves(r.case || {}));
    const paths = [...new Set(cases.flatMap((m) => [...m.keys()]))];
    const differs = (p) => new Set(cases.map((m) => canonical(m.get(p)))).size > 1;
    const diffPaths = paths.filter(differs);
    const key = ["identification.method", "identification.inertia", "identification.noise.level",
                 "identification.response", "identification.stations", "vehicles.0.kind", "vehicles.0.speed"];
    const rows = [];
    const row = (labelText, values, {diff = false, testid} = {}) => rows.push(h("tr",
      {class: diff ? "diff" : null, "data-diff": diff ? "true" : null, testid},
      h("th", {scope: "row"}, labelText), values.map((v) => h("td", {class: typeof v === "number" ? "num" : null},
        typeof v === "number" ? fmt(v) : v))));
    for (const p of [...new Set([...key.filter((p) => paths.includes(p)), ...diffPaths])]) {
      row(p, cases.map((m) => show(m.get(p))), {diff: differs(p), testid: "compare-setting"});
    }
    row("setting", runs.map((r) => r.label.text), {diff: new Set(runs.map((r) => r.label.text)).size > 1,
                                                   testid: "compare-label"});
    row("λ used", runs.map((r) => {
      const lam = r.result.identification?.regularization;
      return typeof lam === "number" ? lam.toExponential(2) : "—";
    }), {testid: "compare-lambda"});
    const nAxles = Math.max(...runs.map((r) => (r.result.axles || []).length));
    for (let a = 0; a < nAxles; a++) {
      row(`axle ${a + 1}: error (%)`, runs.map((r) => r.result.axles?.[a]?.error_percent ?? "—"), {testid: "compare-error"});
      row(`axle ${a + 1}: trimmed error (%)`, runs.map((r) => r.result.axles?.[a]?.error_percent_trimmed ?? "—"),
          {testid: "compare-error-trimmed"});
    }
    return h("div", {class: "table-wrap"},
      h("table", {class: "data compare", testid: "compare-table"},
        h("caption", {}, `Settings and errors${diffPaths.length ? `; highlighted: the ${diffPaths.length} case field(s) that differ` : "; the cases are identical"}`),
        h("thead", {}, h("tr", {}, h("th", {}, "Field"), runs.map((r) => h("th", {}, `${r.letter} · ${r.id.slice(0, 8)}`)))),
        h("tbody", {}, rows)));
  }
}
