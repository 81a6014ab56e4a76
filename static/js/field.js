// Field-realistic runs from the page: a calibration with the case's vehicles as the weighed trucks (its
// factors, frequencies and residuals, and its model file into the form's case), and a COST 323 accuracy
// study over simulated traffic (both methods' table, the time-varying error, an error histogram).
import {api} from "./api.js";
import {drawHistogram, purge} from "./charts.js";
import {RunStatus, runJob} from "./jobs.js";
import {studyLabel} from "./labels.js";
import {TruckTable} from "./study-trucks.js";
import {fmt, h} from "./util.js";

/** COST 323 criteria in the order of docs/accuracy.md, with the words the table shows. */
export const CRITERIA = [
  ["gross_vehicle_weight", "gross vehicle weight"],
  ["group_of_axles", "group of axles"],
  ["single_axle", "single axle"],
  ["axle_of_group", "axle of a group"],
];

const HISTOGRAMS = {gross_percent: "gross weight", single_axle_percent: "single axles"};

const pct = (v, digits = 2) => (v === null || v === undefined ? "–" : fmt(v, digits));

/** A criterion's class cell: its class, "not classified" (with the reason as a tooltip), or "–" (never weighed). */
function classCell(r) {
  if (r.class) return h("td", {class: "class", testid: "class"}, r.class);
  if (!r.n) return h("td", {class: "class", testid: "class"}, "–");
  return h("td", {class: "class not-classified", testid: "class", title: r.not_classified || ""}, "not classified");
}

/** A study's kinematics in words: exact, or the detectors (positions, resolution, jitter). */
export function kinematicsText(kin) {
  if (!kin || kin === "exact") return "exact axle paths (the simulation's own)";
  const at = (kin.positions_m || []).map((x) => fmt(x, 2)).join(", ");
  return `axle detectors at x = ${at} m, resolution ${fmt(1000 * kin.resolution_s, 3)} ms`
    + (kin.jitter_s ? `, jitter ${fmt(1000 * kin.jitter_s, 3)} ms` : "");
}

/** The factors, frequencies and residuals of a calibration (core's CalibrationResult.to_dict()). */
function calibrationRows(c) {
  const freq = (v) => (v === null || v === undefined ? "not seen (no free vibration recorded)" : `${fmt(v, 3)} Hz`);
  return [
    ["stiffness factor", fmt(c.stiffness_factor, 4), "bridge stiffness / the model's before calibration", "stiffness"],
    ["mass factor", fmt(c.mass_factor, 4), "bridge mass / the model's (from the frequency ratio)", "mass"],
    ["damping ratio", c.damping_ratio === null ? "not seen" : `${fmt(100 * c.damping_ratio, 2)} %`,
     "first mode, from the free decay after the truck has left", "damping"],
    ["first frequency, measured", freq(c.measured_frequency_hz), "in the records' free vibration", "f-measured"],
    ["first frequency, model", freq(c.model_frequency_hz), "the model's before calibration", "f-model"],
    ["residual", `${fmt(c.residual_percent, 2)} %`, "misfit of the low-passed records by the calibrated model's "
      + "static response to the known loads", "residual"],
    ["runs", String(c.runs), "crossings of the weighed trucks", "runs"],
  ];
}

/** The calibration's factors as a table (also used for the calibration a study ran first). */
export function calibrationTable(c, testid = "calib-factors") {
  return h("table", {class: "data compact", testid},
    h("tbody", {}, ...calibrationRows(c).map(([name, value, what, key]) => h("tr", {"data-key": key},
      h("th", {scope: "row"}, name), h("td", {class: "num", testid: `${testid}-${key}`}, value),
      h("td", {class: "hint"}, what)))));
}

/** What the table's COST 323 terms mean (π0, δ_min, the test conditions and environment), for this study. */
function cost323Terms(s) {
  const conditions = {r1: "full repeatability (one vehicle, repeated passes)",
                      r2: "extended repeatability (one vehicle, several speeds, loads or lateral positions)",
                      R1: "limited reproducibility (a small fleet of test vehicles)",
                      R2: "full reproducibility (vehicles taken from the traffic flow, as the study's trucks are)"};
  const environments = {I: "environmental repeatability: one bridge state, within a day (the study's one model and temperature)",
                        II: "limited environmental reproducibility: over several days of a week or season",
                        III: "full environmental reproducibility: over a year"};
  const item = (term, text) => [h("dt", {}, term), h("dd", {}, text)];
  return h("details", {class: "terms", testid: "study-terms"},
    h("summary", {}, "What π0, δ_min and the test conditions mean"),
    h("dl", {class: "summary"},
      item("π0", "the confidence a class must reach: the least share of single weighings whose error must lie within "
        + "the class's tolerance ±δ, for this many weighings under these test conditions (COST 323; it grows with the "
        + "sample, so a small study is judged leniently, and below 10 weighings not at all)."),
      item("δ_min", "the smallest tolerance ±δ (%) that the sample's errors (their mean and spread, with Student's t for "
        + "the sample's size) meet with confidence π0; the class is the narrowest one whose tolerance is at least δ_min."),
      item(`${s.test_conditions}, environment ${s.environment}`,
        `test conditions ${s.test_conditions}: ${conditions[s.test_conditions] || "as named by COST 323"}; environment `
        + `${s.environment}: ${environments[s.environment] || "as named by COST 323"}.`)));
}

