// The case form: the main inputs of a case file, kept in step with an "advanced" JSON editor that
// shows the whole case. The case object is the single source of truth; form inputs carry the dotted
// path of the field they edit (data-path), so an API error's `loc` can be pointed back at them.
import {clone, getPath, h, joinPath, setPath, splitPath, tidy, uniqueId} from "./util.js";

const VEHICLE_KINDS = [
  ["sdof", "SDOF: mass on spring and damper (the paper's)"],
  ["quarter_car", "Quarter car: sprung + unsprung mass, 1 axle"],
  ["half_car", "Half car: rigid body, 2 axles"],
  ["truck", "Truck: rigid body, 2+ axles"],
  ["force", "Constant moving force"],
];
const PLACEMENT_KEYS = ["kind", "speed", "lateral_position", "start_position", "acceleration", "track"];
// Values a vehicle of a kind needs when the user switches to it (the others have schema defaults).
const KIND_DEFAULTS = {
  force: {load: 49050.0},
  sdof: {mass: 5000.0, stiffness: 1.0e6, damping: 500.0},
  quarter_car: {},
  half_car: {},
  truck: {},
};
const KIND_FIELDS = {
  force: [{key: "load", label: "Load", unit: "N, downward", required: true}],
  sdof: [
    {key: "mass", label: "Mass", unit: "kg", required: true},
    {key: "stiffness", label: "Stiffness", unit: "N/m", required: true},
    {key: "damping", label: "Damping", unit: "N·s/m", placeholder: "0"},
  ],
  quarter_car: [
    {key: "sprung_mass", label: "Sprung mass", unit: "kg", placeholder: "4500"},
    {key: "unsprung_mass", label: "Unsprung mass", unit: "kg", placeholder: "500"},
    {key: "suspension_stiffness", label: "Suspension stiffness", unit: "N/m", placeholder: "1e6"},
    {key: "tyre_stiffness", label: "Tyre stiffness", unit: "N/m", placeholder: "3.5e6"},
  ],
  half_car: [
    {key: "body_mass", label: "Body mass", unit: "kg", placeholder: "12000"},
    {key: "axle_spacing", label: "Axle spacing", unit: "m", placeholder: "4.0"},
  ],
  truck: [
    {key: "body_mass", label: "Body mass", unit: "kg", placeholder: "20000"},
    {key: "cg_from_front", label: "CG behind front axle", unit: "m", placeholder: "3.6"},
  ],
};
const ROUGHNESS = [
  ["smooth", "smooth (no roughness)"],
  ["good", "good: Φ(n0) = 5e-6 m³/cycle"],
  ["average", "average: Φ(n0) = 20e-6 m³/cycle"],
  ["poor", "poor: Φ(n0) = 80e-6 m³/cycle"],
  ...["A", "B", "C", "D", "E", "F", "G", "H"].map((c) => [c, `ISO 8608 class ${c}`]),
];
const INERTIA = [
  ["none", "none (conventional B-WIM)"],
  ["full", "whole-bridge accelerations (simulation only: the paper's idealisation)"],
  ["sensors", "from accelerometers (tick stations above)"],
];
const METHODS = [
  ["paper", "paper: per-step Tikhonov (Deng & Cai eqs. 25–27)"],
  ["moses", "moses: static axle weights (B-WIM, Moses 1979)"],
  ["crossing", "crossing: whole crossing at once, smoothed in time"],
];
const REG_MODES = [
  ["auto", "auto (= GCV)"],
  ["gcv", "GCV: generalised cross-validation"],
  ["lcurve", "L-curve corner"],
  ["number", "fixed weight λ"],
];
const DEFAULT_IDENTIFICATION = {
  response: "deflection", stations: [], method: "paper", inertia: "full", regularization: "auto",
  noise: {level: 0.0, model: "std", seed: 1},
};

function label(text, unit) {
  return unit ? `${text} (${unit})` : text;
}

/** Read an input's value as the case wants it; `undefined` means "leave the field out". */
function readValue(input) {
  const kind = input.dataset.kind || "text";
  if (input.type === "checkbox") return input.checked;
  const raw = input.value.trim();
  if (kind === "number" || kind === "int" || kind === "percent") {
    if (raw === "") return undefined;
    const value = Number(raw);
    if (Number.isNaN(value)) return raw;  // let the API say what is wrong with it
    return kind === "percent" ? Number((value / 100).toPrecision(12)) : value;
  }
  return input.value;
}

