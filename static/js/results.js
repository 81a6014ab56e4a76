// The results view: true vs identified forces per axle, the error table, station responses, downloads.
import {caseResultUrl, resultUrl, token} from "./api.js";
import {drawForceChart, drawLines, drawStationChart, purge, QUANTITIES, setChartCursor} from "./charts.js";
import {drawGroupCharts, groupSection} from "./group-totals.js";
import {hasReference, hasTruth, isMeasured, runCaption, runLabel} from "./labels.js";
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

/** What λ means for each method, for results from before the engine reported it itself. */
export const LAMBDA_MEANING = {
  paper: "Tikhonov weight of each time step's solve, F = (HᵀH + λI)⁻¹HᵀR, with the influence values scaled to a peak of 1: "
    + "larger λ pulls the loads towards zero where the stations see the axles poorly (near the supports).",
  crossing: "weight of the smoothness-in-time penalty (second differences) of the whole-crossing solve, in units of the "
    + "mean static weight: larger λ gives smoother forces; chosen by GCV unless fixed.",
  moses: "not used: Moses fits one constant weight per axle by plain least squares.",
};
export const SKILL_FORMULA = "dynamic skill = 1 − E_identified / E_constant: E is the error above, E_constant that of a "
  + "constant equal to the true static load (1: the true force; 0: no better than the static load; negative: worse)";
export const ERROR_FORMULA = "error = Σ|F_identified − F_true| / Σ|F_true| × 100 %, summed over the time steps the axle "
  + "is on the span (0 < x < L); the paper's eq. 28. Trimmed: only the steps with f·L ≤ x ≤ (1 − f)·L.";

