// The studies ("#/studies"): the newest studies, followed with the list's ETag long-poll.

import { isStatus, STUDIES_PATH } from "./api.js";
import { $, el, globalMessage, showView } from "./dom.js";
import { showError } from "./errors.js";
import { follow } from "./follow.js";
import { badge, progressBar, timeCell } from "./format.js";
import { countText, showRows } from "./rows.js";
import { studyHash } from "./routes.js";
import { byCell, showByColumn } from "./submitters.js";

const LIST_PATH = `${STUDIES_PATH}?limit=50`;

/** Show the studies page and follow the list until `signal` aborts (the next route). */
export function showStudiesPage(signal) {
  showView("studies");
  document.title = "Studies · slipevo";
  follow(LIST_PATH, {
    signal,
    onChange(page) {
      globalMessage("");
      renderStudies(page);
    },
    onError(error) {
      showError(error);
      return !isStatus(error, 401); // the token form's answer shows the page again
    },
  });
}

function renderStudies(page) {
  showRows($("studies-body"), page.data, {
    idOf: (study) => study.id,
    changeKey: (study) => [study.status, study.counts, study.progress, study.name, study.submitted_by],
    fill: fillRow,
    empty: () =>
      el(
        "tr",
        { id: "studies-empty" },
        el("td", { colspan: 6, class: "muted" }, "No studies yet: start one with the form on the Jobs page."),
      ),
  });
  showByColumn($("studies-table"), page.data);
  $("studies-count").textContent = countText(page, "study", "studies");
}

/** "2 succeeded · 1 running · 3 queued": a study's jobs per status (those it has). */
export function countsText(counts) {
  const parts = Object.entries(counts)
    .filter(([, n]) => n > 0)
    .map(([status, n]) => `${n} ${status}`);
  return parts.join(" · ") || "no jobs";
}

function fillRow(row, study) {
  row.dataset.studyId = study.id;
  row.dataset.status = study.status;
  const title = el(
    "td",
    {},
    el("a", { href: studyHash(study.id), class: "job-link" }, study.name),
    el("div", { class: "muted mono small" }, study.id.slice(0, 8)),
  );
  row.replaceChildren(
    title,
    byCell(study.submitted_by),
    el("td", {}, badge(study.status)),
    el("td", { class: "counts" }, countsText(study.counts)),
    el("td", {}, progressBar(study.progress.generation, study.progress.total)),
    el("td", {}, timeCell(study.created_at)),
  );
}