export class FieldPanel {
  /**
   * @param root the field panel (calibration and study)
   * @param {{getCase: Function, caseProblem: Function, onSubmitted: Function, onUseModel: Function}} hooks
   *   onUseModel(name, job) puts the saved calibrated model file into the form's case
   */
  constructor(root, {getCase, caseProblem, onSubmitted, onUseModel}) {
    this.root = root;
    this.getCase = getCase;
    this.caseProblem = caseProblem;
    this.onSubmitted = onSubmitted;
    this.onUseModel = onUseModel;
    const $ = (id) => root.querySelector(`[data-testid="${id}"]`);
    this.$ = $;
    this.trucks = $("study-trucks");
    this.seed = $("study-seed");
    this.useCase = $("study-use-case");
    this.studyButton = $("study-run");
    this.calibButton = $("calib-run");
    this.studyView = $("study-view");
    this.calibView = $("calib-view");
    this.studyStatus = new RunStatus($("study-run-card"), {prefix: "study", noun: "Study"});
    this.calibStatus = new RunStatus($("calib-run-card"), {prefix: "calib", noun: "Calibration"});
    this.studyButton.addEventListener("click", () => this.runStudy());
    this.calibButton.addEventListener("click", () => this.runCalibration());
    this.recordsFile = $("calib-records-file");
    this.recordsButton = $("calib-records-run");
    this.recordsButton.addEventListener("click", () => this.runCalibration(this.recordsFile.files[0] || null));
    this.calibView.replaceChildren(h("p", {class: "hint"}, "Calibrate with the case in the form, or open a finished "
      + "calibration job."));
    this.studyView.replaceChildren(h("p", {class: "hint"}, "Run a study, or open a finished study job."));
  }

  /** The case in the form, or null with the reason shown in `status`. */
  formCase(status) {
    const problem = this.caseProblem?.();
    const c = problem ? null : this.getCase();
    if (!c) {
      status.root.hidden = false;
      status.showError(problem || "The form has no valid case yet: load a preset or fix the fields.");
    }
    return c;
  }

  submit(button, status, submit, what) {
    return runJob(button, status, submit, what, this.onSubmitted);
  }

  async runStudy() {
    const trucks = Number(this.trucks.value);
    const seed = Number(this.seed.value);
    if (!Number.isInteger(trucks) || trucks < 2 || trucks > 1000) {
      this.studyStatus.root.hidden = false;
      this.studyStatus.showError("Trucks: a whole number from 2 to 1000.");
      return;
    }
    if (!Number.isInteger(seed) || seed < 0) {
      this.studyStatus.root.hidden = false;
      this.studyStatus.showError("Seed: a whole number ≥ 0.");
      return;
    }
    const body = {trucks, seed};
    if (this.useCase.checked) {
      body.case = this.formCase(this.studyStatus);
      if (!body.case) return;
    }
    // The previous study's tables go: the progress above is what there is until this one finishes.
    for (const div of this.studyView.querySelectorAll(".plot")) purge(div);
    this.studyView.replaceChildren(h("p", {class: "hint", testid: "study-pending"},
      `A study of ${trucks} trucks is running: its tables and plots appear here when it finishes.`));
    const done = await this.submit(this.studyButton, this.studyStatus, () => api.submitStudy(body), "study");
    if (done) await this.openStudy(done);
  }

  /** Calibrate with the form's case: its vehicles simulated, or `file`, the measured records of their crossing. */
  async runCalibration(file) {
    if (file === null) {
      this.calibStatus.root.hidden = false;
      this.calibStatus.showError("Choose the measurements CSV of the calibration crossing first.");
      return;
    }
    const c = this.formCase(this.calibStatus);
    if (!c) return;
    const button = file ? this.recordsButton : this.calibButton;
    const submit = file ? () => api.calibrateFromRecords(c, file) : () => api.submitCalibration(c);
    const done = await this.submit(button, this.calibStatus, submit, "calibration");
    if (done) await this.openCalibration(done);
  }

