// The saved calibrated model files (GET /api/models): each file's name, when and from which calibration it
// was saved, what it holds; "use in the case" names it in the form's identification, "delete" removes it
// (after asking). The list is also what the form's model-file field offers.
import {api} from "./api.js";
import {fmt, formatTime, h} from "./util.js";

/** The model a file holds, in words: "stiffness × 1.0523, mass × 0.9987, damping 2.10 %, 6 modes". */
export function factorsText(factors) {
  if (!factors) return "";
  const parts = [];
  if (typeof factors.stiffness_factor === "number") parts.push(`stiffness × ${fmt(factors.stiffness_factor, 4)}`);
  if (typeof factors.mass_factor === "number") parts.push(`mass × ${fmt(factors.mass_factor, 4)}`);
  if (typeof factors.damping_ratio === "number") parts.push(`damping ${fmt(100 * factors.damping_ratio, 2)} %`);
  if (typeof factors.n_modes === "number") parts.push(`${factors.n_modes} modes`);
  return parts.join(", ");
}

const NO_JOB = "no calibration job recorded (written by axleload calibrate or placed by hand)";

/** Where a file came from: "saved <time> from calibration <id>", or what the server knows of it. */
export function originText(file) {
  const job = file.job?.slice(0, 8);
  if (job) return `saved ${formatTime(file.saved_at || file.modified_at)} from calibration ${job}`;
  return `${NO_JOB}; last changed ${formatTime(file.modified_at)}`;
}

/** The records, stations, bridge and fit a file was calibrated with, in words. */
function calibratedOnText(file) {
  const parts = [];
  if (file.bridge_kind) parts.push(`${file.bridge_kind} bridge`);
  if (file.response || file.stations?.length) {
    parts.push(`${file.response || "records"}${file.stations?.length ? ` at ${file.stations.join(", ")}` : ""}`);
  }
  if (typeof file.runs === "number") parts.push(`${file.runs} run${file.runs === 1 ? "" : "s"}`);
  if (typeof file.residual_percent === "number") parts.push(`residual ${fmt(file.residual_percent, 2)} %`);
  return parts.join(" · ");
}

/** A saved file named by a submitted job since its save (retention counts from then): that time is newer. */
function lastUsed(file) {
  if (!file.job || !file.saved_at) return false;
  return Date.parse(file.modified_at) - Date.parse(file.saved_at) > 1000;  // ms: more than the write itself
}

const sizeText = (bytes) => (bytes < 1024 ? `${bytes} B` : `${fmt(bytes / 1024, 1)} kB`);

export class SavedModels {
  /**
   * @param {HTMLElement} root the block holding the list (models-view, -status, -error, -total, -refresh)
   * @param {{onUse: Function, onList: Function, onOpenJob: Function}} hooks onUse(name) names the file in the
   *   form's case and returns null, or why it could not; onList(files) is told every fresh listing (null when
   *   it failed); onOpenJob(id) shows the calibration a file was saved from
   */
  constructor(root, {onUse, onList, onOpenJob}) {
    this.root = root;
    this.onUse = onUse;
    this.onList = onList;
    this.onOpenJob = onOpenJob;
    const $ = (id) => root.querySelector(`[data-testid="${id}"]`);
    this.view = $("models-view");
    this.status = $("models-status");
    this.error = $("models-error");
    this.total = $("models-total");
    this.files = null;
    this.refreshToken = 0;
    this.refreshButton = $("models-refresh");
    this.refreshButton.addEventListener("click", () => this.refresh());
  }

  setStatus(text) {
    this.status.textContent = text || "";
    this.status.hidden = !text;
  }

  showError(text) {
    this.error.textContent = text || "";
    this.error.hidden = !text;
  }

  /** List the files again (after a save, a delete, or on demand). */
  async refresh() {
    const token = ++this.refreshToken;
    let files;
    try {
      files = await api.calibratedModels();
    } catch (err) {
      if (token !== this.refreshToken) return;
      this.showError(`Could not list the saved models: ${err.message}`);
      this.files = null;
      this.onList?.(null);
      return;
    }
    if (token !== this.refreshToken) return;  // a later refresh is under way
    this.files = files;
    this.render();
    this.onList?.(files);
  }