export class CaseForm {
  /**
   * @param {HTMLElement} root where the form's fieldsets are drawn
   * @param {{editor: HTMLTextAreaElement, jsonError: HTMLElement, errors: HTMLElement, onChange: Function}} opts
   */
  constructor(root, {editor, jsonError, errors, onChange}) {
    this.root = root;
    this.editor = editor;
    this.jsonErrorBox = jsonError;
    this.errorsBox = errors;
    this.onChange = onChange || (() => {});
    this.case = null;
    this.jsonError = null;
    this.stashedIdentification = null;
    root.addEventListener("input", (e) => this.onEvent(e));
    root.addEventListener("change", (e) => this.onEvent(e));
    root.addEventListener("click", (e) => this.onClick(e));
    editor.addEventListener("input", () => this.onEditorInput());
    this.render();
  }

  // ---------------------------------------------------------------------------------------------
  // Public
  setCase(caseFile) {
    this.case = clone(caseFile);
    this.stashedIdentification = null;
    this.render();
    this.writeJson();
    this.clearErrors();
    this.onChange(this.case);
  }

  /** A copy of the current case, or null. */
  getCase() {
    return this.case ? clone(this.case) : null;
  }

  stationNames() {
    return (this.case?.stations || []).map((s) => s.name);
  }

  /** Show the API's 422 messages, in a list next to the form and under the fields they name. */
  showErrors(fieldErrors, fallbackText) {
    this.clearErrors();
    const items = [];
    for (const err of fieldErrors) {
      const path = this.normalizeLoc(err.loc || []);
      const text = `${path.length ? joinPath(path) : "case"}: ${err.msg}`;
      items.push(h("li", {testid: "form-error"}, text));
      this.attachInline(path, err.msg);
    }
    if (!items.length && fallbackText) items.push(h("li", {testid: "form-error"}, fallbackText));
    if (!items.length) return;
    this.errorsBox.replaceChildren(
      h("p", {class: "errors-title"}, "The API refused the case; nothing was run:"),
      h("ul", {}, items));
    this.errorsBox.hidden = false;
  }

  showMessage(text) {
    this.clearErrors();
    this.errorsBox.replaceChildren(h("p", {class: "errors-title"}, text));
    this.errorsBox.hidden = false;
  }

  clearErrors() {
    this.errorsBox.replaceChildren();
    this.errorsBox.hidden = true;
    for (const el of this.root.querySelectorAll(".field-error.api")) el.remove();
    for (const el of this.root.querySelectorAll("[aria-invalid]")) el.removeAttribute("aria-invalid");
  }

  /** API `loc` → the case path: drop "body" and pydantic's union tags ("vehicles.0.sdof.speed"). */
  normalizeLoc(loc) {
    const parts = loc[0] === "body" ? loc.slice(1) : loc.slice();
    const out = [];
    let node = this.case;
    for (const seg of parts) {
      const isObject = node && typeof node === "object" && !Array.isArray(node);
      if (isObject && node.kind === seg && !(seg in node)) continue;
      out.push(seg);
      node = node && typeof node === "object" ? node[seg] : undefined;
    }
    return out;
  }

  // ---------------------------------------------------------------------------------------------
  // Form ↔ case ↔ JSON
  writeJson() {
    this.editor.value = this.case ? JSON.stringify(this.case, null, 2) : "";
    this.setJsonError(null);
  }

  setJsonError(message) {
    this.jsonError = message;
    this.editor.classList.toggle("invalid", Boolean(message));
    this.editor.setAttribute("aria-invalid", message ? "true" : "false");
    this.jsonErrorBox.hidden = !message;
    this.jsonErrorBox.textContent = message
      ? `Invalid JSON: ${message}. The form keeps the last valid case; nothing is sent until this is fixed.`
      : "";
  }

  onEditorInput() {
    const text = this.editor.value;
    let parsed;
    try {
      parsed = JSON.parse(text);
      if (!parsed || typeof parsed !== "object" || Array.isArray(parsed)) {
        throw new Error("a case is a JSON object { … }");
      }
    } catch (err) {
      this.setJsonError(err.message);
      return;
    }
    this.setJsonError(null);
    this.case = parsed;
    this.render();
    this.onChange(this.case);
  }

  changed({rerender = false} = {}) {
    if (rerender) this.render();
    this.writeJson();
    this.onChange(this.case);
  }

