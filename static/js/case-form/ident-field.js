// The case form's identification inputs of a field study (the field panel's model error, calibration
// and axle detectors): the model the identification uses when it is not the simulated bridge (its
// stiffness, mass and damping factors, modes and mesh, or a calibrated model file on the server, and
// which of the file's values to use), and where the identification's axle paths come from (exact, or
// estimated from axle detectors' hits). The model-file field offers the saved calibrated model files
// (GET /api/models, via form.setModelFiles) and says in a live note whether the name it holds is one
// of them, usable, or not on the server. Shown when the schema has these blocks.
import {factorsText, originText} from "../models.js";
import {getPath, h, setPath, tidy, uniqueId} from "../util.js";
import {field, labelledChoices} from "./fields.js";

/** The model the identification uses, when it is not the simulating bridge (model error, calibration). */
export function renderIdentModel(form, c) {
  const mp = (key) => `identification.model.${key}`;
  const model = c.identification.model;
  const id = uniqueId("f");
  const toggle = h("div", {class: "field check wide", "data-field-path": "identification.model"},
    h("input", {type: "checkbox", id, "data-action": "model-toggle", checked: Boolean(model), testid: "ident-model-toggle"}),
    h("label", {for: id}, "The identification's model differs from the simulated bridge (model error, calibration)"));
  if (!model) return h("div", {class: "grid subgrid", testid: "ident-model"}, toggle);
  return h("div", {class: "grid subgrid", testid: "ident-model"}, toggle,
    field(form, {path: mp("stiffness_factor"), text: "Stiffness factor", unit: "model / bridge", testid: "model-stiffness"}),
    field(form, {path: mp("mass_factor"), text: "Mass factor", unit: "model / bridge", testid: "model-mass"}),
    field(form, {path: mp("damping_ratio"), text: "Model damping", unit: "% of critical", kind: "percent",
                 testid: "model-damping"}),
    field(form, {path: mp("n_modes"), text: "Model modes", unit: "count", kind: "int", testid: "model-n-modes"}),
    field(form, {path: mp("mesh.nx"), text: "Model mesh along span", unit: "elements", kind: "int", testid: "model-mesh-nx"}),
    field(form, {path: mp("mesh.ny"), text: "Model mesh across", unit: "elements", kind: "int", testid: "model-mesh-ny"}),
    modelFileField(form, mp("file")),
    field(form, {path: mp("use"), text: "Use the file's", options: labelledChoices(form, mp("use")),
                 value: getPath(c, mp("use")) ?? form.schema?.defaultOf(mp("use"), c), testid: "model-use"}),
    h("p", {class: "field-hint wide"}, "Another bridge for the model, and calibration trucks: advanced JSON editor."));
}

/** The calibrated model file: free text (an operator's file), offering the saved ones, saying what it names. */
export function modelFileField(form, path) {
  const listId = uniqueId("saved-models");
  const box = field(form, {path, text: "Calibrated model file", unit: "on the server; alone", kind: "text",
                           testid: "model-file", wide: true, list: listId,
                           placeholder: "a saved model's name (pick from the list)"});
  const noteId = uniqueId("f");
  const note = h("p", {id: noteId, class: "field-hint", testid: "model-file-note", role: "status"});
  box.querySelector("input").setAttribute("aria-describedby", noteId);
  box.append(h("datalist", {id: listId, testid: "model-file-options"}), note);
  return box;
}