  // -- calibration --------------------------------------------------------------------------------
  async openCalibration(job) {
    try {
      this.renderCalibration(job, await api.result(job.id));
    } catch (err) {
      this.calibView.replaceChildren(h("p", {class: "error"},
        `Could not load calibration ${job.id.slice(0, 8)}: ${err.message}`));
    }
  }

  renderCalibration(job, doc) {
    const c = doc.calibration;
    const lines = Object.entries(c.influence_line_residual_percent || {});
    const after = doc.model || {};
    const use = h("button", {type: "button", class: "primary small", testid: "calib-use"},
      "Use this calibrated model in the form's case");
    const note = h("p", {class: "field-hint", testid: "calib-use-status", role: "status"});
    use.addEventListener("click", async () => {
      use.disabled = true;
      try {
        const saved = await api.saveCalibratedModel(job.id);
        this.onUseModel?.(saved.name, job);
        note.textContent = `Saved as ${saved.name} (listed under Saved models below): the form's identification `
          + "now uses it (identification.model.file). Run the case to identify with the calibrated model.";
      } catch (err) {
        note.textContent = `Could not use the model: ${err.message}`;
      } finally {
        use.disabled = false;
      }
    });
    this.calibView.replaceChildren(...[
      h("p", {class: "meta", testid: "calib-job"}, `Calibration ${job.id.slice(0, 8)} · ${doc.response} at `
        + `${(doc.stations || []).map((s) => s.name).join(", ")} · ${c.runs} run${c.runs === 1 ? "" : "s"}`),
      calibrationTable(c),
      h("p", {class: "field-hint", testid: "calib-model-after"}, "The model after calibration, relative to the "
        + `bridge specification: stiffness × ${fmt(after.stiffness_factor, 4)}, mass × ${fmt(after.mass_factor, 4)}`
        + (after.damping_ratio === null || after.damping_ratio === undefined ? ""
          : `, damping ${fmt(100 * after.damping_ratio, 2)} %`)
        + (after.n_modes ? `, ${after.n_modes} modes` : "") + "."),
      lines.length ? h("table", {class: "data compact", testid: "calib-lines"},
        h("caption", {}, "Calibrated influence line per station: misfit of each run (%)"),
        h("tbody", {}, ...lines.map(([name, values]) => h("tr", {},
          h("th", {scope: "row"}, name), h("td", {class: "num"}, values.map((v) => fmt(v, 2)).join(", ")))))) : null,
      h("div", {class: "controls"}, use,
        h("a", {class: "button small", href: `/api/jobs/${encodeURIComponent(job.id)}/result`, target: "_blank",
                rel: "noopener", testid: "calib-download"}, "The model file (JSON)")),
      note].filter(Boolean));
  }

  // -- study ----------------------------------------------------------------------------------------
  async openStudy(job) {
    try {
      this.study = await api.result(job.id);
      this.studyJob = job;
      this.renderStudy();
    } catch (err) {
      this.studyView.replaceChildren(h("p", {class: "error"}, `Could not load study ${job.id.slice(0, 8)}: ${err.message}`));
    }
  }

