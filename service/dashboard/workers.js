// The workers ("#/workers"): the job workers the service's registry knows (GET /v1/workers),
// alive ones first, then those gone within the hour; asked again every few seconds while the
// page is shown (a worker's row changes with each heartbeat: there is nothing to long-poll).

import { api, isStatus } from "./api.js";
import { $, el, globalMessage, showView } from "./dom.js";
import { showError } from "./errors.js";
import { sleep } from "./follow.js";
import { badge, timeCell } from "./format.js";
import { jobHash } from "./routes.js";
import { showRows } from "./rows.js";

export const WORKERS_PATH = "/v1/workers";
/** How often the page asks again, ms (a hidden page asks nothing). */
export const REFRESH_MS = 3000;

/** Show the workers page and refresh it until `signal` aborts (the next route). */
export async function showWorkersPage(signal) {
  showView("workers");
  showHeader();
  document.title = "Workers · slipevo";
  while (!signal.aborted) {
    if (document.visibilityState === "visible") {
      try {
        const response = await api(WORKERS_PATH, { signal, cache: "no-store" });
        const page = await response.json();
        if (signal.aborted) return;
        globalMessage("");
        renderWorkers(page);
      } catch (error) {
        if (signal.aborted) return;
        showError(error);
        if (isStatus(error, 401)) return; // the token form's answer shows the page again
      }
    }
    await sleep(REFRESH_MS, signal);
  }
}

function renderWorkers(page) {
  showRows($("workers-body"), page.data, {
    idOf: (worker) => worker.id,
    changeKey: (worker) => [worker.state, worker.heartbeat_at, worker.jobs, worker.jobs_finished, worker.jobs_failed, worker.ray_cpus],
    fill: fillRow,
    empty: () =>
      el(
        "tr",
        { id: "workers-empty" },
        el("td", { colspan: COLUMNS.length, class: "muted" }, "No worker alive or gone within the hour: start one with slipevo worker."),
      ),
  });
  const alive = page.data.filter((worker) => worker.state === "alive").length;
  $("workers-count").textContent = `${alive} alive, ${page.data.length - alive} gone`;
}

/** "local", "ray · 16 CPUs". */
const kindText = (worker) => (worker.ray_cpus === null ? worker.workers : `${worker.workers} · ${worker.ray_cpus} CPUs`);

function jobsCell(worker) {
  const cell = el("td", {}, el("div", {}, `${worker.jobs.length} / ${worker.concurrency}`));
  for (const id of worker.jobs) cell.append(el("div", { class: "small" }, el("a", { href: jobHash(id), class: "mono" }, id.slice(0, 8))));
  return cell;
}

/** "worker-id", then "host · pid 123 · slipevo 0.1.0" under it. */
const titleCell = (worker) =>
  el(
    "td",
    {},
    el("div", { class: "mono small" }, worker.id),
    el("div", { class: "muted small" }, `${worker.host} · pid ${worker.pid} · slipevo ${worker.version}`),
  );

function stateCell(worker) {
  const gone = worker.gone_at ? el("div", { class: "muted small" }, "gone ", timeCell(worker.gone_at)) : null;
  return el("td", {}, badge(worker.state), gone);
}

/** The table's columns, each its header and a worker's cell (the header row is made from them). */
export const COLUMNS = [
  ["Worker", titleCell],
  ["State", stateCell],
  ["Evaluates on", (worker) => el("td", {}, kindText(worker))],
  ["Jobs held", jobsCell],
  ["Finished", (worker) => el("td", { class: "num" }, String(worker.jobs_finished))],
  ["Failed attempts", (worker) => el("td", { class: "num" }, String(worker.jobs_failed))],
  [
    "Last heard",
    (worker) => el("td", {}, timeCell(worker.heartbeat_at), el("div", { class: "muted small" }, "started ", timeCell(worker.started_at))),
  ],
];

/** The header row of the workers' table, from {@link COLUMNS}. */
function showHeader() {
  $("workers-head").replaceChildren(...COLUMNS.map(([header]) => el("th", { scope: "col" }, header)));
}

function fillRow(row, worker) {
  row.dataset.workerId = worker.id;
  row.dataset.state = worker.state;
  row.replaceChildren(...COLUMNS.map(([, cell]) => cell(worker)));
}
