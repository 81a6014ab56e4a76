// The results view's axle groups: the total force of each tandem or tridem (the sum of its axles, which is
// what the records can separate), with its 95 % band, true total and dynamic skill, from the result's
// `identification.groups` (core/simulation/results.py's force_bands). Shown on the "group totals" toggle;
// each chart is the force chart of one axle (charts.js's drawForceChart) given the group's totals.
import {drawForceChart, purge} from "./charts.js";
import {fmt, h} from "./util.js";

/** The result's axle index of a group's first axle (its position is the group's x; -1 if none). */
function firstAxleIndex(result, group) {
  return (result.axles || []).findIndex((a) => a.vehicle === group.vehicle && a.axle === group.axles[0]);
}

/** A group's totals in the shape of one axle's entry (drawForceChart's input): the group's identified and true
 * totals and band, its first axle's positions, and the sums of its axles' static loads and identified static
 * weights where every axle has one. */
export function groupAxle(result, group) {
  const members = (result.axles || []).filter((a) => a.vehicle === group.vehicle && group.axles.includes(a.axle));
  const sum = (key) => (members.length === group.axles.length && members.every((a) => typeof a[key] === "number")
    ? members.reduce((s, a) => s + a[key], 0) : undefined);
  const first = result.axles?.[firstAxleIndex(result, group)];
  return {vehicle: group.vehicle, axle: group.axles[0], position_x: first?.position_x || [],
          identified_force: group.identified_force, true_force: group.true_force, band: group.band,
          static_load: sum("static_load"), static_weight: sum("static_weight")};
}

/** "tandem" (2 axles), "tridem" (3), else "group of n". */
function groupName(group) {
  const n = group.axles.length;
  return n === 2 ? "tandem" : n === 3 ? "tridem" : `group of ${n}`;
}

function describe(group) {
  const axles = group.axles.map((a) => a + 1);
  return `Vehicle ${group.vehicle + 1} · ${groupName(group)}, axles ${axles.join(" + ")}`;
}

/**
 * The section: a "group totals" toggle and one figure per group (drawn when the toggle is on); null when the
 * result has no group of more than one axle.
 * @param result the axleload.result/1
 * @param view the ResultsView (its `groupTotals` flag, `drawForces`, `setTime`, `cursorTime`, `label`)
 * @param figure the view's figure(caption, testid, filename, alt) builder
 */
export function groupSection(result, view, figure) {
  const groups = result.identification?.groups || [];
  if (!groups.length) return null;
  const charts = groups.map((g, j) => {
    const skill = typeof g.dynamic_skill === "number" ? `; dynamic skill ${fmt(g.dynamic_skill)}` : "";
    const band = g.band ? "with its 95 % band" : "no band (the method identifies no time-varying force)";
    return figure(`${describe(g)}: total force (kN), ${band}${skill} · ${view.label.setting}`,
                  `group-chart-${j}`, `group-v${g.vehicle + 1}-a${g.axles.map((a) => a + 1).join("-")}`,
                  `Total force of vehicle ${g.vehicle + 1}'s ${groupName(g)} (axles ${g.axles.map((a) => a + 1).join(", ")})`
                    + ` (${view.label.setting}), ${band}${skill}`);
  });
  const wrap = h("div", {class: "charts", testid: "group-charts", hidden: !view.groupTotals}, charts);
  const toggle = h("label", {class: "radio", for: "group-totals"},
    h("input", {type: "checkbox", id: "group-totals", testid: "group-totals", checked: !!view.groupTotals,
                onchange: (e) => {
                  view.groupTotals = e.target.checked;
                  wrap.hidden = !view.groupTotals;
                  if (!view.groupTotals) for (const div of wrap.querySelectorAll(".plot")) purge(div);
                  view.drawForces();
                  view.setTime(view.cursorTime());
                }}),
    "group totals");
  return h("section", {class: "block", testid: "group-section"},
    h("div", {class: "block-head"},
      h("h3", {}, `Axle groups: the total force of each tandem or tridem (${groups.length})`),
      h("fieldset", {class: "inline"}, h("legend", {}, "Show"), toggle)),
    h("p", {class: "field-hint"}, "The records tell a group's total better than how its axles share it: each chart is "
      + "the sum of the group's identified forces with its 95 % band, the true total and the sum of the static loads."),
    wrap);
}

/** Draw the group charts when the toggle is on (the force charts' axis, range and trim). */
export function drawGroupCharts(root, result, axis, span, opts) {
  const wrap = root.querySelector('[data-testid="group-charts"]');
  if (!wrap || wrap.hidden) return;
  (result.identification?.groups || []).forEach((g, j) => {
    const div = wrap.querySelector(`[data-testid="group-chart-${j}"]`);
    if (!div) return;
    div.dataset.cursorKind = axis === "time" ? "time" : "position";
    div.dataset.axle = String(firstAxleIndex(result, g));
    drawForceChart(div, groupAxle(result, g), result.time, axis, span, opts);
  });
}
