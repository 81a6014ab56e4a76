// Plotly charts: forces per axle, station responses, influence surfaces. Plotly is the global
// window.Plotly loaded from /vendor/plotly.min.js (served by the app; no CDN). Every chart of the page is
// drawn by react() below: one toolbar for all (no cloud "Share", no logo), and export buttons (export.js).
import {BOTTOM_LEGEND, ensureExportBar, NARROW_EXTRA, NOTE, TOP_LEGEND} from "./export.js";

const COLORS = {true: "#1d3f7a", identified: "#e0660f", static: "#6b7280", weight: "#16803c",
                measured: "#6b7280", reconstructed: "#e0660f", residual: "#b91c1c"};
/** The one Plotly config of every chart: nothing leaves the page (no "Share chart" to a cloud service, no
 * "Edit in Chart Studio", no logo link); the toolbar's own image button is replaced by the export buttons
 * beside each chart, whose images leave the on-screen notes out. */
export const CONFIG = Object.freeze({
  responsive: true, displaylogo: false, showSendToCloud: false, showEditInChartStudio: false, showLink: false,
  modeBarButtonsToRemove: ["select2d", "lasso2d", "autoScale2d", "toImage", "sendDataToCloud", "editInChartStudio"],
});

function plotly() {
  if (!window.Plotly) throw new Error("Plotly did not load (/vendor/plotly.min.js)");
  return window.Plotly;
}

/** Chart colours from the page's theme (light or dark, following the system's preference). */
function theme() {
  const css = getComputedStyle(document.documentElement);
  const v = (name, fallback) => css.getPropertyValue(name).trim() || fallback;
  return {ink: v("--ink", "#1f2933"), plot: v("--plot-bg", "#ffffff"), grid: v("--plot-grid", "#e5e7eb"),
          muted: v("--muted", "#6b7280"), trueLine: v("--plot-true", COLORS.true)};
}

export const baseLayout = (extra) => {
  const t = theme();
  const narrow = window.innerWidth < 600;  // a phone: the legend under the plot, the toolbar alone on top
  const layout = {
    font: {family: "system-ui, -apple-system, 'Segoe UI', Roboto, sans-serif", size: 12, color: t.ink},
    paper_bgcolor: "rgba(0,0,0,0)", plot_bgcolor: t.plot,
    margin: {l: 64, r: 16, t: 36, b: 48},
    legend: {...(narrow ? BOTTOM_LEGEND : TOP_LEGEND)},
    hovermode: "x unified",
    ...extra,
  };
  if (narrow && layout.showlegend !== false) {
    layout.margin = {...layout.margin, b: (layout.margin.b ?? 48) + NARROW_EXTRA};
    if (layout.height) layout.height += NARROW_EXTRA;
  }
  for (const axis of ["xaxis", "yaxis"]) if (layout[axis]) layout[axis] = {gridcolor: t.grid, ...layout[axis]};
  return layout;
};

const toKn = (values) => values.map((v) => (v === null || v === undefined ? null : v / 1000));

/** The vertical time cursor on a chart: at `x` in the chart's own x units (null removes it). */
export function setChartCursor(div, x) {
  if (!div || !div.layout || !window.Plotly) return;
  const base = div._baseShapes || [];
  const shapes = x === null || x === undefined || !Number.isFinite(x) ? base
    : [...base, {type: "line", xref: "x", yref: "paper", x0: x, x1: x, y0: 0, y1: 1, name: "cursor",
                 line: {color: "#dc2626", width: 1.5}}];
  div.dataset.cursor = x === null || x === undefined ? "" : String(x);
  return plotly().relayout(div, {shapes});
}

export function react(div, traces, layout) {
  div._baseShapes = layout.shapes || [];
  return plotly().react(div, traces, layout, {...CONFIG}).then((gd) => {
    ensureExportBar(div);
    return gd;
  });
}

/** Index of the first step at which `test(x)` holds, or -1. */
const firstIndex = (xs, test) => xs.findIndex((v) => v !== null && test(v));
const lastIndex = (xs, test) => {
  for (let i = xs.length - 1; i >= 0; i--) if (xs[i] !== null && test(xs[i])) return i;
  return -1;
};

