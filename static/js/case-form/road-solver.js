// The case form's road and solver sections. The road: its roughness (a free value in the schema, a
// class name or a number, so its documented names are listed here, and a number the case holds is
// offered as a custom choice), the profile's seed, wheel paths and spatial frequency band, and a note
// when the case carries a measured profile (edited in the JSON editor). The solver: time step,
// integrator, free vibration after the vehicles leave, strain formula, loss of contact, static
// correction and the tyre contact patch; its choices and defaults come from the schema.
import {getPath, h, setPath} from "../util.js";
import {field, labelledChoices, patchFields, section} from "./fields.js";

// Road roughness is a free value (a class name or a number): its names are documented, not an enum.
const ROUGHNESS = [
  ["smooth", "smooth (no roughness)"],
  ["good", "good: Φ(n0) = 5e-6 m³/cycle"],
  ["average", "average: Φ(n0) = 20e-6 m³/cycle"],
  ["poor", "poor: Φ(n0) = 80e-6 m³/cycle"],
  ...["A", "B", "C", "D", "E", "F", "G", "H"].map((c) => [c, `ISO 8608 class ${c}`]),
];

/** The road section. */
export function renderRoad(form, c) {
  const roughness = getPath(c, "road.roughness") ?? "smooth";
  const options = ROUGHNESS.slice();
  let value = roughness;
  if (typeof roughness === "number") {
    options.push(["__number__", `custom: Φ(n0) = ${roughness} m³/cycle`]);
    value = "__number__";
  } else if (!options.some(([v]) => v === String(roughness))) {
    options.push([String(roughness), String(roughness)]);
  }
  const profile = getPath(c, "road.profile");
  return section("Road", "road-section",
    h("div", {class: "grid"},
      field(form, {path: "road.roughness", text: "Roughness", unit: "ISO 8608 / Φ(n0) in m³/cycle",
                   options, action: "roughness", value, testid: "road-roughness", wide: true}),
      field(form, {path: "road.seed", text: "Road seed", unit: "integer; empty = new each run", kind: "int",
                   placeholder: "random", testid: "road-seed"}),
      field(form, {path: "road.tracks", text: "Wheel paths", options: labelledChoices(form, "road.tracks"),
                   value: getPath(c, "road.tracks") ?? form.schema?.defaultOf("road.tracks", c), testid: "road-tracks"}),
      field(form, {path: "road.n_min", text: "Lowest spatial frequency", unit: "cycle/m", testid: "road-n-min"}),
      field(form, {path: "road.n_max", text: "Highest spatial frequency", unit: "cycle/m", testid: "road-n-max"})),
    profile ? h("p", {class: "field-hint"}, "A measured profile is set (advanced JSON): roughness and seed are ignored.")
      : null);
}

/** The solver section. */
export function renderSolver(form, c) {
  const sp = (key) => `solver.${key}`;
  const value = (key) => getPath(c, sp(key)) ?? form.schema?.defaultOf(sp(key), c);
  return section("Solver", "solver-section",
    h("div", {class: "grid"},
      field(form, {path: sp("time_step"), text: "Time step", unit: "s", testid: "solver-time-step"}),
      field(form, {path: sp("integrator"), text: "Integrator", unit: "scheme",
                   options: labelledChoices(form, sp("integrator")), value: value("integrator"),
                   testid: "solver-integrator"}),
      field(form, {path: sp("free_vibration_time"), text: "Free vibration after exit", unit: "s",
                   testid: "solver-free-vibration"}),
      field(form, {path: sp("strain_formula"), text: "Strain formula",
                   options: labelledChoices(form, sp("strain_formula")), value: value("strain_formula"),
                   testid: "solver-strain-formula"}),
      field(form, {path: sp("loss_of_contact"), text: "Release a wheel that would pull on the road", kind: "checkbox",
                   testid: "solver-loss-of-contact"}),
      field(form, {path: sp("static_correction"), text: "Static correction for truncated modes", kind: "checkbox",
                   testid: "solver-static-correction"}),
      ...(form.schema?.at(sp("contact_patch"), c) ? patchFields(form, sp("contact_patch"), "solver-patch") : [])));
}


// What an input's data-action does, for the road's inputs: handler(form, input, index).
export const ROAD_ACTIONS = {
  roughness: (form, input) => {
    if (input.value !== "__number__") setPath(form.case, "road.roughness", input.value);
    form.changed();
  },
};
