// The case form's building blocks, shared by every part of the case: the labels of the schema's
// values (the allowed values themselves, their defaults and bounds come from the API's schema via
// schema.js; only labels and units are written here), how an input's text becomes a case value
// (readValue), the one field builder every part uses (field: a labelled input, select or checkbox
// carrying the dotted case path it edits in data-path, with the schema's default as placeholder, its
// bounds and its description), the choices of a schema enum with their labels, a section's
// fieldset, the tyre contact patch fields, and the two generic form actions (a choice that redraws
// the form, the contact-patch toggle). Each function takes the CaseForm as `form`.
import {getPath, h, setPath, tidy, uniqueId} from "../util.js";

// Labels of the schema's values (a value the schema adds later shows as itself).
export const LABELS = {
  "vehicles.kind": {
    sdof: "SDOF: mass on spring and damper (the paper's)", quarter_car: "Quarter car: sprung + unsprung mass, 1 axle",
    half_car: "Half car: rigid body, 2 axles", truck: "Truck: rigid body, 2+ axles", force: "Constant moving force"},
  "bridge.kind": {plate: "plate: Kirchhoff thin-plate slab (finite elements)", beam: "beam: simply supported Euler–Bernoulli",
                  modal: "modal: your own FE modes (uploaded file)"},
  "bridge.supports": {"ss-free": "simply supported ends, long edges free", "ss-all": "all four edges simply supported"},
  "identification.inertia": {none: "none (conventional B-WIM)",
                             full: "whole-bridge accelerations (simulation only: the paper's idealisation)",
                             sensors: "from accelerometers (tick stations above)"},
  "identification.method": {paper: "paper: per-step Tikhonov (Deng & Cai eqs. 25–27)",
                            moses: "moses: static axle weights (B-WIM, Moses 1979)",
                            crossing: "crossing: whole crossing at once, smoothed in time"},
  "identification.regularization": {auto: "auto (= GCV)", gcv: "GCV: generalised cross-validation",
                                    lcurve: "L-curve corner"},
  "identification.response": {deflection: "deflection", strain: "strain (bottom fibre)"},
  "identification.influence": {auto: "auto (static for plate and beam, modal for imported modes)",
                               static: "static stiffness (the paper's)", modal: "truncated modes"},
  "identification.noise.model": {std: "std: R + E·σ(R)·N(0,1)", proportional: "proportional: R·(1 + E·N(0,1))"},
  "solver.integrator": {rk4: "RK4 (the paper's)", newmark: "Newmark average acceleration"},
  "solver.strain_formula": {exact: "exact: from the model's curvature", three_node: "three-node: the paper's eq. 22"},
  "road.tracks": {same: "same profile under every wheel", independent: "independent profile per wheel path"},
};

function label(text, unit) {
  return unit ? `${text} (${unit})` : text;
}

/** Read an input's value as the case wants it; `undefined` means "leave the field out". */
export function readValue(input) {
  const kind = input.dataset.kind || "text";
  if (input.type === "checkbox") return input.checked;
  const raw = input.value.trim();
  if (kind === "tristate") return raw === "" ? undefined : raw === "true";
  if (kind === "list") {
    if (raw === "") return undefined;
    const values = raw.split(/[,;\s]+/).filter((v) => v !== "").map((v) => (Number.isNaN(Number(v)) ? v : Number(v)));
    return values;
  }
  if (kind === "number" || kind === "int" || kind === "percent") {
    if (raw === "") return undefined;
    const value = Number(raw);
    if (Number.isNaN(value)) return raw;  // let the API say what is wrong with it
    return kind === "percent" ? Number((value / 100).toPrecision(12)) : value;
  }
  return input.value;
}

/** [[value, label]] of a choice: the schema's values, this file's labels. */
export function labelledChoices(form, path, labelKey = path) {
  const values = form.schema ? form.schema.choices(path, form.case) : Object.keys(LABELS[labelKey] || {});
  // Identification strategies describe themselves in the schema (x-strategies): a new one needs no label here.
  const described = Object.fromEntries((form.schema?.at(path, form.case)?.["x-strategies"] || [])
    .map((d) => [d.name, `${d.name}: ${d.summary}`]));
  return values.map((v) => [v, LABELS[labelKey]?.[v] ?? described[v] ?? String(v)]);
}