  renderStudy() {
    const st = this.study;
    const s = st.setting;
    for (const div of this.studyView.querySelectorAll(".plot")) purge(div);
    const best = st.cost323;
    const moses = st.moses.cost323;
    const cells = (r) => [
      h("td", {class: "num"}, String(r.n)), h("td", {class: "num"}, pct(r.mean_percent)),
      h("td", {class: "num"}, pct(r.std_percent)), h("td", {class: "num"}, pct(r.pi0_percent, 1)),
      h("td", {class: "num"}, pct(r.delta_min_percent, 1)), classCell(r)];
    const rows = CRITERIA.map(([key, words]) => h("tr", {testid: "study-row", "data-criterion": key},
      h("th", {scope: "row"}, words),
      ...cells(best[key]).map((td) => (td.dataset.method = "best", td)),
      ...cells(moses[key]).map((td) => (td.dataset.method = "moses", td))));
    const dyn = (d) => `mean ${pct(d.mean)} %, median ${pct(d.median)} %, 95th percentile ${pct(d.p95)} % (${d.n} axles)`;
    const head = (m) => ["n", "mean (%)", "std (%)", "π0 (%)", "δ_min (%)", "class"].map((t) => h("th", {"data-method": m}, t));
    const select = h("select", {testid: "study-hist-field", "aria-label": "Histogram of"},
      ...Object.entries(HISTOGRAMS).filter(([k]) => st.histograms?.[k]).map(([k, w]) => h("option", {value: k}, w)));
    const label = studyLabel(s);
    const caption = `Study ${this.studyJob.id.slice(0, 8)}: ${s.trucks} trucks, seed ${s.seed}; ${s.description}; `
      + `best: the ${s.method} method; Moses: static B-WIM; noise ${fmt(100 * s.noise.level, 1)} % (${s.noise.model}); `
      + `road roughness ${s.roughness_m3} m³/cycle; COST 323 ${s.test_conditions}, environment ${s.environment}`;
    const trucks = new TruckTable(st, {label: label.text, caption, jobId: this.studyJob.id});
    const chart = h("div", {class: "plot", testid: "study-histogram", role: "img", "data-export-name": "study-histogram",
                            "aria-label": "Error histogram: the best method and Moses, over the trucks"});
    const outside = h("p", {class: "field-hint", testid: "study-hist-outside"});
    const draw = () => {
      const hist = st.histograms?.[select.value];
      if (!hist) return;
      drawHistogram(chart, [
        {name: `${s.method} (best)`, ...hist.best, color: "#16803c"},
        {name: "Moses (B-WIM)", ...hist.moses, color: "#e0660f"},
      ], {xTitle: `${HISTOGRAMS[select.value]} error (%)`, yTitle: "count"});
      outside.textContent = `Outside the bins: ${hist.best.outside} (best), ${hist.moses.outside} (Moses).`;
    };
    select.addEventListener("change", draw);
    chart.exportLabel = label.text;
    chart.exportCaption = () => caption;
    // Criteria weighed too few times for COST 323 have no class (core says how many were needed).
    const thin = CRITERIA.filter(([key]) => best[key].n && best[key].classified === false)
      .map(([key, words]) => `${words} (${best[key].not_classified})`);
    const model = s.model ? `Model: ${s.model}.` : "Model: the simulating model itself (no model error).";
    this.studyView.replaceChildren(...[
      h("p", {class: "meta", testid: "study-job"}, `Study ${this.studyJob.id.slice(0, 8)} · ${s.trucks} trucks, `
        + `seed ${s.seed} · COST 323 test conditions ${s.test_conditions}, environment ${s.environment}`),
      h("p", {class: "meta run-label", testid: "study-label", "data-setting": label.setting},
        h("strong", {}, label.setting), `: ${label.parts.join("; ")}`),
      h("div", {class: "field-hint", testid: "study-setting"},
        h("p", {}, `Setting: ${s.description}.`), h("p", {}, model),
        h("p", {}, `Kinematics: ${kinematicsText(s.kinematics)}. Stations ${s.stations.join(", ")}; inertia `
          + `${s.inertia}${s.accelerometers.length ? ` (accelerometers ${s.accelerometers.join(", ")})` : ""}; noise `
          + `${fmt(100 * s.noise.level, 1)} % (${s.noise.model}); road roughness Φ(n₀) ${s.roughness_m3} m³/cycle.`),
        h("p", {}, `Best: the ${s.method} method. Moses: ${s.moses}.`)),
      h("div", {class: "table-wrap"},
        h("table", {class: "data", testid: "study-table"},
          h("caption", {}, "COST 323 accuracy: static weights of each criterion, both methods on the same records"),
          h("thead", {},
            h("tr", {}, h("th", {rowspan: 2}, "Criterion"), h("th", {colspan: 6}, `${s.method} (best)`),
              h("th", {colspan: 6}, "Moses")),
            h("tr", {}, ...head("best"), ...head("moses"))),
          h("tbody", {}, rows,
            h("tr", {testid: "study-overall"}, h("th", {scope: "row"}, "overall class"),
              h("td", {colspan: 6, class: "class", testid: "overall-best"}, best.overall || "not classified"),
              h("td", {colspan: 6, class: "class", testid: "overall-moses"}, moses.overall || "not classified"))))),
      cost323Terms(s),
      thin.length ? h("p", {class: "field-hint error", testid: "study-small-sample", role: "note"},
        `Not classified: too few weighings for COST 323 in ${thin.join(", ")}. Below that, the confidence `
        + "the specification asks for is too small to mean anything (at 3 weighings it is below 0 %, and every "
        + "class would pass); run more trucks for a class.") : null,
      h("p", {testid: "study-dynamic"}, "Time-varying axle-force error (eq. 28, full crossing): ",
        h("strong", {}, `${s.method}`), ` ${dyn(st.dynamic_error_percent)}; `, h("strong", {}, "Moses"),
        ` ${dyn(st.moses.dynamic_error_percent)}.`),
      h("p", {class: "field-hint"}, `Identifications with a residual warning: ${st.warnings_count} of ${s.trucks}.`),
      st.calibration ? h("div", {testid: "study-calibration"},
        h("h3", {}, "The calibration the study ran first"), calibrationTable(st.calibration, "study-calib")) : null,
      h("div", {class: "controls"}, h("label", {}, "Error histogram of ", select)),
      chart, outside, trucks.element()].filter(Boolean));
    draw();
    trucks.drawPlot();
  }
}
