// Running a case (submit, poll, progress) and the panel of recent jobs.
import {api, FINISHED} from "./api.js";
import {caseSetting} from "./labels.js";
import {formatTime, h} from "./util.js";

const POLL_MS = 250;
const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

/** The run card: a progress bar and the status of the job being watched. */
export class RunStatus {
  /**
   * @param root the card holding a progress bar, a status line and an error box
   * @param {{prefix?: string, noun?: string}} opts `prefix` of their test ids ("sweep" → "sweep-progress",
   *   "sweep-status", "sweep-error"; none: "progress", "run-status", "run-error"); `noun` names the job
   */
  constructor(root, {prefix = "", noun = "Job"} = {}) {
    this.root = root;
    const find = (plain, suffix) => root.querySelector(`[data-testid="${prefix ? `${prefix}-${suffix}` : plain}"]`);
    this.bar = find("progress", "progress");
    this.fill = this.bar.querySelector(".progress-fill");
    this.text = find("run-status", "status");
    this.error = find("run-error", "error");
    this.noun = noun;
    this.watchToken = 0;
  }

  set(job) {
    this.root.hidden = false;
    const pct = Math.max(0, Math.min(100, Number(job.progress) || 0));
    this.bar.setAttribute("aria-valuenow", String(Math.round(pct)));
    this.bar.dataset.status = job.status;
    this.bar.dataset.jobId = job.id;
    // A failed or cancelled job shows a full red bar (its progress stays in aria-valuenow).
    this.fill.style.width = job.status === "failed" || job.status === "dismissed" ? "100%" : `${pct}%`;
    this.text.textContent = `${this.noun} ${job.id.slice(0, 8)}: ${job.status}, ${pct.toFixed(0)} %`
      + (job.message && job.message !== job.status ? ` (${job.message})` : "")
      + (job.warnings?.length && !job.message?.includes(job.warnings[0]) ? ` Warning: ${job.warnings.join(" ")}` : "");
    this.showError(job.status === "failed" ? `The ${this.noun.toLowerCase()} failed: ${job.error || job.message || "no reason given"}` : null);
  }

  showError(text) {
    this.error.hidden = !text;
    this.error.textContent = text || "";
  }

  /** Poll a job until it finishes (or another watch starts); calls onUpdate with each record. */
  async watch(job, onUpdate) {
    const token = ++this.watchToken;
    this.set(job);
    let current = job;
    let failures = 0;
    while (!FINISHED.includes(current.status)) {
      await sleep(POLL_MS);
      if (token !== this.watchToken) return null;
      try {
        current = await api.job(job.id);
        failures = 0;
      } catch (err) {
        if (err.status === 404) {
          this.showError(`${this.noun} ${job.id.slice(0, 8)} no longer exists (deleted).`);
          return null;
        }
        if (++failures > 20) {
          this.showError(`Lost contact with the server: ${err.message}`);
          return null;
        }
        continue;
      }
      if (token !== this.watchToken) return null;
      this.set(current);
      onUpdate?.(current);
    }
    return current;
  }

  stop() {
    this.watchToken++;
  }
}

/**
 * Submit a job from a panel's button and watch it on `status` (a RunStatus): the button is off meanwhile, a
 * refusal is shown, `onSubmitted` is called when the job is stored and when it ends. The finished job if it
 * was successful, else null.
 */
export async function runJob(button, status, submit, what, onSubmitted) {
  button.disabled = true;
  status.showError(null);
  let job;
  try {
    job = await submit();
  } catch (err) {
    status.root.hidden = false;
    status.showError(`Could not start the ${what}: ${err.message}`);
    button.disabled = false;
    return null;
  }
  onSubmitted?.();
  const done = await status.watch(job);
  button.disabled = false;
  onSubmitted?.();
  return done?.status === "successful" ? done : null;
}

/** Job kinds the page has a view for (the others open as their JSON result). */
const VIEWED = ["simulate", "identify", "sweep", "table2", "calibrate", "study", "stream", "wim"];