/** The value at fraction q of sorted numbers. */
const quantile = (sorted, q) => sorted[Math.min(sorted.length - 1, Math.max(0, Math.round(q * (sorted.length - 1))))];

/** The y-range (kN) that keeps the true force and the static load readable: a spike elsewhere is cut off.
 * With no truth (measured records), the identified force's own 2nd to 98th percentiles set it. */
export function readableRange(axle) {
  const vals = (axle.true_force || []).filter((v) => v !== null).map((v) => v / 1000);
  if (typeof axle.static_load === "number") vals.push(axle.static_load / 1000);
  if (!vals.length && Array.isArray(axle.identified_force)) {
    const ident = axle.identified_force.filter((v) => v !== null && Number.isFinite(v)).map((v) => v / 1000)
      .sort((a, b) => a - b);
    if (ident.length) vals.push(quantile(ident, 0.02), quantile(ident, 0.98));
  }
  if (typeof axle.static_weight === "number") vals.push(axle.static_weight / 1000);
  if (!vals.length) return null;
  const lo = Math.min(...vals);
  const hi = Math.max(...vals);
  const span = hi - lo || Math.abs(hi) * 0.2 || 1;
  return [lo - 0.35 * span, hi + 0.35 * span];
}

/** The closed outline (kN) of a band ``{low, high}`` (N, null where there is none) over ``x``: the high
 * edge forwards, the low edge backwards, over the samples where both are known; null without any. */
export function bandPolygon(x, band) {
  if (!band || !Array.isArray(band.low) || !Array.isArray(band.high)) return null;
  const idx = [];
  for (let i = 0; i < Math.min(x.length, band.low.length, band.high.length); i++) {
    if (band.low[i] !== null && band.high[i] !== null && x[i] !== null) idx.push(i);
  }
  if (!idx.length) return null;
  const back = [...idx].reverse();
  return {x: [...idx.map((i) => x[i]), ...back.map((i) => x[i])],
          y: [...idx.map((i) => band.high[i] / 1000), ...back.map((i) => band.low[i] / 1000)]};
}

/**
 * One axle's forces (kN) against its position x (m) or time t (s), with the identified force's 95 % band
 * when the result has one (``axle.band``).
 * @param {HTMLElement} div
 * @param {object} axle result.axles[i]
 * @param {number[]} time result.time
 * @param {"position"|"time"} axis
 * @param {number|null} span bridge length (m) for the shaded "on the span" band, when known
 * @param {{fullRange?: boolean, trim?: number}} opts full y-range instead of the readable one; the trim
 *   fraction (share of the span at each end left out of the trimmed error)
 */
