// The submit form: its defaults, bounds and model inputs come from GET /v1/defaults; a 422 is
// shown next to the fields it names. "Submit job" posts one job; "Start study" posts a study
// whose base is the job the form describes (and its name, replicates and varied fields).

import { api, detailText, isStatus, STUDIES_PATH } from "./api.js";
import { $, el, setMessage } from "./dom.js";
import { jobHash, studyHash } from "./routes.js";
import { setUpVary, varyRequest, wireVary } from "./vary.js";

const form = $("job-form");

function numberField(name) {
  const text = form.elements.namedItem(name).value.trim();
  if (text === "") return null; // the service says what is missing
  const value = Number(text);
  return Number.isFinite(value) ? value : text;
}

function jobRequest() {
  const request = {
    mode: form.elements.namedItem("mode").value,
    criterion: form.elements.namedItem("criterion").value,
    generations: numberField("generations"),
    population: numberField("population"),
    seed: numberField("seed"),
    grid: {
      angles: {
        min: numberField("angles.min"),
        max: numberField("angles.max"),
        count: numberField("angles.count"),
      },
      stiffness: {
        min: numberField("stiffness.min"),
        max: numberField("stiffness.max"),
        count: numberField("stiffness.count"),
      },
    },
    scenario: { t_max: numberField("t_max"), step_time: numberField("step_time") },
    aggregate: form.elements.namedItem("aggregate").value,
  };
  const heights = stepHeights();
  if (heights) request.scenario.step_heights = heights;
  const name = form.elements.namedItem("name").value.trim();
  if (name) request.name = name;
  request.adapt = form.elements.namedItem("adapt").value;
  for (const input of $("model-inputs").querySelectorAll("input[data-loc]")) {
    const [part, key] = input.dataset.loc.split(".");
    (request[part] ||= {})[key] = numberField(input.name);
  }
  return request;
}

/** One number input per body and rules setting that GET /v1/defaults lists (by its dotted
 *  path, e.g. body.mass): the page names none of them; their defaults, bounds and
 *  descriptions are filled in with the others'. */
function addModelInputs(fields) {
  const box = $("model-inputs");
  if (box.childElementCount > 0) return;
  for (const loc of Object.keys(fields)) {
    const [part, key] = loc.split(".");
    if (part !== "body" && part !== "rules") continue;
    const id = `f-${loc.replace(/[._]/g, "-")}`;
    const input = el("input", { id, name: loc, "data-loc": loc, type: "number", step: "any" });
    const text = `${part === "body" ? "Body" : "Rules"}: ${key.replace(/_/g, " ")}`;
    const label = el("label", { for: id }, text);
    box.append(el("div", { class: "field" }, label, input));
  }
}

/** The terrain set of the form: comma-separated metres (null when empty; a value that is not
 * a number is sent as it is, for the service to name it). */
function stepHeights() {
  const text = form.elements.namedItem("step_heights").value.trim();
  if (text === "") return null;
  return text.split(",").map((part) => {
    const value = Number(part.trim());
    return part.trim() !== "" && Number.isFinite(value) ? value : part.trim();
  });
}

/** The form's defaults and bounds come from the service (GET /v1/defaults), once. */
let formDefaults = null;

export async function loadFormDefaults() {
  if (formDefaults) return;
  try {
    formDefaults = await (await api("/v1/defaults")).json();
  } catch {
    return; // asked again on the next visit of the list (e.g. once the token is given)
  }
  addModelInputs(formDefaults.fields);
  for (const control of form.querySelectorAll("input[data-loc], select[data-loc]")) {
    const loc = control.dataset.loc;
    const value = loc
      .split(".")
      .reduce((node, key) => (node == null ? node : node[key]), formDefaults.job);
    if (control.tagName === "SELECT") {
      for (const option of control.options) option.defaultSelected = option.value === value;
      continue;
    }
    if (value !== undefined) control.defaultValue = value === null ? "" : String(value);
    const field = formDefaults.fields[loc];
    if (!field) continue;
    if (field.ge !== null && field.ge !== undefined) control.min = String(field.ge);
    if (field.le !== null && field.le !== undefined) control.max = String(field.le);
    if (field.description) control.title = field.description;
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
