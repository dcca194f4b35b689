// The submit form: its job fields are built from GET /v1/defaults (one control per field of
// `fields`, by its dotted path, grouped as the request nests them; each control's kind,
// choices, unit, default, bounds and help are the field's, so the page names none of them); a
// 422 is shown next to the fields it names. "Submit job" posts one job; "Start study" posts a
// study whose base is the job the form describes (and its name, replicates and varied fields).

import { api, detailText, isStatus, STUDIES_PATH } from "./api.js";
import { $, el, setMessage } from "./dom.js";
import { jobHash, studyHash } from "./routes.js";
import { setUpVary, varyRequest, wireVary } from "./vary.js";

const form = $("job-form");

/** The form's defaults and fields come from the service (GET /v1/defaults), once. */
let formDefaults = null;

function numberField(name) {
  const text = form.elements.namedItem(name).value.trim();
  if (text === "") return null; // the service says what is missing
  const value = Number(text);
  return Number.isFinite(value) ? value : text;
}

/** A list field's numbers: comma-separated (null when empty; a value that is not a number is
 * sent as it is, for the service to name it). */
function listField(name) {
  const text = form.elements.namedItem(name).value.trim();
  if (text === "") return null;
  return text.split(",").map((part) => {
    const value = Number(part.trim());
    return part.trim() !== "" && Number.isFinite(value) ? value : part.trim();
  });
}

/** The value of the control of `path`, as the request takes it (undefined: left out). */
function valueOf(path, field) {
  const control = form.elements.namedItem(path);
  if (field.kind === "choice") return control.value;
  if (field.kind === "boolean") return control.checked;
  if (field.kind === "list") return listField(path);
  if (field.kind === "text") return control.value.trim() || undefined;
  return numberField(path);
}

/** The job the form describes: every field the user set (a field left at its default is left
 * out, the service's default, unless the request must give it), nested as its path says. */
function jobRequest() {
  const request = {};
  for (const [path, field] of Object.entries(formDefaults.fields)) {
    const value = valueOf(path, field);
    if (value === undefined) continue;
    if (!field.required && JSON.stringify(value) === JSON.stringify(field.default)) continue;
    const keys = path.split(".");
    const last = keys.pop();
    keys.reduce((node, key) => (node[key] ||= {}), request)[last] = value;
  }
  return request;
}

const capital = (text) => text.charAt(0).toUpperCase() + text.slice(1);

/** "Body: mass (kg)", "Generations": a field's label from its path and unit. */
function labelText(path, field) {
  const parts = path.split(".").map((part) => part.replace(/_/g, " "));
  const name = parts.pop();
  const text = parts.length > 0 ? `${capital(parts.join(" "))}: ${name}` : capital(name);
  return field.unit ? `${text} (${field.unit})` : text;
}

/** The control of one field, by its kind. */
function control(path, field) {
  const attrs = { id: `f-${path.replace(/[._]/g, "-")}`, name: path, "data-loc": path };
  if (field.kind === "choice") {
    return el("select", attrs, ...field.choices.map((choice) => el("option", { value: choice }, choice)));
  }
  if (field.kind === "boolean") return el("input", { ...attrs, type: "checkbox" });
  if (field.kind === "list") {
    const count = `${field.min_count ?? 0} to ${field.max_count ?? "any"}`;
    return el("input", { ...attrs, type: "text", placeholder: `optional: ${count} values, comma-separated` });
  }
  if (field.kind === "text") return el("input", { ...attrs, type: "text" });
  return el("input", { ...attrs, type: "number", step: field.kind === "integer" ? "1" : "any" });
}

/** One labelled control per field of GET /v1/defaults, in the request's order: the top-level
 * fields in grids of their own, a nested part's (e.g. body, grid.angles) in its fieldset. */
function addFields(fields) {
  const box = $("job-fields");
  if (box.childElementCount > 0) return;
  let grid = null;
  let group = null;
  for (const [path, field] of Object.entries(fields)) {
    const parent = path.split(".").slice(0, -1).join(".");
    if (grid === null || parent !== group) {
      group = parent;
      grid = el("div", { class: "form-grid" });
      if (parent === "") {
        box.append(grid);
      } else {
        const legend = el("legend", {}, capital(parent.replace(/[._]/g, " ")));
        box.append(el("fieldset", { "data-loc": parent }, legend, grid));
      }
    }
    const input = control(path, field);
    const label = el("label", { for: input.id }, labelText(path, field));
    grid.append(el("div", { class: "field" }, label, input));
  }
}

export async function loadFormDefaults() {
  if (formDefaults) return;
  try {
    formDefaults = await (await api("/v1/defaults")).json();
  } catch {
    return; // asked again on the next visit of the list (e.g. once the token is given)
  }
  addFields(formDefaults.fields);
  for (const [loc, field] of Object.entries(formDefaults.fields)) {
    const control = form.elements.namedItem(loc);
    const value = field.default;
    if (field.description || field.help) control.title = field.description || field.help;
    if (control.tagName === "SELECT") {
      for (const option of control.options) option.defaultSelected = option.value === value;
      continue;
    }
    if (field.kind === "boolean") {
      control.defaultChecked = value === true;
      continue;
    }
    control.defaultValue = value === null || value === undefined ? "" : String(value);
    if (field.kind === "list") continue; // the bounds are each value's
    if (field.ge !== null && field.ge !== undefined) control.min = String(field.ge);
    if (field.le !== null && field.le !== undefined) control.max = String(field.le);
  }
  setUpVary(formDefaults);
  form.dataset.defaults = "loaded";
}

