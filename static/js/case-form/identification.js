// The case form's identification section: whether the job identifies the axle loads from the station
// records at all (ticking it off keeps the block aside, so ticking it on again brings it back), and
// how: the method (the schema lists the registered strategies; one not labelled here shows its
// summary), the bridge-inertia term, the response and influence surfaces used, the regularization (a
// rule, or a fixed weight λ), the simulated noise, the trimmed ends, damping forces and the tyre
// contact patch. The field study's inputs (the identification's own model, the axle detectors) are
// drawn below it by ident-field.js; the stations it uses are ticked in the stations table (stations.js).
import {clone, getPath, h, uniqueId} from "../util.js";
import {field, labelledChoices, patchFields, section} from "./fields.js";
import {renderIdentModel, renderKinematics} from "./ident-field.js";

const DEFAULT_IDENTIFICATION = {
  response: "deflection", stations: [], method: "paper", inertia: "full", regularization: "auto",
  noise: {level: 0.0, model: "std", seed: 1},
};

/** The identification section. */
export function renderIdentification(form, c) {
  const ident = c.identification;
  const toggleId = uniqueId("f");
  const toggle = h("div", {class: "field check"},
    h("input", {type: "checkbox", id: toggleId, "data-action": "ident-toggle", checked: Boolean(ident),
                testid: "ident-toggle"}),
    h("label", {for: toggleId}, "Identify the axle loads from the station records"));
  if (!ident) {
    return section("Identification", "identification-section", toggle,
      h("p", {class: "field-hint"}, "Off: the job only simulates the crossing."));
  }
  const reg = ident.regularization ?? "auto";
  const regMode = typeof reg === "number" ? "number" : String(reg);
  const ip = (key) => `identification.${key}`;
  const value = (key) => getPath(ident, key) ?? form.schema?.defaultOf(ip(key), c);
  const damping = getPath(ident, "include_damping");
  return section("Identification", "identification-section", toggle,
    h("div", {class: "grid"},
      field(form, {path: ip("method"), text: "Method", unit: "algorithm", options: labelledChoices(form, ip("method")),
                   value: value("method"), testid: "ident-method", wide: true, rerender: true}),
      ident.method === "moses"
        ? h("p", {class: "field-hint wide"}, "Moses fits one static weight per axle to the records net of the "
            + "bridge-inertia term chosen below (“none” is conventional B-WIM).") : null,
      field(form, {path: ip("inertia"), text: "Bridge inertia term", unit: "source of accelerations",
                   options: labelledChoices(form, ip("inertia")), value: value("inertia"), testid: "ident-inertia",
                   wide: true}),
      field(form, {path: ip("response"), text: "Response used", unit: "records",
                   options: labelledChoices(form, ip("response")), value: value("response"), testid: "ident-response"}),
      field(form, {path: ip("influence"), text: "Influence surfaces", unit: "from",
                   options: labelledChoices(form, ip("influence")), value: value("influence"), testid: "ident-influence"}),
      field(form, {path: ip("regularization"), text: "Regularization", unit: "rule or weight",
                   options: [...labelledChoices(form, ip("regularization")), ["number", "fixed weight λ"]],
                   action: "reg-mode", value: regMode, testid: "ident-reg-mode"}),
      regMode === "number"
        ? field(form, {path: ip("regularization"), text: "Weight λ", unit: "dimensionless, ≥ 0",
                       testid: "ident-reg-value"})
        : h("div", {class: "field-hint"}, "The rule picks λ from a logarithmic grid; the result reports it."),
      field(form, {path: ip("noise.level"), text: "Noise level E", unit: "%", kind: "percent",
                   placeholder: "0", testid: "noise-level"}),
      field(form, {path: ip("noise.model"), text: "Noise model", unit: "–",
                   options: labelledChoices(form, ip("noise.model")), value: value("noise.model"), testid: "noise-model"}),
      field(form, {path: ip("noise.seed"), text: "Noise seed", unit: "integer; empty = 1", kind: "int",
                   placeholder: "1", testid: "noise-seed"}),
      field(form, {path: ip("trim_fraction"), text: "Trimmed ends", unit: "% of span each", kind: "percent",
                   testid: "ident-trim"}),
      field(form, {path: ip("include_damping"), text: "Subtract damping forces", kind: "tristate",
                   options: [["", "method's default"], ["true", "yes"], ["false", "no"]],
                   value: damping === undefined || damping === null ? "" : String(damping), testid: "ident-damping"}),
      ...(form.schema?.at(ip("contact_patch"), c) ? patchFields(form, ip("contact_patch"), "ident-patch") : [])),
    form.schema?.at(ip("model"), c) ? renderIdentModel(form, c) : null,
    form.schema?.at(ip("kinematics"), c) ? renderKinematics(form, c) : null);
}

// What an input's data-action does, for the identification's inputs: handler(form, input, index).
export const IDENTIFICATION_ACTIONS = {
  "ident-toggle": (form, input) => {
    const c = form.case;
    if (input.checked) {
      c.identification = form.stashedIdentification || {
        ...clone(DEFAULT_IDENTIFICATION), stations: (c.stations || []).slice(0, 1).map((s) => s.name)};
    } else {
      form.stashedIdentification = c.identification;
      delete c.identification;
    }
    form.changed({rerender: true});
  },
  "reg-mode": (form, input) => {
    const current = form.case.identification.regularization;
    form.case.identification.regularization = input.value === "number"
      ? (typeof current === "number" ? current : 1e-6) : input.value;
    form.changed({rerender: true});
  },
};