export function drawForceChart(div, axle, time, axis, span, {fullRange = false, trim = null} = {}) {
  const x = axis === "time" ? time : axle.position_x;
  const n = time.length;
  const t = theme();
  const traces = [];
  const line = (name, y, color, extra = {}) => traces.push({
    type: "scatter", mode: "lines", name, x, y, line: {color, width: 1.6, ...(extra.line || {})},
    hovertemplate: `%{y:.2f} kN<extra>${name}</extra>`, connectgaps: false, ...extra.trace,
  });
  const band = bandPolygon(x, axle.band);
  if (band) {
    // The identified force's 95 % band: one closed polygon (high forwards, low backwards), beneath the lines.
    traces.push({type: "scatter", mode: "lines", name: "95 % band", x: band.x, y: band.y, fill: "toself",
                 fillcolor: "rgba(224,102,15,0.18)", line: {width: 0, color: "rgba(224,102,15,0)"}, hoverinfo: "skip",
                 meta: "band"});
  }
  if (Array.isArray(axle.true_force)) line("true", toKn(axle.true_force), t.trueLine);
  if (Array.isArray(axle.identified_force)) line("identified", toKn(axle.identified_force), COLORS.identified);
  if (typeof axle.static_load === "number") {
    line("static", new Array(n).fill(axle.static_load / 1000), COLORS.static, {line: {dash: "dash", width: 1.2}});
  }
  if (typeof axle.static_weight === "number") {
    // The identified static weight, drawn where the axle is on the span.
    const onSpan = Array.isArray(axle.identified_force) ? axle.identified_force.map((v) => v !== null) : null;
    const y = onSpan ? onSpan.map((on) => (on ? axle.static_weight / 1000 : null)) : new Array(n).fill(axle.static_weight / 1000);
    line("static weight", y, COLORS.weight, {line: {dash: "dot", width: 2}});
  }
  const shapes = [];
  const annotations = [];
  const pos = axle.position_x || [];
  // x of a position along the span in this chart's axis (time: when the axle is there).
  const at = (p, last = false) => {
    if (axis !== "time") return p;
    const i = last ? lastIndex(pos, (v) => v <= p) : firstIndex(pos, (v) => v >= p);
    return i >= 0 ? time[i] : null;
  };
  if (span && pos.length) {
    const x0 = at(0);
    const x1 = at(span, true);
    if (x0 !== null && x1 !== null) {
      shapes.push({type: "rect", xref: "x", yref: "paper", x0, x1, y0: 0, y1: 1, layer: "below",
                   fillcolor: "rgba(29,63,122,0.06)", line: {width: 0}, name: "span"});
      for (const [xv, text] of [[x0, "enters"], [x1, "leaves"]]) {
        shapes.push({type: "line", xref: "x", yref: "paper", x0: xv, x1: xv, y0: 0, y1: 1, name: text,
                     line: {color: t.muted, width: 1, dash: "dot"}});
        annotations.push({xref: "x", yref: "paper", x: xv, y: 1, yanchor: "bottom", text, showarrow: false,
                          font: {size: 10, color: t.muted}});
      }
      if (trim) {
        const bands = [[at(0), at(trim * span)], [at((1 - trim) * span, true), at(span, true)]];
        for (const [b0, b1] of bands) {
          if (b0 === null || b1 === null) continue;
          shapes.push({type: "rect", xref: "x", yref: "paper", x0: b0, x1: b1, y0: 0, y1: 1, layer: "below", name: "trimmed",
                       fillcolor: "rgba(107,114,128,0.18)", line: {width: 0}});
        }
        annotations.push({xref: "paper", yref: "paper", x: 1, y: 0, xanchor: "right", yanchor: "bottom", showarrow: false,
                          text: `shaded: trimmed ends, ${Math.round(trim * 1000) / 10} % of the span each`,
                          font: {size: 10, color: t.muted}});
      }
    }
  }
  const range = fullRange ? null : readableRange(axle);
  if (range && Array.isArray(axle.identified_force)) {
    const out = axle.identified_force.filter((v) => v !== null && (v / 1000 < range[0] || v / 1000 > range[1])).length;
    if (out) {
      annotations.push({xref: "paper", yref: "paper", x: 0, y: 0, xanchor: "left", yanchor: "bottom", showarrow: false,
                        yshift: trim ? 16 : 0, name: NOTE, text: `${out} identified value(s) beyond this range: “full range” shows them`,
                        font: {size: 10, color: COLORS.identified}});
    }
  }
  div.dataset.yrange = range ? "readable" : "full";
  const layout = baseLayout({
    height: 300,
    xaxis: {title: {text: axis === "time" ? "time t (s)" : "axle position x (m)"}, zeroline: false},
    yaxis: {title: {text: "force (kN)"}, zeroline: false, ...(range ? {range, autorange: false} : {autorange: true})},
    shapes, annotations,
  });
  return react(div, traces, layout);
}