  onEvent(event) {
    const input = event.target;
    if (!(input instanceof HTMLInputElement || input instanceof HTMLSelectElement)) return;
    // Text and number fields act on "input", selects and checkboxes on "change".
    const isTyped = input instanceof HTMLInputElement && input.type !== "checkbox";
    if ((event.type === "input") !== isTyped) return;
    if (!this.case) return;
    for (const el of input.closest(".field, tr")?.querySelectorAll(".field-error.api") || []) el.remove();
    input.removeAttribute("aria-invalid");
    const action = input.dataset.action;
    if (action) {
      this.onAction(action, input);
      return;
    }
    if (!input.dataset.path) return;
    setPath(this.case, input.dataset.path, readValue(input));
    this.changed();
  }

  onAction(action, input) {
    const c = this.case;
    const index = Number(input.dataset.index);
    if (action === "vehicle-kind") {
      const old = c.vehicles[index];
      const next = {};
      for (const key of PLACEMENT_KEYS) if (key in old) next[key] = old[key];
      next.kind = input.value;
      Object.assign(next, clone(KIND_DEFAULTS[input.value] || {}));
      c.vehicles[index] = next;
      this.changed({rerender: true});
    } else if (action === "roughness") {
      if (input.value !== "__number__") setPath(c, "road.roughness", input.value);
      this.changed();
    } else if (action === "station-name") {
      const old = c.stations[index].name;
      const name = input.value;
      c.stations[index].name = name;
      const ident = c.identification;
      if (ident) {
        for (const key of ["stations", "accelerometers"]) {
          if (Array.isArray(ident[key])) ident[key] = ident[key].map((n) => (n === old ? name : n));
        }
      }
      this.changed();
    } else if (action === "station-use" || action === "station-accel") {
      const key = action === "station-use" ? "stations" : "accelerometers";
      const name = c.stations[index].name;
      if (!c.identification) return;
      const names = Array.isArray(c.identification[key]) ? c.identification[key] : [];
      const kept = names.filter((n) => n !== name);
      if (input.checked) kept.push(name);
      // Keep the case's station order.
      const order = c.stations.map((s) => s.name);
      c.identification[key] = kept.sort((a, b) => order.indexOf(a) - order.indexOf(b));
      this.changed();
    } else if (action === "ident-toggle") {
      if (input.checked) {
        c.identification = this.stashedIdentification || {
          ...clone(DEFAULT_IDENTIFICATION), stations: (c.stations || []).slice(0, 1).map((s) => s.name)};
      } else {
        this.stashedIdentification = c.identification;
        delete c.identification;
      }
      this.changed({rerender: true});
    } else if (action === "reg-mode") {
      const current = c.identification.regularization;
      c.identification.regularization = input.value === "number"
        ? (typeof current === "number" ? current : 1e-6) : input.value;
      this.changed({rerender: true});
    }
  }

  onClick(event) {
    const button = event.target.closest("button[data-action]");
    if (!button || !this.case) return;
    const c = this.case;
    const index = Number(button.dataset.index);
    const action = button.dataset.action;
    if (action === "add-vehicle") {
      const last = c.vehicles[c.vehicles.length - 1];
      const next = clone(last);
      next.start_position = (typeof last.start_position === "number" ? last.start_position : 0) - 10;
      c.vehicles.push(next);
    } else if (action === "remove-vehicle") {
      c.vehicles.splice(index, 1);
    } else if (action === "add-station") {
      c.stations = c.stations || [];
      const names = new Set(c.stations.map((s) => s.name));
      let n = c.stations.length + 1;
      while (names.has(`P${n}`)) n++;
      const length = typeof c.bridge?.length === "number" ? c.bridge.length : 0;
      const width = typeof c.bridge?.width === "number" ? c.bridge.width : 0;
      c.stations.push({name: `P${n}`, x: length / 2, y: width / 2});
    } else if (action === "remove-station") {
      const [removed] = c.stations.splice(index, 1);
      const ident = c.identification;
      if (ident && removed) {
        for (const key of ["stations", "accelerometers"]) {
          if (Array.isArray(ident[key])) ident[key] = ident[key].filter((n) => n !== removed.name);
        }
      }
    } else {
      return;
    }
    event.preventDefault();
    this.changed({rerender: true});
  }