/** A tyre contact patch (length × width, m) or point loads (null), at `path`. */
export function patchFields(form, path, testid) {
  const value = getPath(form.case, path);
  const points = value === null;
  const id = uniqueId("f");
  return [
    h("div", {class: "field check wide", "data-field-path": path},
      h("input", {type: "checkbox", id, "data-action": "patch-toggle", "data-cell": path, checked: points,
                  testid: `${testid}-points`}),
      h("label", {for: id}, "Point loads (no tyre contact patch)")),
    points ? null : field(form, {path: `${path}.length`, text: "Contact patch length", unit: "m, along travel",
                                 testid: `${testid}-length`}),
    points ? null : field(form, {path: `${path}.width`, text: "Contact patch width", unit: "m, across",
                                 testid: `${testid}-width`}),
  ];
}

/** A labelled control editing the case at `path` (`value`, when given, is what it shows instead of the case's). */
export function field(form, {path, text, unit, kind = "number", placeholder, required, options, testid, action, index,
                             hint, value, wide, describe, rerender, list}) {
  const id = uniqueId("f");
  if (rerender) action = "set-rerender";  // a choice that changes which fields are shown
  const current = value !== undefined ? value : getPath(form.case, path);
  const def = form.schema?.defaultOf(path, form.case);
  let control;
  if (kind === "checkbox") {
    control = h("input", {id, testid, type: "checkbox", "data-path": path,
                          checked: Boolean(current ?? def)});
    return h("div", {class: "field check wide", "data-field-path": path}, control,
      h("label", {for: id}, label(text, unit)), hint ? h("div", {class: "field-hint"}, hint) : null);
  }
  if (options) {
    control = h("select", {id, testid, "data-path": action ? null : path, "data-action": action,
                           "data-index": index, "data-kind": kind === "tristate" ? "tristate" : null,
                           "data-cell": rerender ? path : null});
    for (const [optValue, optText] of options) {
      control.append(h("option", {value: optValue, selected: String(current ?? "") === String(optValue)}, optText));
    }
  } else {
    const numeric = kind === "number" || kind === "int" || kind === "percent";
    const shown = kind === "percent" && typeof current === "number" ? current * 100 : current;
    const bounds = numeric && kind !== "percent" && form.schema ? form.schema.bounds(path, form.case) : {};
    const shownDefault = def !== undefined && def !== null && typeof def !== "object"
      ? `default ${tidy(kind === "percent" ? def * 100 : def)}` : undefined;
    control = h("input", {
      id, testid, type: numeric ? "number" : "text", step: numeric ? "any" : null,
      inputmode: numeric ? "decimal" : null, "data-path": action ? null : path, "data-kind": kind,
      "data-action": action, "data-index": index, required: Boolean(required), min: bounds.min, max: bounds.max,
      placeholder: placeholder !== undefined ? String(placeholder) : shownDefault, autocomplete: "off", list,
    });
    control.value = shown === undefined || shown === null ? ""
      : Array.isArray(shown) ? shown.map(tidy).join(", ") : tidy(shown);
  }
  const title = describe !== false ? form.schema?.description(path, form.case) : "";
  if (title) control.title = title;
  return h("div", {class: `field${wide ? " wide" : ""}`, "data-field-path": path},
    h("label", {for: id}, label(text, unit)), control, hint ? h("div", {class: "field-hint"}, hint) : null);
}

export function section(title, testid, ...children) {
  return h("fieldset", {class: "section", testid}, h("legend", {}, title), ...children);
}

// What an input's data-action does, for the actions any part's fields use: handler(form, input, index).
export const FIELD_ACTIONS = {
  "set-rerender": (form, input) => {
    setPath(form.case, input.dataset.cell, readValue(input));
    form.changed({rerender: true});
  },
  "patch-toggle": (form, input) => {
    // Unticked: the key is removed, so the server fills in its default patch.
    setPath(form.case, input.dataset.cell, input.checked ? null : undefined);
    form.changed({rerender: true});
  },
};
