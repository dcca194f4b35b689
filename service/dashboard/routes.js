// The page's routes: "#/" (job list and form; "#/?submitted_by=NAME": the jobs NAME submitted),
// "#/jobs/{id}" (a job), "#/studies" (the studies), "#/studies/{id}" (a study) and "#/workers"
// (the job workers).

export const jobHash = (id) => `#/jobs/${encodeURIComponent(id)}`;
export const studyHash = (id) => `#/studies/${encodeURIComponent(id)}`;
export const STUDIES_HASH = "#/studies";
export const WORKERS_HASH = "#/workers";

/** The job list's route, of the jobs `submitter` submitted when given. */
export const jobsHash = (submitter) => (submitter ? `#/?submitted_by=${encodeURIComponent(submitter)}` : "#/");

/** The submitter the job list's route names ("#/?submitted_by=NAME"), or "". */
export function listSubmitter() {
  const query = location.hash.split("?")[1] || "";
  return new URLSearchParams(query).get("submitted_by") || "";
}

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
