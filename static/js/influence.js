// The influence-surface view: for the current bridge and a station, POST /api/bridges/influence and
// draw the surface (heatmap or 3-D) over the deck.
import {api} from "./api.js";
import {drawInfluence} from "./charts.js";
import {h} from "./util.js";

export class InfluenceView {
  constructor(root, getCase) {
    this.root = root;
    this.getCase = getCase;
    this.station = root.querySelector('[data-testid="influence-station"]');
    this.response = root.querySelector('[data-testid="influence-response"]');
    this.method = root.querySelector('[data-testid="influence-method"]');
    this.type = root.querySelector('[data-testid="influence-type"]');
    this.button = root.querySelector('[data-testid="influence-draw"]');
    this.status = root.querySelector('[data-testid="influence-status"]');
    this.chart = root.querySelector('[data-testid="influence-chart"]');
    this.button.addEventListener("click", () => this.draw());
    this.type.addEventListener("change", () => { if (this.last) this.plot(this.last); });
    this.update(null);
  }

  /** Called when the case changes: refresh the station choices. */
  update(caseFile) {
    const stations = Array.isArray(caseFile?.stations) ? caseFile.stations : [];
    const previous = this.station.value;
    const preferred = caseFile?.identification?.stations?.[0];
    this.station.replaceChildren(...stations.map((s, i) =>
      h("option", {value: String(i)}, `${s.name} (x ${s.x} m, y ${s.y ?? 0} m)`)));
    const names = stations.map((s) => s.name);
    const keep = previous !== "" && Number(previous) < stations.length ? previous : null;
    this.station.value = keep ?? String(Math.max(0, names.indexOf(preferred)));
    this.button.disabled = !caseFile?.bridge || !stations.length;
  }

  async draw() {
    const c = this.getCase();
    const station = c?.stations?.[Number(this.station.value)];
    if (!c?.bridge || !station) {
      this.say("The case needs a bridge and at least one station.", true);
      return;
    }
    this.button.disabled = true;
    this.say("Computing the influence surface…");
    try {
      const grid = await api.influence({bridge: c.bridge, station, response: this.response.value,
                                        method: this.method.value, grid: {nx: 61, ny: 41}});
      this.last = grid;
      this.plot(grid);
      this.say("");
    } catch (err) {
      this.say(`Could not compute the influence surface: ${err.message}`, true);
    } finally {
      this.button.disabled = false;
    }
  }

  plot(grid) {
    const c = this.getCase();
    const paths = (c?.vehicles || []).map((v, i) => ({name: `vehicle ${i + 1} path`, y: v.lateral_position ?? 0}));
    this.chart.dataset.exportName = `influence-${grid.station.name}-${grid.response}`;
    this.chart.exportCaption = () => `Influence surface of station ${grid.station.name} (x ${grid.station.x_m} m, `
      + `y ${grid.station.y_m} m): ${grid.response} per unit load, from the ${grid.method === "modal" ? "kept modes" : "static stiffness"}`;
    drawInfluence(this.chart, grid, {type: this.type.value, paths});
  }

  say(text, isError = false) {
    this.status.textContent = text;
    this.status.classList.toggle("error", isError);
    this.status.hidden = !text;
  }
}
