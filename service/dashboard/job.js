// A job's page ("#/jobs/{id}"): its record followed with the ETag long-poll, its best rule set
// and fitness curve loaded once per new generation, its stability map once it succeeded, and
// the cancel button.

import { api, isStatus, jobPath } from "./api.js";
import { loadBest, resetBest } from "./best.js";
import { $, el, globalMessage, setMessage, showView } from "./dom.js";
import { showError } from "./errors.js";
import { follow, newest } from "./follow.js";
import { badge, progressBar, variantText, when } from "./format.js";
import { loadImage } from "./images.js";
import { studyHash } from "./routes.js";
import { renderSettings } from "./settings.js";
import { isFinished } from "./statuses.js";
import { showSubmitter } from "./submitters.js";

/** The job shown: its id and the signal that ends its page; null before the first. */
let current = null;

function resetPage(id) {
  showView("job");
  $("job-title").textContent = "Job";
  $("job-id").textContent = id;
  $("job-status").replaceChildren();
  $("job-progress").replaceChildren();
  $("job-study").replaceChildren();
  $("job-study").hidden = true;
  showSubmitter("job-submitter", null);
  $("job-settings").replaceChildren();
  delete $("job-settings").dataset.key; // rendered afresh for this visit
  $("job-cancel").hidden = true;
  $("job-cancel-note").hidden = true;
  setMessage($("job-error"), "");
  resetBest();
  $("fitness-placeholder").textContent = "The fitness curve appears after the first generation.";
  $("fitness-placeholder").hidden = false;
  $("map-placeholder").textContent = "The stability map is drawn once the job has succeeded.";
  $("map-placeholder").hidden = false;
}

/** Show job `id` and follow it until `signal` aborts (the next route). */
export function showJobPage(id, signal) {
  resetPage(id);
  current = { id, signal };
  const bestError = (error) => isStatus(error, 404) || showError(error);
  const wantBest = newest(() => loadBest(id, signal), { signal, onError: bestError });
  const plot = (name, g) => `${jobPath(id)}/plots/${name}.png?g=${g}`;
  const wantFitness = newest((g) => loadImage(plot("fitness", g), "fitness-img", signal), { signal });
  const notFound = "The stability map is being computed…";
  const wantMap = newest((g) => loadImage(plot("stability_map", g), "map-img", signal, { notFound }), {
    signal,
  });
  follow(jobPath(id), {
    signal,
    onChange(job) {
      globalMessage("");
      renderJob(job);
      const generation = job.progress.generation;
      if (generation > 0) {
        wantBest(generation);
        wantFitness(generation);
      }
      if (job.status === "succeeded") wantMap(generation);
    },
    onError(error) {
      if (isStatus(error, 404)) {
        globalMessage(`No job has the id ${id}.`);
        return false;
      }
      showError(error);
      return !isStatus(error, 401); // the token form's answer shows the page again
    },
  });
}

function renderJob(job) {
  const title = job.name || `Job ${job.id.slice(0, 8)}`;
  $("job-title").textContent = title;
  document.title = `${title} · slipevo`;
  $("job-status").replaceChildren(badge(job.status, job.cancel_requested));
  const started = job.started_at ? `, started ${when(job.started_at)}` : "";
  const finished = job.finished_at ? `, finished ${when(job.finished_at)}` : "";
  $("job-progress").replaceChildren(
    progressBar(job.progress.generation, job.progress.total),
    el("p", { class: "muted" }, `Created ${when(job.created_at)}${started}${finished}.`),
  );
  const cancellable = !isFinished(job.status);
  $("job-cancel").hidden = !cancellable || job.cancel_requested;
  $("job-cancel-note").hidden = !(cancellable && job.cancel_requested);
  const error = $("job-error");
  if (job.error) {
    error.replaceChildren(el("strong", {}, "Error: "), el("pre", {}, job.error));
    error.hidden = false;
  } else {
    setMessage(error, "");
  }
  showSubmitter("job-submitter", job.submitted_by);
  renderStudy(job);
  renderSettings(job);
}

/** A study's job links its study and names its variant's values. */
function renderStudy(job) {
  const line = $("job-study");
  line.hidden = !job.study_id;
  if (!job.study_id) return;
  const link = el("a", { href: studyHash(job.study_id), id: "job-study-link" }, `study ${job.study_id.slice(0, 8)}`);
  const variant = job.variant ? el("span", { id: "job-variant", class: "mono" }, variantText(job.variant)) : null;
  line.replaceChildren("A job of ", link, variant ? "; its variant: " : "", variant ?? "");
}

async function cancel() {
  if (!current) return;
  const { id, signal } = current;
  const button = $("job-cancel");
  button.disabled = true;
  try {
    const job = await (await api(`${jobPath(id)}/cancel`, { method: "POST" })).json();
    if (!signal.aborted) renderJob(job);
  } catch (error) {
    showError(error);
  } finally {
    button.disabled = false;
  }
}

export function setUpJobPage() {
  $("job-cancel").addEventListener("click", cancel);
}
