// The page's routes: "#/" (job list and form) and "#/jobs/{id}" (a job).

export const jobHash = (id) => `#/jobs/${encodeURIComponent(id)}`;

/** The job id of the current route, or null for the list. */
export function routedJobId() {
  const match = location.hash.match(/^#\/jobs\/([^/?#]+)/);
  return match ? decodeURIComponent(match[1]) : null;
}
