// Wiring: presets → case form (with deck plan) → run → results; comparisons; the paper's Table 2;
// uploads (modes files, measured records); sweeps; jobs panel (reopening past jobs); influence view;
// the saved calibrated model files (listed, used in the form's case, deleted).
import {api, token} from "./api.js";
import {canonical, CaseForm} from "./case-form.js";
import {CompareView} from "./compare.js";
import {FieldPanel} from "./field.js";
import {InfluenceView} from "./influence.js";
import {JobsPanel, RunStatus} from "./jobs.js";
import {SavedModels} from "./models.js";
import {PaperPanel} from "./paper.js";
import {ResultsView} from "./results.js";
import {CaseSchema} from "./schema.js";
import {SweepPanel} from "./sweep.js";
import {TrafficPanel} from "./traffic.js";
import {installHints} from "./hints.js";
import {h} from "./util.js";

const $ = (testid) => document.querySelector(`[data-testid="${testid}"]`);

const runButton = $("run-button");
const presetSelect = $("preset-select");
const presetDescription = $("preset-description");
let sweeps = null;  // the sweep panel (made once the form exists)
let shownCaseKey = null;  // the case of the results on show (canonical JSON, defaults filled)

// The case lives in the URL (#case=…), so a reload, or a bookmark, keeps it; a very large one (a measured
// road profile, say) in the browser's local storage instead, the URL saying so.
const URL_LIMIT = 60_000;  // characters of encoded JSON
const STORED_KEY = "axleload.case";

function saveToUrl(c) {
  let hash = c ? `#case=${encodeURIComponent(JSON.stringify(c))}` : "";
  if (hash.length > URL_LIMIT) {
    try {
      localStorage.setItem(STORED_KEY, JSON.stringify(c));
      hash = "#case=stored";
    } catch {
      hash = "";  // storage full or off: a reload starts empty
    }
  }
  if (location.hash !== hash) history.replaceState(null, "", `${location.pathname}${location.search}${hash}`);
}

