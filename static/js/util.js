// Small helpers shared by the modules: DOM building, dotted paths into the case, number formatting.

/** Create an element: h("div", {class: "x", dataset: {testid: "y"}, onclick: fn}, child, "text", ...). */
export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs || {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key === "class") el.className = value;
    else if (key === "dataset") Object.assign(el.dataset, value);
    else if (key === "testid") el.dataset.testid = value;
    else if (key.startsWith("on") && typeof value === "function") el.addEventListener(key.slice(2), value);
    else if (key === "text") el.textContent = value;
    else if (value === true) el.setAttribute(key, "");
    else el.setAttribute(key, String(value));
  }
  for (const child of children.flat(Infinity)) {
    if (child === undefined || child === null || child === false) continue;
    el.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return el;
}

/** "vehicles.0.speed" -> ["vehicles", 0, "speed"] (numeric segments become indices). */
export function splitPath(path) {
  if (Array.isArray(path)) return path;
  return String(path).split(".").filter((s) => s !== "").map((s) => (/^\d+$/.test(s) ? Number(s) : s));
}

export function joinPath(parts) {
  return parts.map(String).join(".");
}

export function getPath(obj, path) {
  let node = obj;
  for (const key of splitPath(path)) {
    if (node === null || node === undefined || typeof node !== "object") return undefined;
    node = node[key];
  }
  return node;
}

/** Set a value at a dotted path, creating objects on the way; `undefined` deletes the key. */
export function setPath(obj, path, value) {
  const parts = splitPath(path);
  let node = obj;
  for (let i = 0; i < parts.length - 1; i++) {
    const key = parts[i];
    if (node[key] === null || node[key] === undefined || typeof node[key] !== "object") {
      if (value === undefined) return;  // nothing to delete
      node[key] = typeof parts[i + 1] === "number" ? [] : {};
    }
    node = node[key];
  }
  const last = parts[parts.length - 1];
  if (value === undefined) {
    if (Array.isArray(node) && typeof last === "number") node.splice(last, 1);
    else delete node[last];
  } else {
    node[last] = value;
  }
}

export const clone = (value) => (value === undefined ? undefined : JSON.parse(JSON.stringify(value)));

/** A number for a table or a label: fixed decimals, "—" when missing. */
export function fmt(value, digits = 2) {
  if (value === null || value === undefined || Number.isNaN(value)) return "—";
  if (typeof value !== "number") return String(value);
  return value.toFixed(digits);
}

/** A value for an input field without floating-point noise (0.07 * 100 -> "7"). */
export function tidy(value) {
  if (typeof value !== "number") return value ?? "";
  return String(Number(value.toPrecision(12)));
}

export function formatTime(iso) {
  if (!iso) return "—";
  const date = new Date(iso);
  if (Number.isNaN(date.getTime())) return iso;
  return date.toLocaleString(undefined, {year: "numeric", month: "short", day: "2-digit",
                                         hour: "2-digit", minute: "2-digit", second: "2-digit"});
}

let uid = 0;
export const uniqueId = (prefix = "id") => `${prefix}-${++uid}`;

/** A CSV field: a list joined by ";", quoted when it holds a comma, quote, semicolon or line break. */
export function csvCell(v) {
  if (v === null || v === undefined) return "";
  if (Array.isArray(v)) return csvCell(v.map((x) => (x === null ? "" : String(x))).join(";"));
  const s = String(v);
  return /[",\n;]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s;
}

/** CSV text of a heading row and data rows. */
export const csvLines = (head, rows) => [head.map(csvCell).join(","), ...rows.map((r) => r.map(csvCell).join(","))]
  .join("\n") + "\n";

/** Save text as a file, built in the page (no request). */
export function saveText(text, filename, type = "text/csv") {
  const url = URL.createObjectURL(new Blob([text], {type}));
  const a = h("a", {href: url, download: filename, hidden: true});
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}
