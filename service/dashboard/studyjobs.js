// A study page's jobs: one row per job (by index) with its variant's values, status, progress,
// best so far and a link to its page.

import { $, el } from "./dom.js";
import { badge, percent, progressBar, recovery, recoveryUnit, valueText } from "./format.js";
import { jobHash } from "./routes.js";
import { showRows } from "./rows.js";

/** The varied paths of a study's jobs, in the order their variants name them. */
function variedPaths(jobs) {
  const paths = [];
  for (const job of jobs) for (const path of Object.keys(job.variant)) if (!paths.includes(path)) paths.push(path);
  return paths;
}

function renderHead(paths) {
  const names = ["Job", ...paths, "Status", "Progress", "Best success", "Mean recovery"];
  const key = JSON.stringify(names);
  const head = $("study-jobs-head");
  if (head.dataset.key === key) return;
  head.dataset.key = key;
  head.replaceChildren(
    ...names.map((name, i) => el("th", { scope: "col", class: i > 0 && i <= paths.length ? "mono" : null }, name)),
  );
}

/** Fill the jobs table of `study` (StudyPublic). */
export function renderStudyJobs(study) {
  const paths = variedPaths(study.jobs);
  renderHead(paths);
  const mode = (job) => job.variant.mode ?? (study.request.base || {}).mode;
  showRows($("study-jobs-body"), study.jobs, {
    idOf: (job) => job.job_id,
    changeKey: (job) => [paths, job.status, job.progress, job.best],
    fill(row, job) {
      row.dataset.jobId = job.job_id;
      row.dataset.status = job.status;
      const unit = recoveryUnit(mode(job));
      row.replaceChildren(
        el(
          "td",
          {},
          el("a", { href: jobHash(job.job_id), class: "job-link" }, `#${job.index}`),
          el("div", { class: "muted mono small" }, job.job_id.slice(0, 8)),
        ),
        ...paths.map((path) => el("td", { class: "num" }, path in job.variant ? valueText(job.variant[path]) : "—")),
        el("td", {}, badge(job.status)),
        el("td", {}, progressBar(job.progress.generation, job.progress.total)),
        el("td", { class: "num" }, job.best ? percent(job.best.success_rate) : "—"),
        el("td", { class: "num" }, job.best ? recovery(job.best.mean_recovery, unit) : "—"),
      );
    },
    empty: () => el("tr", {}, el("td", { class: "muted" }, "No jobs.")),
  });
  $("study-jobs-count").textContent = `${study.jobs.length} job${study.jobs.length === 1 ? "" : "s"}`;
}
