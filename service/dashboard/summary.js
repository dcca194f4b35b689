// A study page's summary (GET /v1/studies/{id}/summary): per group of replicates, for each
// figure (success rate, mean recovery) the runs' n, mean ± sd, median, best and the difference
// of means against the reference group with its bootstrap interval and Mann–Whitney p.

import { api, studyPath } from "./api.js";
import { $, el, setMessage } from "./dom.js";
import { downloadOnClick } from "./download.js";
import { showError } from "./errors.js";
import { fixed, percent, recovery, valueText, variantText } from "./format.js";
import { jobHash } from "./routes.js";

/** The summary's figures: their key, title and unit (the summary's; per group, null when
 * the groups' units differ). */
const FIGURES = [
  { key: "success_rate", title: "Success rate", unit: () => "%" },
  { key: "mean_recovery", title: "Mean recovery", unit: (of) => of.recovery_unit },
];

/** The summary shown: its study, the signal that ends its page and the reference group asked
 * for (null: the API's default, the first). */
const shown = { id: null, signal: null, reference: null };

export function resetSummary() {
  Object.assign(shown, { id: null, signal: null, reference: null });
  $("summary-actions").hidden = true;
  $("summary-content").replaceChildren(
    el("p", { class: "placeholder" }, "The summary appears once a run has finished."),
  );
  setMessage($("summary-note"), "");
}

/** Load study `id`'s summary and show it, unless `signal` aborted (then null); returns it. */
export async function loadSummary(id, signal) {
  Object.assign(shown, { id, signal });
  const placeholder = $("summary-content").querySelector(".placeholder");
  if (placeholder) placeholder.textContent = "Computing the summary…";
  const reference = shown.reference;
  const query = reference === null ? "" : `?reference=${reference}`;
  const summary = await (await api(`${studyPath(id)}/summary${query}`, { signal })).json();
  if (signal.aborted) return null;
  if (reference === shown.reference) renderSummary(summary); // else a newer one is coming
  return summary;
}

/** The "Compare with" choice (one option per group) and the CSV link of `summary`. */
function renderActions(summary) {
  const select = $("summary-reference");
  select.replaceChildren(
    ...summary.groups.map((group) =>
      el("option", { value: group.index, selected: group.index === summary.reference }, groupName(group)),
    ),
  );
  $("summary-csv").href = `${studyPath(summary.study_id)}/summary?format=csv&reference=${summary.reference}`;
  $("summary-actions").hidden = summary.groups.length === 0;
}

function chooseReference() {
  if (!shown.id) return;
  shown.reference = Number($("summary-reference").value);
  loadSummary(shown.id, shown.signal).catch((error) => shown.signal.aborted || showError(error));
}

export function setUpSummary() {
  $("summary-reference").addEventListener("change", chooseReference);
  downloadOnClick($("summary-csv"), () => `slipevo-study-${shown.id}-summary.csv`);
}

const groupName = (group) => variantText(group.values) || "all runs";

/** "12.50 ± 3.20" (the sd left out when there is none). */
function meanSd(stats) {
  if (!stats || stats.mean == null) return "—";
  return stats.sd == null ? fixed(stats.mean, 2) : `${fixed(stats.mean, 2)} ± ${fixed(stats.sd, 2)}`;
}

function signed(value) {
  return typeof value === "number" ? `${value > 0 ? "+" : ""}${fixed(value, 2)}` : "—";
}

function versusCells(group, figure) {
  if (!group.versus_reference) return [el("td", { class: "muted" }, "reference"), el("td", {}, "")];
  const versus = group.versus_reference[figure.key];
  if (!versus) return [el("td", { class: "muted", title: "in another unit than the reference's" }, "—"), el("td", {}, "")];
  const interval = `[${signed(versus.ci_low)}, ${signed(versus.ci_high)}]`;
  const p = typeof versus.p_value !== "number" ? "—" : versus.p_value < 0.001 ? "< 0.001" : versus.p_value.toFixed(3);
  return [
    el("td", { class: "num" }, `${signed(versus.difference)} ${interval}`),
    el("td", { class: "num", title: `n ${versus.n} vs ${versus.n_reference}` }, p),
  ];
}

function bestCell(group, figure) {
  const best = group.best;
  if (!best) return el("td", {}, "—");
  return el("td", { class: "num" }, el("a", { href: jobHash(best.job_id) }, fixed(best[figure.key], 2)));
}

function figureTable(summary, figure) {
  const unit = figure.unit(summary) ?? "each group's unit";
  const confidence = Math.round(100 * summary.bootstrap.confidence);
  const reference = summary.groups.find((group) => group.index === summary.reference);
  const names = [
    "Group",
    "n",
    `Mean ± sd (${unit})`,
    "Median",
    "Best run",
    `Δ vs ${reference ? groupName(reference) : "reference"} [${confidence}% CI]`,
    "p (Mann–Whitney)",
  ];
  const body = el("tbody");
  for (const group of summary.groups) {
    const stats = group[figure.key];
    body.append(
      el(
        "tr",
        { "data-group": group.index },
        el("th", { scope: "row" }, groupName(group), figure.unit(summary) ? "" : ` (${figure.unit(group)})`),
        el("td", { class: "num" }, `${group.n} / ${group.runs_total}`),
        el("td", { class: "num" }, meanSd(stats)),
        el("td", { class: "num" }, stats ? fixed(stats.median, 2) : "—"),
        bestCell(group, figure),
        ...versusCells(group, figure),
      ),
    );
  }
  return el(
    "table",
    { class: "rules summary", id: `summary-${figure.key}` },
    el("caption", {}, `${figure.title} of each group's runs (final best, ${unit})`),
    el("thead", {}, el("tr", {}, ...names.map((name) => el("th", { scope: "col" }, name)))),
    body,
  );
}

/** The study's best run: its figures and a link to its job. */
function studyBest(summary) {
  const best = summary.best;
  if (!best) return null;
  const group = summary.groups.find((g) => g.index === best.group);
  const unit = group ? group.recovery_unit : "";
  return el(
    "p",
    { id: "summary-best" },
    "Best run of the study: ",
    el("a", { href: jobHash(best.job_id) }, `#${best.index}`),
    ` (${group ? groupName(group) : `group ${best.group}`}, ${summary.replicate_over} ${valueText(best.replicate)}): `,
    `${percent(best.success_rate)} success, mean recovery ${recovery(best.mean_recovery, unit)}, `,
    `found in generation ${best.generation}.`,
  );
}

function renderSummary(summary) {
  const note = summary.note ? `${summary.note[0].toUpperCase()}${summary.note.slice(1)}.` : "";
  setMessage($("summary-note"), note);
  const { resamples, seed } = summary.bootstrap;
  renderActions(summary);
  $("summary-content").replaceChildren(
    ...FIGURES.map((figure) => figureTable(summary, figure)),
    studyBest(summary),
    el(
      "p",
      { class: "muted small" },
      `Groups differ in everything but ${summary.replicate_over}; sd is the sample's (n − 1); the `,
      `interval a bootstrap of ${resamples} resamples (seed ${seed}); p two-sided.`,
    ),
  );
}
