// The words of a job's and a study's status as the service declares them (GET /v1/defaults'
// statuses, from service/choices.py): which states are final. Asked for before a page shows.

import { api } from "./api.js";

/** The final states (a Set), once the service said them. */
let finished = null;
/** The request for them while one is under way. */
let asking = null;

async function ask() {
  try {
    finished = new Set((await (await api("/v1/defaults")).json()).statuses.finished);
  } catch {
    /* asked again on the next page (e.g. once the token is given): its own requests say why */
  } finally {
    asking = null;
  }
}

/** Ask the service for its statuses unless it said them (one request at a time). */
export function loadStatuses() {
  if (finished) return Promise.resolve();
  if (!asking) asking = ask();
  return asking;
}

/** Whether `status` is final (none is until the service said which are). */
export const isFinished = (status) => finished !== null && finished.has(status);
