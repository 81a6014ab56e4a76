// The case form's vehicles: a card per vehicle (its kind, its placement on the road, the values its
// kind needs) and, for the rigid-body kinds (half car, truck), a table of its axles front to rear
// (spacing, unsprung mass, suspension and tyre stiffness and damping), shown from the schema's
// defaults until a cell is edited, when the per-axle lists are written into the case. Switching a
// vehicle's kind keeps its placement; a truck's axles can be added and removed. The kinds come from
// the schema's vehicle union; the fields of each kind and their units are written here.
import {clone, h, setPath, tidy} from "../util.js";
import {field, LABELS, readValue, section} from "./fields.js";

const PLACEMENT_KEYS = ["kind", "speed", "lateral_position", "start_position", "acceleration", "track"];
// Values a vehicle of a kind needs when the user switches to it (required, so without a schema default).
const KIND_DEFAULTS = {
  force: {load: 49050.0},
  sdof: {mass: 5000.0, stiffness: 1.0e6, damping: 500.0},
};
const PER_AXLE = [
  ["unsprung_masses", "Unsprung mass", "kg"],
  ["suspension_stiffness", "Suspension k", "N/m"],
  ["suspension_damping", "Suspension c", "N·s/m"],
  ["tyre_stiffness", "Tyre k", "N/m"],
  ["tyre_damping", "Tyre c", "N·s/m"],
];
const KIND_FIELDS = {
  force: [["load", "Load", "N, downward"]],
  sdof: [["mass", "Mass", "kg"], ["stiffness", "Stiffness", "N/m"], ["damping", "Damping", "N·s/m"]],
  quarter_car: [["sprung_mass", "Sprung mass", "kg"], ["unsprung_mass", "Unsprung mass", "kg"],
                ["suspension_stiffness", "Suspension stiffness", "N/m"], ["suspension_damping", "Suspension damping", "N·s/m"],
                ["tyre_stiffness", "Tyre stiffness", "N/m"], ["tyre_damping", "Tyre damping", "N·s/m"]],
  half_car: [["body_mass", "Body mass", "kg"], ["pitch_inertia", "Pitch inertia", "kg·m²"],
             ["cg_from_front", "CG behind front axle", "m"]],
  truck: [["body_mass", "Body mass", "kg"], ["pitch_inertia", "Pitch inertia", "kg·m²"],
          ["cg_from_front", "CG behind front axle", "m"]],
};

/** A rigid-body vehicle's per-axle lists, filled from the schema's defaults where the case has none. */
export function materialiseAxles(form, i) {
  const v = form.case.vehicles[i];
  const keys = PER_AXLE.map(([k]) => k).concat(v.kind === "truck" ? ["axle_spacings"] : []);
  for (const key of keys) {
    if (!Array.isArray(v[key])) v[key] = clone(form.schema?.defaultOf(`vehicles.${i}.${key}`, form.case) ?? []);
  }
  return v;
}

/** The vehicles section: a card per vehicle and the "Add vehicle" button. */
export function renderVehicles(form, c) {
  const vehicles = Array.isArray(c.vehicles) ? c.vehicles : [];
  const kindOptions = form.schema
    ? form.schema.kinds("vehicles.0", c).map((k) => [k, LABELS["vehicles.kind"][k] ?? k])
    : Object.entries(LABELS["vehicles.kind"]);
  const cards = vehicles.map((v, i) => {
    const kind = v.kind;
    const p = (key) => `vehicles.${i}.${key}`;
    const kindFields = (KIND_FIELDS[kind] || []).map(([key, text, unit]) =>
      field(form, {path: p(key), text, unit, required: !form.schema?.at(p(key), c)?.default && kind !== "quarter_car",
                   testid: `vehicle-${i}-${key}`}));
    return h("div", {class: "card vehicle", testid: `vehicle-${i}`, "data-field-path": `vehicles.${i}`},
      h("div", {class: "card-head"},
        h("h3", {}, `Vehicle ${i + 1}`),
        h("button", {type: "button", class: "small ghost", "data-action": "remove-vehicle", "data-index": i,
                     testid: `remove-vehicle-${i}`, disabled: vehicles.length <= 1,
                     title: "A case needs at least one vehicle"}, "Remove")),
      h("div", {class: "grid"},
        field(form, {path: p("kind"), text: "Kind", options: kindOptions, action: "vehicle-kind", index: i,
                     value: kind, testid: `vehicle-${i}-kind`, wide: true, describe: false}),
        field(form, {path: p("speed"), text: "Speed", unit: "m/s", required: true, testid: `vehicle-${i}-speed`}),
        field(form, {path: p("lateral_position"), text: "Lateral position y", unit: "m",
                     testid: `vehicle-${i}-lateral`}),
        field(form, {path: p("start_position"), text: "Start position x of front axle", unit: "m",
                     testid: `vehicle-${i}-start`, hint: "negative: starts on the approach"}),
        field(form, {path: p("acceleration"), text: "Acceleration", unit: "m/s²", testid: `vehicle-${i}-acceleration`}),
        field(form, {path: p("track"), text: "Wheel track", unit: "m; empty = one wheel on the centre line",
                     testid: `vehicle-${i}-track`}),
        ...kindFields),
      kind === "truck" || kind === "half_car" ? renderAxles(form, v, i) : null);
  });
  return section("Vehicles", "vehicles-section", ...cards,
    h("button", {type: "button", class: "small", "data-action": "add-vehicle", testid: "add-vehicle"},
      "Add vehicle"));
}

