// The job list ("#/"): the newest jobs, followed with the list's ETag long-poll.

import { isStatus } from "./api.js";
import { $, el, globalMessage } from "./dom.js";
import { showError } from "./errors.js";
import { follow } from "./follow.js";
import { loadFormDefaults } from "./form.js";
import { badge, percent, progressBar, recovery, recoveryUnit, timeCell } from "./format.js";
import { jobHash } from "./routes.js";

const LIST_PATH = "/v1/jobs?limit=50";

/** Show the list page and follow the list until `signal` aborts (the next route). */
export function showListPage(signal) {
  $("job-view").hidden = true;
  $("list-view").hidden = false;
  document.title = "slipevo dashboard";
  loadFormDefaults();
  follow(LIST_PATH, {
    signal,
    onChange(page) {
      globalMessage("");
      renderList(page);
    },
    onError(error) {
      showError(error);
      return !isStatus(error, 401); // the token form's answer shows the page again
    },
  });
}

function renderList(list) {
  const body = $("jobs-body");
  const rows = new Map();
  for (const row of body.querySelectorAll("tr[data-job-id]")) rows.set(row.dataset.jobId, row);
  for (const row of body.querySelectorAll("tr:not([data-job-id])")) row.remove();
  const keep = new Set();
  let previous = null;
  for (const job of list.data) {
    keep.add(job.id);
    const row = rows.get(job.id) || el("tr", { "data-job-id": job.id });
    fillRow(row, job);
    const next = previous ? previous.nextSibling : body.firstChild;
    if (row !== next) body.insertBefore(row, next);
    previous = row;
  }
  for (const [id, row] of rows) if (!keep.has(id)) row.remove();
  if (list.data.length === 0) {
    body.append(
      el("tr", { id: "jobs-empty" }, el("td", { colspan: 8, class: "muted" }, "No jobs yet: submit one below.")),
    );
  }
  const shown = list.data.length;
  $("jobs-count").textContent =
    list.count > shown ? `newest ${shown} of ${list.count}` : `${list.count} job${list.count === 1 ? "" : "s"}`;
}

function fillRow(row, job) {
  // Rebuild the cells only when the job changed, so links keep focus between answers.
  const key = JSON.stringify([job.status, job.progress, job.best, job.cancel_requested, job.name]);
  if (row.dataset.key === key) return;
  row.dataset.key = key;
  row.dataset.status = job.status;
  const unit = recoveryUnit(job.mode);
  const label = job.name || job.id.slice(0, 8);
  const link = el("a", { href: jobHash(job.id), class: "job-link" }, label);
  const title = el("td", {}, link);
  if (job.name) title.append(el("div", { class: "muted mono small" }, job.id.slice(0, 8)));
  row.replaceChildren(
    title,
    el("td", {}, badge(job.status, job.cancel_requested)),
    el("td", {}, progressBar(job.progress.generation, job.progress.total)),
    el("td", {}, job.mode),
    el("td", {}, job.criterion),
    el("td", { class: "num" }, job.best ? percent(job.best.success_rate) : "—"),
    el("td", { class: "num" }, job.best ? recovery(job.best.mean_recovery, unit) : "—"),
    el("td", {}, timeCell(job.created_at)),
  );
}
