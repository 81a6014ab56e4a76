// The traffic panel's Plotly charts: the record's timeline (a min/max envelope per channel, computed by
// the wim job, with the events shaded and the vehicles marked), a truck's identified axle forces with
// its static weights and their 95 % intervals, and the report's histograms. Same layout and toolbar
// as every other chart of the page (charts.js).
import {baseLayout, PALETTE, react as plot} from "./charts.js";

const OVER = "#b91c1c";
const EVENT_FILL = "rgba(29,63,122,0.09)";
const kn = (v) => (v === null || v === undefined ? null : v / 1000);
const rgba = (hex, a) => `rgba(${[1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16)).join(",")},${a})`;

/** Value range of every channel's envelope (for the event bands and the vehicle marks). */
function envelopeRange(timeline) {
  let lo = Infinity;
  let hi = -Infinity;
  for (const ch of Object.values(timeline.channels)) {
    for (const v of ch.min) if (v < lo) lo = v;
    for (const v of ch.max) if (v > hi) hi = v;
  }
  if (!Number.isFinite(lo)) return [0, 1];
  return [lo, hi > lo ? hi : lo + 1];
}

/**
 * The record's timeline: each channel as the envelope of its buckets (a line down each bucket's min–max),
 * the events as bands, the weighed trucks (red: overloaded) and the cars counted as marks above.
 * @param {object} timeline the job's timeline.json
 * @param {{vehicles: object[], events: object[], overloaded: (v: object) => boolean}} doc vehicles.json and the test
 * @param {(index: number) => void} onPick a click on a truck's mark
 */
export function drawTimeline(div, timeline, {vehicles, events, overloaded}, onPick) {
  const traces = [];
  const names = Object.keys(timeline.channels);
  names.forEach((name, i) => {
    const ch = timeline.channels[name];
    const x = [];
    const y = [];
    timeline.t.forEach((t, k) => { x.push(t, t); y.push(ch.min[k], ch.max[k]); });
    traces.push({type: "scatter", mode: "lines", name, x, y, line: {color: PALETTE[i % PALETTE.length], width: 1},
                 hovertemplate: `%{y:.2f} ${timeline.unit}<extra>${name}</extra>`});
  });
  const [lo, hi] = envelopeRange(timeline);
  const pad = 0.08 * (hi - lo);
  const ex = [];
  const ey = [];
  for (const e of events) ex.push(e.start_s, e.end_s, e.end_s, e.start_s, e.start_s, null);
  for (let k = 0; k < events.length; k++) ey.push(lo, lo, hi, hi, lo, null);
  traces.push({type: "scatter", mode: "lines", name: "events", x: ex, y: ey, fill: "toself", fillcolor: EVENT_FILL,
               line: {width: 0}, hoverinfo: "skip"});
  const truckY = hi + 2 * pad;
  traces.push({type: "scatter", mode: "markers", name: "trucks (weighed)", x: vehicles.map((v) => v.arrival_s),
               y: vehicles.map(() => truckY), customdata: vehicles.map((_, i) => i),
               text: vehicles.map((v, i) => `truck ${i} · lane ${v.lane} · ${(v.gross_weight_n / 1000).toFixed(1)} kN`),
               marker: {symbol: "triangle-down", size: 11, color: vehicles.map((v) => (overloaded(v) ? OVER : PALETTE[0]))},
               hovertemplate: "%{text}<br>front axle at x = 0: %{x:.2f} s<extra></extra>"});
  const cars = timeline.cars || [];
  traces.push({type: "scatter", mode: "markers", name: "cars (counted)", x: cars.map((c) => c.arrival_s),
               y: cars.map(() => hi + pad), text: cars.map((c) => `car · lane ${c.lane}`),
               marker: {symbol: "circle", size: 6, color: "#9ca3af"},
               hovertemplate: "%{text}<br>at x = 0: %{x:.2f} s<extra></extra>"});
  const layout = baseLayout({
    height: 360, hovermode: "closest",
    xaxis: {title: {text: "time t (s, the record's clock)"}, zeroline: false},
    yaxis: {title: {text: `${timeline.quantity} (${timeline.unit}, offset removed)`}, zeroline: false,
            range: [lo - pad, truckY + pad]},
  });
  div.dataset.buckets = String(timeline.t.length);
  return plot(div, traces, layout).then(() => {
    div.removeAllListeners("plotly_click");
    div.on("plotly_click", (ev) => {
      const point = ev.points?.find((p) => p.data.name === "trucks (weighed)");
      if (point) onPick?.(point.customdata);
    });
  });
}

