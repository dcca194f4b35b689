// The form's varied fields (for a study): rows of a path of a job request and its values.
// The paths are those of GET /v1/defaults' job (every field, name aside); how a path's values
// are typed follows its field's kind: numbers, words (the choices of e.g. modes) or, for a
// list field such as the terrain set, lists.

import { $, el } from "./dom.js";
import { flatten } from "./format.js";

/** The service's defaults (GET /v1/defaults), once set. */
let defaults = null;
let rowCount = 0;

/** Whether `path` takes a list (a list-valued field varies over lists). */
function isList(path) {
  const field = defaults.fields[path];
  return Boolean(field && field.kind === "list");
}

/** The choices of a path (e.g. mode's), else null. */
function choices(path) {
  const field = defaults.fields[path];
  return field && field.choices ? field.choices : null;
}

function example(path) {
  if (isList(path)) return "lists, separated by “;”: e.g. 0 ; 0, -0.5, -1";
  const words = choices(path);
  if (words) return `comma-separated: ${words.join(", ")}`;
  const value = path.split(".").reduce((node, key) => (node == null ? node : node[key]), defaults.job);
  return typeof value === "number" ? `comma-separated numbers (the default: ${value})` : "comma-separated";
}

/** One value as typed: a number when it reads as one, else the text (the service names what
 * it refuses). */
function scalar(text) {
  const value = Number(text);
  return text !== "" && Number.isFinite(value) ? value : text;
}

/** The values of a row's text for `path`: "70, 80" → [70, 80]; "0 ; 0, -0.5" → [[0], [0, -0.5]]
 * for a list field; words for a select's field. */
function parseValues(path, text) {
  const split = (part, on) => part.split(on).map((t) => t.trim()).filter((t) => t !== "");
  if (isList(path)) return split(text, ";").map((list) => split(list, ",").map(scalar));
  const words = choices(path);
  return split(text, ",").map(words ? (t) => t : scalar);
}

function setPath(row, path) {
  const input = row.querySelector("input");
  row.querySelector(`label[for="${input.id}"]`).textContent = `Values of ${path}`;
  input.dataset.loc = `study.vary.${path}`;
  input.placeholder = example(path);
  const field = defaults.fields[path];
  input.title = field && field.description ? field.description : "";
}

function addRow() {
  if (!defaults) return;
  const n = rowCount++;
  const paths = Object.keys(flatten(defaults.job)).filter((path) => path !== "name");
  const select = el("select", { id: `f-vary-path-${n}`, name: `vary.path.${n}` });
  for (const path of paths) select.append(el("option", { value: path }, path));
  const input = el("input", { id: `f-vary-values-${n}`, name: `vary.values.${n}`, type: "text" });
  const remove = el("button", { type: "button", class: "link-button", "aria-label": "Remove this varied field" }, "remove");
  const row = el(
    "div",
    { class: "form-grid vary-row" },
    el("div", { class: "field" }, el("label", { for: select.id }, "Varied field"), select),
    el("div", { class: "field" }, el("label", { for: input.id }, "Values"), input),
    el("div", { class: "field vary-remove" }, remove),
  );
  select.addEventListener("change", () => setPath(row, select.value));
  remove.addEventListener("click", () => row.remove());
  $("vary-rows").append(row);
  setPath(row, select.value);
}

/** Set the rows up once the service's defaults are known: one row to begin with. */
export function setUpVary(serviceDefaults) {
  defaults = serviceDefaults;
  if ($("vary-rows").childElementCount === 0) addRow();
}

export function wireVary() {
  $("vary-add").addEventListener("click", addRow);
}

/** The form's `vary`: path → values, rows without values left out (in the rows' order: the
 * first row varies slowest). */
export function varyRequest() {
  const vary = {};
  for (const row of $("vary-rows").querySelectorAll(".vary-row")) {
    const path = row.querySelector("select").value;
    const text = row.querySelector("input").value.trim();
    if (text !== "") vary[path] = parseValues(path, text);
  }
  return vary;
}
