// Figures fit for a paper: every Plotly chart of the page gets export buttons (SVG, PNG at 2× and 4×).
// An export is drawn afresh from the chart's data on a white background, without what is only there for
// the screen (the time cursor, notes such as "3 identified value(s) beyond this range"), with the run's
// label (idealised, field-realistic or measured) under the plot and, when asked, a caption of its settings.
// Charts come here through charts.js's react(), so no chart is left without them.
import {h} from "./util.js";

/** Annotations named so are on-screen notes: shown on the page, left out of every export. */
export const NOTE = "note";

const PAPER = {ink: "#1f2933", grid: "#d9dee5", bg: "#ffffff"};

/** The legend above the plot (and the toolbar beside it); on a narrow screen, under the plot, out of the
 * toolbar's way, with `NARROW_EXTRA` px more bottom margin. An export always has it above. */
export const TOP_LEGEND = {orientation: "h", x: 0, y: 1.02, xanchor: "left", yanchor: "bottom", font: {size: 11}};
export const BOTTOM_LEGEND = {orientation: "h", x: 0, xanchor: "left", yref: "container", y: 0, yanchor: "bottom",
                              font: {size: 11}};
export const NARROW_EXTRA = 34;
const FORMATS = [["svg", 1, "SVG"], ["png", 2, "PNG 2×"], ["png4", 4, "PNG 4×"]];

/** Words wrapped into lines of at most `width` characters (Plotly text breaks only at <br>). */
export function wrap(text, width = 110) {
  const lines = [];
  for (const para of String(text).split("\n")) {
    let line = "";
    for (const word of para.split(/\s+/).filter(Boolean)) {
      if (line && line.length + 1 + word.length > width) {
        lines.push(line);
        line = word;
      } else {
        line = line ? `${line} ${word}` : word;
      }
    }
    if (line) lines.push(line);
  }
  return lines;
}

const escapeText = (s) => String(s).replace(/&/g, "&amp;").replace(/</g, "&lt;").replace(/>/g, "&gt;");

/** What a chart shows for export: its label (one line) and its caption (the settings), either may be empty. */
function textsOf(div) {
  const get = (v) => (typeof v === "function" ? v() : v) || "";
  return {label: get(div.exportLabel), caption: get(div.exportCaption) || div.getAttribute("aria-label") || ""};
}

/**
 * The figure an export draws: the chart's traces, and its layout on white without the screen's notes and
 * cursor, with the label and (if `withCaption`) the caption as text under the plot.
 * @returns {{data: object[], layout: object, width: number, height: number}}
 */
export function exportFigure(div, {withCaption = false} = {}) {
  const layout = JSON.parse(JSON.stringify(div.layout || {}));
  if (layout.legend?.yref === "container") {
    layout.legend = {...TOP_LEGEND};
    if (layout.margin) layout.margin.b -= NARROW_EXTRA;
  }
  layout.annotations = (layout.annotations || []).filter((a) => a.name !== NOTE);
  layout.shapes = (layout.shapes || []).filter((s) => s.name !== "cursor");
  layout.paper_bgcolor = PAPER.bg;
  layout.plot_bgcolor = PAPER.bg;
  layout.font = {...(layout.font || {}), color: PAPER.ink};
  for (const key of Object.keys(layout)) {
    if (/^[xy]axis\d*$/.test(key)) layout[key] = {...layout[key], gridcolor: PAPER.grid, linecolor: PAPER.ink};
  }
  const {label, caption} = textsOf(div);
  const lines = [...(label ? wrap(label) : []), ...(withCaption && caption ? wrap(caption) : [])];
  const margin = {l: 64, r: 16, t: 36, b: 48, ...(layout.margin || {})};
  const height = layout.height || div.clientHeight || 340;
  if (lines.length) {
    const extra = 14 * lines.length + 10;
    layout.annotations.push({xref: "paper", yref: "paper", x: 0, y: 0, xanchor: "left", yanchor: "top",
                             yshift: -margin.b + 4, align: "left", showarrow: false, name: "export-caption",
                             text: lines.map(escapeText).join("<br>"), font: {size: 11, color: PAPER.ink}});
    layout.margin = {...margin, b: margin.b + extra};
    layout.height = height + extra;
  }
  const width = div.clientWidth || 900;
  return {data: div.data || [], layout, width, height: layout.height || height};
}

/** Save a chart as `format` ("svg", "png" at 2× or "png4" at 4×) under `filename`. */
export async function exportChart(div, format, filename, {withCaption = false} = {}) {
  const Plotly = window.Plotly;
  const [, scale] = FORMATS.find(([f]) => f === format) || FORMATS[1];
  const fig = exportFigure(div, {withCaption});
  const type = format === "svg" ? "svg" : "png";
  const url = await Plotly.toImage({data: fig.data, layout: fig.layout, config: {staticPlot: true}},
                                   {format: type, width: fig.width, height: fig.height, scale});
  const name = `${filename}${scale > 2 ? `@${scale}x` : ""}.${type}`;
  const a = h("a", {href: url, download: name, hidden: true});
  document.body.append(a);
  a.click();
  a.remove();
  return name;
}

/** A chart's file name: what the owner set (data-export-name), else its test id. */
const fileOf = (div) => `axleload-${div.dataset.exportName || div.dataset.testid || "chart"}`;

/** The export buttons of `div` (and the caption switch). */
export function exportBar(div) {
  const caption = h("input", {type: "checkbox", testid: "export-caption"});
  const buttons = FORMATS.map(([format, , text]) => h("button", {
    type: "button", class: "small ghost", testid: `export-${format}`,
    "aria-label": `Download this chart as ${text}${format === "svg" ? " (vector)" : ""}`,
    onclick: () => exportChart(div, format, fileOf(div), {withCaption: caption.checked})}, text));
  return h("span", {class: "exports", testid: "chart-exports"}, ...buttons,
    h("label", {class: "radio", title: "Write the run's settings under the exported figure"}, caption, "caption"));
}

/** Give a drawn chart its export buttons once: in its figure's caption if it has one, else just above it. */
export function ensureExportBar(div) {
  if (div._exportBar?.isConnected) return;
  const bar = exportBar(div);
  const caption = div.closest("figure")?.querySelector("figcaption");
  if (caption && !caption.querySelector('[data-testid="chart-exports"]')) caption.append(bar);
  else if (div.parentNode) div.before(h("div", {class: "export-row"}, bar));
  div._exportBar = bar;
}
