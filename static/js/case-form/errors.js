// The case form's error display: the API's 422 messages (from a refused run, or from the "Before you
// run" check of POST /api/cases/resolve) listed in a box beside the form, each linking to the field it
// names, and, for a refused run, written under that field too (marked aria-invalid). An error's `loc`
// is turned back into a dotted case path (dropping "body" and pydantic's union tags) and matched to
// the innermost element whose data-field-path is a prefix of it. Each function takes the CaseForm as
// `form`; the form's showErrors, showMessage and clearErrors call these. The check's warnings (a case the
// server would run, with a sensor layout that works poorly) go to the same checks box (showWarnings).
import {h, joinPath, splitPath} from "../util.js";

/** Show `fieldErrors` in `box`: the form's errors box (then also under the fields) or its checks box. */
export function showErrors(form, fieldErrors, fallbackText, box, title) {
  if (box === form.errorsBox) clearErrors(form);
  const items = [];
  for (const err of fieldErrors) {
    const path = normalizeLoc(form, err.loc || []);
    const where = path.length ? joinPath(path) : "case";
    const control = box === form.errorsBox ? attachInline(form, path, err.msg) : findControl(form, path);
    const text = control?.id
      ? h("a", {href: `#${control.id}`, testid: "error-link",
                onclick: (e) => { e.preventDefault(); focusControl(control); }}, where)
      : where;
    items.push(h("li", {testid: box === form.errorsBox ? "form-error" : "check-error"}, text, `: ${err.msg}`));
  }
  if (!items.length && fallbackText) items.push(h("li", {testid: "form-error"}, fallbackText));
  if (!items.length) {
    box.hidden = true;
    return;
  }
  box.replaceChildren(h("p", {class: "errors-title"}, title), h("ul", {}, items));
  box.hidden = false;
}

/**
 * The server's warnings on a case it would run (the sensor layout checked before the run: modes the
 * accelerometers cannot tell apart, and where to put or move one), in the checks box; hidden when none.
 */
export function showWarnings(form, warnings, box) {
  if (!warnings.length) {
    box.hidden = true;
    return;
  }
  const items = warnings.map((text) => h("li", {testid: "check-warning"}, text));
  box.replaceChildren(h("p", {class: "errors-title"}, "Before you run: the server would run this case, but warns:"),
    h("ul", {}, items));
  box.hidden = false;
}

/** Open whichever <details> hides a control, then bring it into view with the keyboard on it. */
export function focusControl(control) {
  for (let el = control.parentElement; el; el = el.parentElement) if (el.tagName === "DETAILS") el.open = true;
  control.scrollIntoView({block: "center"});
  control.focus();
}

/** A message from the page (not an API error) in the errors box, replacing any errors. */
export function showMessage(form, text) {
  clearErrors(form);
  form.errorsBox.replaceChildren(h("p", {class: "errors-title"}, text));
  form.errorsBox.hidden = false;
}

/** Empty the errors box and remove the messages and marks under the fields. */
export function clearErrors(form) {
  form.errorsBox.replaceChildren();
  form.errorsBox.hidden = true;
  for (const el of form.root.querySelectorAll(".field-error.api")) el.remove();
  for (const el of form.root.querySelectorAll("[aria-invalid]")) el.removeAttribute("aria-invalid");
}

/** API `loc` → the case path: drop "body" and pydantic's union tags ("vehicles.0.sdof.speed"). */
export function normalizeLoc(form, loc) {
  const parts = loc[0] === "body" ? loc.slice(1) : loc.slice();
  const out = [];
  let node = form.case;
  for (const seg of parts) {
    const isObject = node && typeof node === "object" && !Array.isArray(node);
    if (isObject && node.kind === seg && !(seg in node)) continue;
    out.push(seg);
    node = node && typeof node === "object" ? node[seg] : undefined;
  }
  return out;
}

/** The innermost element whose data-field-path leads to `path` (an array of segments), or null. */
export function findField(form, path) {
  let best = null;
  let bestLength = -1;
  for (const el of form.root.querySelectorAll("[data-field-path]")) {
    const target = splitPath(el.dataset.fieldPath).map(String);
    if (target.length > path.length || target.length <= bestLength) continue;
    if (target.every((seg, i) => seg === String(path[i]))) {
      best = el;
      bestLength = target.length;
    }
  }
  return best;
}

/** The control of the field at `path`, or null. */
export function findControl(form, path) {
  const best = findField(form, path);
  if (!best) return null;
  return best.matches("input, select") ? best : best.querySelector("input, select, textarea, button");
}

/** Write `message` under the field at `path` and mark its control invalid; returns that control. */
export function attachInline(form, path, message) {
  const best = findField(form, path);
  if (!best) return null;
  const slot = h("div", {class: "field-error api", role: "alert"}, message);
  if (best.tagName === "TR") best.cells[0].append(slot);
  else best.append(slot);
  const control = best.matches("input, select") ? best : best.querySelector(":scope > input, :scope > select")
    || best.querySelector("input, select");
  if (control) control.setAttribute("aria-invalid", "true");
  return control;
}