/** A one-line description of what a job ran: its vehicles, method, setting (idealised, field-realistic or measured
 * records), inertia, noise, response and error. */
export function describeJob(job, params) {
  if (job.kind === "table2") {
    return [`table2 · ${params?.seeds?.length ?? "?"} seed(s)`,
            params?.setting === "field" ? `field-realistic (realistic setting 2)${params.presets ? ": "
              + params.presets.join(", ") : ""}` : null].filter(Boolean).join(" · ");
  }
  if (job.kind === "study") {
    return [`study · ${params?.trucks ?? "?"} trucks, seed ${params?.seed ?? "?"}`,
            params?.case ? `the form's case, ${caseSetting("study", params.case) ?? "no identification"}`
              : "the default setting, field-realistic"].join(" · ");
  }
  if (job.kind === "stream") return `stream · ${params?.duration ?? "?"} s, seed ${params?.seed ?? "?"}`;
  if (job.kind === "wim") return `wim · ${params?.stream ? `stream ${params.stream.slice(0, 8)}` : "an uploaded record"}`;
  const c = job.kind === "sweep" ? params?.base : params;
  if (!c) return job.kind;
  const vehicles = (c.vehicles || []).map((v) => `${v.kind} ${v.speed} m/s`).join(" + ");
  const parts = [job.kind, vehicles];
  const id = c.identification;
  if (id) {
    parts.push(id.method, caseSetting(job.kind, c), `inertia ${id.inertia ?? "full"}`,
               job.kind === "identify" ? null : `noise ${Math.round((id.noise?.level ?? 0) * 1000) / 10} %`,
               `${id.response ?? "deflection"} @ ${(id.stations || []).join(",")}`);
  }
  if (job.kind === "sweep") parts.push(`over ${Object.keys(params.grid || {}).join(", ")}`);
  const err = job.summary?.axles?.[0]?.error_percent;
  if (typeof err === "number") parts.push(`error ${err.toFixed(2)} %`);
  return parts.filter(Boolean).join(" · ");
}

/** The recent jobs: status, progress, what each ran, created; tick to compare; open, cancel or delete. */
export class JobsPanel {
  constructor(root, {onOpen, onDeleted, onSelect}) {
    this.root = root;
    this.body = root.querySelector("tbody");
    this.total = root.querySelector('[data-testid="jobs-total"]');
    this.message = root.querySelector('[data-testid="jobs-message"]');
    this.onOpen = onOpen;
    this.onDeleted = onDeleted;
    this.onSelect = onSelect;
    this.selected = new Set();
    this.params = new Map();  // job id → its parameters (immutable: fetched once)
    this.timer = null;
    this.busy = false;
    root.querySelector('[data-testid="jobs-refresh"]').addEventListener("click", () => this.refresh());
  }

  async paramsOf(job) {
    if (!this.params.has(job.id)) {
      this.params.set(job.id, api.jobCase(job.id).catch(() => null));
    }
    return this.params.get(job.id);
  }

  toggle(id, on) {
    if (on) this.selected.add(id);
    else this.selected.delete(id);
    for (const box of this.body.querySelectorAll(`input[data-job-id="${id}"]`)) box.checked = on;
    this.onSelect?.([...this.selected]);
  }

  async refresh() {
    clearTimeout(this.timer);
    let page;
    try {
      page = await api.jobs({limit: 25});
    } catch (err) {
      this.message.textContent = `Could not list the jobs: ${err.message}`;
      this.message.hidden = false;
      return;
    }
    this.message.hidden = true;
    this.render(page);
    // Keep refreshing while some job is still running.
    if (page.items.some((j) => !FINISHED.includes(j.status))) {
      this.timer = setTimeout(() => this.refresh(), 1500);
    }
  }

