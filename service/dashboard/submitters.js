// Who submitted what: the "By" column of the job and study lists (hidden while no row has a
// submitter: a service without per-person tokens records none), the job list's filter by
// submitter ("#/?submitted_by=NAME") and the "Submitted by" line of a job's and a study's page.

import { $, el } from "./dom.js";
import { jobsHash } from "./routes.js";

/** Show the table's "By" column (cells of class "by") when any of `items` has a submitter or
 * the list is filtered by one. */
export function showByColumn(table, items, filtered = false) {
  table.classList.toggle("hide-by", !filtered && !items.some((item) => item.submitted_by));
}

/** A list's "By" cell: the submitter, as a button that filters the job list by them when
 * `filters` (the job list), else as text; "—" for none. */
export function byCell(name, { filters = false } = {}) {
  if (!name) return el("td", { class: "by muted" }, "—");
  if (!filters) return el("td", { class: "by" }, name);
  const button = el("button", { type: "button", class: "link-button by-filter", title: `Only the jobs submitted by ${name}` }, name);
  button.addEventListener("click", () => {
    location.hash = jobsHash(name);
  });
  return el("td", { class: "by" }, button);
}

/** The "Submitted by NAME" line of a page (`id`: its <p>), hidden for none. */
export function showSubmitter(id, name) {
  const line = $(id);
  line.hidden = !name;
  line.replaceChildren(...(name ? ["Submitted by ", el("strong", { class: "submitter" }, name)] : []));
}

/** Wire the job list's filter form: its submitter goes in the route ("#/?submitted_by=NAME";
 * empty: every job). */
export function setUpSubmitterFilter() {
  $("jobs-filter").addEventListener("submit", (event) => {
    event.preventDefault();
    location.hash = jobsHash($("jobs-by").value.trim());
  });
}