  // ---------------------------------------------------------------------------------------------
  // Inline errors
  attachInline(path, message) {
    let best = null;
    let bestLength = -1;
    for (const el of this.root.querySelectorAll("[data-field-path]")) {
      const target = splitPath(el.dataset.fieldPath).map(String);
      if (target.length > path.length || target.length <= bestLength) continue;
      if (target.every((seg, i) => seg === String(path[i]))) {
        best = el;
        bestLength = target.length;
      }
    }
    if (!best) return;
    const slot = h("div", {class: "field-error api", role: "alert"}, message);
    if (best.tagName === "TR") best.cells[0].append(slot);
    else best.append(slot);
    const control = best.matches("input, select") ? best : best.querySelector(":scope > input, :scope > select");
    if (control) control.setAttribute("aria-invalid", "true");
  }

  // ---------------------------------------------------------------------------------------------
  // Rendering
  render() {
    const c = this.case;
    if (!c) {
      this.root.replaceChildren(h("p", {class: "hint", testid: "form-empty"},
        "Choose a preset above to start from, or paste a case into the advanced JSON editor below."));
      return;
    }
    this.root.replaceChildren(
      this.renderVehicles(c),
      this.renderRoad(c),
      this.renderStations(c),
      this.renderIdentification(c),
      this.renderBridge(c),
      this.renderSolver(c),
    );
  }

  field({path, text, unit, kind = "number", placeholder, required, options, testid, action, index, hint,
         value, wide}) {
    const id = uniqueId("f");
    const current = value !== undefined ? value : getPath(this.case, path);
    let control;
    if (options) {
      control = h("select", {id, testid, "data-path": action ? null : path, "data-action": action,
                             "data-index": index});
      for (const [optValue, optText] of options) {
        control.append(h("option", {value: optValue, selected: String(current) === String(optValue)}, optText));
      }
    } else {
      const numeric = kind === "number" || kind === "int" || kind === "percent";
      const shown = kind === "percent" && typeof current === "number" ? current * 100 : current;
      control = h("input", {
        id, testid, type: numeric ? "number" : "text", step: numeric ? "any" : null,
        inputmode: numeric ? "decimal" : null, "data-path": action ? null : path, "data-kind": kind,
        "data-action": action, "data-index": index, required: Boolean(required),
        placeholder: placeholder !== undefined ? String(placeholder) : null, autocomplete: "off",
      });
      control.value = shown === undefined || shown === null ? "" : tidy(shown);
    }
    return h("div", {class: `field${wide ? " wide" : ""}`, "data-field-path": path},
      h("label", {for: id}, label(text, unit)), control, hint ? h("div", {class: "field-hint"}, hint) : null);
  }

  section(title, testid, ...children) {
    return h("fieldset", {class: "section", testid}, h("legend", {}, title), ...children);
  }

  renderVehicles(c) {
    const vehicles = Array.isArray(c.vehicles) ? c.vehicles : [];
    const cards = vehicles.map((v, i) => {
      const kind = v.kind;
      const p = (key) => `vehicles.${i}.${key}`;
      const kindFields = (KIND_FIELDS[kind] || []).map((f) =>
        this.field({path: p(f.key), text: f.label, unit: f.unit, required: f.required,
                    placeholder: f.placeholder ? `default ${f.placeholder}` : undefined,
                    testid: `vehicle-${i}-${f.key}`}));
      const note = kind === "truck" || kind === "half_car" || kind === "quarter_car"
        ? h("p", {class: "field-hint wide"}, "Per-axle masses, springs and dampers: advanced JSON editor.")
        : null;
      return h("div", {class: "card vehicle", testid: `vehicle-${i}`, "data-field-path": `vehicles.${i}`},
        h("div", {class: "card-head"},
          h("h3", {}, `Vehicle ${i + 1}`),
          h("button", {type: "button", class: "small ghost", "data-action": "remove-vehicle", "data-index": i,
                       testid: `remove-vehicle-${i}`, disabled: vehicles.length <= 1,
                       title: "A case needs at least one vehicle"}, "Remove")),
        h("div", {class: "grid"},
          this.field({path: p("kind"), text: "Kind", options: VEHICLE_KINDS, action: "vehicle-kind", index: i,
                      value: kind, testid: `vehicle-${i}-kind`, wide: true}),
          this.field({path: p("speed"), text: "Speed", unit: "m/s", required: true, testid: `vehicle-${i}-speed`}),
          this.field({path: p("lateral_position"), text: "Lateral position y", unit: "m", placeholder: "0",
                      testid: `vehicle-${i}-lateral`}),
          this.field({path: p("start_position"), text: "Start position x of front axle", unit: "m",
                      placeholder: "0", testid: `vehicle-${i}-start`,
                      hint: "negative: starts on the approach"}),
          this.field({path: p("acceleration"), text: "Acceleration", unit: "m/s²", placeholder: "0",
                      testid: `vehicle-${i}-acceleration`}),
          ...kindFields, note));
    });
    return this.section("Vehicles", "vehicles-section", ...cards,
      h("button", {type: "button", class: "small", "data-action": "add-vehicle", testid: "add-vehicle"},
        "Add vehicle"));
  }