function clearFormErrors() {
  for (const node of form.querySelectorAll(".field-error")) node.remove();
  for (const node of form.querySelectorAll("[aria-invalid]")) {
    node.removeAttribute("aria-invalid");
    node.removeAttribute("aria-describedby");
  }
  setMessage($("form-errors"), "");
}

/** The form control (or fieldset) of a 422 error's loc, e.g. ["body", "grid", "angles"]
 * (the longest part of it that names one, no shorter than `least`). */
function controlAt(path, least = 1) {
  for (let n = path.length; n >= least; n--) {
    const node = form.querySelector(`[data-loc="${CSS.escape(path.slice(0, n).join("."))}"]`);
    if (node) return node;
  }
  return null;
}

/** The control of a 422 error's loc; a study's (service/studies.py): ["body", "base", …] is
 * the job's part of the form, ["body", "vary", INDEX, …field] a variant's field (its varied
 * field's values when it is varied, else the job's field), the others the study's own. */
function controlFor(loc, study) {
  const path = loc[0] === "body" ? loc.slice(1) : loc.slice();
  if (!study) return controlAt(path);
  if (path[0] === "base") return controlAt(path.slice(1));
  if (path[0] === "vary" && typeof path[1] === "number") {
    const field = path.slice(2);
    const varied = controlAt(["study", "vary", ...field], 3);
    if (varied || field.length > 0) return varied || controlAt(field) || controlAt(["study", "vary"]);
  }
  return controlAt(["study", ...path]);
}

function labelFor(node) {
  if (node.tagName === "FIELDSET") return node.querySelector("legend").textContent;
  const label = form.querySelector(`label[for="${node.id}"]`);
  return label ? label.firstChild.textContent.trim() : node.name;
}

function showFormErrors(detail, status, study) {
  const errors = Array.isArray(detail)
    ? detail.map((d) => ({ loc: Array.isArray(d.loc) ? d.loc : [], msg: d.msg }))
    : [{ loc: [], msg: detailText(status, detail) }];
  const list = el("ul");
  errors.forEach((error, index) => {
    const node = controlFor(error.loc, study);
    const where = error.loc.filter((part) => part !== "body").join(".") || "request";
    list.append(el("li", {}, el("strong", {}, `${node ? labelFor(node) : where}: `), error.msg));
    if (node) {
      const id = `field-error-${index}`;
      const note = el("p", { class: "field-error", id }, error.msg);
      if (node.tagName === "FIELDSET") node.append(note);
      else node.after(note);
      node.setAttribute("aria-invalid", "true");
      const described = node.getAttribute("aria-describedby");
      node.setAttribute("aria-describedby", described ? `${described} ${id}` : id);
    }
  });
  const box = $("form-errors");
  box.replaceChildren(el("p", {}, `The service refused the ${study ? "study" : "job"}:`), list);
  box.hidden = false;
}

/** The form's study: its name, the job as its base, its varied fields and replicates. */
function studyRequest() {
  const base = jobRequest();
  delete base.name; // a study names its jobs
  const request = { name: form.elements.namedItem("study.name").value.trim(), base, vary: varyRequest() };
  const replicates = numberField("study.replicates");
  if (replicates !== null) request.replicates = replicates;
  return request;
}

/** Post the job (or the study) and show its page. */
async function post(study) {
  if (study) {
    const created = await (await api(STUDIES_PATH, { method: "POST", body: studyRequest() })).json();
    location.hash = studyHash(created.id);
  } else {
    const job = await (await api("/v1/jobs", { method: "POST", body: jobRequest() })).json();
    location.hash = jobHash(job.id);
  }
}

async function submit(event) {
  event.preventDefault();
  clearFormErrors();
  const button = event.submitter && event.submitter.type === "submit" ? event.submitter : $("submit-button");
  const study = button.id === "study-button";
  const what = study ? "study" : "job";
  const label = button.textContent;
  button.disabled = true;
  button.textContent = "Submitting…";
  try {
    await post(study);
  } catch (error) {
    if (isStatus(error, 401)) {
      setMessage($("form-errors"), "Enter the API token above, then submit again.");
    } else if (isStatus(error, 422)) {
      showFormErrors(error.detail, error.status, study);
    } else {
      setMessage($("form-errors"), `The ${what} was not submitted: ${error.message}`);
    }
  } finally {
    button.disabled = false;
    button.textContent = label;
  }
}

export function setUpForm() {
  form.addEventListener("submit", submit);
  form.addEventListener("reset", clearFormErrors);
  wireVary();
}
