// Fetch wrappers for the axleload web API. Every failure becomes an ApiError with the HTTP status
// and, for 422 responses, the API's `detail` list ({loc, msg, type}).

export class ApiError extends Error {
  constructor(status, detail, message) {
    super(message);
    this.name = "ApiError";
    this.status = status;
    this.detail = detail;
  }

  /** The 422 validation messages as [{loc: [...], msg}] (empty for other errors). */
  get fieldErrors() {
    if (!Array.isArray(this.detail)) return [];
    return this.detail.filter((d) => d && typeof d === "object" && "msg" in d);
  }
}

function describe(status, statusText, detail) {
  if (Array.isArray(detail)) {
    return detail.map((d) => {
      const loc = Array.isArray(d.loc) ? d.loc.filter((p) => p !== "body").join(".") : "";
      return loc ? `${loc}: ${d.msg}` : String(d.msg ?? JSON.stringify(d));
    }).join("\n");
  }
  if (typeof detail === "string" && detail) return detail;
  return `HTTP ${status} ${statusText || ""}`.trim();
}

const TOKEN_KEY = "axleload.token";

/** The service's API token, when it asks for one (kept for this tab only). */
export const token = {
  get: () => sessionStorage.getItem(TOKEN_KEY),
  set: (value) => (value ? sessionStorage.setItem(TOKEN_KEY, value) : sessionStorage.removeItem(TOKEN_KEY)),
};

async function request(method, path, body) {
  const init = {method, headers: {Accept: "application/json"}};
  if (token.get()) init.headers.Authorization = `Bearer ${token.get()}`;
  if (body instanceof FormData) {
    init.body = body;  // multipart: the browser sets the boundary
  } else if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  let resp;
  try {
    resp = await fetch(path, init);
  } catch (err) {
    throw new ApiError(0, null, `Cannot reach the server (${err.message}).`);
  }
  if (resp.status === 204) return null;
  const text = await resp.text();
  let data = null;
  if (text) {
    try {
      data = JSON.parse(text);
    } catch {
      data = text;
    }
  }
  if (resp.status === 401) window.dispatchEvent(new CustomEvent("axleload:unauthorized"));
  if (!resp.ok) {
    const detail = data && typeof data === "object" ? data.detail : data;
    throw new ApiError(resp.status, detail, describe(resp.status, resp.statusText, detail));
  }
  return data;
}

/** The multipart body of a case (JSON text) and its measured records (a CSV file). */
function caseAndRecords(caseFile, csvFile) {
  const body = new FormData();
  body.append("case", JSON.stringify(caseFile));
  body.append("measurements", csvFile);
  return body;
}

export const api = {
  health: () => request("GET", "/api/health"),
  presets: () => request("GET", "/api/presets"),
  preset: (name) => request("GET", `/api/presets/${encodeURIComponent(name)}`),
  submitJob: (caseFile) => request("POST", "/api/jobs", caseFile),
  job: (id) => request("GET", `/api/jobs/${encodeURIComponent(id)}`),
  jobs: ({offset = 0, limit = 20} = {}) => request("GET", `/api/jobs?offset=${offset}&limit=${limit}`),
  result: (id) => request("GET", `/api/jobs/${encodeURIComponent(id)}/result`),
  /** The parameters a job was submitted with: its case, or for a sweep the sweep body {base, grid, seeds}. */
  jobCase: (id) => request("GET", `/api/jobs/${encodeURIComponent(id)}/case`),
  submitSweep: (sweep) => request("POST", "/api/sweeps", sweep),
  caseResult: (id, index) => request("GET", caseResultUrl(id, index)),
  deleteJob: (id) => request("DELETE", `/api/jobs/${encodeURIComponent(id)}`),
  influence: (body) => request("POST", "/api/bridges/influence", body),
  modes: (body) => request("POST", "/api/bridges/modes", body),
  /** The case the server would run: {valid: true, case} with defaults filled, or {valid: false, errors}. */
  resolve: (caseFile) => request("POST", "/api/cases/resolve", caseFile),
  /** Record views of a result (noisy records, reconstruction, residual, decomposition, road); null if none. */
  views: (id, index) => request("GET", `/api/jobs/${encodeURIComponent(id)}${index === undefined || index === null
    ? "" : `/cases/${Number(index)}`}/views`).catch((err) => { if (err.status === 404) return null; throw err; }),
  modesFiles: () => request("GET", "/api/modes"),
  uploadModes: (file, name) => {
    const body = new FormData();
    body.append("file", file);
    if (name) body.append("name", name);
    return request("POST", "/api/modes", body);
  },
  identify: (caseFile, csvFile) => request("POST", "/api/identify", caseAndRecords(caseFile, csvFile)),
  /** body: {seeds, setting?, presets?} (POST /api/reproductions/table2). */
  submitTable2: (body) => request("POST", "/api/reproductions/table2", body),
  /** A calibration job: the case's vehicles cross its bridge alone, their static loads taken as weighed. */
  submitCalibration: (caseFile) => request("POST", "/api/calibrations", caseFile),
  /** The same from measured records of the weighed truck's crossing (a measurements CSV). */
  calibrateFromRecords: (caseFile, csvFile) =>
    request("POST", "/api/calibrations/records", caseAndRecords(caseFile, csvFile)),
  /** A COST 323 accuracy study: {case?, trucks, seed}. */
  submitStudy: (body) => request("POST", "/api/studies", body),
  /** A finished calibration's model saved as a file a case names: {name, job, factors}. */
  saveCalibratedModel: (id) => request("POST", `/api/models/from-job/${encodeURIComponent(id)}`),
  /** The calibrated model files on the server, newest first: name, times, what each holds (or why it is unusable). */
  calibratedModels: () => request("GET", "/api/models"),
  deleteCalibratedModel: (name) => request("DELETE", `/api/models/${encodeURIComponent(name)}`),
  /** A simulated traffic stream: {case (an installation), duration, seed}. */
  submitStream: (body) => request("POST", "/api/streams", body),
  /** Weigh a stream job's record: {case, stream (its id), options}. */
  submitWim: (body) => request("POST", "/api/wim", body),
  /** Weigh a record file of your own (CSV or HDF5) through an installation. */
  weighRecord: (caseFile, file, options) => {
    const body = new FormData();
    body.append("case", JSON.stringify(caseFile));
    body.append("measurements", file);
    body.append("options", JSON.stringify(options || {}));
    return request("POST", "/api/wim/records", body);
  },
  wimTimeline: (id) => request("GET", `/api/wim/${encodeURIComponent(id)}/timeline`),
  wimForces: (id, index) => request("GET", `/api/wim/${encodeURIComponent(id)}/vehicles/${Number(index)}/forces`),
};

export const resultUrl = (id, format) =>
  `/api/jobs/${encodeURIComponent(id)}/result${format ? `?format=${format}` : ""}`;

/** One case of a sweep: /api/jobs/{id}/cases/{i} (JSON, or ?format=csv|npz). */
export const caseResultUrl = (id, index, format) =>
  `/api/jobs/${encodeURIComponent(id)}/cases/${Number(index)}${format ? `?format=${format}` : ""}`;

export const FINISHED = ["successful", "failed", "dismissed"];