  render() {
    const files = this.files || [];
    this.total.textContent = `${files.length} file${files.length === 1 ? "" : "s"}`;
    this.root.dataset.count = String(files.length);
    if (!files.length) {
      this.view.replaceChildren(h("p", {class: "hint", testid: "models-empty"},
        "No saved models yet. Run a calibration above (with the form's case, or from measured records of the "
        + "weighed truck's crossing), then “Use this calibrated model in the form's case”: that saves its model "
        + "here as a file a case can name."));
      return;
    }
    this.view.replaceChildren(h("table", {class: "data models", testid: "models-table"},
      h("caption", {class: "sr-only"}, "Saved calibrated model files, newest first"),
      h("thead", {}, h("tr", {}, h("th", {scope: "col"}, "File"), h("th", {scope: "col"}, "Saved"),
        h("th", {scope: "col"}, "Holds"), h("th", {scope: "col", class: "num"}, "Size"),
        h("th", {scope: "col"}, "Actions"))),
      h("tbody", {}, ...files.map((file) => this.row(file)))));
  }

  row(file) {
    const usable = !file.error;
    const holds = usable
      ? [h("div", {testid: "saved-model-factors"}, factorsText(file.factors) || "no factors given"),
         h("div", {class: "hint", testid: "saved-model-calibrated-on"}, calibratedOnText(file))]
      : [h("div", {class: "error", testid: "saved-model-problem"}, `Not usable: ${file.error}.`)];
    return h("tr", {testid: "saved-model", "data-name": file.name, "data-usable": String(usable)},
      h("th", {scope: "row"}, h("code", {testid: "saved-model-name"}, file.name)),
      h("td", {testid: "saved-model-origin", title: file.job ? `job ${file.job}` : ""},
        h("div", {class: "when"}, formatTime(file.job ? file.saved_at || file.modified_at : file.modified_at)),
        h("div", {class: "hint"}, file.job ? ["from calibration ", this.jobButton(file)] : NO_JOB),
        lastUsed(file) ? h("div", {class: "hint", testid: "saved-model-used"},
          `last named by a job ${formatTime(file.modified_at)}`) : null),
      h("td", {class: "holds"}, ...holds),
      h("td", {class: "num", testid: "saved-model-size", title: `${file.size_bytes} bytes`}, sizeText(file.size_bytes)),
      h("td", {}, h("div", {class: "actions"},
        h("button", {type: "button", class: "small primary", testid: "saved-model-use", disabled: !usable,
                     "aria-label": `Use ${file.name} in the form's case`,
                     title: usable ? "Name it as the form's identification model (identification.model.file)"
                       : "Not a usable calibrated model file",
                     onclick: () => this.use(file)}, "Use in the case"),
        h("button", {type: "button", class: "small danger", testid: "saved-model-delete",
                     "aria-label": `Delete ${file.name}`, onclick: (e) => this.remove(file, e.currentTarget)},
          "Delete"))));
  }

  /** The calibration a file was saved from, as a button that shows it in the calibration view. */
  jobButton(file) {
    const job = file.job.slice(0, 8);
    return h("button", {type: "button", class: "link", testid: "saved-model-job",
                        "aria-label": `Open calibration ${job}, which saved ${file.name}`,
                        onclick: () => this.onOpenJob?.(file.job)}, job);
  }

  use(file) {
    this.showError(null);
    const problem = this.onUse?.(file.name);
    if (problem) {
      this.setStatus(null);
      this.showError(`Not used: ${problem}`);
      return;
    }
    this.setStatus(`The form's case now identifies with ${file.name} (identification.model.file); `
      + "run it to identify with this calibrated model.");
  }

  async remove(file, button) {
    if (!window.confirm(`Delete the calibrated model file ${file.name}? A case that names it will be refused.`)) {
      return;
    }
    button.disabled = true;
    this.showError(null);
    this.setStatus(null);
    try {
      await api.deleteCalibratedModel(file.name);
      this.setStatus(`Deleted ${file.name}.`);
    } catch (err) {
      this.showError(err.status === 404
        ? `${file.name} was already gone from the server (deleted meanwhile): the list is up to date again.`
        : `Could not delete ${file.name}: ${err.message}`);
    }
    await this.refresh();
    // The row went with the focus on its button: keep the keyboard in the list.
    if (!this.root.contains(button)) {
      (this.view.querySelector('[data-testid="saved-model-delete"]') || this.refreshButton).focus();
    }
  }
}
