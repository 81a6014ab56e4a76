// The case form: every field of a case file, kept in step with an "advanced" JSON editor that shows
// the case the server will run (defaults filled in, from POST /api/cases/resolve). The case object is
// the single source of truth; inputs carry the dotted path of the field they edit (data-path), so an
// API error's `loc` can be pointed back at them. Allowed values, defaults and bounds come from the
// API's own schema (CaseSchema); only labels and units are written here.
import {DeckPlan} from "./deck.js";
import {factorsText, originText} from "./models.js";
import {clone, getPath, h, joinPath, setPath, splitPath, tidy, uniqueId} from "./util.js";

// Labels of the schema's values (a value the schema adds later shows as itself).
const LABELS = {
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
// Road roughness is a free value (a class name or a number): its names are documented, not an enum.
const ROUGHNESS = [
  ["smooth", "smooth (no roughness)"],
  ["good", "good: Φ(n0) = 5e-6 m³/cycle"],
  ["average", "average: Φ(n0) = 20e-6 m³/cycle"],
  ["poor", "poor: Φ(n0) = 80e-6 m³/cycle"],
  ...["A", "B", "C", "D", "E", "F", "G", "H"].map((c) => [c, `ISO 8608 class ${c}`]),
];
const PLACEMENT_KEYS = ["kind", "speed", "lateral_position", "start_position", "acceleration", "track"];
// Values a vehicle or bridge of a kind needs when the user switches to it (required, so without a schema default).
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

/** JSON with sorted keys: two cases compare equal when they hold the same values. */
export function canonical(value) {
  if (Array.isArray(value)) return `[${value.map(canonical).join(",")}]`;
  if (value && typeof value === "object") {
    return `{${Object.keys(value).sort().filter((k) => value[k] !== undefined)
      .map((k) => `${JSON.stringify(k)}:${canonical(value[k])}`).join(",")}}`;
  }
  return JSON.stringify(value ?? null);
}

export class CaseForm {
  /**
   * @param {HTMLElement} root where the form's fieldsets are drawn
   * @param {{editor: HTMLTextAreaElement, jsonError: HTMLElement, errors: HTMLElement, checks: HTMLElement,
   *          onChange: Function, resolve: Function}} opts `resolve(case)` → the API's {valid, case | errors}
   */
  constructor(root, {editor, jsonError, errors, checks, onChange, resolve}) {
    this.root = root;
    this.editor = editor;
    this.jsonErrorBox = jsonError;
    this.errorsBox = errors;
    this.checksBox = checks;
    this.onChange = onChange || (() => {});
    this.resolveCase = resolve;
    this.schema = null;
    this.case = null;
    this.resolved = null;  // the server's view of the current case (defaults filled), when valid
    this.dirty = false;  // edited since it was loaded (a preset, a job, the URL)
    this.jsonError = null;
    this.stashedIdentification = null;
    this.modesFiles = [];
    this.modelFiles = null;  // the saved calibrated model files (GET /api/models); null: not listed
    this.resolveToken = 0;
    this.deck = new DeckPlan({
      onAdd: (x, y) => this.addStation(x, y),
      onMove: (i, x, y) => this.moveStation(i, x, y),
    });
    root.addEventListener("input", (e) => this.onEvent(e));
    root.addEventListener("change", (e) => this.onEvent(e));
    root.addEventListener("click", (e) => this.onClick(e));
    editor.addEventListener("input", () => this.onEditorInput());
    editor.addEventListener("blur", () => { if (!this.jsonError && this.resolved) this.writeJson(); });
    this.render();
  }

  // ---------------------------------------------------------------------------------------------
  // Public
  setSchema(schema) {
    this.schema = schema;
    this.render();
  }

  setModesFiles(files) {
    this.modesFiles = files || [];
    if (this.case?.bridge?.kind === "modal") this.render();
    this.deck.update(this.case, this.deckExtent());
  }

  /** The saved calibrated model files: offered by the model-file field, which says when its name is not one. */
  setModelFiles(files) {
    this.modelFiles = files;
    this.updateModelFile();
  }

  setCase(caseFile, {dirty = false} = {}) {
    this.case = clone(caseFile);
    this.stashedIdentification = null;
    this.dirty = dirty;
    this.render();
    this.writeJson();
    this.clearErrors();
    this.emit();
  }

  /** A copy of the current case, or null. */
  getCase() {
    return this.case ? clone(this.case) : null;
  }

  stationNames() {
    return (this.case?.stations || []).map((s) => s.name);
  }

  /** Deck length and width (m) the case states, or an uploaded modes file's; null when unknown. */
  deckExtent() {
    const b = this.case?.bridge;
    if (!b) return null;
    if (b.kind === "modal") {
      const f = this.modesFiles.find((m) => m.name === b.file);
      return f && typeof f.length === "number" ? {length: f.length, width: f.width || 0, beam: !f.width} : null;
    }
    if (typeof b.length !== "number") return null;
    return b.kind === "beam" ? {length: b.length, width: 0, beam: true}
      : {length: b.length, width: typeof b.width === "number" ? b.width : 0, beam: false};
  }

  /** Show the API's 422 messages, in a list next to the form (each linking to its field) and under the fields. */
  showErrors(fieldErrors, fallbackText, box = this.errorsBox, title = "The API refused the case; nothing was run:") {
    if (box === this.errorsBox) this.clearErrors();
    const items = [];
    for (const err of fieldErrors) {
      const path = this.normalizeLoc(err.loc || []);
      const where = path.length ? joinPath(path) : "case";
      const control = box === this.errorsBox ? this.attachInline(path, err.msg) : this.findControl(path);
      const text = control?.id
        ? h("a", {href: `#${control.id}`, testid: "error-link",
                  onclick: (e) => { e.preventDefault(); this.focusControl(control); }}, where)
        : where;
      items.push(h("li", {testid: box === this.errorsBox ? "form-error" : "check-error"}, text, `: ${err.msg}`));
    }
    if (!items.length && fallbackText) items.push(h("li", {testid: "form-error"}, fallbackText));
    if (!items.length) {
      box.hidden = true;
      return;
    }
    box.replaceChildren(h("p", {class: "errors-title"}, title), h("ul", {}, items));
    box.hidden = false;
  }

  focusControl(control) {
    // Open whichever <details> hides it, then bring it into view with the keyboard on it.
    for (let el = control.parentElement; el; el = el.parentElement) if (el.tagName === "DETAILS") el.open = true;
    control.scrollIntoView({block: "center"});
    control.focus();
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
    const shown = this.resolved && canonical(this.resolved.source) === canonical(this.case) ? this.resolved.case : this.case;
    this.editor.value = shown ? JSON.stringify(shown, null, 2) : "";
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
    this.dirty = true;
    this.render();
    this.emit();
  }

  /** The case changed: tell the page, and ask the server what it would run (defaults, errors). */
  emit() {
    this.deck.update(this.case, this.deckExtent());
    this.updateModelFile();
    this.onChange(this.case);
    this.scheduleResolve();
  }

  scheduleResolve() {
    clearTimeout(this.resolveTimer);
    if (!this.case || !this.resolveCase) return;
    const token = ++this.resolveToken;
    this.resolveTimer = setTimeout(async () => {
      const source = clone(this.case);
      let answer;
      try {
        answer = await this.resolveCase(source);
      } catch {
        return;  // the server is away: the form still works, the run will say why
      }
      if (token !== this.resolveToken) return;  // the case moved on meanwhile
      if (answer.valid) {
        this.resolved = {source, case: answer.case};
        if (document.activeElement !== this.editor && !this.jsonError) this.writeJson();
        this.showErrors([], null, this.checksBox);
      } else {
        this.resolved = null;
        this.showErrors(answer.errors || [], null, this.checksBox, "Before you run: the server would refuse this case:");
      }
      this.onResolved?.(this.resolved);
    }, 200);
  }

  changed({rerender = false} = {}) {
    this.dirty = true;
    if (rerender) this.render();
    this.writeJson();
    this.emit();
  }

  onEvent(event) {
    const input = event.target;
    if (!(input instanceof HTMLInputElement || input instanceof HTMLSelectElement)) return;
    if (input.type === "file") return;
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

  /** A rigid-body vehicle's per-axle lists, filled from the schema's defaults where the case has none. */
  materialiseAxles(i) {
    const v = this.case.vehicles[i];
    const keys = PER_AXLE.map(([k]) => k).concat(v.kind === "truck" ? ["axle_spacings"] : []);
    for (const key of keys) {
      if (!Array.isArray(v[key])) v[key] = clone(this.schema?.defaultOf(`vehicles.${i}.${key}`, this.case) ?? []);
    }
    return v;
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
    } else if (action === "bridge-kind") {
      c.bridge = this.bridgeOfKind(input.value, c.bridge);
      this.changed({rerender: true});
    } else if (action === "axle-cell") {
      this.materialiseAxles(index);
      setPath(c, input.dataset.cell, readValue(input));
      this.changed();
    } else if (action === "set-rerender") {
      setPath(c, input.dataset.cell, readValue(input));
      this.changed({rerender: true});
    } else if (action === "model-toggle") {
      if (input.checked) c.identification.model = {stiffness_factor: 1.0};
      else delete c.identification.model;
      this.changed({rerender: true});
    } else if (action === "patch-toggle") {
      // Unticked: the key is removed, so the server fills in its default patch.
      setPath(c, input.dataset.cell, input.checked ? null : undefined);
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

  /** A bridge of another kind, keeping the deck's size and material where they carry over. */
  bridgeOfKind(kind, old = {}) {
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
      next = {kind, file: this.modesFiles.find((m) => !m.error)?.name || ""};
    }
    if (typeof damping === "number") next.damping_ratio = damping;
    return next;
  }

  addStation(x, y) {
    const c = this.case;
    if (!c) return;
    c.stations = c.stations || [];
    const names = new Set(c.stations.map((s) => s.name));
    let n = c.stations.length + 1;
    while (names.has(`P${n}`)) n++;
    c.stations.push({name: `P${n}`, x, y});
    this.changed({rerender: true});
  }

  moveStation(i, x, y) {
    const st = this.case?.stations?.[i];
    if (!st) return;
    st.x = x;
    st.y = y;
    this.changed({rerender: true});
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
    } else if (action === "add-axle") {
      const v = this.materialiseAxles(index);
      v.axle_spacings.push(v.axle_spacings[v.axle_spacings.length - 1] ?? 1.3);
      for (const [key] of PER_AXLE) v[key].push(v[key][v[key].length - 1]);
    } else if (action === "remove-axle") {
      const v = this.materialiseAxles(index);
      const axle = Number(button.dataset.axle);
      if (v.axle_spacings.length < 2) return;
      v.axle_spacings.splice(Math.max(0, axle - 1), 1);
      for (const [key] of PER_AXLE) v[key].splice(axle, 1);
      const total = v.axle_spacings.reduce((a, b) => a + b, 0);
      if (typeof v.cg_from_front === "number" && v.cg_from_front > total) v.cg_from_front = Number((total / 2).toPrecision(6));
    } else if (action === "add-station") {
      const ext = this.deckExtent();
      this.addStation(ext ? ext.length / 2 : 0, ext ? ext.width / 2 : 0);
      event.preventDefault();
      return;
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
  findField(path) {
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
    return best;
  }

  findControl(path) {
    const best = this.findField(path);
    if (!best) return null;
    return best.matches("input, select") ? best : best.querySelector("input, select, textarea, button");
  }

  attachInline(path, message) {
    const best = this.findField(path);
    if (!best) return null;
    const slot = h("div", {class: "field-error api", role: "alert"}, message);
    if (best.tagName === "TR") best.cells[0].append(slot);
    else best.append(slot);
    const control = best.matches("input, select") ? best : best.querySelector(":scope > input, :scope > select")
      || best.querySelector("input, select");
    if (control) control.setAttribute("aria-invalid", "true");
    return control;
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
    const focused = document.activeElement;
    const focusKey = focused && this.root.contains(focused) ? focused.dataset.testid : null;
    this.root.replaceChildren(
      this.renderVehicles(c),
      this.renderRoad(c),
      this.renderStations(c),
      this.renderIdentification(c),
      this.renderBridge(c),
      this.renderSolver(c),
    );
    this.updateModelFile();
    if (focusKey) this.root.querySelector(`[data-testid="${focusKey}"]`)?.focus();
  }

  /** [[value, label]] of a choice: the schema's values, this file's labels. */
  options(path, labelKey = path) {
    const values = this.schema ? this.schema.choices(path, this.case) : Object.keys(LABELS[labelKey] || {});
    // Identification strategies describe themselves in the schema (x-strategies): a new one needs no label here.
    const described = Object.fromEntries((this.schema?.at(path, this.case)?.["x-strategies"] || [])
      .map((d) => [d.name, `${d.name}: ${d.summary}`]));
    return values.map((v) => [v, LABELS[labelKey]?.[v] ?? described[v] ?? String(v)]);
  }

  /** A tyre contact patch (length × width, m) or point loads (null), at `path`. */
  patchFields(path, testid) {
    const value = getPath(this.case, path);
    const points = value === null;
    const id = uniqueId("f");
    return [
      h("div", {class: "field check wide", "data-field-path": path},
        h("input", {type: "checkbox", id, "data-action": "patch-toggle", "data-cell": path, checked: points,
                    testid: `${testid}-points`}),
        h("label", {for: id}, "Point loads (no tyre contact patch)")),
      points ? null : this.field({path: `${path}.length`, text: "Contact patch length", unit: "m, along travel",
                                  testid: `${testid}-length`}),
      points ? null : this.field({path: `${path}.width`, text: "Contact patch width", unit: "m, across",
                                  testid: `${testid}-width`}),
    ];
  }

  field({path, text, unit, kind = "number", placeholder, required, options, testid, action, index, hint,
         value, wide, describe, rerender, list}) {
    const id = uniqueId("f");
    if (rerender) action = "set-rerender";  // a choice that changes which fields are shown
    const current = value !== undefined ? value : getPath(this.case, path);
    const def = this.schema?.defaultOf(path, this.case);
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
      const bounds = numeric && kind !== "percent" && this.schema ? this.schema.bounds(path, this.case) : {};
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
    const title = describe !== false ? this.schema?.description(path, this.case) : "";
    if (title) control.title = title;
    return h("div", {class: `field${wide ? " wide" : ""}`, "data-field-path": path},
      h("label", {for: id}, label(text, unit)), control, hint ? h("div", {class: "field-hint"}, hint) : null);
  }

  section(title, testid, ...children) {
    return h("fieldset", {class: "section", testid}, h("legend", {}, title), ...children);
  }

  renderVehicles(c) {
    const vehicles = Array.isArray(c.vehicles) ? c.vehicles : [];
    const kindOptions = this.schema
      ? this.schema.kinds("vehicles.0", c).map((k) => [k, LABELS["vehicles.kind"][k] ?? k])
      : Object.entries(LABELS["vehicles.kind"]);
    const cards = vehicles.map((v, i) => {
      const kind = v.kind;
      const p = (key) => `vehicles.${i}.${key}`;
      const kindFields = (KIND_FIELDS[kind] || []).map(([key, text, unit]) =>
        this.field({path: p(key), text, unit, required: !this.schema?.at(p(key), c)?.default && kind !== "quarter_car",
                    testid: `vehicle-${i}-${key}`}));
      return h("div", {class: "card vehicle", testid: `vehicle-${i}`, "data-field-path": `vehicles.${i}`},
        h("div", {class: "card-head"},
          h("h3", {}, `Vehicle ${i + 1}`),
          h("button", {type: "button", class: "small ghost", "data-action": "remove-vehicle", "data-index": i,
                       testid: `remove-vehicle-${i}`, disabled: vehicles.length <= 1,
                       title: "A case needs at least one vehicle"}, "Remove")),
        h("div", {class: "grid"},
          this.field({path: p("kind"), text: "Kind", options: kindOptions, action: "vehicle-kind", index: i,
                      value: kind, testid: `vehicle-${i}-kind`, wide: true, describe: false}),
          this.field({path: p("speed"), text: "Speed", unit: "m/s", required: true, testid: `vehicle-${i}-speed`}),
          this.field({path: p("lateral_position"), text: "Lateral position y", unit: "m",
                      testid: `vehicle-${i}-lateral`}),
          this.field({path: p("start_position"), text: "Start position x of front axle", unit: "m",
                      testid: `vehicle-${i}-start`, hint: "negative: starts on the approach"}),
          this.field({path: p("acceleration"), text: "Acceleration", unit: "m/s²", testid: `vehicle-${i}-acceleration`}),
          this.field({path: p("track"), text: "Wheel track", unit: "m; empty = one wheel on the centre line",
                      testid: `vehicle-${i}-track`}),
          ...kindFields),
        kind === "truck" || kind === "half_car" ? this.renderAxles(v, i) : null);
    });
    return this.section("Vehicles", "vehicles-section", ...cards,
      h("button", {type: "button", class: "small", "data-action": "add-vehicle", testid: "add-vehicle"},
        "Add vehicle"));
  }

  renderAxles(v, i) {
    const d = (key) => (Array.isArray(v[key]) ? v[key] : this.schema?.defaultOf(`vehicles.${i}.${key}`, this.case) || []);
    const truck = v.kind === "truck";
    const spacings = truck ? d("axle_spacings") : [v.axle_spacing ?? this.schema?.defaultOf(`vehicles.${i}.axle_spacing`, this.case)];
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
                    placeholder: "random", testid: "road-seed"}),
        this.field({path: "road.tracks", text: "Wheel paths", options: this.options("road.tracks"),
                    value: getPath(c, "road.tracks") ?? this.schema?.defaultOf("road.tracks", c), testid: "road-tracks"}),
        this.field({path: "road.n_min", text: "Lowest spatial frequency", unit: "cycle/m", testid: "road-n-min"}),
        this.field({path: "road.n_max", text: "Highest spatial frequency", unit: "cycle/m", testid: "road-n-max"})),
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
      const cell = (control) => h("td", {}, control);
      const num = (key, text) => {
        const input = h("input", {id: id(key), type: "number", step: "any", inputmode: "decimal",
                                  "data-path": `stations.${i}.${key}`, "data-kind": "number",
                                  "aria-label": `${text} of station ${s.name}`, testid: `station-${i}-${key}`});
        input.value = tidy(s[key] ?? "");
        return input;
      };
      const name = h("input", {type: "text", "data-action": "station-name", "data-index": i, id: id("name"),
                               "aria-label": `Name of station ${i + 1}`, testid: `station-${i}-name`});
      name.value = s.name ?? "";
      const check = (action, set, what) => h("input", {
        type: "checkbox", "data-action": action, "data-index": i, checked: set.has(s.name), disabled: !ident,
        "aria-label": `${what}: station ${s.name}`, testid: `station-${i}-${action === "station-use" ? "use" : "accel"}`});
      return h("tr", {"data-field-path": `stations.${i}`},
        cell(name), cell(num("x", "x (m)")), cell(num("y", "y (m)")),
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
    return this.section("Deck and stations", "stations-section",
      this.deck.element,
      h("div", {"data-field-path": "stations"},
        h("p", {class: "field-hint"}, "Points under the deck (x along the span, y across, m). Click the plan to add "
          + "one, drag one to move it. Tick the records used for identification and the accelerometers "
          + "(inertia “sensors”)."),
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
    const ip = (key) => `identification.${key}`;
    const value = (key) => getPath(ident, key) ?? this.schema?.defaultOf(ip(key), c);
    const damping = getPath(ident, "include_damping");
    return this.section("Identification", "identification-section", toggle,
      h("div", {class: "grid"},
        this.field({path: ip("method"), text: "Method", unit: "algorithm", options: this.options(ip("method")),
                    value: value("method"), testid: "ident-method", wide: true, rerender: true}),
        ident.method === "moses"
          ? h("p", {class: "field-hint wide"}, "Moses fits one static weight per axle to the records net of the "
              + "bridge-inertia term chosen below (“none” is conventional B-WIM).") : null,
        this.field({path: ip("inertia"), text: "Bridge inertia term", unit: "source of accelerations",
                    options: this.options(ip("inertia")), value: value("inertia"), testid: "ident-inertia", wide: true}),
        this.field({path: ip("response"), text: "Response used", unit: "records",
                    options: this.options(ip("response")), value: value("response"), testid: "ident-response"}),
        this.field({path: ip("influence"), text: "Influence surfaces", unit: "from",
                    options: this.options(ip("influence")), value: value("influence"), testid: "ident-influence"}),
        this.field({path: ip("regularization"), text: "Regularization", unit: "rule or weight",
                    options: [...this.options(ip("regularization")), ["number", "fixed weight λ"]],
                    action: "reg-mode", value: regMode, testid: "ident-reg-mode"}),
        regMode === "number"
          ? this.field({path: ip("regularization"), text: "Weight λ", unit: "dimensionless, ≥ 0",
                        testid: "ident-reg-value"})
          : h("div", {class: "field-hint"}, "The rule picks λ from a logarithmic grid; the result reports it."),
        this.field({path: ip("noise.level"), text: "Noise level E", unit: "%", kind: "percent",
                    placeholder: "0", testid: "noise-level"}),
        this.field({path: ip("noise.model"), text: "Noise model", unit: "–", options: this.options(ip("noise.model")),
                    value: value("noise.model"), testid: "noise-model"}),
        this.field({path: ip("noise.seed"), text: "Noise seed", unit: "integer; empty = 1", kind: "int",
                    placeholder: "1", testid: "noise-seed"}),
        this.field({path: ip("trim_fraction"), text: "Trimmed ends", unit: "% of span each", kind: "percent",
                    testid: "ident-trim"}),
        this.field({path: ip("include_damping"), text: "Subtract damping forces", kind: "tristate",
                    options: [["", "method's default"], ["true", "yes"], ["false", "no"]],
                    value: damping === undefined || damping === null ? "" : String(damping), testid: "ident-damping"}),
        ...(this.schema?.at(ip("contact_patch"), c) ? this.patchFields(ip("contact_patch"), "ident-patch") : [])),
      this.schema?.at(ip("model"), c) ? this.renderIdentModel(c) : null,
      this.schema?.at(ip("kinematics"), c) ? this.renderKinematics(c) : null);
  }

  /** The model the identification uses, when it is not the simulating bridge (model error, calibration). */
  renderIdentModel(c) {
    const mp = (key) => `identification.model.${key}`;
    const model = c.identification.model;
    const id = uniqueId("f");
    const toggle = h("div", {class: "field check wide", "data-field-path": "identification.model"},
      h("input", {type: "checkbox", id, "data-action": "model-toggle", checked: Boolean(model), testid: "ident-model-toggle"}),
      h("label", {for: id}, "The identification's model differs from the simulated bridge (model error, calibration)"));
    if (!model) return h("div", {class: "grid subgrid", testid: "ident-model"}, toggle);
    return h("div", {class: "grid subgrid", testid: "ident-model"}, toggle,
      this.field({path: mp("stiffness_factor"), text: "Stiffness factor", unit: "model / bridge", testid: "model-stiffness"}),
      this.field({path: mp("mass_factor"), text: "Mass factor", unit: "model / bridge", testid: "model-mass"}),
      this.field({path: mp("damping_ratio"), text: "Model damping", unit: "% of critical", kind: "percent",
                  testid: "model-damping"}),
      this.field({path: mp("n_modes"), text: "Model modes", unit: "count", kind: "int", testid: "model-n-modes"}),
      this.field({path: mp("mesh.nx"), text: "Model mesh along span", unit: "elements", kind: "int", testid: "model-mesh-nx"}),
      this.field({path: mp("mesh.ny"), text: "Model mesh across", unit: "elements", kind: "int", testid: "model-mesh-ny"}),
      this.modelFileField(mp("file")),
      this.field({path: mp("use"), text: "Use the file's", options: this.options(mp("use")),
                  value: getPath(c, mp("use")) ?? this.schema?.defaultOf(mp("use"), c), testid: "model-use"}),
      h("p", {class: "field-hint wide"}, "Another bridge for the model, and calibration trucks: advanced JSON editor."));
  }

  /** The calibrated model file: free text (an operator's file), offering the saved ones, saying what it names. */
  modelFileField(path) {
    const listId = uniqueId("saved-models");
    const field = this.field({path, text: "Calibrated model file", unit: "on the server; alone", kind: "text",
                              testid: "model-file", wide: true, list: listId,
                              placeholder: "a saved model's name (pick from the list)"});
    const noteId = uniqueId("f");
    const note = h("p", {id: noteId, class: "field-hint", testid: "model-file-note", role: "status"});
    field.querySelector("input").setAttribute("aria-describedby", noteId);
    field.append(h("datalist", {id: listId, testid: "model-file-options"}), note);
    return field;
  }

  /** Refresh the model-file field's offered names and its note from the listing and the case. */
  updateModelFile() {
    const options = this.root.querySelector('[data-testid="model-file-options"]');
    const note = this.root.querySelector('[data-testid="model-file-note"]');
    if (!options || !note) return;
    const usable = (this.modelFiles || []).filter((f) => !f.error);
    if (options.filesShown !== this.modelFiles) {  // (the case changes far more often than the listing)
      options.filesShown = this.modelFiles;
      options.replaceChildren(...usable.map((f) => h("option", {value: f.name,
        label: [factorsText(f.factors), f.job ? `calibration ${f.job.slice(0, 8)}` : ""].filter(Boolean).join(" · ")})));
    }
    const name = getPath(this.case, "identification.model.file");
    const file = (this.modelFiles || []).find((f) => f.name === name);
    let text = "";
    let state = "";
    if (this.modelFiles === null) {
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

  /** Where the identification's axle paths come from: exact, or axle detectors. */
  renderKinematics(c) {
    const kp = (key) => `identification.kinematics.${key}`;
    const source = getPath(c, kp("source")) ?? this.schema?.defaultOf(kp("source"), c);
    return h("div", {class: "grid subgrid", testid: "ident-kinematics"},
      this.field({path: kp("source"), text: "Axle paths from", options: this.options(kp("source")), value: source,
                  testid: "kinematics-source", wide: true, rerender: true}),
      source === "exact" ? null : [
        this.field({path: kp("positions"), text: "Detector positions", unit: "m, comma-separated", kind: "list",
                    testid: "kinematics-positions", wide: true}),
        this.field({path: kp("resolution"), text: "Hit time resolution", unit: "s", testid: "kinematics-resolution"}),
        this.field({path: kp("jitter"), text: "Timing jitter", unit: "s, std", testid: "kinematics-jitter"}),
        this.field({path: kp("seed"), text: "Jitter seed", unit: "integer", kind: "int", testid: "kinematics-seed"})]);
  }

  renderBridge(c) {
    const b = c.bridge || {};
    const p = (key) => `bridge.${key}`;
    const common = [
      this.field({path: p("damping_ratio"), text: "Damping ratio", unit: "% of critical", kind: "percent",
                  testid: "bridge-damping"}),
      this.field({path: p("n_modes"), text: "Modes kept", unit: "count", kind: "int", testid: "bridge-n-modes"}),
    ];
    let fields = [];
    if (b.kind === "plate") {
      fields = [
        this.field({path: p("length"), text: "Span length", unit: "m", testid: "bridge-length"}),
        this.field({path: p("width"), text: "Width", unit: "m", testid: "bridge-width"}),
        this.field({path: p("thickness"), text: "Thickness", unit: "m", testid: "bridge-thickness"}),
        this.field({path: p("density"), text: "Density", unit: "kg/m³", testid: "bridge-density"}),
        this.field({path: p("elastic_modulus"), text: "Young's modulus E", unit: "Pa", testid: "bridge-modulus"}),
        this.field({path: p("poisson_ratio"), text: "Poisson's ratio", unit: "–", testid: "bridge-poisson"}),
        this.field({path: p("supports"), text: "Supports", options: this.options(p("supports")),
                    value: b.supports ?? this.schema?.defaultOf(p("supports"), c), testid: "bridge-supports", wide: true}),
        ...common,
        this.field({path: p("mesh.nx"), text: "Mesh along span", unit: "elements", kind: "int", testid: "bridge-mesh-nx"}),
        this.field({path: p("mesh.ny"), text: "Mesh across", unit: "elements", kind: "int", testid: "bridge-mesh-ny"}),
      ];
    } else if (b.kind === "beam") {
      fields = [
        this.field({path: p("length"), text: "Span length", unit: "m", testid: "bridge-length"}),
        this.field({path: p("flexural_rigidity"), text: "Flexural rigidity EI", unit: "N·m²", testid: "bridge-ei"}),
        this.field({path: p("mass_per_length"), text: "Mass per length", unit: "kg/m", testid: "bridge-mu"}),
        this.field({path: p("bottom_fibre_distance"), text: "Bottom fibre distance", unit: "m; for strain",
                    testid: "bridge-fibre"}),
        ...common,
      ];
    } else if (b.kind === "modal") {
      const files = this.modesFiles.filter((m) => !m.error);
      const opts = files.map((m) => [m.name, `${m.name}: ${tidy(m.length)} m × ${tidy(m.width)} m, ${m.n_modes} modes`]);
      if (b.file && !files.some((m) => m.name === b.file)) opts.unshift([b.file, `${b.file} (not among the uploaded files)`]);
      if (!opts.length) opts.push(["", "— upload a modes file below —"]);
      fields = [
        this.field({path: p("file"), text: "Modes file", unit: "uploaded to the server", options: opts, value: b.file ?? "",
                    testid: "bridge-file", wide: true}),
        ...common,
      ];
    }
    const kinds = this.schema ? this.schema.kinds("bridge", c) : Object.keys(LABELS["bridge.kind"]);
    return this.section("Bridge", "bridge-section",
      h("div", {class: "grid", "data-field-path": "bridge"},
        this.field({path: p("kind"), text: "Model", options: kinds.map((k) => [k, LABELS["bridge.kind"][k] ?? k]),
                    action: "bridge-kind", value: b.kind, testid: "bridge-kind", wide: true, describe: false}),
        fields));
  }

  renderSolver(c) {
    const sp = (key) => `solver.${key}`;
    const value = (key) => getPath(c, sp(key)) ?? this.schema?.defaultOf(sp(key), c);
    return this.section("Solver", "solver-section",
      h("div", {class: "grid"},
        this.field({path: sp("time_step"), text: "Time step", unit: "s", testid: "solver-time-step"}),
        this.field({path: sp("integrator"), text: "Integrator", unit: "scheme", options: this.options(sp("integrator")),
                    value: value("integrator"), testid: "solver-integrator"}),
        this.field({path: sp("free_vibration_time"), text: "Free vibration after exit", unit: "s",
                    testid: "solver-free-vibration"}),
        this.field({path: sp("strain_formula"), text: "Strain formula", options: this.options(sp("strain_formula")),
                    value: value("strain_formula"), testid: "solver-strain-formula"}),
        this.field({path: sp("loss_of_contact"), text: "Release a wheel that would pull on the road", kind: "checkbox",
                    testid: "solver-loss-of-contact"}),
        this.field({path: sp("static_correction"), text: "Static correction for truncated modes", kind: "checkbox",
                    testid: "solver-static-correction"}),
        ...(this.schema?.at(sp("contact_patch"), c) ? this.patchFields(sp("contact_patch"), "solver-patch") : [])));
  }
}
