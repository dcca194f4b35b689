// The page's routes: "#/" (job list and form), "#/jobs/{id}" (a job), "#/studies" (the
// studies), "#/studies/{id}" (a study) and "#/workers" (the job workers).

export const jobHash = (id) => `#/jobs/${encodeURIComponent(id)}`;
export const studyHash = (id) => `#/studies/${encodeURIComponent(id)}`;
export const STUDIES_HASH = "#/studies";
export const WORKERS_HASH = "#/workers";

/** The current route: `{ page: "jobs" | "job" | "studies" | "study" | "workers", id }` (id
 * null for the lists). */
export function currentRoute() {
  if (/^#\/workers(?:[/?#]|$)/.test(location.hash)) return { page: "workers", id: null };
  const match = location.hash.match(/^#\/(jobs|studies)(?:\/([^/?#]+))?/);
  if (!match) return { page: "jobs", id: null };
  const [, section, id] = match;
  if (id === undefined) return { page: section, id: null };
  return { page: section === "jobs" ? "job" : "study", id: decodeURIComponent(id) };
}