/** Refresh the model-file field's offered names and its note from the listing and the case. */
export function updateModelFile(form) {
  const options = form.root.querySelector('[data-testid="model-file-options"]');
  const note = form.root.querySelector('[data-testid="model-file-note"]');
  if (!options || !note) return;
  const usable = (form.modelFiles || []).filter((f) => !f.error);
  if (options.filesShown !== form.modelFiles) {  // (the case changes far more often than the listing)
    options.filesShown = form.modelFiles;
    options.replaceChildren(...usable.map((f) => h("option", {value: f.name,
      label: [factorsText(f.factors), f.job ? `calibration ${f.job.slice(0, 8)}` : ""].filter(Boolean).join(" · ")})));
  }
  const name = getPath(form.case, "identification.model.file");
  const file = (form.modelFiles || []).find((f) => f.name === name);
  let text = "";
  let state = "";
  if (form.modelFiles === null) {
    text = "The saved models could not be listed: the name is checked when the case is run.";
  } else if (!name) {
    text = usable.length ? `${usable.length} saved model file${usable.length === 1 ? "" : "s"}: pick one from `
      + "the list (Saved models, in the field panel, shows what each holds), or name a file an operator placed "
      + "in the models directory."
      : "No saved model files yet: calibrate in the field panel and save its model, or name a file an operator "
        + "placed in the models directory.";
  } else if (!file) {
    state = "missing";
    text = `${name} is not among the saved model files on the server: the server refuses a case that names a `
      + "file it does not have (a file in a subfolder of the models directory is not listed).";
  } else if (file.error) {
    state = "unusable";
    text = `${name} is on the server but is not a usable calibrated model file: ${file.error}.`;
  } else {
    state = "saved";
    text = `${name}: ${factorsText(file.factors) || "no factors given"}; ${originText(file)}.`;
  }
  if (note.textContent !== text) note.textContent = text;  // a live region: said again only when it changes
  note.dataset.state = state;
  note.classList.toggle("error", state === "missing" || state === "unusable");
}

/** Detector positions a case starts with (m): docs/accuracy.md's field layout (x = −7, −3.5 and 1 m, for
 * vehicles starting at x = −10 m), moved back with the earliest front axle so every axle passes them. */
export function defaultDetectors(c) {
  const starts = (c?.vehicles || []).map((v) => v.start_position).filter((x) => typeof x === "number");
  const s = Math.min(-10, ...starts);
  return [s + 3, s + 6.5, s + 11].map((x) => Number(x.toFixed(3)));
}

/** Where the identification's axle paths come from: exact, or axle detectors. */
export function renderKinematics(form, c) {
  const kp = (key) => `identification.kinematics.${key}`;
  const source = getPath(c, kp("source")) ?? form.schema?.defaultOf(kp("source"), c);
  return h("div", {class: "grid subgrid", testid: "ident-kinematics"},
    field(form, {path: kp("source"), text: "Axle paths from", options: labelledChoices(form, kp("source")),
                 value: source, testid: "kinematics-source", wide: true, action: "kinematics-source"}),
    source === "exact" ? null : [
      field(form, {path: kp("positions"), text: "Detector positions", unit: "m, comma-separated", kind: "list",
                   testid: "kinematics-positions", wide: true,
                   hint: `Choosing detectors fills in ${defaultDetectors(c).map(tidy).join(", ")} m (the accuracy study's `
                     + "layout, ahead of the vehicles' start); every axle must pass at least two."}),
      field(form, {path: kp("resolution"), text: "Hit time resolution", unit: "s", testid: "kinematics-resolution"}),
      field(form, {path: kp("jitter"), text: "Timing jitter", unit: "s, std", testid: "kinematics-jitter"}),
      field(form, {path: kp("seed"), text: "Jitter seed", unit: "integer", kind: "int", testid: "kinematics-seed"})]);
}

// What an input's data-action does, for these inputs: handler(form, input, index).
export const IDENT_FIELD_ACTIONS = {
  "kinematics-source": (form, input) => {
    const c = form.case;
    setPath(c, "identification.kinematics.source", input.value);
    const positions = getPath(c, "identification.kinematics.positions");
    if (input.value === "detectors" && !(Array.isArray(positions) && positions.length)) {
      setPath(c, "identification.kinematics.positions", defaultDetectors(c));
    }
    form.changed({rerender: true});
  },
  "model-toggle": (form, input) => {
    if (input.checked) form.case.identification.model = {stiffness_factor: 1.0};
    else delete form.case.identification.model;
    form.changed({rerender: true});
  },
};