/**
 * A truck's identified time-varying force of each axle (kN) over its event, with each axle's static
 * weight (dashed) and its 95 % interval (band) where the axle is on the span.
 * @param {{time_s: number[], forces_n: (number|null)[][]}} forces the job's forces of this vehicle
 * @param {object} vehicle its vehicles.json entry
 */
export function drawAxleForces(div, forces, vehicle) {
  const t = forces.time_s;
  const traces = [];
  forces.forces_n.forEach((row, a) => {
    const color = PALETTE[a % PALETTE.length];
    const onSpan = row.map((v) => v !== null);
    const [low, high] = vehicle.axle_load_interval_n[a] || [null, null];
    const band = (v) => onSpan.map((on) => (on && v !== null ? v / 1000 : null));
    traces.push({type: "scatter", mode: "lines", x: t, y: band(low), line: {width: 0}, showlegend: false,
                 hoverinfo: "skip", legendgroup: `a${a}`, connectgaps: false});
    traces.push({type: "scatter", mode: "lines", x: t, y: band(high), line: {width: 0}, fill: "tonexty",
                 fillcolor: rgba(color, 0.14), name: `axle ${a + 1}: 95 % interval`, showlegend: false,
                 hoverinfo: "skip", legendgroup: `a${a}`, connectgaps: false});
    traces.push({type: "scatter", mode: "lines", name: `axle ${a + 1}`, x: t, y: row.map(kn), legendgroup: `a${a}`,
                 line: {color, width: 1.6}, connectgaps: false,
                 hovertemplate: `%{y:.2f} kN<extra>axle ${a + 1}</extra>`});
    traces.push({type: "scatter", mode: "lines", name: `axle ${a + 1} static`, x: t, y: band(vehicle.axle_loads_n[a]),
                 legendgroup: `a${a}`, showlegend: false, line: {color, width: 1.2, dash: "dash"}, connectgaps: false,
                 hovertemplate: `static %{y:.2f} kN<extra>axle ${a + 1}</extra>`});
  });
  // The axis spans the vehicle's time on the span (the event's window may be much longer).
  const on = t.filter((_, k) => forces.forces_n.some((row) => row[k] !== null));
  const pad = on.length ? 0.08 * (on[on.length - 1] - on[0]) : 0;
  const layout = baseLayout({
    height: 320, xaxis: {title: {text: "time t (s)"}, zeroline: false,
                         ...(on.length > 1 ? {range: [on[0] - pad, on[on.length - 1] + pad]} : {})},
    yaxis: {title: {text: "axle force (kN)"}, zeroline: false},
    annotations: [{xref: "paper", yref: "paper", x: 1, y: 0, xanchor: "right", yanchor: "bottom", showarrow: false,
                   text: "dashed: static weight · band: its 95 % interval", font: {size: 10, color: "#6b7280"}}],
  });
  return plot(div, traces, layout);
}

/** Counts of `values` in the bins of `edges` (values outside them are left out and counted apart). */
export function binned(values, edges) {
  const counts = new Array(edges.length - 1).fill(0);
  let outside = 0;
  for (const v of values) {
    const k = edges.findIndex((e, i) => i < edges.length - 1 && v >= e && v < edges[i + 1]);
    if (k < 0) outside++;
    else counts[k]++;
  }
  return {edges, counts, outside};
}

export const range = (start, stop, step) => Array.from({length: Math.round((stop - start) / step) + 1},
  (_, i) => start + i * step);