function caseFromUrl() {
  const m = location.hash.match(/^#case=(.*)$/);
  if (!m) return null;
  try {
    const c = JSON.parse(m[1] === "stored" ? localStorage.getItem(STORED_KEY) : decodeURIComponent(m[1]));
    return c && typeof c === "object" && !Array.isArray(c) ? c : null;
  } catch {
    return null;
  }
}

function markStale() {
  const stale = Boolean(shownCaseKey && form.resolved && canonical(form.resolved.case) !== shownCaseKey);
  $("results-stale").hidden = !stale;
  $("results-section").classList.toggle("is-stale", stale);
  if (stale && form.deck.cursor) form.deck.setCursor(null);  // the old run's axles do not belong on the new case
}

const influence = new InfluenceView($("influence-panel"), () => form.getCase());
const form = new CaseForm($("case-form"), {
  editor: $("json-editor"),
  jsonError: $("json-error"),
  errors: $("form-errors"),
  checks: $("case-checks"),
  resolve: (c) => api.resolve(c),
  onChange: (c) => {
    runButton.disabled = !c;
    influence.update(c);
    sweeps?.update(c);
    saveToUrl(c);
  },
});
form.onResolved = () => markStale();
const results = new ResultsView($("results"), {
  onPin: (job) => compare.pin(job.id).then(() => $("compare-panel").scrollIntoView({block: "start"})),
  onCursor: (cursor) => form.deck.setCursor(cursor),
  onInfluence: (stationName) => drawInfluenceOf(stationName),
});
const runStatus = new RunStatus($("run-card"));
const compare = new CompareView($("compare-view"));
compare.onClear = () => {};
sweeps = new SweepPanel($("sweep-panel"), {
  getCase: () => form.getCase(),
  caseProblem: () => (form.jsonError ? "The advanced JSON is not valid: fix it first (nothing was sent)." : null),
  onBaseErrors: (errors) => form.showErrors(errors),
  onSubmitted: () => jobs.refresh(),
  onFinished: () => jobs.refresh(),
  onOpenCase: (job, row) => openSweepCase(job, row),
});
sweeps.update(form.getCase());
const jobs = new JobsPanel($("jobs-panel"), {
  onOpen: (job) => reopen(job),
  onDeleted: (job) => {
    if (results.job?.id === job.id) {
      results.clear(`Job ${job.id.slice(0, 8)} was deleted.`);
      shownCaseKey = null;
      markStale();
    }
    sweeps.forget(job.id, `Sweep ${job.id.slice(0, 8)} was deleted.`);
    compare.forget(job.id);
  },
  onSelect: (ids) => compare.setSelected(ids),
});
const paper = new PaperPanel($("paper-panel"), {
  onSubmitted: () => jobs.refresh(),
  onOpenRow: (row, seed) => openTable2Row(row, seed),
});

const field = new FieldPanel($("field-panel"), {
  getCase: () => form.getCase(),
  caseProblem: () => (form.jsonError ? "The advanced JSON is not valid: fix it first (nothing was sent)." : null),
  onSubmitted: () => jobs.refresh(),
  onUseModel: (name) => {
    useCalibratedModel(name);
    models.refresh();  // the file just saved joins the list
  },
});
const traffic = new TrafficPanel($("traffic-panel"), {onSubmitted: () => jobs.refresh()});
const models = new SavedModels($("models-block"), {
  onUse: (name) => useCalibratedModel(name),
  onList: (files) => form.setModelFiles(files),
  onOpenJob: async (id) => {
    await field.openCalibration({id});  // (a job deleted since: the calibration view says so)
    $("calib-block").scrollIntoView({behavior: "smooth", block: "start"});
  },
});

/** The form's identification through a saved calibrated model file (given alone, as the schema asks);
 * null, or why it could not. */
function useCalibratedModel(name) {
  const c = form.getCase();
  if (!c?.identification) {
    const why = c ? "the case in the form has no identification block to use the calibrated model in."
      : "the form has no case yet: load a preset first.";
    form.showMessage(`Could not use ${name}: ${why}`);
    return why;
  }
  const use = c.identification.model?.use;
  c.identification.model = {file: name, ...(use ? {use} : {})};
  form.setCase(c, {dirty: true});
  return null;
}

const scrollTo = (testid) => $(testid).scrollIntoView({behavior: "smooth", block: "start"});

/** Fig. 5 of a result: the influence panel's 3-D surface for a station of the case in the form. */
function drawInfluenceOf(stationName) {
  const c = form.getCase();
  const i = (c?.stations || []).findIndex((s) => s.name === stationName);
  if (i < 0) return;
  influence.station.value = String(i);
  influence.type.value = "surface";
  scrollTo("influence-panel");
  influence.draw();
}

/** Show a finished job's results (the case, when known, is only a fallback for the span). */
async function openJob(job, caseFile, {focus = false} = {}) {
  try {
    const [record, result, ran] = await Promise.all([api.job(job.id), api.result(job.id), api.jobCase(job.id)]);
    const views = record.kind === "simulate" || record.kind === "identify" ? await api.views(job.id) : null;
    results.show(record, result, ran || caseFile, null, views);
    shownCaseKey = ran ? canonical(ran) : null;
    markStale();
    sweeps.markOpen(null);
    scrollTo("results-section");
    if (focus) results.focus();
  } catch (err) {
    results.clear(`Could not open job ${job.id.slice(0, 8)}: ${err.message}`);
  }
}

/** One case of a sweep in the results view. */
async function openSweepCase(job, row) {
  try {
    const [result, views] = await Promise.all([api.caseResult(job.id, row.index), api.views(job.id, row.index)]);
    results.show(job, result, null, {index: row.index, values: row.values}, views);
    shownCaseKey = null;
    markStale();
    sweeps.markOpen(row.index);
    scrollTo("results-section");
  } catch (err) {
    results.clear(`Could not open case ${row.index} of sweep ${job.id.slice(0, 8)}: ${err.message}`);
  }
}

/** Edits would be lost: ask first. */
function mayReplaceCase(what) {
  if (!form.dirty || !form.case) return true;
  return window.confirm(`Replace the edited case in the form with ${what}? Your edits would be lost.`);
}

/** Load a job's parameters into the form, saying where they came from. */
function loadCaseOf(job, caseFile) {
  form.setCase(caseFile);
  presetSelect.value = "";
  presetDescription.textContent = (job.kind === "sweep"
    ? `Reopened: the base case of sweep ${job.id.slice(0, 8)}.`
    : `Reopened: the case of job ${job.id.slice(0, 8)} (${job.kind}).`)
    + " Edit it and run again, or sweep one of its parameters.";
}

/** The jobs panel's Open: the job's case into the form, and its results (or the sweep's table). */
async function reopen(job) {
  if (job.kind === "table2") {
    await paper.open(job);
    scrollTo("paper-panel");
    return;
  }
  // A calibration or a study opens in the field panel; the form keeps its case (a study may have none).
  if (job.kind === "calibrate" || job.kind === "study") {
    await (job.kind === "calibrate" ? field.openCalibration(job) : field.openStudy(job));
    scrollTo("field-panel");
    return;
  }
  if (job.kind === "stream" || job.kind === "wim") {  // the traffic panel; the form keeps its case
    await traffic.open(job);
    scrollTo("traffic-panel");
    return;
  }
  let params = null;
  try {
    params = await api.jobCase(job.id);
  } catch (err) {
    form.showMessage(`Could not load the case of job ${job.id.slice(0, 8)}: ${err.message}`);
  }
  const caseFile = job.kind === "sweep" ? params?.base : params;
  if (caseFile && !mayReplaceCase(`the case of job ${job.id.slice(0, 8)}`)) params = null;
  if (job.kind === "sweep") {
    if (params?.base) {
      loadCaseOf(job, params.base);
      sweeps.setFromSweep(params);
    }
    await sweeps.open(job, params);
    scrollTo("sweep-panel");
    return;
  }
  if (params) loadCaseOf(job, params);
  await openJob(job, params);
}

/** A Table 2 row: its case (the preset, with the row's response and the table's first seed) into the form. */
async function openTable2Row(row, seed) {
  if (!mayReplaceCase(`the case of Table 2 row ${row.id}`)) return;
  let c;
  try {
    c = await api.preset(row.id === "baseline-sensors" ? "baseline" : row.id);
  } catch (err) {
    form.showMessage(`Could not load the case of row ${row.id}: ${err.message}`);
    return;
  }
  if (row.id === "baseline-sensors") {
    c.identification.inertia = "sensors";
    c.identification.accelerometers = ["S1", "S2", "S4"];
  }
  c.identification.response = row.response;
  c.road.seed = seed;
  c.identification.noise = {...(c.identification.noise || {}), seed};
  form.setCase(c);
  presetSelect.value = "";
  presetDescription.textContent = `Table 2 row ${row.id} (${row.response}), seed ${seed}: run it to see its figures.`;
}

async function submitAndShow(submit, what) {
  if (form.jsonError) {
    form.showMessage("The advanced JSON is not valid: fix it first (nothing was sent).");
    return;
  }
  const caseFile = form.getCase();
  if (!caseFile) return;
  form.clearErrors();
  runStatus.showError(null);
  runButton.disabled = true;
  let job;
  try {
    job = await submit(caseFile);
  } catch (err) {
    runButton.disabled = false;
    if (err.status === 422) {
      form.showErrors(err.fieldErrors, err.message);
      // A model file refused (deleted meanwhile, say): the list and the form's field catch up with the server.
      if (err.fieldErrors.some((e) => (e.loc || []).join(".").endsWith("model.file"))) models.refresh();
    }
    else form.showMessage(`Could not submit ${what}: ${err.message}`);
    return null;
  }
  runButton.disabled = false;
  form.dirty = false;  // the case is kept with the job now
  jobs.refresh();
  const finished = await runStatus.watch(job);
  jobs.refresh();
  if (finished?.status === "successful") await openJob(finished, caseFile, {focus: true});
  return finished;
}

const run = () => submitAndShow((c) => api.submitJob(c), "the case");

async function identifyFromFile() {
  const status = $("measurements-status");
  const file = $("measurements-file").files[0];
  if (!file) {
    status.textContent = "Choose a measurements CSV first.";
    return;
  }
  status.textContent = `Identifying from ${file.name} with the case in the form…`;
  const done = await submitAndShow((c) => api.identify(c, file), "the records");
  status.textContent = done?.status === "successful" ? `Identified from ${file.name}.`
    : done ? `The identification ${done.status}.` : "Nothing was run (see the errors above the run button).";
}

async function refreshModes() {
  try {
    form.setModesFiles(await api.modesFiles());
  } catch {
    // no listing: the form still takes a file name in the JSON editor
  }
}

async function uploadModes() {
  const status = $("modes-status");
  const file = $("modes-file").files[0];
  if (!file) {
    status.textContent = "Choose a modes file first.";
    return;
  }
  status.textContent = `Uploading ${file.name}…`;
  try {
    const info = await api.uploadModes(file);
    await refreshModes();
    status.textContent = `${info.name}: ${info.length} m × ${info.width} m, ${info.n_modes} modes `
      + `(${info.frequencies_hz.slice(0, 3).map((f) => f.toFixed(2)).join(", ")} … Hz). It is now the case's bridge.`;
    const c = form.getCase();
    if (c) {
      c.bridge = {kind: "modal", file: info.name, ...(typeof c.bridge?.damping_ratio === "number" ? {damping_ratio: c.bridge.damping_ratio} : {})};
      form.setCase(c, {dirty: true});
    }
  } catch (err) {
    status.textContent = `Refused: ${err.message}`;
  }
}

async function loadPreset(name) {
  if (!name) return;
  if (!mayReplaceCase(`preset ${name}`)) {
    presetSelect.value = presetSelect.dataset.current || "";
    return;
  }
  presetSelect.disabled = true;
  try {
    form.setCase(await api.preset(name));
    presetSelect.dataset.current = name;
    const info = presets.find((p) => p.name === name);
    presetDescription.textContent = info ? info.description : "";
  } catch (err) {
    form.showMessage(`Could not load preset ${name}: ${err.message}`);
  } finally {
    presetSelect.disabled = false;
  }
}

let presets = [];

/** A service started with an API token answers 401 until the page has it: ask once, keep it for the tab. */
function askForToken() {
  const box = $("token-form");
  if (!box.hidden) return;
  box.hidden = false;
  $("token-input").focus();
}

async function init() {
  installHints();
  window.addEventListener("axleload:unauthorized", askForToken);
  $("token-form").addEventListener("submit", (e) => {
    e.preventDefault();
    token.set($("token-input").value.trim());
    location.reload();
  });
  runButton.addEventListener("click", run);
  presetSelect.addEventListener("change", () => loadPreset(presetSelect.value));
  $("json-format").addEventListener("click", () => { if (!form.jsonError && form.case) form.writeJson(); });
  $("identify-button").addEventListener("click", identifyFromFile);
  $("modes-upload").addEventListener("click", uploadModes);
  runButton.disabled = true;
  const health = $("health");
  api.health().then(
    (hl) => { health.textContent = `API ${hl.status} · v${hl.version} · ${hl.executor} executor`; health.dataset.state = "ok"; },
    (err) => { health.textContent = `API unreachable: ${err.message}`; health.dataset.state = "down"; });
  try {
    const schema = await CaseSchema.load();
    form.setSchema(schema);
    paper.setSchema(schema.doc);
  } catch (err) {
    form.showMessage(`Could not read the API's schema (${err.message}): choices fall back to their labels.`);
  }
  await refreshModes();
  await models.refresh();
  await traffic.init();
  try {
    presets = await api.presets();
    presetSelect.append(...presets.map((p) => h("option", {value: p.name}, `${p.name}: ${p.description}`)));
  } catch (err) {
    form.showMessage(`Could not load the presets: ${err.message}`);
  }
  const saved = caseFromUrl();
  if (saved) {
    form.setCase(saved, {dirty: true});
    presetDescription.textContent = "The case from this page's address (kept across reloads).";
  }
  await jobs.refresh();
  document.body.dataset.ready = "true";
}

init();