/** Several runs' identified forces for one axle, with the true force of each distinct simulation. */
export function drawCompareChart(div, runs) {
  const t = theme();
  const traces = [];
  const seen = new Map();
  runs.forEach((r, i) => {
    if (!r.axle) return;
    if (Array.isArray(r.axle.true_force) && !seen.has(r.caseKey)) {
      seen.set(r.caseKey, true);
      traces.push({type: "scatter", mode: "lines", name: seen.size === 1 ? "true" : `true (${r.name})`,
                   x: r.axle.position_x, y: toKn(r.axle.true_force),
                   line: {color: t.trueLine, width: 2, dash: seen.size === 1 ? "solid" : "dash"}});
    }
    if (Array.isArray(r.axle.identified_force)) {
      traces.push({type: "scatter", mode: "lines", name: r.name, x: r.axle.position_x, y: toKn(r.axle.identified_force),
                   line: {color: PALETTE[(i + 1) % PALETTE.length], width: 1.5}, connectgaps: false});
    }
  });
  const range = readableRange(runs.find((r) => r.axle)?.axle || {});
  return react(div, traces, baseLayout({
    height: 320, xaxis: {title: {text: "axle position x (m)"}, zeroline: false},
    yaxis: {title: {text: "force (kN)"}, zeroline: false, ...(range ? {range} : {})},
  }));
}

/**
 * Generic lines against a shared x: series [{name, y, color?, dash?}] (road profile, decomposition, records).
 */
export function drawLines(div, x, series, {xTitle, yTitle, height = 300, title} = {}) {
  const traces = series.map((sr, i) => ({
    type: "scatter", mode: "lines", name: sr.name, x: sr.x || x, y: sr.y,
    line: {color: sr.color || PALETTE[i % PALETTE.length], width: sr.width || 1.5, dash: sr.dash || "solid"},
    yaxis: sr.axis === 2 ? "y2" : "y", connectgaps: false,
  }));
  const layout = baseLayout({
    height, ...(title ? {title: {text: title, font: {size: 13}}} : {}),
    xaxis: {title: {text: xTitle}, zeroline: false}, yaxis: {title: {text: yTitle}},
  });
  if (series.some((sr) => sr.axis === 2)) {
    layout.yaxis2 = {overlaying: "y", side: "right", showgrid: false, title: {text: series.find((sr) => sr.axis === 2).axisTitle}};
  }
  return react(div, traces, layout);
}

export const QUANTITIES = {
  deflection: {label: "deflection (mm, downward +)", scale: 1e3, unit: "mm"},
  strain: {label: "strain (µε, tension +)", scale: 1e6, unit: "µε"},
  acceleration: {label: "acceleration (m/s², downward +)", scale: 1, unit: "m/s²"},
};

/** Station records against time; `names` are the stations to draw. */
export function drawStationChart(div, result, names, quantity) {
  const q = QUANTITIES[quantity];
  const palette = ["#1d3f7a", "#e0660f", "#16803c", "#9333ea", "#b91c1c", "#0e7490", "#a16207", "#4b5563"];
  const traces = names.map((name, i) => {
    const values = result.stations[name]?.[quantity];
    return {
      type: "scatter", mode: "lines", name, x: result.time,
      y: Array.isArray(values) ? values.map((v) => (v === null ? null : v * q.scale)) : [],
      line: {color: palette[i % palette.length], width: 1.5},
      hovertemplate: `%{y:.4g} ${q.unit}<extra>${name}</extra>`,
    };
  });
  const layout = baseLayout({
    height: 300,
    xaxis: {title: {text: "time t (s)"}, zeroline: false},
    yaxis: {title: {text: q.label}},
  });
  return react(div, traces, layout);
}

/** Influence-surface units from the API's, scaled to what an engineer reads. */
export function influenceUnits(units) {
  if (units === "m/N") return {scale: 1e6, label: "mm/kN"};
  if (units === "1/N") return {scale: 1e9, label: "µε/kN"};
  return {scale: 1, label: units || ""};
}

/**
 * A station's influence surface: heatmap (or 3-D surface) over the deck, x along the span, y across.
 * @param {object} grid the API's on_grid dict {x, y, values, units, station, response, method}
 * @param {{type: "heatmap"|"surface", paths: {name: string, y: number}[]}} opts
 */
