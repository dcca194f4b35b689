// How the pages show numbers, times, statuses and progress.

import { el } from "./dom.js";
import { isFinished } from "./statuses.js";

export function fixed(value, digits) {
  return typeof value === "number" && Number.isFinite(value) ? value.toFixed(digits) : "—";
}

export const percent = (value) => (typeof value === "number" ? `${fixed(value, 2)} %` : "—");
export const recoveryUnit = (mode) => (mode === "offline" ? "episodes" : "seconds"); // sim.Mode.recovery_unit

export function recovery(value, unit) {
  return typeof value === "number" && Number.isFinite(value) ? `${fixed(value, 2)} ${unit}` : "—";
}

export function when(iso) {
  if (!iso) return "—";
  const date = new Date(iso);
  return Number.isNaN(date.getTime()) ? iso : date.toLocaleString();
}

export function timeCell(iso) {
  return el("time", { datetime: iso, title: iso }, when(iso));
}

export function badge(status, cancelRequested) {
  const text = cancelRequested && !isFinished(status) ? `${status} (cancelling)` : status;
  return el("span", { class: `badge status-${status}`, "data-status": status }, text);
}

export function progressBar(done, total) {
  const fraction = total > 0 ? Math.min(1, done / total) : 0;
  const bar = el("div", {
    class: "progress",
    role: "progressbar",
    "aria-label": "Generations evaluated",
    "aria-valuemin": 0,
    "aria-valuemax": total,
    "aria-valuenow": done,
  });
  bar.append(
    el("div", { class: "progress-fill", style: `width: ${(fraction * 100).toFixed(1)}%` }),
    el("span", { class: "progress-text" }, `${done} / ${total}`),
  );
  return bar;
}

/** A variant's value as the pages show it: numbers and words as they are, lists in brackets. */
export const valueText = (value) => (Array.isArray(value) ? `[${value.map(valueText).join(", ")}]` : String(value));

/** "body.mass = 80, seed = 3": a variant's values (path → value). */
export const variantText = (variant) =>
  Object.entries(variant || {})
    .map(([path, value]) => `${path} = ${valueText(value)}`)
    .join(", ");

/** A duration in seconds as "45 s", "12 min", "3.5 h". */
export function duration(seconds) {
  if (typeof seconds !== "number" || !Number.isFinite(seconds)) return "—";
  if (seconds < 90) return `${Math.round(seconds)} s`;
  if (seconds < 5400) return `${Math.round(seconds / 60)} min`;
  return `${(seconds / 3600).toFixed(1)} h`;
}

/** The leaves of a request by dotted path, e.g. {grid: {angles: {count: 4}}} → {"grid.angles.count":
 * 4} (lists are leaves). */
export function flatten(value, prefix = "", into = {}) {
  if (value === null || typeof value !== "object" || Array.isArray(value)) {
    into[prefix] = value;
    return into;
  }
  for (const [key, child] of Object.entries(value)) flatten(child, prefix ? `${prefix}.${key}` : key, into);
  return into;
}
