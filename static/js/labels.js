// What a run was, in words the whole page shares: identified from measured records, or simulated, and
// then idealised (the simulating model itself, exact axle paths, the whole bridge's accelerations) or
// field-realistic (another model, axle detectors, accelerometers or no inertia term), or partly idealised.
// Chart titles, exports, the jobs list and the compare legend all say it with these functions.
import {fmt} from "./util.js";

/** Whether a result has a truth to compare with: a simulated (true) force for some axle. */
export function hasTruth(result) {
  return (result?.axles || []).some((a) => Array.isArray(a.true_force));
}

/** Whether an axle has a reference weight (its static load) for an error and a COST 323 class. */
export const hasReference = (axle) => typeof axle?.static_load === "number";

/** Whether the result is an identification from measured (uploaded) records rather than a simulation. */
export function isMeasured(result, job = null) {
  if (job?.kind === "identify") return true;
  const ident = result?.identification;
  if (!ident) return false;
  return Boolean(ident.noise_note) || String(ident.model?.note || "").startsWith("measured") || !hasTruth(result);
}

const IDEAL = "idealised";
const REAL = "field-realistic";

/** The setting from its three parts' idealisations (true: idealised, false: realistic, null: not applicable). */
function settingOf(parts) {
  const known = parts.filter((p) => p !== null);
  if (known.every((p) => p)) return IDEAL;
  if (known.every((p) => !p)) return REAL;
  return "partly idealised";
}

function inertiaWords(inertia, accelerometers) {
  if (inertia === "full") return "inertia from the whole bridge's accelerations";
  if (inertia === "sensors") return `inertia from accelerometers${accelerometers?.length ? ` ${accelerometers.join(", ")}` : ""}`;
  if (inertia === "none") return "no inertia term";
  return inertia ? `inertia ${inertia}` : "";
}

/**
 * A result's label: `setting` ("measured records", "idealised", "field-realistic", "partly idealised"),
 * `parts` (model, axle paths, inertia in words) and `text` (the setting and its parts, one line).
 */
export function runLabel(result, job = null) {
  const ident = result?.identification;
  if (!ident) return {setting: "simulation only", parts: [], text: "simulation only (no identification)"};
  const moses = ident.method === "moses";
  const inertia = moses ? null : inertiaWords(ident.inertia, ident.accelerometers);
  const detectors = ident.kinematics?.source === "detectors";
  if (isMeasured(result, job)) {
    const own = ident.model?.note?.includes("identification.model");
    const model = own ? `the case's bridge with identification.model (${ident.model?.label ?? "given"})` : "the case's bridge model";
    const paths = detectors ? `axle paths from the recorded detector hits (${ident.kinematics.label})`
      : "axle paths from the case's speeds, spacings and entry times (assumed, not measured)";
    const parts = [model, paths, inertia].filter(Boolean);
    return {setting: "measured records", parts, text: `measured records: ${parts.join("; ")}`};
  }
  const simulating = ident.model?.simulating_model === true
    || String(ident.model?.label || "").startsWith("simulating model");
  const model = simulating ? "the simulating model (no model error)" : `model error: ${ident.model?.label ?? "another model"}`;
  const paths = detectors ? `axle paths from detectors (${ident.kinematics.label})` : "exact axle paths";
  const setting = settingOf([simulating, !detectors, moses ? null : ident.inertia === "full"]);
  const parts = [model, paths, inertia].filter(Boolean);
  return {setting, parts, text: `${setting}: ${parts.join("; ")}`};
}

/** The same label from a job's submitted case (the jobs list has no result to read): a short form. */
export function caseSetting(kind, c) {
  const id = c?.identification;
  if (!id) return null;
  if (kind === "identify") return "measured records";
  const m = id.model;
  const simulating = !m || (!m.file && !m.bridge && !m.calibration && !m.mesh && m.n_modes == null
    && m.damping_ratio == null && (m.stiffness_factor ?? 1) === 1 && (m.mass_factor ?? 1) === 1);
  const detectors = id.kinematics?.source === "detectors";
  const inertia = id.method === "moses" ? null : (id.inertia ?? "full") === "full";
  return settingOf([simulating, !detectors, inertia]);
}

/** The run's settings as a caption for an exported figure: method, response, stations, label, noise, λ. */
export function runCaption(result, job = null) {
  const ident = result?.identification;
  const id = job?.id ? `job ${job.id.slice(0, 8)}` : "";
  if (!ident) return [id, "simulation only"].filter(Boolean).join(" · ");
  const noise = ident.noise ? `noise ${fmt(100 * ident.noise.level, 1)} % (${ident.noise.model}, seed ${ident.noise.seed ?? "random"})`
    : ident.noise_note ? "measured records (their own noise)" : "";
  const lam = typeof ident.regularization === "number" && ident.method !== "moses"
    ? `λ = ${ident.regularization.toExponential(2)}${ident.regularization_rule ? ` (${ident.regularization_rule})` : ""}` : "";
  const b = result.bridge;
  const span = typeof b?.length === "number" ? `span ${b.length} m${typeof b.width === "number" ? ` × ${b.width} m` : ""}` : "";
  return [id, `${ident.method} method`, `${ident.response} at ${(ident.stations || []).join(", ")}`, span, noise, lam,
          runLabel(result, job).text].filter(Boolean).join(" · ");
}

/** A study's setting in the same words: idealised, field-realistic or partly idealised, and its parts. */
export function studyLabel(s) {
  const simulating = !s.model || String(s.model).startsWith("simulating model");
  const detectors = Boolean(s.kinematics && s.kinematics !== "exact");
  const setting = settingOf([simulating, !detectors, s.inertia === "full"]);
  const parts = [simulating ? "the simulating model (no model error)" : `model error: ${s.model}`,
                 detectors ? "axle paths from detectors" : "exact axle paths", inertiaWords(s.inertia, s.accelerometers)];
  return {setting, parts, text: `${setting}: ${parts.join("; ")}`};
}