export function drawInfluence(div, grid, {type = "heatmap", paths = []} = {}) {
  const {scale, label} = influenceUnits(grid.units);
  const z = grid.values.map((row) => row.map((v) => v * scale));
  const title = `${grid.station.name}: ${grid.response} per unit load (${label})`;
  const length = grid.x[grid.x.length - 1];
  if (grid.y.length === 1) {  // a beam: a line along the span
    const traces = [{type: "scatter", mode: "lines", name: "influence line", x: grid.x, y: z[0],
                     line: {color: COLORS.true}}];
    return react(div, traces, baseLayout({
      height: 340, title: {text: title, font: {size: 13}},
      xaxis: {title: {text: "load position x (m)"}}, yaxis: {title: {text: label}}}));
  }
  if (type === "surface") {
    const traces = [{type: "surface", x: grid.x, y: grid.y, z, colorscale: "Viridis",
                     colorbar: {title: {text: label}}, name: "influence"}];
    return react(div, traces, baseLayout({
      height: 460, margin: {l: 0, r: 0, t: 36, b: 0}, title: {text: title, font: {size: 13}},
      scene: {xaxis: {title: {text: "x (m)"}}, yaxis: {title: {text: "y (m)"}}, zaxis: {title: {text: label}},
              aspectmode: "manual",
              aspectratio: {x: 1.4, y: 1.4 * grid.y[grid.y.length - 1] / length, z: 0.6}}}));
  }
  const traces = [{
    type: "heatmap", x: grid.x, y: grid.y, z, colorscale: "Viridis", zsmooth: "best", name: "influence",
    colorbar: {title: {text: label, side: "right"}},
    hovertemplate: `x %{x:.2f} m, y %{y:.2f} m<br>%{z:.4g} ${label}<extra></extra>`,
  }];
  for (const path of paths) {
    traces.push({type: "scatter", mode: "lines", name: path.name, x: [0, length], y: [path.y, path.y],
                 line: {color: "#ffffff", dash: "dash", width: 1.5}, hoverinfo: "name"});
  }
  traces.push({type: "scatter", mode: "markers+text", name: `station ${grid.station.name}`,
               x: [grid.station.x_m], y: [grid.station.y_m], text: [grid.station.name], textposition: "top center",
               textfont: {color: "#ffffff"}, marker: {symbol: "x", size: 11, color: "#ffffff",
                                                      line: {color: "#111827", width: 1}}, hoverinfo: "name"});
  return react(div, traces, baseLayout({
    height: 420, title: {text: title, font: {size: 13}}, hovermode: "closest", showlegend: false,
    xaxis: {title: {text: "x along the span (m)"}, range: [0, length], constrain: "domain"},
    yaxis: {title: {text: "y across (m)"}, scaleanchor: "x", scaleratio: 1, range: [0, grid.y[grid.y.length - 1]],
            constrain: "domain"},
  }));
}

export const PALETTE = ["#1d3f7a", "#e0660f", "#16803c", "#9333ea", "#b91c1c", "#0e7490", "#a16207", "#4b5563"];

/**
 * A sweep: an error (%) per axle against the swept value. Each series is one axle (and, for a grid of
 * several parameters, one combination of the others); with several seeds a point is the mean over them
 * and its bar runs from the least to the largest.
 * @param {{name: string, x: (number|string)[], y: number[], lo: number[], hi: number[], n: number[]}[]} series
 * @param {{xTitle: string, yTitle: string, categorical: boolean}} opts
 */
