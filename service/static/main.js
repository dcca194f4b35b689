// slipevo dashboard: job list, job pages and the submit form, on the service's /v1 API.
// ES modules loaded by the browser (index.html loads this one), no framework, no build step.
// Each page follows what it shows with the service's ETag long-poll (follow.js).

import { setUpBest } from "./best.js";
import { globalMessage } from "./dom.js";
import { setUpForm } from "./form.js";
import { releaseImages } from "./images.js";
import { setUpJobPage, showJobPage } from "./job.js";
import { showListPage } from "./list.js";
import { routedJobId } from "./routes.js";
import { setUpToken } from "./token.js";

/** The shown page's lifetime: aborted on every route change (its requests too). */
let view = null;

function route() {
  if (view) view.abort();
  view = new AbortController();
  globalMessage("");
  releaseImages();
  const id = routedJobId();
  if (id === null) showListPage(view.signal);
  else showJobPage(id, view.signal);
}

setUpToken(route);
setUpForm();
setUpJobPage();
setUpBest();
window.addEventListener("hashchange", route);
route();