  renderRoad(c) {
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
    return this.section("Road", "road-section",
      h("div", {class: "grid"},
        this.field({path: "road.roughness", text: "Roughness", unit: "ISO 8608 / Φ(n0) in m³/cycle",
                    options, action: "roughness", value, testid: "road-roughness", wide: true}),
        this.field({path: "road.seed", text: "Road seed", unit: "integer; empty = new each run", kind: "int",
                    placeholder: "random", testid: "road-seed"})),
      profile ? h("p", {class: "field-hint"}, "A measured profile is set (advanced JSON): roughness and seed are ignored.")
        : null);
  }

  renderStations(c) {
    const stations = Array.isArray(c.stations) ? c.stations : [];
    const ident = c.identification;
    const used = new Set(ident?.stations || []);
    const accel = new Set(ident?.accelerometers || []);
    const rows = stations.map((s, i) => {
      const id = (what) => `st-${i}-${what}`;
      const cell = (what, control) => h("td", {}, control);
      const num = (key, text) => {
        const input = h("input", {id: id(key), type: "number", step: "any", inputmode: "decimal",
                                  "data-path": `stations.${i}.${key}`, "data-kind": "number",
                                  "aria-label": `${text} of station ${s.name}`, testid: `station-${i}-${key}`});
        input.value = tidy(s[key] ?? "");
        return input;
      };
      const name = h("input", {type: "text", "data-action": "station-name", "data-index": i,
                               "aria-label": `Name of station ${i + 1}`, testid: `station-${i}-name`});
      name.value = s.name ?? "";
      const check = (action, set, what) => h("input", {
        type: "checkbox", "data-action": action, "data-index": i, checked: set.has(s.name), disabled: !ident,
        "aria-label": `${what}: station ${s.name}`, testid: `station-${i}-${action === "station-use" ? "use" : "accel"}`});
      return h("tr", {"data-field-path": `stations.${i}`},
        cell("name", name), cell("x", num("x", "x (m)")), cell("y", num("y", "y (m)")),
        h("td", {class: "center"}, check("station-use", used, "Use for identification")),
        h("td", {class: "center"}, check("station-accel", accel, "Accelerometer")),
        h("td", {}, h("button", {type: "button", class: "small ghost", "data-action": "remove-station",
                                 "data-index": i, "aria-label": `Remove station ${s.name}`}, "✕")));
    });
    const table = h("table", {class: "stations", testid: "stations-table"},
      h("thead", {}, h("tr", {},
        h("th", {}, "Name"), h("th", {}, "x (m)"), h("th", {}, "y (m)"),
        h("th", {title: "Records used to identify the axle loads"}, "Identify"),
        h("th", {title: "Accelerometer, for inertia 'sensors'"}, "Accel."), h("th", {}, ""))),
      h("tbody", {}, rows));
    return this.section("Stations", "stations-section",
      h("div", {"data-field-path": "stations"},
        h("p", {class: "field-hint"}, "Points under the deck (x along the span, y across, m). Tick the records "
          + "used for identification and the accelerometers (inertia “sensors”)."),
        table),
      h("div", {"data-field-path": "identification.stations"}),
      h("div", {"data-field-path": "identification.accelerometers"}),
      h("button", {type: "button", class: "small", "data-action": "add-station", testid: "add-station"},
        "Add station"));
  }