/** The axle table of a rigid-body vehicle (`v`, the case's vehicle `i`). */
export function renderAxles(form, v, i) {
  const d = (key) => (Array.isArray(v[key]) ? v[key] : form.schema?.defaultOf(`vehicles.${i}.${key}`, form.case) || []);
  const truck = v.kind === "truck";
  const spacings = truck ? d("axle_spacings") : [v.axle_spacing ?? form.schema?.defaultOf(`vehicles.${i}.axle_spacing`, form.case)];
  const n = spacings.length + 1;
  const cell = (path, value, aria, testid) => {
    const input = h("input", {type: "number", step: "any", inputmode: "decimal", "data-kind": "number",
                              "data-action": truck || !path.endsWith("axle_spacing") ? "axle-cell" : null,
                              "data-path": !truck && path.endsWith("axle_spacing") ? path : null,
                              "data-cell": path, "data-index": i, "aria-label": aria, testid});
    input.value = value === undefined || value === null ? "" : tidy(value);
    return h("td", {"data-field-path": path}, input);
  };
  const rows = [];
  for (let k = 0; k < n; k++) {
    const spacingPath = truck ? `vehicles.${i}.axle_spacings.${k - 1}` : `vehicles.${i}.axle_spacing`;
    rows.push(h("tr", {testid: `vehicle-${i}-axle-${k}`},
      h("th", {scope: "row"}, String(k + 1)),
      k === 0 ? h("td", {class: "center"}, "—")
        : cell(spacingPath, spacings[k - 1], `Spacing from axle ${k} to axle ${k + 1} (m), vehicle ${i + 1}`,
               `vehicle-${i}-axle-${k}-spacing`),
      ...PER_AXLE.map(([key, text, unit]) => cell(`vehicles.${i}.${key}.${k}`, d(key)[k],
        `${text} (${unit}) of axle ${k + 1}, vehicle ${i + 1}`, `vehicle-${i}-axle-${k}-${key}`)),
      h("td", {}, truck && n > 2 ? h("button", {type: "button", class: "small ghost", "data-action": "remove-axle",
                                                "data-index": i, "data-axle": k, testid: `vehicle-${i}-remove-axle-${k}`,
                                                "aria-label": `Remove axle ${k + 1} of vehicle ${i + 1}`}, "✕") : null)));
  }
  const note = Array.isArray(v.unsprung_masses) ? null
    : h("p", {class: "field-hint"}, "The schema's default axles; editing a cell writes them into the case.");
  return h("div", {class: "axles", "data-field-path": `vehicles.${i}.axles`},
    h("div", {class: "table-wrap"},
      h("table", {class: "axle-table", testid: `vehicle-${i}-axles`},
        h("caption", {}, `Axles, front to rear (${n})`),
        h("thead", {}, h("tr", {}, h("th", {}, "#"), h("th", {}, "Spacing (m)"),
          ...PER_AXLE.map(([, text, unit]) => h("th", {}, `${text} (${unit})`)), h("th", {}, ""))),
        h("tbody", {}, rows))),
    note,
    truck ? h("button", {type: "button", class: "small", "data-action": "add-axle", "data-index": i,
                         testid: `vehicle-${i}-add-axle`}, "Add axle") : null);
}

// What an input's data-action does, for the vehicles' inputs: handler(form, input, index).
export const VEHICLE_ACTIONS = {
  "vehicle-kind": (form, input, index) => {
    const old = form.case.vehicles[index];
    const next = {};
    for (const key of PLACEMENT_KEYS) if (key in old) next[key] = old[key];
    next.kind = input.value;
    Object.assign(next, clone(KIND_DEFAULTS[input.value] || {}));
    form.case.vehicles[index] = next;
    form.changed({rerender: true});
  },
  "axle-cell": (form, input, index) => {
    materialiseAxles(form, index);
    setPath(form.case, input.dataset.cell, readValue(input));
    form.changed();
  },
};

// What a button's data-action does, for the vehicles' buttons: handler(form, button, index, event);
// false when it changed nothing, else the form is redrawn.
export const VEHICLE_CLICKS = {
  "add-vehicle": (form) => {
    const c = form.case;
    const last = c.vehicles[c.vehicles.length - 1];
    const next = clone(last);
    next.start_position = (typeof last.start_position === "number" ? last.start_position : 0) - 10;
    c.vehicles.push(next);
  },
  "remove-vehicle": (form, button, index) => {
    form.case.vehicles.splice(index, 1);
  },
  "add-axle": (form, button, index) => {
    const v = materialiseAxles(form, index);
    v.axle_spacings.push(v.axle_spacings[v.axle_spacings.length - 1] ?? 1.3);
    for (const [key] of PER_AXLE) v[key].push(v[key][v[key].length - 1]);
  },
  "remove-axle": (form, button, index) => {
    const v = materialiseAxles(form, index);
    const axle = Number(button.dataset.axle);
    if (v.axle_spacings.length < 2) return false;
    v.axle_spacings.splice(Math.max(0, axle - 1), 1);
    for (const [key] of PER_AXLE) v[key].splice(axle, 1);
    const total = v.axle_spacings.reduce((a, b) => a + b, 0);
    if (typeof v.cg_from_front === "number" && v.cg_from_front > total) v.cg_from_front = Number((total / 2).toPrecision(6));
  },
};
