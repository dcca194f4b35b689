// The job list ("#/"): the newest jobs (of one submitter: "#/?submitted_by=NAME"), followed
// with the list's ETag long-poll.

import { isStatus } from "./api.js";
import { $, el, globalMessage, showView } from "./dom.js";
import { showError } from "./errors.js";
import { follow } from "./follow.js";
import { loadFormDefaults } from "./form.js";
import { badge, percent, progressBar, recovery, recoveryUnit, timeCell } from "./format.js";
import { jobHash, listSubmitter, studyHash } from "./routes.js";
import { countText, showRows } from "./rows.js";
import { byCell, showByColumn } from "./submitters.js";

const LIST_PATH = "/v1/jobs?limit=50";

/** The list's path: of the jobs `submitter` submitted, when given. */
const listPath = (submitter) =>
  submitter ? `${LIST_PATH}&submitted_by=${encodeURIComponent(submitter)}` : LIST_PATH;

/** Show the list page and follow the list until `signal` aborts (the next route). */
export function showListPage(signal) {
  showView("list");
  document.title = "slipevo dashboard";
  loadFormDefaults();
  const submitter = listSubmitter();
  $("jobs-by").value = submitter;
  follow(listPath(submitter), {
    signal,
    onChange(page) {
      globalMessage("");
      renderList(page, submitter);
    },
    onError(error) {
      showError(error);
      return !isStatus(error, 401); // the token form's answer shows the page again
    },
  });
}

function renderList(list, submitter) {
  const none = submitter ? `No jobs submitted by ${submitter}.` : "No jobs yet: submit one below.";
  showRows($("jobs-body"), list.data, {
    idOf: (job) => job.id,
    changeKey: (job) => [job.status, job.progress, job.best, job.cancel_requested, job.name, job.submitted_by],
    fill: fillRow,
    empty: () => el("tr", { id: "jobs-empty" }, el("td", { colspan: 9, class: "muted" }, none)),
  });
  showByColumn($("jobs-table"), list.data, Boolean(submitter));
  $("jobs-count").textContent = countText(list, "job") + (submitter ? ` submitted by ${submitter}` : "");
}

function fillRow(row, job) {
  row.dataset.jobId = job.id;
  row.dataset.status = job.status;
  const unit = recoveryUnit(job.mode);
  const label = job.name || job.id.slice(0, 8);
  const link = el("a", { href: jobHash(job.id), class: "job-link" }, label);
  const title = el("td", {}, link);
  if (job.name) title.append(el("div", { class: "muted mono small" }, job.id.slice(0, 8)));
  if (job.study_id) title.append(el("div", { class: "small" }, el("a", { href: studyHash(job.study_id) }, "its study")));
  row.replaceChildren(
    title,
    byCell(job.submitted_by, { filters: true }),
    el("td", {}, badge(job.status, job.cancel_requested)),
    el("td", {}, progressBar(job.progress.generation, job.progress.total)),
    el("td", {}, job.mode),
    el("td", {}, job.criterion),
    el("td", { class: "num" }, job.best ? percent(job.best.success_rate) : "—"),
    el("td", { class: "num" }, job.best ? recovery(job.best.mean_recovery, unit) : "—"),
    el("td", {}, timeCell(job.created_at)),
  );
}
