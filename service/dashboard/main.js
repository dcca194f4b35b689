// slipevo dashboard: job and study lists, their pages, the submit form and the job workers, on
// the service's /v1 API. ES modules loaded by the browser (index.html loads this one), no
// framework, no build step. Each page follows what it shows with the service's ETag long-poll
// (follow.js); the workers page asks again every few seconds (workers.js).

import { setUpBest } from "./best.js";
import { globalMessage } from "./dom.js";
import { setUpForm } from "./form.js";
import { releaseImages } from "./images.js";
import { setUpJobPage, showJobPage } from "./job.js";
import { showListPage } from "./list.js";
import { showRole } from "./role.js";
import { currentRoute } from "./routes.js";
import { loadStatuses } from "./statuses.js";
import { showStudiesPage } from "./studies.js";
import { setUpStudyPage, showStudyPage } from "./study.js";
import { setUpSubmitterFilter } from "./submitters.js";
import { setUpToken } from "./token.js";
import { showWorkersPage } from "./workers.js";

/** Each route's page: shown with the route's id and the signal that ends it. */
const PAGES = {
  jobs: (id, signal) => showListPage(signal),
  job: showJobPage,
  studies: (id, signal) => showStudiesPage(signal),
  study: showStudyPage,
  workers: (id, signal) => showWorkersPage(signal),
};
/** The nav section of each route's page. */
const SECTIONS = { jobs: "jobs", job: "jobs", studies: "studies", study: "studies", workers: "workers" };

/** The shown page's lifetime: aborted on every route change (its requests too). */
let view = null;

async function route() {
  if (view) view.abort();
  const shown = new AbortController();
  view = shown;
  globalMessage("");
  releaseImages();
  const { page, id } = currentRoute();
  for (const link of document.querySelectorAll("nav [data-section]")) {
    const here = link.dataset.section === SECTIONS[page];
    if (here) link.setAttribute("aria-current", "page");
    else link.removeAttribute("aria-current");
  }
  await loadStatuses(); // the pages tell finished jobs and studies by the service's words
  if (!shown.signal.aborted) PAGES[page](id, shown.signal);
}

setUpToken(() => {
  showRole();
  route();
});
setUpForm();
setUpSubmitterFilter();
setUpJobPage();
setUpStudyPage();
setUpBest();
window.addEventListener("hashchange", route);
showRole();
route();
