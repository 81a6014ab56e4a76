// The case form: every field of a case file, kept in step with an "advanced" JSON editor that shows
// the case the server will run (defaults filled in, from POST /api/cases/resolve). The case object is
// the single source of truth; inputs carry the dotted path of the field they edit (data-path), so an
// API error's `loc` can be pointed back at them. This module is the form's shell: its state (the case,
// the server's resolved view of it, the schema, the uploaded modes files and saved model files), the
// JSON editor, the debounced resolve, the page's public methods, and the dispatch of every input's
// and button's data-action to the part of the case that handles it. Each part draws its section and
// handles its actions in a module of case-form/: vehicles.js (the vehicles and their axle tables),
// road-solver.js, stations.js (the deck plan and the stations table), identification.js,
// ident-field.js (the identification's own model, calibrated model file and axle detectors) and
// bridge.js; fields.js holds the field builder and labels they share, errors.js the display of the
// API's messages. Allowed values, defaults and bounds come from the API's own schema (CaseSchema);
// only labels and units are written in these modules.
import {DeckPlan} from "./deck.js";
import {BRIDGE_ACTIONS, deckExtent, renderBridge} from "./case-form/bridge.js";
import {clearErrors, showErrors, showMessage, showWarnings} from "./case-form/errors.js";
import {FIELD_ACTIONS, readValue} from "./case-form/fields.js";
import {IDENT_FIELD_ACTIONS, updateModelFile} from "./case-form/ident-field.js";
import {IDENTIFICATION_ACTIONS, renderIdentification} from "./case-form/identification.js";
import {renderRoad, renderSolver, ROAD_ACTIONS} from "./case-form/road-solver.js";
import {addStation, moveStation, renderStations, STATION_ACTIONS, STATION_CLICKS} from "./case-form/stations.js";
import {renderVehicles, VEHICLE_ACTIONS, VEHICLE_CLICKS} from "./case-form/vehicles.js";
import {clone, h, setPath} from "./util.js";

// What each data-action does: an input's (select, checkbox, typed field) handler(form, input, index) applies
// its change; a button's handler(form, button, index, event) returns false when the form needs nothing more,
// else the form is redrawn.
const ACTIONS = {...FIELD_ACTIONS, ...VEHICLE_ACTIONS, ...BRIDGE_ACTIONS, ...ROAD_ACTIONS, ...STATION_ACTIONS,
                 ...IDENTIFICATION_ACTIONS, ...IDENT_FIELD_ACTIONS};
const CLICKS = {...VEHICLE_CLICKS, ...STATION_CLICKS};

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
   *          onChange: Function, resolve: Function}} opts `resolve(case)` → the API's {valid, case, warnings | errors}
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
      onAdd: (x, y) => addStation(this, x, y),
      onMove: (i, x, y) => moveStation(this, i, x, y),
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
    updateModelFile(this);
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
    return deckExtent(this);
  }

  /** Show the API's 422 messages, in a list next to the form (each linking to its field) and under the fields. */
  showErrors(fieldErrors, fallbackText, box = this.errorsBox, title = "The API refused the case; nothing was run:") {
    showErrors(this, fieldErrors, fallbackText, box, title);
  }

  /** A message from the page in the errors box (replacing any errors). */
  showMessage(text) {
    showMessage(this, text);
  }

  /** Empty the errors box and the messages under the fields. */
  clearErrors() {
    clearErrors(this);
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
    updateModelFile(this);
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
        showWarnings(this, answer.warnings || [], this.checksBox);  // e.g. a sensor layout that works poorly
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

  onAction(action, input) {
    ACTIONS[action]?.(this, input, Number(input.dataset.index));
  }

  onClick(event) {
    const button = event.target.closest("button[data-action]");
    if (!button || !this.case) return;
    const handler = CLICKS[button.dataset.action];
    if (!handler) return;
    if (handler(this, button, Number(button.dataset.index), event) === false) return;
    event.preventDefault();
    this.changed({rerender: true});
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
      renderVehicles(this, c),
      renderRoad(this, c),
      renderStations(this, c),
      renderIdentification(this, c),
      renderBridge(this, c),
      renderSolver(this, c),
    );
    updateModelFile(this);
    if (focusKey) this.root.querySelector(`[data-testid="${focusKey}"]`)?.focus();
  }
}
