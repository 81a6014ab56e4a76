// The case form's deck and stations: the deck plan (deck.js's DeckPlan, where a click adds a station
// and a drag moves one) above a table of the stations (name, x, y, and two ticks: the records used for
// the identification and the accelerometers for its "sensors" inertia). Renaming a station renames it
// in the identification's lists, removing one takes it out of them, and the ticks keep the lists in
// the case's station order (and the row's accessible names follow the new name). A new station is called
// P<n>, the first free n from the station count + 1, and lands on a free point of the deck.
import {h, tidy} from "../util.js";
import {deckExtent} from "./bridge.js";
import {section} from "./fields.js";

/** The accessible names of a station row's controls (by their test id's end), for station `name`. */
const rowLabels = (name) => ({x: `x (m) of station ${name}`, y: `y (m) of station ${name}`,
                              use: `Use for identification: station ${name}`, accel: `Accelerometer: station ${name}`,
                              remove: `Remove station ${name}`});

/** A point of the deck (m) with no station within 0.3 m: a 3 × 3 grid at quarters of the deck, centre first,
 * then its offsets; the centre again once every point is taken. */
export function freeSpot(stations, length, width) {
  const points = [[0.5, 0.5], [0.25, 0.5], [0.75, 0.5], [0.5, 0.25], [0.5, 0.75], [0.25, 0.25], [0.75, 0.25],
                  [0.25, 0.75], [0.75, 0.75]].map(([fx, fy]) => [Number((fx * length).toFixed(3)), Number((fy * width).toFixed(3))]);
  const taken = ([x, y]) => stations.some((s) => Math.hypot((s.x ?? 0) - x, (s.y ?? 0) - y) < 0.3);
  return points.find((p) => !taken(p)) || points[0];
}

/** Add a station at (x, y) m, named P<n>. */
export function addStation(form, x, y) {
  const c = form.case;
  if (!c) return;
  c.stations = c.stations || [];
  const names = new Set(c.stations.map((s) => s.name));
  let n = c.stations.length + 1;
  while (names.has(`P${n}`)) n++;
  c.stations.push({name: `P${n}`, x, y});
  form.changed({rerender: true});
}

/** Move station `i` to (x, y) m. */
export function moveStation(form, i, x, y) {
  const st = form.case?.stations?.[i];
  if (!st) return;
  st.x = x;
  st.y = y;
  form.changed({rerender: true});
}

/** The deck and stations section. */
export function renderStations(form, c) {
  const stations = Array.isArray(c.stations) ? c.stations : [];
  const ident = c.identification;
  const used = new Set(ident?.stations || []);
  const accel = new Set(ident?.accelerometers || []);
  const rows = stations.map((s, i) => {
    const id = (what) => `st-${i}-${what}`;
    const cell = (control) => h("td", {}, control);
    const labels = rowLabels(s.name);
    const num = (key) => {
      const input = h("input", {id: id(key), type: "number", step: "any", inputmode: "decimal",
                                "data-path": `stations.${i}.${key}`, "data-kind": "number",
                                "aria-label": labels[key], testid: `station-${i}-${key}`});
      input.value = tidy(s[key] ?? "");
      return input;
    };
    const name = h("input", {type: "text", "data-action": "station-name", "data-index": i, id: id("name"),
                             "aria-label": `Name of station ${i + 1}`, testid: `station-${i}-name`});
    name.value = s.name ?? "";
    const check = (action, set, key) => h("input", {
      type: "checkbox", "data-action": action, "data-index": i, checked: set.has(s.name), disabled: !ident,
      "aria-label": labels[key], testid: `station-${i}-${key}`});
    return h("tr", {"data-field-path": `stations.${i}`},
      cell(name), cell(num("x")), cell(num("y")),
      h("td", {class: "center"}, check("station-use", used, "use")),
      h("td", {class: "center"}, check("station-accel", accel, "accel")),
      h("td", {}, h("button", {type: "button", class: "small ghost", "data-action": "remove-station",
                               "data-index": i, "aria-label": labels.remove, testid: `station-${i}-remove`}, "✕")));
  });
  const table = h("table", {class: "stations", testid: "stations-table"},
    h("thead", {}, h("tr", {},
      h("th", {}, "Name"), h("th", {}, "x (m)"), h("th", {}, "y (m)"),
      h("th", {title: "Records used to identify the axle loads"}, "Identify"),
      h("th", {title: "Accelerometer, for inertia 'sensors'"}, "Accel."), h("th", {}, ""))),
    h("tbody", {}, rows));
  return section("Deck and stations", "stations-section",
    form.deck.element,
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


// What an input's data-action does, for the stations' inputs: handler(form, input, index).
export const STATION_ACTIONS = {
  "station-name": (form, input, index) => {
    const c = form.case;
    const old = c.stations[index].name;
    const name = input.value;
    c.stations[index].name = name;
    // The row is not redrawn (the name field keeps its focus): its controls' accessible names follow here.
    for (const [key, text] of Object.entries(rowLabels(name))) {
      input.closest("tr")?.querySelector(`[data-testid="station-${index}-${key}"]`)?.setAttribute("aria-label", text);
    }
    const ident = c.identification;
    if (ident) {
      for (const key of ["stations", "accelerometers"]) {
        if (Array.isArray(ident[key])) ident[key] = ident[key].map((n) => (n === old ? name : n));
      }
    }
    form.changed();
  },
  "station-use": (form, input, index) => tickStation(form, input, index, "stations"),
  "station-accel": (form, input, index) => tickStation(form, input, index, "accelerometers"),
};

/** A station ticked or unticked in the identification's list `key` ("stations" or "accelerometers"). */
function tickStation(form, input, index, key) {
  const c = form.case;
  const name = c.stations[index].name;
  if (!c.identification) return;
  const names = Array.isArray(c.identification[key]) ? c.identification[key] : [];
  const kept = names.filter((n) => n !== name);
  if (input.checked) kept.push(name);
  // Keep the case's station order.
  const order = c.stations.map((s) => s.name);
  c.identification[key] = kept.sort((a, b) => order.indexOf(a) - order.indexOf(b));
  form.changed();
}

// What a button's data-action does, for the stations' buttons: handler(form, button, index, event);
// false when the form needs nothing more, else it is redrawn.
export const STATION_CLICKS = {
  "add-station": (form, button, index, event) => {
    const ext = deckExtent(form);
    const [x, y] = ext ? freeSpot(form.case.stations || [], ext.length, ext.width) : [0, 0];
    addStation(form, x, y);
    event.preventDefault();
    return false;
  },
  "remove-station": (form, button, index) => {
    const c = form.case;
    const [removed] = c.stations.splice(index, 1);
    const ident = c.identification;
    if (ident && removed) {
      for (const key of ["stations", "accelerometers"]) {
        if (Array.isArray(ident[key])) ident[key] = ident[key].filter((n) => n !== removed.name);
      }
    }
  },
};