  renderIdentification(c) {
    const ident = c.identification;
    const toggleId = uniqueId("f");
    const toggle = h("div", {class: "field check"},
      h("input", {type: "checkbox", id: toggleId, "data-action": "ident-toggle", checked: Boolean(ident),
                  testid: "ident-toggle"}),
      h("label", {for: toggleId}, "Identify the axle loads from the station records"));
    if (!ident) {
      return this.section("Identification", "identification-section", toggle,
        h("p", {class: "field-hint"}, "Off: the job only simulates the crossing."));
    }
    const reg = ident.regularization ?? "auto";
    const regMode = typeof reg === "number" ? "number" : String(reg);
    return this.section("Identification", "identification-section", toggle,
      h("div", {class: "grid"},
        this.field({path: "identification.method", text: "Method", unit: "algorithm", options: METHODS,
                    value: ident.method ?? "paper", testid: "ident-method", wide: true}),
        this.field({path: "identification.inertia", text: "Bridge inertia term", unit: "source of accelerations",
                    options: INERTIA, value: ident.inertia ?? "full", testid: "ident-inertia", wide: true}),
        this.field({path: "identification.response", text: "Response used", unit: "records",
                    options: [["deflection", "deflection"], ["strain", "strain (bottom fibre)"]],
                    value: ident.response ?? "deflection", testid: "ident-response"}),
        this.field({path: "identification.regularization", text: "Regularization", unit: "rule or weight",
                    options: REG_MODES, action: "reg-mode", value: regMode, testid: "ident-reg-mode"}),
        regMode === "number"
          ? this.field({path: "identification.regularization", text: "Weight λ", unit: "dimensionless, ≥ 0",
                        testid: "ident-reg-value"})
          : h("div", {class: "field-hint"}, "The rule picks λ from a logarithmic grid; the result reports it."),
        this.field({path: "identification.noise.level", text: "Noise level E", unit: "%", kind: "percent",
                    placeholder: "0", testid: "noise-level"}),
        this.field({path: "identification.noise.model", text: "Noise model", unit: "–",
                    options: [["std", "std: R + E·σ(R)·N(0,1)"], ["proportional", "proportional: R·(1 + E·N(0,1))"]],
                    value: getPath(ident, "noise.model") ?? "std", testid: "noise-model"}),
        this.field({path: "identification.noise.seed", text: "Noise seed", unit: "integer; empty = 1", kind: "int",
                    placeholder: "1", testid: "noise-seed"})));
  }

  renderBridge(c) {
    const b = c.bridge || {};
    const p = (key) => `bridge.${key}`;
    let fields = [];
    if (b.kind === "plate") {
      fields = [
        this.field({path: p("length"), text: "Span length", unit: "m", testid: "bridge-length"}),
        this.field({path: p("width"), text: "Width", unit: "m", testid: "bridge-width"}),
        this.field({path: p("thickness"), text: "Thickness", unit: "m", testid: "bridge-thickness"}),
        this.field({path: p("n_modes"), text: "Modes kept", unit: "count", kind: "int", placeholder: "20",
                    testid: "bridge-n-modes"}),
        this.field({path: p("mesh.nx"), text: "Mesh along span", unit: "elements", kind: "int", placeholder: "48",
                    testid: "bridge-mesh-nx"}),
        this.field({path: p("mesh.ny"), text: "Mesh across", unit: "elements", kind: "int", placeholder: "32",
                    testid: "bridge-mesh-ny"}),
      ];
    } else if (b.kind === "beam") {
      fields = [
        this.field({path: p("length"), text: "Span length", unit: "m", testid: "bridge-length"}),
        this.field({path: p("flexural_rigidity"), text: "Flexural rigidity EI", unit: "N·m²"}),
        this.field({path: p("mass_per_length"), text: "Mass per length", unit: "kg/m"}),
        this.field({path: p("n_modes"), text: "Modes kept", unit: "count", kind: "int", placeholder: "10",
                    testid: "bridge-n-modes"}),
      ];
    } else if (b.kind === "modal") {
      fields = [this.field({path: p("file"), text: "Modes file", unit: "path on the server", kind: "text", wide: true})];
    }
    const kinds = {plate: "plate: Kirchhoff thin-plate slab (finite elements)",
                   beam: "beam: simply supported Euler–Bernoulli", modal: "modal: modes from a file"};
    return this.section("Bridge", "bridge-section",
      h("p", {class: "field-hint"}, `${kinds[b.kind] || "unknown kind"}. Material, damping and supports: advanced JSON.`),
      h("div", {class: "grid", "data-field-path": "bridge"}, fields));
  }

  renderSolver(c) {
    return this.section("Solver", "solver-section",
      h("div", {class: "grid"},
        this.field({path: "solver.time_step", text: "Time step", unit: "s", placeholder: "0.001",
                    testid: "solver-time-step"}),
        this.field({path: "solver.integrator", text: "Integrator", unit: "scheme",
                    options: [["rk4", "RK4 (the paper's)"], ["newmark", "Newmark average acceleration"]],
                    value: getPath(c, "solver.integrator") ?? "rk4", testid: "solver-integrator"})));
  }
}