export function drawSweepChart(div, series, {xTitle, yTitle, categorical}) {
  const traces = series.map((s, i) => {
    const color = PALETTE[i % PALETTE.length];
    const spread = s.n.some((n) => n > 1);
    return {
      // Categories (methods, road labels) are not on a line: markers only.
      type: "scatter", mode: categorical ? "markers" : "lines+markers", name: s.name, x: s.x, y: s.y,
      line: {color, width: 1.8}, marker: {color, size: categorical ? 9 : 7},
      customdata: s.x.map((_, j) => [s.lo[j], s.hi[j], s.n[j]]),
      hovertemplate: spread
        ? `%{y:.3f} % (mean of %{customdata[2]}; %{customdata[0]:.3f} to %{customdata[1]:.3f})<extra>${s.name}</extra>`
        : `%{y:.3f} %<extra>${s.name}</extra>`,
      error_y: spread ? {type: "data", symmetric: false, visible: true, color, thickness: 1.4, width: 6,
                         array: s.y.map((y, j) => s.hi[j] - y), arrayminus: s.y.map((y, j) => y - s.lo[j])}
        : {visible: false},
    };
  });
  // Lines do not pad the axis: keep the end points (and their bars) off the plot's edges.
  const xs = categorical ? [] : series.flatMap((s) => s.x);
  const [lo, hi] = [Math.min(...xs), Math.max(...xs)];
  const pad = hi > lo ? 0.05 * (hi - lo) : Math.abs(lo) * 0.1 || 1;
  const layout = baseLayout({
    height: 340, hovermode: "closest",
    // Categories: the series side by side at each value, so their bars do not hide each other.
    ...(categorical && series.length > 1 ? {scattermode: "group", scattergap: 0.6} : {}),
    xaxis: {title: {text: xTitle}, type: categorical ? "category" : "linear", gridcolor: "#e5e7eb", zeroline: false,
            automargin: true, ...(xs.length ? {range: [lo - pad, hi + pad]} : {})},
    yaxis: {title: {text: yTitle}, gridcolor: "#e5e7eb", rangemode: "tozero", zeroline: false},
  });
  return react(div, traces, layout);
}

/**
 * Pre-binned histograms side by side on common bins: series [{name, edges, counts, color?}], `edges` one
 * longer than `counts` (the study's error histograms of both methods).
 */
export function drawHistogram(div, series, {xTitle, yTitle = "count", height = 320} = {}) {
  const traces = series.map((sr, i) => {
    const mids = sr.counts.map((_, j) => (sr.edges[j] + sr.edges[j + 1]) / 2);
    const ranges = sr.counts.map((_, j) => [sr.edges[j], sr.edges[j + 1]]);
    return {type: "bar", name: sr.name, x: mids, y: sr.counts, customdata: ranges,
            width: sr.counts.map((_, j) => 0.45 * (sr.edges[j + 1] - sr.edges[j])),
            offset: sr.counts.map((_, j) => (i - series.length / 2) * 0.45 * (sr.edges[j + 1] - sr.edges[j])),
            marker: {color: sr.color || PALETTE[i % PALETTE.length]},
            hovertemplate: `%{customdata[0]:.1f} to %{customdata[1]:.1f}: %{y}<extra>${sr.name}</extra>`};
  });
  const top = Math.max(0, ...series.flatMap((sr) => sr.counts));
  const layout = baseLayout({height, hovermode: "closest", barmode: "overlay",
                             xaxis: {title: {text: xTitle}, zeroline: true},
                             // Whole counts: no 0.5 ticks on a small study.
                             yaxis: {title: {text: yTitle}, rangemode: "tozero", ...(top <= 10 ? {dtick: 1} : {})}});
  return react(div, traces, layout);
}

export function purge(div) {
  if (window.Plotly && div) window.Plotly.purge(div);
}

/**
 * Points of several series against a shared quantity: series [{name, x, y, color?, text?}] (a study's trucks,
 * each method's error against speed, gross weight or configuration); categories side by side.
 */
export function drawScatter(div, series, {xTitle, yTitle, categorical = false, height = 340} = {}) {
  const traces = series.map((sr, i) => ({
    type: "scatter", mode: "markers", name: sr.name, x: sr.x, y: sr.y, text: sr.text,
    marker: {color: sr.color || PALETTE[i % PALETTE.length], size: 7, opacity: 0.8},
    hovertemplate: `%{text}<br>%{y:.2f} %<extra>${sr.name}</extra>`,
  }));
  return react(div, traces, baseLayout({
    height, hovermode: "closest", ...(categorical && series.length > 1 ? {scattermode: "group", scattergap: 0.5} : {}),
    xaxis: {title: {text: xTitle}, type: categorical ? "category" : "linear", zeroline: false, automargin: true},
    yaxis: {title: {text: yTitle}, zeroline: true},
  }));
}
