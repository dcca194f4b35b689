// A job's best rule set: its readable form as the API renders it (`rendering`, also read into
// a table), its figures overall and per terrain, and its downloads (JSON; CSV with the token).

import { api, jobPath } from "./api.js";
import { download, downloadOnClick } from "./download.js";
import { $, el } from "./dom.js";
import { percent, recovery } from "./format.js";

/** The names of the rendering's parameters, as the table shows them (others as they are). */
const PARAMETERS = { angle: "Angle of attack", stiffness: "Leg stiffness" };

/** The best rule set shown (what "Download JSON" saves); null before the first. */
let shown = null;

export function resetBest() {
  shown = null;
  $("best-content").replaceChildren(
    el("p", { class: "placeholder" }, "The best rule set appears after the first generation."),
  );
  $("best-actions").hidden = true;
}

/** Load job `jobId`'s best rule set (GET …/best) and show it, unless `signal` aborted. */
export async function loadBest(jobId, signal) {
  const best = await (await api(`${jobPath(jobId)}/best`, { signal })).json();
  if (!signal.aborted) renderBest(best);
}

/** The rules of a rendering as rows [parameter, direction, rise, fall], e.g. "angle: Decrease,
 * rise Unfixed 0.21, fall Fixed 0.63; stiffness: …" → [["angle", "Decrease", "Unfixed 0.21",
 * "Fixed 0.63"], …]; null for a rendering that does not read so (then only the text shows). */
export function ruleRows(rendering) {
  const rows = [];
  for (const part of rendering.split(";")) {
    const match = part.trim().match(/^(.+?):\s*(.+?),\s*rise\s+(.+?),\s*fall\s+(.+)$/);
    if (!match) return null;
    rows.push(match.slice(1));
  }
  return rows;
}

function rulesTable(rows) {
  const head = ["Parameter", "Direction", "Rise", "Fall"].map((name) => el("th", { scope: "col" }, name));
  const body = el("tbody");
  for (const [name, ...rule] of rows) {
    body.append(
      el("tr", {}, el("th", { scope: "row" }, PARAMETERS[name] || name), ...rule.map((text) => el("td", {}, text))),
    );
  }
  return el(
    "table",
    { class: "rules", id: "best-table" },
    el("caption", {}, "Adaptation rules (rise: the learning signal grew, fall: it did not)"),
    el("thead", {}, el("tr", {}, ...head)),
    body,
  );
}

/** The best rule set's figures per terrain (GET …/best's terrains). */
function terrainTable(terrains, unit) {
  const body = el("tbody");
  for (const terrain of terrains) {
    body.append(
      el(
        "tr",
        {},
        el("th", { scope: "row" }, `${terrain.step_height} m`),
        el("td", {}, percent(terrain.success_rate)),
        el("td", {}, recovery(terrain.mean_recovery, unit)),
      ),
    );
  }
  const head = ["Step", "Success rate", "Mean recovery"].map((name) => el("th", { scope: "col" }, name));
  return el(
    "table",
    { class: "rules", id: "best-terrains" },
    el("caption", {}, "Per terrain (step height at the step time)"),
    el("thead", {}, el("tr", {}, ...head)),
    body,
  );
}

function renderBest(best) {
  shown = best;
  const unit = best.recovery_unit;
  const final = best.status === "succeeded" ? "final" : "best so far";
  const figures = el(
    "dl",
    { class: "figures" },
    el("dt", {}, "Success rate"),
    el("dd", { id: "best-success" }, percent(best.success_rate)),
    el("dt", {}, "Mean recovery"),
    el("dd", { id: "best-recovery" }, recovery(best.mean_recovery, unit)),
    el("dt", {}, "Found in generation"),
    el("dd", {}, `${best.generation} (${best.generations_evaluated} evaluated, ${final})`),
  );
  const rows = ruleRows(best.rendering);
  const terrains = Array.isArray(best.terrains) && best.terrains.length ? terrainTable(best.terrains, unit) : null;
  $("best-content").replaceChildren(
    el("p", { class: "rendering mono", id: "best-rendering" }, best.rendering),
    rows ? rulesTable(rows) : null,
    figures,
    terrains,
    el("p", { class: "muted mono small" }, `genome: ${best.genome.map((g) => String(g)).join(", ")}`),
  );
  $("best-csv").href = `${jobPath(best.job_id)}/best?format=csv`;
  $("best-actions").hidden = false;
}

/** Wire the download buttons: the JSON is the /best document shown, the CSV is fetched with the
 * token. */
export function setUpBest() {
  $("best-download").addEventListener("click", () => {
    if (!shown) return;
    const text = `${JSON.stringify(shown, null, 2)}\n`;
    download(`slipevo-${shown.job_id}-best.json`, new Blob([text], { type: "application/json" }));
  });
  downloadOnClick($("best-csv"), () => `slipevo-${shown.job_id}-best.csv`);
}
