// Wiring: presets → case form → run → results; jobs panel; influence view.
import {api} from "./api.js";
import {CaseForm} from "./case-form.js";
import {InfluenceView} from "./influence.js";
import {JobsPanel, RunStatus} from "./jobs.js";
import {ResultsView} from "./results.js";
import {h} from "./util.js";

const $ = (testid) => document.querySelector(`[data-testid="${testid}"]`);

const casesByJob = new Map();  // job id → the case submitted from this page (for the span of the charts)
const runButton = $("run-button");
const presetSelect = $("preset-select");
const presetDescription = $("preset-description");

const influence = new InfluenceView($("influence-panel"), () => form.getCase());
const form = new CaseForm($("case-form"), {
  editor: $("json-editor"),
  jsonError: $("json-error"),
  errors: $("form-errors"),
  onChange: (c) => {
    runButton.disabled = !c;
    influence.update(c);
  },
});
const results = new ResultsView($("results"));
const runStatus = new RunStatus($("run-card"));
const jobs = new JobsPanel($("jobs-panel"), {
  onOpen: (job) => openJob(job),
  onDeleted: (job) => {
    if (results.job?.id === job.id) results.clear(`Job ${job.id.slice(0, 8)} was deleted.`);
  },
});

async function openJob(job) {
  try {
    const [record, result] = await Promise.all([api.job(job.id), api.result(job.id)]);
    results.show(record, result, casesByJob.get(job.id));
    $("results-section").scrollIntoView({behavior: "smooth", block: "start"});
  } catch (err) {
    results.clear(`Could not open job ${job.id.slice(0, 8)}: ${err.message}`);
  }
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
  casesByJob.set(job.id, caseFile);
  jobs.refresh();
  const finished = await runStatus.watch(job);
  jobs.refresh();
  if (finished?.status === "successful") {
    await openJob(finished);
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
