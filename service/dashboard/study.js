// A study's page ("#/studies/{id}"): its record followed with the ETag long-poll (status,
// counts, progress, times, ETA, its request and every job with a link to the job's page), its
// summary and both figures loaded again whenever another run finished, and the cancel button.

import { api, isStatus, studyPath } from "./api.js";
import { $, el, globalMessage, showView } from "./dom.js";
import { showError } from "./errors.js";
import { follow, newest } from "./follow.js";
import { badge, duration, flatten, progressBar, valueText, variantText, when } from "./format.js";
import { loadImage } from "./images.js";
import { countsText } from "./studies.js";
import { renderStudyJobs } from "./studyjobs.js";
import { isFinished } from "./statuses.js";
import { showSubmitter } from "./submitters.js";
import { loadSummary, resetSummary, setUpSummary } from "./summary.js";

/** The study shown: its id and the signal that ends its page; null before the first. */
let current = null;

const PLACEHOLDERS = {
  "curves-placeholder": "The curves appear once a run has finished.",
  "boxes-placeholder": "The boxes appear once a run has finished.",
};

function resetPage(id) {
  showView("study");
  $("study-title").textContent = "Study";
  $("study-id").textContent = id;
  for (const part of ["study-status", "study-progress", "study-request", "study-jobs-head", "study-jobs-body"]) {
    $(part).replaceChildren();
  }
  delete $("study-request").dataset.key;
  $("study-jobs-count").textContent = "";
  $("study-cancel").hidden = true;
  $("study-cancel-note").hidden = true;
  showSubmitter("study-submitter", null);
  resetSummary();
  for (const [placeholder, text] of Object.entries(PLACEHOLDERS)) {
    $(placeholder).textContent = text;
    $(placeholder).hidden = false;
  }
}

/** Runs finished (succeeded, failed or cancelled): the version of a study's results. */
const finishedRuns = (study) =>
  Object.entries(study.counts).reduce((sum, [status, n]) => sum + (isFinished(status) ? n : 0), 0);

/** Show study `id` and follow it until `signal` aborts (the next route). */
export function showStudyPage(id, signal) {
  resetPage(id);
  current = { id, signal };
  const plot = (name) => `${studyPath(id)}/plots/${name}?format=png`;
  const results = newest(
    async () => {
      const summary = await loadSummary(id, signal);
      if (!summary || summary.runs_finished === 0) return; // no run to draw
      await Promise.all([
        loadImage(plot("curves"), "curves-img", signal),
        loadImage(plot("boxes"), "boxes-img", signal),
      ]);
    },
    { signal, onError: (error) => isStatus(error, 404) || showError(error) },
  );
  follow(studyPath(id), {
    signal,
    onChange(study) {
      globalMessage("");
      renderStudy(study);
      const finished = finishedRuns(study);
      if (finished > 0) results(finished);
    },
    onError(error) {
      if (isStatus(error, 404)) {
        globalMessage(`No study has the id ${id}.`);
        return false;
      }
      showError(error);
      return !isStatus(error, 401); // the token form's answer shows the page again
    },
  });
}

function renderStudy(study) {
  $("study-title").textContent = study.name;
  document.title = `${study.name} · slipevo`;
  $("study-status").replaceChildren(badge(study.status));
  const times = [`Created ${when(study.created_at)}`];
  if (study.started_at) times.push(`started ${when(study.started_at)}`);
  if (study.finished_at) times.push(`finished ${when(study.finished_at)}`);
  else if (study.eta_seconds != null) times.push(`about ${duration(study.eta_seconds)} to go`);
  $("study-progress").replaceChildren(
    progressBar(study.progress.generation, study.progress.total),
    el("p", { id: "study-counts" }, `${study.variants} jobs: ${countsText(study.counts)}`),
    el("p", { class: "muted" }, `${times.join(", ")}.`),
  );
  showSubmitter("study-submitter", study.submitted_by);
  const finished = isFinished(study.status);
  $("study-cancel").hidden = finished || $("study-cancel-note").hidden === false;
  if (finished) $("study-cancel-note").hidden = true;
  renderRequest(study);
  renderStudyJobs(study);
}

/** The study's request: its base (as submitted: what it left out is the default), its varied
 * fields and replicates; the base's fields by path ("grid.angles.count = 4"), as a variant's. */
function renderRequest(study) {
  const request = study.request || {};
  const items = [
    ["Base job", variantText(flatten(request.base || {})) || "the defaults"],
    ...varyItems(request.vary),
    ["Replicates", request.replicates ? `${request.replicates} (${study.replicate_over})` : "—"],
    ["Groups over", study.replicate_over],
    ["Work budget", `${study.budget.lane_steps.toLocaleString()} lane-steps`],
  ];
  const key = JSON.stringify(items);
  const list = $("study-request");
  if (list.dataset.key === key) return;
  list.dataset.key = key;
  list.replaceChildren(...items.flatMap(([term, value]) => [el("dt", {}, term), el("dd", {}, value)]));
}

/** The varied fields as [term, values] items: one factorial (an object), or a union of them
 * (a list of objects, each its own set). */
function varyItems(vary) {
  const sets = Array.isArray(vary) ? vary : [vary || {}];
  return sets.flatMap((set, index) =>
    Object.entries(set).map(([path, values]) => [
      sets.length > 1 ? `Set ${index + 1} varies ${path}` : `Varies ${path}`,
      values.map(valueText).join(" · "),
    ]),
  );
}

async function cancel() {
  if (!current) return;
  const { id, signal } = current;
  const button = $("study-cancel");
  button.disabled = true;
  try {
    const study = await (await api(`${studyPath(id)}/cancel`, { method: "POST" })).json();
    if (signal.aborted) return;
    $("study-cancel-note").hidden = isFinished(study.status);
    renderStudy(study);
  } catch (error) {
    showError(error);
  } finally {
    button.disabled = false;
  }
}

export function setUpStudyPage() {
  $("study-cancel").addEventListener("click", cancel);
  setUpSummary();
}
