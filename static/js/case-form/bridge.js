// The case form's bridge: its model (the kinds of the schema's bridge union: a plate, a beam, or the
// user's own FE modes from an uploaded modes file) and the fields of that kind (geometry, material,
// supports, mesh; or the modes file, offered from the uploaded ones), with the damping and modes kept
// that every kind has. Switching kinds carries the deck's size, material and damping over where they
// apply (a plate becomes the beam of the same bending stiffness and mass). Also the deck's extent the
// case states, which the deck plan and a new station use.
import {h, tidy} from "../util.js";
import {field, labelledChoices, LABELS, section} from "./fields.js";

/** Deck length and width (m) the case states, or an uploaded modes file's; null when unknown. */
export function deckExtent(form) {
  const b = form.case?.bridge;
  if (!b) return null;
  if (b.kind === "modal") {
    const f = form.modesFiles.find((m) => m.name === b.file);
    return f && typeof f.length === "number" ? {length: f.length, width: f.width || 0, beam: !f.width} : null;
  }
  if (typeof b.length !== "number") return null;
  return b.kind === "beam" ? {length: b.length, width: 0, beam: true}
    : {length: b.length, width: typeof b.width === "number" ? b.width : 0, beam: false};
}

/** A bridge of another kind, keeping the deck's size and material where they carry over. */
export function bridgeOfKind(form, kind, old = {}) {
  const length = typeof old.length === "number" ? old.length : 12;
  const width = typeof old.width === "number" ? old.width : 8;
  const damping = old.damping_ratio;
  let next;
  if (kind === "plate") {
    next = {kind, length, width, thickness: 0.3, density: 2300.0, elastic_modulus: 2.1e11};
  } else if (kind === "beam") {
    // The slab's bending stiffness and mass as one beam, so the two are comparable.
    const t = typeof old.thickness === "number" ? old.thickness : 0.3;
    const e = typeof old.elastic_modulus === "number" ? old.elastic_modulus : 2.1e11;
    const rho = typeof old.density === "number" ? old.density : 2300.0;
    next = {kind, length, flexural_rigidity: Number((e * width * t ** 3 / 12).toPrecision(6)),
            mass_per_length: Number((rho * width * t).toPrecision(6)), bottom_fibre_distance: t / 2};
  } else {
    next = {kind, file: form.modesFiles.find((m) => !m.error)?.name || ""};
  }
  if (typeof damping === "number") next.damping_ratio = damping;
  return next;
}

/** The bridge section: the model and the fields of its kind. */
export function renderBridge(form, c) {
  const b = c.bridge || {};
  const p = (key) => `bridge.${key}`;
  const common = [
    field(form, {path: p("damping_ratio"), text: "Damping ratio", unit: "% of critical", kind: "percent",
                 testid: "bridge-damping"}),
    field(form, {path: p("n_modes"), text: "Modes kept", unit: "count", kind: "int", testid: "bridge-n-modes"}),
  ];
  let fields = [];
  if (b.kind === "plate") {
    fields = [
      field(form, {path: p("length"), text: "Span length", unit: "m", testid: "bridge-length"}),
      field(form, {path: p("width"), text: "Width", unit: "m", testid: "bridge-width"}),
      field(form, {path: p("thickness"), text: "Thickness", unit: "m", testid: "bridge-thickness"}),
      field(form, {path: p("density"), text: "Density", unit: "kg/m³", testid: "bridge-density"}),
      field(form, {path: p("elastic_modulus"), text: "Young's modulus E", unit: "Pa", testid: "bridge-modulus"}),
      field(form, {path: p("poisson_ratio"), text: "Poisson's ratio", unit: "–", testid: "bridge-poisson"}),
      field(form, {path: p("supports"), text: "Supports", options: labelledChoices(form, p("supports")),
                   value: b.supports ?? form.schema?.defaultOf(p("supports"), c), testid: "bridge-supports", wide: true}),
      ...common,
      field(form, {path: p("mesh.nx"), text: "Mesh along span", unit: "elements", kind: "int", testid: "bridge-mesh-nx"}),
      field(form, {path: p("mesh.ny"), text: "Mesh across", unit: "elements", kind: "int", testid: "bridge-mesh-ny"}),
    ];
  } else if (b.kind === "beam") {
    fields = [
      field(form, {path: p("length"), text: "Span length", unit: "m", testid: "bridge-length"}),
      field(form, {path: p("flexural_rigidity"), text: "Flexural rigidity EI", unit: "N·m²", testid: "bridge-ei"}),
      field(form, {path: p("mass_per_length"), text: "Mass per length", unit: "kg/m", testid: "bridge-mu"}),
      field(form, {path: p("bottom_fibre_distance"), text: "Bottom fibre distance", unit: "m; for strain",
                   testid: "bridge-fibre"}),
      ...common,
    ];
  } else if (b.kind === "modal") {
    const files = form.modesFiles.filter((m) => !m.error);
    const opts = files.map((m) => [m.name, `${m.name}: ${tidy(m.length)} m × ${tidy(m.width)} m, ${m.n_modes} modes`]);
    if (b.file && !files.some((m) => m.name === b.file)) opts.unshift([b.file, `${b.file} (not among the uploaded files)`]);
    if (!opts.length) opts.push(["", "— upload a modes file below —"]);
    fields = [
      field(form, {path: p("file"), text: "Modes file", unit: "uploaded to the server", options: opts, value: b.file ?? "",
                   testid: "bridge-file", wide: true}),
      ...common,
    ];
  }
  const kinds = form.schema ? form.schema.kinds("bridge", c) : Object.keys(LABELS["bridge.kind"]);
  return section("Bridge", "bridge-section",
    h("div", {class: "grid", "data-field-path": "bridge"},
      field(form, {path: p("kind"), text: "Model", options: kinds.map((k) => [k, LABELS["bridge.kind"][k] ?? k]),
                   action: "bridge-kind", value: b.kind, testid: "bridge-kind", wide: true, describe: false}),
      fields));
}


// What an input's data-action does, for the bridge's inputs: handler(form, input, index).
export const BRIDGE_ACTIONS = {
  "bridge-kind": (form, input) => {
    form.case.bridge = bridgeOfKind(form, input.value, form.case.bridge);
    form.changed({rerender: true});
  },
};
