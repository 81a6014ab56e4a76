// The case form's deck and stations: the deck plan (deck.js's DeckPlan, where a click adds a station
// and a drag moves one) above a table of the stations (name, x, y, and two ticks: the records used for
// the identification and the accelerometers for its "sensors" inertia). Renaming a station renames it
// in the identification's lists, removing one takes it out of them, and the ticks keep the lists in
// the case's station order. A new station is called P<n>, the first free n from the station count + 1.
import {h, tidy} from "../util.js";
import {deckExtent} from "./bridge.js";
import {section} from "./fields.js";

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
    addStation(form, ext ? ext.length / 2 : 0, ext ? ext.width / 2 : 0);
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