  render(page) {
    this.total.textContent = page.total === page.items.length
      ? `${page.total} job${page.total === 1 ? "" : "s"}`
      : `latest ${page.items.length} of ${page.total}`;
    if (!page.items.length) {
      this.body.replaceChildren(h("tr", {}, h("td", {colspan: 7, class: "hint"}, "No jobs yet.")));
      return;
    }
    this.body.replaceChildren(...page.items.map((job) => this.row(job)));
  }

  row(job) {
    const unfinished = !FINISHED.includes(job.status);
    const pct = Math.round(Number(job.progress) || 0);
    // A sweep opens from its start: its table fills in as its cases finish, and keeps what it did.
    const canOpen = job.status === "successful" || (job.kind === "sweep" && job.status !== "accepted");
    const detail = job.status === "failed" ? job.error || job.message : job.message;
    const warnings = job.warnings || [];
    const comparable = canOpen && (job.kind === "simulate" || job.kind === "identify");
    const what = h("td", {class: "job-what", testid: "job-desc"}, job.kind);
    this.paramsOf(job).then((params) => { what.textContent = describeJob(job, params); what.title = what.textContent; });
    return h("tr", {testid: "job-row", "data-job-id": job.id, "data-status": job.status},
      h("td", {}, comparable ? h("input", {type: "checkbox", testid: "job-compare", "data-job-id": job.id,
                                           checked: this.selected.has(job.id),
                                           "aria-label": `Compare job ${job.id.slice(0, 8)}`,
                                           onchange: (e) => this.toggle(job.id, e.target.checked)}) : null),
      h("td", {}, formatTime(job.created)),
      what,
      h("td", {}, h("span", {class: `badge ${job.status}`}, job.status)),
      h("td", {},
        h("div", {class: "progress mini", role: "progressbar", "aria-valuemin": 0, "aria-valuemax": 100,
                  "aria-valuenow": pct, "aria-label": `progress of job ${job.id.slice(0, 8)}`},
          h("div", {class: "progress-fill", style: `width:${pct}%`})),
        h("span", {class: "num"}, ` ${pct} %`)),
      h("td", {class: "job-detail", title: [detail, ...warnings].filter(Boolean).join("\n")},
        h("code", {}, job.id.slice(0, 8)), " ", detail || "",
        // Said before the run (its sensor layout), kept after its message has moved on.
        warnings.length ? h("div", {class: "job-warnings", testid: "job-warnings", role: "note"},
                            `Warning: ${warnings.join(" ")}`) : null),
      h("td", {class: "actions"},
        VIEWED.includes(job.kind) || !canOpen
          ? h("button", {type: "button", class: "small", disabled: !canOpen, testid: "job-open",
                         title: job.kind === "sweep" ? "Show the sweep's table and chart (the cases done so far while it runs), "
                           + "and load its base case"
                           : job.kind === "table2" ? "Show the reproduced Table 2"
                             : job.kind === "calibrate" ? "Show the factors found (the case stays in the form)"
                             : job.kind === "study" ? "Show the study's COST 323 table and histogram"
                             : job.kind === "stream" || job.kind === "wim" ? "Show it in the traffic panel"
                             : "Show the results and load the case into the form",
                         onclick: () => this.onOpen(job)}, "Open")
          // A kind with no view here: its result document itself.
          : h("a", {class: "button small", testid: "job-open", href: job.links?.result, target: "_blank",
                    rel: "noopener"}, "JSON"),
        h("button", {type: "button", class: "small danger", testid: "job-delete",
                     onclick: (e) => this.remove(job, e.currentTarget)}, unfinished ? "Cancel" : "Delete")));
  }

  async remove(job, button) {
    button.disabled = true;
    try {
      await api.deleteJob(job.id);
    } catch (err) {
      if (err.status !== 404) {
        this.message.textContent = `Could not delete job ${job.id.slice(0, 8)}: ${err.message}`;
        this.message.hidden = false;
      }
    }
    this.onDeleted?.(job);
    await this.refresh();
  }
}