/** A link's file fetched with the API token (a plain link cannot send it), then saved. */
async function tokenDownload(event) {
  if (!token.get()) return;  // no token: the link downloads by itself
  event.preventDefault();
  const link = event.currentTarget;
  const resp = await fetch(link.href, {headers: {Authorization: `Bearer ${token.get()}`}});
  if (!resp.ok) return;
  const url = URL.createObjectURL(await resp.blob());
  const a = h("a", {href: url, download: link.getAttribute("download") || ""});
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

/** A figure: caption and the plot (with a text alternative); its export buttons join the caption once drawn. */
function figure(caption, testid, filename, alt) {
  return h("figure", {class: "chart"},
    h("figcaption", {}, h("span", {}, caption)),
    h("div", {class: "plot", testid, role: "img", "aria-label": alt || caption, "data-export-name": filename}));
}

/** The step index nearest to time t (s) in a uniformly sampled time vector. */
function indexAt(time, t) {
  if (!time.length) return 0;
  const dt = time.length > 1 ? time[1] - time[0] : 1;
  return Math.max(0, Math.min(time.length - 1, Math.round((t - time[0]) / dt)));
}

export class ResultsView {
  constructor(root, {onPin, onCursor, onInfluence} = {}) {
    this.root = root;
    this.axis = "position";
    this.quantity = "deflection";
    this.fullRange = false;
    this.station = null;
    this.onPin = onPin;
    this.onCursor = onCursor;
    this.onInfluence = onInfluence;
    this.clear();
  }

  clear(message = "Run a case, or open a finished job from the jobs panel, to see its results here.") {
    for (const div of this.root.querySelectorAll(".plot")) purge(div);
    this.stopPlayback();
    this.onCursor?.(null);
    this.job = null;
    this.result = null;
    this.views = null;
    this.root.replaceChildren(h("p", {class: "hint", testid: "results-empty"}, message));
  }

  /**
   * @param job the job record (for a sweep case: the sweep's)
   * @param result its axleload.result/1
   * @param caseFile the case, if known
   * @param sweepCase for one case of a sweep: {index, values} (its row of the sweep table)
   */
  show(job, result, caseFile, sweepCase = null, views = null) {
    for (const div of this.root.querySelectorAll(".plot")) purge(div);
    this.stopPlayback();
    this.job = job;
    this.result = result;
    this.views = views;
    this.caseFile = caseFile || null;
    this.sweepCase = sweepCase;
    this.span = inferSpan(result, caseFile);
    this.measured = isMeasured(result, job);
    this.label = runLabel(result, job);
    const names = Object.keys(result.stations || {});
    const identStations = result.identification?.stations || [];
    if (!this.station || !(this.station === "__all__" || names.includes(this.station))) {
      this.station = identStations.find((n) => names.includes(n)) || names[0] || null;
    }
    this.root.replaceChildren(...[  // (a part with nothing to show is null: left out, never the word "null")
      this.header(job, result),
      this.identificationSummary(result),
      this.errorTable(result),
      this.grossTable(result),
      this.cursorBar(result),
      this.forceSection(result),
      groupSection(result, this, figure),
      this.recordSection(result, views),
      this.stationSection(result, names),
      this.paperFigures(result, views),
    ].filter(Boolean));
    // Every chart's export says what the run was; its caption, when asked for, the run's settings.
    const caption = runCaption(result, job) + (sweepCase ? ` · sweep case ${sweepCase.index}: ${describeValues(sweepCase.values)}` : "");
    for (const div of this.root.querySelectorAll(".plot")) {
      div.exportLabel = this.label.text;
      div.exportCaption = () => `${div.getAttribute("aria-label")}. ${caption}`;
    }
    this.drawForces();
    this.drawRecords();
    this.drawStations();
    this.drawFigures();
    this.setTime(null);
  }

  /** Move keyboard focus to the results heading (after a run). */
  focus() {
    this.root.querySelector('[data-testid="results-job"]')?.focus();
  }

  // -- time cursor ----------------------------------------------------------------------------
  cursorBar(result) {
    const time = result.time || [];
    if (time.length < 2) return null;
    const slider = h("input", {type: "range", id: "time-cursor", testid: "time-cursor", min: 0, max: time.length - 1,
                               step: 1, value: 0, "aria-label": "Time cursor (s)",
                               oninput: (e) => this.setTime(time[Number(e.target.value)])});
    return h("div", {class: "cursor-bar", testid: "cursor-bar"},
      h("label", {for: "time-cursor"}, "Time cursor"), slider,
      h("output", {for: "time-cursor", testid: "time-cursor-value"}, "—"),
      h("button", {type: "button", class: "small", testid: "time-play", onclick: () => this.togglePlayback()}, "Play"),
      h("span", {class: "field-hint"}, "Moves the axles on the deck plan and a marker on every chart."));
  }

  togglePlayback() {
    if (this.playTimer) {
      this.stopPlayback();
      return;
    }
    const slider = this.root.querySelector('[data-testid="time-cursor"]');
    const button = this.root.querySelector('[data-testid="time-play"]');
    if (!slider) return;
    button.textContent = "Pause";
    const steps = Number(slider.max);
    const stride = Math.max(1, Math.round(steps / 120));  // about 5 s for a crossing
    this.playTimer = setInterval(() => {
      const next = Number(slider.value) + stride;
      if (next > steps) {
        this.stopPlayback();
        return;
      }
      slider.value = String(next);
      this.setTime(this.result.time[next]);
    }, 40);
  }

  stopPlayback() {
    clearInterval(this.playTimer);
    this.playTimer = null;
    const button = this.root.querySelector('[data-testid="time-play"]');
    if (button) button.textContent = "Play";
  }

  /** Put the cursor at time t (s) on every chart and the deck plan; null hides it. */
  setTime(t) {
    if (!this.result) return;
    const time = this.result.time || [];
    const out = this.root.querySelector('[data-testid="time-cursor-value"]');
    if (t === null || t === undefined) {
      if (out) out.textContent = "—";
      for (const div of this.root.querySelectorAll(".plot[data-cursor-kind]")) setChartCursor(div, null);
      this.onCursor?.(null);
      return;
    }
    const i = indexAt(time, t);
    if (out) out.textContent = `t = ${time[i].toFixed(3)} s`;
    const axles = (this.result.axles || []).map((a) => ({vehicle: a.vehicle, axle: a.axle, x: a.position_x?.[i]}));
    for (const div of this.root.querySelectorAll(".plot[data-cursor-kind]")) {
      const kind = div.dataset.cursorKind;
      const x = kind === "time" ? time[i] : (this.result.axles[Number(div.dataset.axle)]?.position_x?.[i] ?? null);
      setChartCursor(div, x);
    }
    this.onCursor?.({time: time[i], axles});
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
        h("h3", {testid: "results-job", tabindex: -1},
          sc ? `Sweep ${id.slice(0, 8)} · case ${sc.index}` : `Job ${id.slice(0, 8)} · ${job.kind}`),
        sc ? h("p", {class: "meta sweep-case", testid: "results-sweep-case"}, describeValues(sc.values),
          " · ", h("a", {href: "#sweep-section", testid: "back-to-sweep"}, "back to the sweep table")) : null,
        h("p", {class: "meta"},
          `${steps} steps${dt ? ` of ${fmt(dt * 1000, 3)} ms` : ""}`, deck,
          freqs ? ` · bridge frequencies ${freqs}${result.modes.frequencies_hz.length > 4 ? " …" : ""} Hz` : "",
          job.finished ? ` · finished ${formatTime(job.finished)}` : ""),
        h("p", {class: "meta run-label", testid: "run-label", "data-setting": this.label.setting},
          h("strong", {}, this.label.setting), this.label.parts.length ? `: ${this.label.parts.join("; ")}` : "")),
      h("div", {class: "downloads"},
        h("a", {class: "button small", href: url("csv"), download: `${file}.csv`, testid: "download-csv", onclick: tokenDownload},
          "Download CSV"),
        h("a", {class: "button small", href: url("npz"), download: `${file}.npz`, testid: "download-npz", onclick: tokenDownload},
          "Download NPZ"),
        h("a", {class: "button small ghost", href: url(), target: "_blank", rel: "noopener",
                testid: "download-json"}, "JSON"),
        sc ? null : h("button", {type: "button", class: "small", testid: "pin-run",
                                 title: "Keep this run in the comparison", onclick: () => this.onPin?.(job)}, "Pin to compare")));
  }

  identificationSummary(result) {
    const ident = result.identification;
    if (!ident) return h("p", {class: "hint"}, "Simulation only: the case has no identification block.");
    const noise = ident.noise
      ? `${fmt(ident.noise.level * 100, 1)} % (${ident.noise.model}, seed ${ident.noise.seed ?? "random"})`
      : ident.noise_note || "none";
    const lam = ident.method === "moses" ? "—"
      : typeof ident.regularization === "number" ? ident.regularization.toExponential(2) : ident.regularization;
    const items = [
      ["Method", ident.method], ["Response", ident.response], ["Stations", (ident.stations || []).join(", ")],
      ["Noise", noise], ["Influence surfaces", ident.influence],
      ["λ used", h("span", {testid: "lambda-value"}, lam)],
      ["λ means", h("span", {testid: "lambda-meaning"},
        ident.regularization_meaning ?? LAMBDA_MEANING[ident.method] ?? "—",
        ident.regularization_rule && ident.regularization_rule !== "none" ? ` (chosen: ${ident.regularization_rule})` : ""), true],
    ];
    // Moses gives static weights: the inertia row belongs to the methods that follow the dynamic force.
    if (ident.method !== "moses") items.push(["Inertia", h("span", {testid: "ident-inertia-row"}, ident.inertia_source || ident.inertia), true]);
    // Which model and which axle paths the identification used, in words (the idealised setting says so).
    const measured = this.measured;
    if (measured) {
      // Measured records: the model is the case's bridge and the paths the case's; nothing here was simulated.
      const [model, paths] = this.label.parts;
      items.push(["Records", h("span", {testid: "ident-records"}, "measured (uploaded): no truth to compare with; errors and "
        + "COST 323 classes need a reference weight"), true]);
      items.push(["Model", h("span", {testid: "ident-model-label"}, model), true]);
      if (ident.kinematics?.source !== "detectors") items.push(["Axle paths", h("span", {testid: "ident-kinematics-label"}, paths), true]);
    } else if (ident.model?.label) items.push(["Model", h("span", {testid: "ident-model-label"}, ident.model.label), true]);
    if ((!measured || ident.kinematics?.source === "detectors") && ident.kinematics?.label) {
      const est = (ident.kinematics.vehicles || []).map((v, i) => `vehicle ${i + 1}: ${fmt(v.speed_m_s, 3)} m/s`
        + (typeof v.true_speed_m_s === "number" ? ` (true ${fmt(v.true_speed_m_s, 3)})` : "")
        + (Array.isArray(v.spacings_m) && v.spacings_m.length ? `, spacings ${v.spacings_m.map((x) => fmt(x, 3)).join(", ")} m`
          + (Array.isArray(v.true_spacings_m) ? ` (true ${v.true_spacings_m.map((x) => fmt(x, 3)).join(", ")})` : "") : ""));
      items.push(["Axle paths", h("span", {testid: "ident-kinematics-label"}, ident.kinematics.label,
        est.length ? `; estimated ${est.join("; ")}` : ""), true]);
    }
    if (ident.residual && typeof ident.residual.relative_percent === "number") {
      items.push(["Residual", `${fmt(ident.residual.relative_percent)} % of the records`
        + (typeof ident.residual.noise_percent === "number" ? ` (noise ≈ ${fmt(ident.residual.noise_percent)} %)` : ""), true]);
    }
    const warnings = ident.warnings || [];
    return h("div", {},
      h("dl", {class: "summary", testid: "ident-summary"},
        items.map(([k, v, wide]) => [h("dt", {}, k), h("dd", {class: wide ? "wide" : null}, v ?? "—")])),
      warnings.length ? h("ul", {class: "stale warnings", testid: "ident-warnings", role: "status"},
        warnings.map((w) => h("li", {}, w))) : null);
  }

  /** Measured records without a reference weight: each axle's identified static weight, and no error or class. */
  measuredAxleTable(axles) {
    return h("div", {class: "table-wrap"},
      h("table", {class: "data", testid: "error-table", "data-measured": "true"},
        h("caption", {}, "Identified static weight per axle (measured records: no reference weight, so no error "
          + "and no COST 323 class)"),
        h("thead", {}, h("tr", {}, h("th", {}, "Axle"), h("th", {}, "Static weight (kN)"),
          h("th", {}, "Identified force on the span (kN)"))),
        h("tbody", {}, axles.map((a, i) => {
          const on = (a.identified_force || []).filter((v) => v !== null);
          const span = on.length ? `${fmt(Math.min(...on) / 1000)} to ${fmt(Math.max(...on) / 1000)}` : "—";
          return h("tr", {testid: `error-row-${i}`},
            h("th", {scope: "row"}, `Vehicle ${a.vehicle + 1} · axle ${a.axle + 1}`),
            h("td", {class: "num", testid: "static-weight"}, typeof a.static_weight === "number" ? fmt(a.static_weight / 1000) : "—"),
            h("td", {class: "num"}, span));
        }))));
  }

  errorTable(result) {
    const axles = result.axles || [];
    if (this.measured && !axles.some(hasReference)) return this.measuredAxleTable(axles);
    // A class needs a reference weight; with one, no class from core means beyond the widest, D(25).
    const classOf = (a) => a.static_weight_cost323_class
      ?? (hasReference(a) && typeof a.static_weight_error_percent === "number" ? "beyond D(25)" : "—");
    const rows = axles.map((a, i) => h("tr", {testid: `error-row-${i}`},
      h("th", {scope: "row"}, `Vehicle ${a.vehicle + 1} · axle ${a.axle + 1}`),
      h("td", {class: "num"}, fmt(a.static_load / 1000)),
      h("td", {class: "num", testid: "error-percent"}, fmt(a.error_percent)),
      h("td", {class: "num", testid: "error-percent-trimmed"}, fmt(a.error_percent_trimmed)),
      h("td", {class: "num", testid: "dynamic-skill"}, fmt(a.dynamic_skill)),
      h("td", {class: "num"}, typeof a.static_weight === "number" ? fmt(a.static_weight / 1000) : "—"),
      h("td", {class: "num"}, fmt(a.static_weight_error_percent)),
      h("td", {class: "center"}, classOf(a)),
      h("td", {class: "num"}, a.contact_lost_steps ?? "0")));
    return h("div", {class: "table-wrap"},
      h("table", {class: "data", testid: "error-table"},
        h("caption", {}, "Identification error per axle (eq. 28 of the paper; trimmed: without the ends of the span)"),
        h("thead", {}, h("tr", {},
          h("th", {}, "Axle"), h("th", {}, "Static load (kN)"),
          h("th", {}, h("abbr", {title: ERROR_FORMULA, testid: "error-formula", tabindex: 0}, "Error (%)")),
          h("th", {}, h("abbr", {title: ERROR_FORMULA.replace("f·L", `${fmt((result.identification?.trim_fraction ?? 0.1) * 100, 0)} % of L, f·L`),
                                 tabindex: 0}, "Trimmed error (%)")),
          h("th", {}, h("abbr", {title: SKILL_FORMULA, tabindex: 0}, "Dynamic skill")),
          h("th", {}, "Static weight (kN)"), h("th", {}, "Static weight error (%)"),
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
    if (!vehicles.some((v) => typeof v.true_gross_weight === "number")) {
      return h("div", {class: "table-wrap"},
        h("table", {class: "data", testid: "gross-table", "data-measured": "true"},
          h("caption", {}, "Gross vehicle weight, identified (no reference weight: no error, no COST 323 class)"),
          h("thead", {}, h("tr", {}, h("th", {}, "Vehicle"), h("th", {}, "Identified (kN)"))),
          h("tbody", {}, vehicles.map((v) => h("tr", {},
            h("th", {scope: "row"}, `Vehicle ${v.vehicle + 1}`), h("td", {class: "num"}, fmt(v.gross_weight / 1000)))))));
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
          h("td", {class: "center", testid: "gross-class"},
            v.cost323_class ?? (typeof v.error_percent === "number" ? "beyond D(25)" : "—")))))));
  }

  forceSection(result) {
    const name = "force-axis";
    const radio = (value, text) => {
      const id = `${name}-${value}`;
      return h("label", {for: id, class: "radio"},
        h("input", {type: "radio", id, name, value, checked: this.axis === value, testid: `force-axis-${value}`,
                    onchange: () => { this.axis = value; this.drawForces(); this.setTime(this.cursorTime()); }}), text);
    };
    const full = h("label", {class: "radio", for: "force-full-range"},
      h("input", {type: "checkbox", id: "force-full-range", testid: "force-full-range", checked: this.fullRange,
                  onchange: (e) => { this.fullRange = e.target.checked; this.drawForces(); this.setTime(this.cursorTime()); }}),
      this.measured && !(result.axles || []).some(hasReference)
        ? "full y-range (default: the identified force's 2nd to 98th percentiles)"
        : "full y-range (default: set by the true and static loads)");
    const statics = (a) => (hasReference(a) ? `static ${fmt(a.static_load / 1000)} kN`
      : typeof a.static_weight === "number" ? `identified static weight ${fmt(a.static_weight / 1000)} kN` : "no static load known");
    const charts = (result.axles || []).map((a, i) => figure(
      `Vehicle ${a.vehicle + 1} · axle ${a.axle + 1}: force (kN), ${statics(a)} · ${this.label.setting}`,
      `force-chart-${i}`, `force-v${a.vehicle + 1}-a${a.axle + 1}`,
      `Force on vehicle ${a.vehicle + 1}, axle ${a.axle + 1} (${this.label.setting}): ${statics(a)}`
        + (typeof a.error_percent === "number" ? `; identified with ${fmt(a.error_percent)} % error (trimmed ${fmt(a.error_percent_trimmed)} %)` : "")
        + (Array.isArray(a.true_force) ? `; true force from ${fmt(Math.min(...a.true_force) / 1000)} to ${fmt(Math.max(...a.true_force) / 1000)} kN` : "")));
    return h("section", {class: "block"},
      h("div", {class: "block-head"},
        h("h3", {}, this.measured && !hasTruth(result) ? "Axle forces identified from the measured records"
          : "Axle forces: true, identified and static (the paper's Figs. 6–13)"),
        h("fieldset", {class: "inline"}, h("legend", {}, "Plot against"),
          radio("position", "axle position x (m)"), radio("time", "time t (s)"), full)),
      h("div", {class: "charts"}, charts));
  }

  cursorTime() {
    const slider = this.root.querySelector('[data-testid="time-cursor"]');
    const out = this.root.querySelector('[data-testid="time-cursor-value"]');
    return slider && out?.textContent !== "—" ? this.result.time[Number(slider.value)] : null;
  }

  drawForces() {
    if (!this.result) return;
    const trim = this.result.identification?.trim_fraction ?? null;
    (this.result.axles || []).forEach((a, i) => {
      const div = this.root.querySelector(`[data-testid="force-chart-${i}"]`);
      if (!div) return;
      div.dataset.cursorKind = this.axis === "time" ? "time" : "position";
      div.dataset.axle = String(i);
      drawForceChart(div, a, this.result.time, this.axis, this.span, {fullRange: this.fullRange, trim});
    });
    drawGroupCharts(this.root, this.result, this.axis, this.span, {fullRange: this.fullRange, trim});
  }

  recordSection(result, views) {
    const recs = views?.records;
    if (!result.identification) return null;
    if (!recs) {
      return h("p", {class: "field-hint", testid: "records-missing"}, this.measured
        ? "Measured data: the records the method was given are the station responses below."
        : "This result has no record views (it was run before they were kept).");
    }
    const unit = recs.response === "deflection" ? "mm" : "µε";
    const charts = Object.keys(recs.stations).map((name) => figure(
      `${name}: the ${recs.response} record given to the method (${this.measured ? "as measured" : "with its noise"}), its reconstruction from the identified forces, and the residual (${unit}) · ${this.label.setting}`,
      `record-chart-${name}`, `record-${name}`,
      `Station ${name}: measured ${recs.response} given to the method, reconstructed from the identified forces, and the residual`));
    return h("section", {class: "block"},
      h("div", {class: "block-head"}, h("h3", {}, "Records given to the method")),
      ...(views.notes || []).map((n) => h("p", {class: "field-hint"}, n)),
      h("div", {class: "charts"}, charts));
  }

  drawRecords() {
    const recs = this.views?.records;
    if (!recs) return;
    const scale = recs.response === "deflection" ? 1e3 : 1e6;
    const unit = recs.response === "deflection" ? "mm" : "µε";
    const sc = (v) => v.map((x) => (x === null ? null : x * scale));
    for (const [name, r] of Object.entries(recs.stations)) {
      const div = this.root.querySelector(`[data-testid="record-chart-${name}"]`);
      if (!div) continue;
      div.dataset.cursorKind = "time";
      drawLines(div, this.result.time, [
        {name: this.measured ? "given to the method (measured)" : "given to the method (noisy)",
         y: sc(r.measured), color: "#9ca3af", width: 1},
        r.reconstructed ? {name: "reconstructed", y: sc(r.reconstructed), color: "#e0660f", width: 1.4, dash: "dash"} : null,
        r.residual ? {name: "residual", y: sc(r.residual), color: "#b91c1c", width: 1, dash: "dot"} : null,
      ].filter(Boolean), {xTitle: "time t (s)", yTitle: `${recs.response} (${unit})`});
    }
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
      this.measured
        ? figure("Station records (as measured)", "station-chart", "stations",
                 `Measured station records against time: ${names.join(", ")}`)
        : figure(`Clean station responses (as simulated) · ${this.label.setting}`, "station-chart", "stations",
                 `Station responses against time (${this.label.setting}): ${names.join(", ")}`));
  }

  drawStations() {
    const div = this.root.querySelector('[data-testid="station-chart"]');
    if (!div || !this.result) return;
    const names = this.station === "__all__" ? Object.keys(this.result.stations) : [this.station];
    const note = this.root.querySelector('[data-testid="station-note"]');
    const missing = names.filter((n) => !Array.isArray(this.result.stations[n]?.[this.quantity]));
    note.hidden = !missing.length;
    note.textContent = missing.length ? `No ${this.quantity} for ${missing.join(", ")} (the model gives none).` : "";
    div.dataset.cursorKind = "time";
    drawStationChart(div, this.result, names, this.quantity);
    this.setTime(this.cursorTime());
  }

  // -- the paper's figures as views of this result ---------------------------------------------
  paperFigures(result, views) {
    const dec = views?.decomposition?.stations;
    const names = dec ? Object.keys(dec) : [];
    if (!views || (!views.road && !names.length)) return null;
    if (!this.decStation || !names.includes(this.decStation)) {
      this.decStation = (result.identification?.stations || []).find((n) => names.includes(n)) || names[0];
    }
    const select = h("select", {id: "fig4-station", testid: "fig4-station",
                                onchange: (e) => { this.decStation = e.target.value; this.drawFigures(); }},
      names.map((n) => h("option", {value: n, selected: n === this.decStation}, n)));
    return h("section", {class: "block", testid: "paper-figures"},
      h("div", {class: "block-head"}, h("h3", {}, "The paper's figures, for this run"),
        h("div", {class: "controls"},
          h("label", {for: "fig4-station"}, "Station"), select,
          h("button", {type: "button", class: "small", testid: "fig5-draw",
                       onclick: () => this.onInfluence?.(this.decStation)}, "Fig. 5: its influence surface in 3-D"))),
      h("div", {class: "charts"},
        views.road ? figure(`Fig. 3: the road profile under the wheels (mm, upward +) · ${this.label.setting}`, "fig-road", "road-profile",
          "Road profile elevation against position along the road") : null,
        names.length ? figure(`Fig. 4: deflection at the station, split into the interaction part and the bridge-inertia part (mm) · ${this.label.setting}`,
          "fig-decomposition", "decomposition", "Deflection at the station: total, interaction part and inertia part against time") : null));
  }

  drawFigures() {
    const v = this.views;
    if (!v) return;
    const road = this.root.querySelector('[data-testid="fig-road"]');
    if (road && v.road) {
      drawLines(road, v.road.x, [{name: "elevation", y: v.road.elevation.map((e) => (e === null ? null : e * 1e3))}],
                {xTitle: "x along the road (m; the span is 0 … L)", yTitle: "elevation (mm)"});
    }
    const dec = this.root.querySelector('[data-testid="fig-decomposition"]');
    const d = v.decomposition?.stations?.[this.decStation];
    if (dec && d) {
      dec.dataset.cursorKind = "time";
      const mm = (a) => a.map((x) => (x === null ? null : x * 1e3));
      drawLines(dec, this.result.time, [
        {name: "total", y: mm(d.total), color: "#1d3f7a", width: 1.8},
        {name: "interaction part", y: mm(d.interaction), color: "#e0660f"},
        {name: "inertia part", y: mm(d.inertia), color: "#16803c", dash: "dash"},
      ], {xTitle: "time t (s)", yTitle: `deflection at ${this.decStation} (mm)`});
    }
  }
}
