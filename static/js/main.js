// Wiring: presets → case form → run → results; sweeps; jobs panel (reopening past jobs); influence view.
import {api} from "./api.js";
import {CaseForm} from "./case-form.js";
import {InfluenceView} from "./influence.js";
import {JobsPanel, RunStatus} from "./jobs.js";
import {ResultsView} from "./results.js";
import {SweepPanel} from "./sweep.js";
import {h} from "./util.js";

const $ = (testid) => document.querySelector(`[data-testid="${testid}"]`);

const runButton = $("run-button");
const presetSelect = $("preset-select");
const presetDescription = $("preset-description");
let sweeps = null;  // the sweep panel (made once the form exists)

const influence = new InfluenceView($("influence-panel"), () => form.getCase());
const form = new CaseForm($("case-form"), {
  editor: $("json-editor"),
  jsonError: $("json-error"),
  errors: $("form-errors"),
  onChange: (c) => {
    runButton.disabled = !c;
    influence.update(c);
    sweeps?.update(c);
  },
});
const results = new ResultsView($("results"));
const runStatus = new RunStatus($("run-card"));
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
    if (results.job?.id === job.id) results.clear(`Job ${job.id.slice(0, 8)} was deleted.`);
    sweeps.forget(job.id, `Sweep ${job.id.slice(0, 8)} was deleted.`);
  },
});

const scrollTo = (testid) => $(testid).scrollIntoView({behavior: "smooth", block: "start"});

/** Show a finished job's results (the case, when known, is only a fallback for the span). */
async function openJob(job, caseFile) {
  try {
    const [record, result] = await Promise.all([api.job(job.id), api.result(job.id)]);
    results.show(record, result, caseFile);
    sweeps.markOpen(null);
    scrollTo("results-section");
  } catch (err) {
    results.clear(`Could not open job ${job.id.slice(0, 8)}: ${err.message}`);
  }
}

/** One case of a sweep in the results view. */
async function openSweepCase(job, row) {
  try {
    const result = await api.caseResult(job.id, row.index);
    results.show(job, result, null, {index: row.index, values: row.values});
    sweeps.markOpen(row.index);
    scrollTo("results-section");
  } catch (err) {
    results.clear(`Could not open case ${row.index} of sweep ${job.id.slice(0, 8)}: ${err.message}`);
  }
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
  let params = null;
  try {
    params = await api.jobCase(job.id);
  } catch (err) {
    form.showMessage(`Could not load the case of job ${job.id.slice(0, 8)}: ${err.message}`);
  }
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

async function run() {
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
    job = await api.submitJob(caseFile);
  } catch (err) {
    runButton.disabled = false;
    if (err.status === 422) form.showErrors(err.fieldErrors, err.message);
    else form.showMessage(`Could not submit the case: ${err.message}`);
    return;
  }
  runButton.disabled = false;
  jobs.refresh();
  const finished = await runStatus.watch(job);
  jobs.refresh();
  if (finished?.status === "successful") {
    await openJob(finished, caseFile);
  }
}

async function loadPreset(name) {
  if (!name) return;
  presetSelect.disabled = true;
  try {
    form.setCase(await api.preset(name));
    const info = presets.find((p) => p.name === name);
    presetDescription.textContent = info ? info.description : "";
  } catch (err) {
    form.showMessage(`Could not load preset ${name}: ${err.message}`);
  } finally {
    presetSelect.disabled = false;
  }
}

let presets = [];

async function init() {
  runButton.addEventListener("click", run);
  presetSelect.addEventListener("change", () => loadPreset(presetSelect.value));
  $("json-format").addEventListener("click", () => { if (!form.jsonError && form.case) form.writeJson(); });
  runButton.disabled = true;
  const health = $("health");
  api.health().then(
    (hl) => { health.textContent = `API ${hl.status} · v${hl.version} · ${hl.executor} executor`; health.dataset.state = "ok"; },
    (err) => { health.textContent = `API unreachable: ${err.message}`; health.dataset.state = "down"; });
  try {
    presets = await api.presets();
    presetSelect.append(...presets.map((p) => h("option", {value: p.name}, `${p.name}: ${p.description}`)));
  } catch (err) {
    form.showMessage(`Could not load the presets: ${err.message}`);
  }
  await jobs.refresh();
  document.body.dataset.ready = "true";
}

init();
