// slipevo dashboard: job list, job pages and the submit form, on the service's /v1 API.
// Plain script, no framework, no build step. Routes: "#/" (jobs and form), "#/jobs/{id}".
"use strict";

(() => {
  const TOKEN_KEY = "slipevo.apiToken";
  const POLL_MS = 1000;
  const RETRY_MS = 3000; // how often a missing image (404) is asked for again
  const $ = (id) => document.getElementById(id);

  // ---- API --------------------------------------------------------------------------------

  class ApiError extends Error {
    constructor(status, detail, message) {
      super(message);
      this.status = status;
      this.detail = detail;
    }
  }

  function storedToken() {
    try {
      return localStorage.getItem(TOKEN_KEY) || "";
    } catch {
      return "";
    }
  }

  function authHeaders(extra) {
    const headers = new Headers(extra || {});
    const token = storedToken();
    if (token) headers.set("Authorization", `Bearer ${token}`);
    return headers;
  }

  function detailText(status, detail) {
    if (typeof detail === "string") return detail;
    if (Array.isArray(detail)) return detail.map((d) => d.msg).join("; ");
    return `the service answered ${status}`;
  }

  /** fetch() with the token; a non-2xx answer throws ApiError (a 401 shows the token form).
   * GETs revalidate the browser's copy (the service answers 304 to its ETag). */
  async function api(path, { method = "GET", body } = {}) {
    const headers = authHeaders();
    const init = { method, headers, cache: method === "GET" ? "no-cache" : "no-store" };
    if (body !== undefined) {
      headers.set("Content-Type", "application/json");
      init.body = JSON.stringify(body);
    }
    let response;
    try {
      response = await fetch(path, init);
    } catch {
      throw new ApiError(0, null, "the service does not answer");
    }
    if (response.status === 401) askForToken();
    if (!response.ok) {
      let detail = null;
      try {
        detail = (await response.json()).detail;
      } catch {
        /* not JSON */
      }
      throw new ApiError(response.status, detail, detailText(response.status, detail));
    }
    return response;
  }

  const jobPath = (id) => `/v1/jobs/${encodeURIComponent(id)}`;

  // ---- token ------------------------------------------------------------------------------

  let awaitingToken = false;

  function askForToken() {
    const panel = $("token-panel");
    const message = $("token-message");
    if (storedToken()) {
      message.textContent = "The saved token was refused: enter the service's token.";
      message.hidden = false;
    }
    if (!awaitingToken) {
      awaitingToken = true;
      panel.hidden = false;
      $("token-input").focus();
    }
  }

  function updateTokenButton() {
    $("token-forget").hidden = !storedToken();
  }

  $("token-form").addEventListener("submit", (event) => {
    event.preventDefault();
    const value = $("token-input").value.trim();
    if (!value) return;
    try {
      localStorage.setItem(TOKEN_KEY, value);
    } catch {
      /* private mode: the token lasts for this page only */
    }
    $("token-input").value = "";
    $("token-message").hidden = true;
    $("token-panel").hidden = true;
    awaitingToken = false;
    updateTokenButton();
    route();
  });

  $("token-forget").addEventListener("click", () => {
    try {
      localStorage.removeItem(TOKEN_KEY);
    } catch {
      /* nothing stored */
    }
    updateTokenButton();
    route();
  });

  // ---- formatting -------------------------------------------------------------------------

  function el(tag, attrs, ...children) {
    const node = document.createElement(tag);
    for (const [key, value] of Object.entries(attrs || {})) {
      if (value === undefined || value === null || value === false) continue;
      if (key === "class") node.className = value;
      else if (key === "text") node.textContent = value;
      else node.setAttribute(key, value === true ? "" : String(value));
    }
    for (const child of children) {
      if (child !== null && child !== undefined) {
        node.append(child instanceof Node ? child : document.createTextNode(String(child)));
      }
    }
    return node;
  }

  function fixed(value, digits) {
    return typeof value === "number" && Number.isFinite(value) ? value.toFixed(digits) : "—";
  }

  const percent = (value) => (typeof value === "number" ? `${fixed(value, 2)} %` : "—");
  const recoveryUnit = (mode) => (mode === "offline" ? "episodes" : "seconds"); // sim.Mode.recovery_unit

  function recovery(value, unit) {
    return typeof value === "number" && Number.isFinite(value) ? `${fixed(value, 2)} ${unit}` : "—";
  }

  function when(iso) {
    if (!iso) return "—";
    const date = new Date(iso);
    return Number.isNaN(date.getTime()) ? iso : date.toLocaleString();
  }

  function timeCell(iso) {
    return el("time", { datetime: iso, title: iso }, when(iso));
  }

  function badge(status, cancelRequested) {
    const text = cancelRequested && !isFinished(status) ? `${status} (cancelling)` : status;
    return el("span", { class: `badge status-${status}`, "data-status": status }, text);
  }

  const isFinished = (status) => ["succeeded", "failed", "cancelled"].includes(status);

  function progressBar(done, total) {
    const fraction = total > 0 ? Math.min(1, done / total) : 0;
    const bar = el("div", {
      class: "progress",
      role: "progressbar",
      "aria-label": "Generations evaluated",
      "aria-valuemin": 0,
      "aria-valuemax": total,
      "aria-valuenow": done,
    });
    bar.append(
      el("div", { class: "progress-fill", style: `width: ${(fraction * 100).toFixed(1)}%` }),
      el("span", { class: "progress-text" }, `${done} / ${total}`),
    );
    return bar;
  }

  function setMessage(node, text) {
    node.textContent = text || "";
    node.hidden = !text;
  }

  // ---- polling and routing ----------------------------------------------------------------

  let viewSeq = 0; // bumped on every route change: stale answers are dropped
  let timer = null;

  function poll(tick) {
    const seq = ++viewSeq;
    clearTimeout(timer);
    const loop = async () => {
      if (seq !== viewSeq) return;
      let again = true;
      if (document.visibilityState === "visible" && !awaitingToken) {
        try {
          again = (await tick(seq)) !== false;
        } catch (error) {
          if (seq === viewSeq) showGlobalError(error);
        }
      }
      if (seq === viewSeq && again) timer = setTimeout(loop, POLL_MS);
    };
    loop();
  }

  function showGlobalError(error) {
    if (error instanceof ApiError && error.status === 401) return; // the token form says it
    setMessage($("global-message"), `Error: ${error.message}`);
  }

  function route() {
    const match = location.hash.match(/^#\/jobs\/([^/?#]+)/);
    setMessage($("global-message"), "");
    releaseImages();
    if (match) showJobView(decodeURIComponent(match[1]));
    else showListView();
  }

  // A hidden page skips its polls (see poll()); they resume within a second once it is shown.
  window.addEventListener("hashchange", route);

  // ---- job list ---------------------------------------------------------------------------

  function showListView() {
    $("job-view").hidden = true;
    $("list-view").hidden = false;
    document.title = "slipevo dashboard";
    loadFormDefaults();
    poll(refreshList);
  }

  async function refreshList(seq) {
    const page = await (await api("/v1/jobs?limit=50")).json();
    if (seq !== viewSeq) return;
    setMessage($("global-message"), "");
    renderList(page);
  }

  function renderList(list) {
    const body = $("jobs-body");
    const rows = new Map();
    for (const row of body.querySelectorAll("tr[data-job-id]")) rows.set(row.dataset.jobId, row);
    for (const row of body.querySelectorAll("tr:not([data-job-id])")) row.remove();
    const keep = new Set();
    let previous = null;
    for (const job of list.data) {
      keep.add(job.id);
      const row = rows.get(job.id) || el("tr", { "data-job-id": job.id });
      fillRow(row, job);
      const next = previous ? previous.nextSibling : body.firstChild;
      if (row !== next) body.insertBefore(row, next);
      previous = row;
    }
    for (const [id, row] of rows) if (!keep.has(id)) row.remove();
    if (list.data.length === 0) {
      body.append(
        el("tr", { id: "jobs-empty" }, el("td", { colspan: 8, class: "muted" }, "No jobs yet: submit one below.")),
      );
    }
    const shown = list.data.length;
    $("jobs-count").textContent =
      list.count > shown ? `newest ${shown} of ${list.count}` : `${list.count} job${list.count === 1 ? "" : "s"}`;
  }

  function fillRow(row, job) {
    // Rebuild the cells only when the job changed, so links keep focus between polls.
    const key = JSON.stringify([job.status, job.progress, job.best, job.cancel_requested, job.name]);
    if (row.dataset.key === key) return;
    row.dataset.key = key;
    row.dataset.status = job.status;
    const unit = recoveryUnit(job.mode);
    const label = job.name || job.id.slice(0, 8);
    const link = el("a", { href: `#/jobs/${encodeURIComponent(job.id)}`, class: "job-link" }, label);
    const title = el("td", {}, link);
    if (job.name) title.append(el("div", { class: "muted mono small" }, job.id.slice(0, 8)));
    row.replaceChildren(
      title,
      el("td", {}, badge(job.status, job.cancel_requested)),
      el("td", {}, progressBar(job.progress.generation, job.progress.total)),
      el("td", {}, job.mode),
      el("td", {}, job.criterion),
      el("td", { class: "num" }, job.best ? percent(job.best.success_rate) : "—"),
      el("td", { class: "num" }, job.best ? recovery(job.best.mean_recovery, unit) : "—"),
      el("td", {}, timeCell(job.created_at)),
    );
  }

  // ---- submit form ------------------------------------------------------------------------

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

  async function loadFormDefaults() {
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

  /** The form control (or fieldset) of a 422 error's loc, e.g. ["body", "grid", "angles"]. */
  function controlFor(loc) {
    const path = loc[0] === "body" ? loc.slice(1) : loc.slice();
    while (path.length > 0) {
      const node = form.querySelector(`[data-loc="${CSS.escape(path.join("."))}"]`);
      if (node) return node;
      path.pop();
    }
    return null;
  }

  function labelFor(node) {
    if (node.tagName === "FIELDSET") return node.querySelector("legend").textContent;
    const label = form.querySelector(`label[for="${node.id}"]`);
    return label ? label.firstChild.textContent.trim() : node.name;
  }

  function showFormErrors(detail, status) {
    const errors = Array.isArray(detail)
      ? detail.map((d) => ({ loc: Array.isArray(d.loc) ? d.loc : [], msg: d.msg }))
      : [{ loc: [], msg: detailText(status, detail) }];
    const list = el("ul");
    errors.forEach((error, index) => {
      const node = controlFor(error.loc);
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
    box.replaceChildren(el("p", {}, "The service refused the job:"), list);
    box.hidden = false;
  }

  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    clearFormErrors();
    const button = $("submit-button");
    button.disabled = true;
    button.textContent = "Submitting…";
    try {
      const job = await (await api("/v1/jobs", { method: "POST", body: jobRequest() })).json();
      location.hash = `#/jobs/${encodeURIComponent(job.id)}`;
    } catch (error) {
      if (error instanceof ApiError && error.status === 401) {
        setMessage($("form-errors"), "Enter the API token above, then submit again.");
      } else if (error instanceof ApiError && error.status === 422) {
        showFormErrors(error.detail, error.status);
      } else {
        setMessage($("form-errors"), `The job was not submitted: ${error.message}`);
      }
    } finally {
      button.disabled = false;
      button.textContent = "Submit job";
    }
  });

  form.addEventListener("reset", clearFormErrors);

  // ---- job page ---------------------------------------------------------------------------

  /** What the open job page has loaded; reset on every route change. */
  let page = null;
  const objectUrls = {}; // image id -> object URL shown

  function releaseImages() {
    for (const [id, url] of Object.entries(objectUrls)) {
      URL.revokeObjectURL(url);
      delete objectUrls[id];
      const img = $(id);
      img.removeAttribute("src");
      img.hidden = true;
    }
  }

  function showJobView(id) {
    $("list-view").hidden = true;
    $("job-view").hidden = false;
    page = {
      id,
      job: null,
      best: null,
      bestGeneration: -1,
      images: {
        "fitness-img": { generation: -1, tried: 0, busy: false },
        "map-img": { generation: -1, tried: 0, busy: false },
      },
    };
    $("job-title").textContent = "Job";
    $("job-id").textContent = id;
    $("job-status").replaceChildren();
    $("job-progress").replaceChildren();
    $("job-settings").replaceChildren();
    delete $("job-settings").dataset.key; // rendered afresh for this visit
    $("job-cancel").hidden = true;
    $("job-cancel-note").hidden = true;
    setMessage($("job-error"), "");
    $("best-content").replaceChildren(
      el("p", { class: "placeholder" }, "The best rule set appears after the first generation."),
    );
    $("best-actions").hidden = true;
    $("fitness-placeholder").textContent = "The fitness curve appears after the first generation.";
    $("fitness-placeholder").hidden = false;
    $("map-placeholder").textContent = "The stability map is drawn once the job has succeeded.";
    $("map-placeholder").hidden = false;
    poll((seq) => refreshJob(seq, page));
  }

  async function refreshJob(seq, current) {
    let job;
    try {
      job = await (await api(jobPath(current.id))).json();
    } catch (error) {
      if (error instanceof ApiError && error.status === 404) {
        if (seq === viewSeq) setMessage($("global-message"), `No job has the id ${current.id}.`);
        return false; // stop polling
      }
      throw error;
    }
    if (seq !== viewSeq) return false;
    setMessage($("global-message"), "");
    current.job = job;
    renderJob(job);
    const generation = job.progress.generation;
    if (generation > 0) {
      if (current.bestGeneration !== generation) loadBest(seq, current, generation);
      loadImage(seq, current, "fitness-img", "fitness", generation);
    }
    if (job.status === "succeeded") loadImage(seq, current, "map-img", "stability_map", generation);
    return true;
  }

  function renderJob(job) {
    const title = job.name || `Job ${job.id.slice(0, 8)}`;
    $("job-title").textContent = title;
    document.title = `${title} · slipevo`;
    $("job-status").replaceChildren(badge(job.status, job.cancel_requested));
    const started = job.started_at ? `, started ${when(job.started_at)}` : "";
    const finished = job.finished_at ? `, finished ${when(job.finished_at)}` : "";
    $("job-progress").replaceChildren(
      progressBar(job.progress.generation, job.progress.total),
      el("p", { class: "muted" }, `Created ${when(job.created_at)}${started}${finished}.`),
    );
    const cancellable = job.status === "queued" || job.status === "running";
    $("job-cancel").hidden = !cancellable || job.cancel_requested;
    $("job-cancel-note").hidden = !(cancellable && job.cancel_requested);
    const error = $("job-error");
    if (job.error) {
      error.replaceChildren(el("strong", {}, "Error: "), el("pre", {}, job.error));
      error.hidden = false;
    } else {
      setMessage(error, "");
    }
    renderSettings(job);
  }

  function bodyText(b) {
    const start = `start ${b.start_height} m at ${b.start_speed} m/s`;
    return `${b.mass} kg, leg ${b.leg_length} m, g ${b.gravity} m/s², ${start}`;
  }

  function rulesText(r) {
    const fixed = `fixed ${r.fixed_step_angle}° / ${r.fixed_step_stiffness} N/m`;
    const gain = `gain ${r.gain_angle}° / ${r.gain_stiffness} N/m`;
    return `${fixed}, ${gain}, threshold ${r.threshold}, ${r.max_episodes} episodes`;
  }

  function renderSettings(job) {
    const s = job.settings || {};
    const grid = s.grid || {};
    const scenario = s.scenario || {};
    const axis = (a, unit) => (a ? `${a.min} – ${a.max}${unit}, ${a.count} values` : "—");
    const items = [
      ["Mode", job.mode],
      ["Criterion", job.criterion],
      ["Generations", s.generations ?? job.progress.total],
      ["Population", s.population],
      ["Seed", s.seed],
      ["Priority", job.priority],
      ["Start angles", axis(grid.angles, "°")],
      ["Start stiffnesses", axis(grid.stiffness, " N/m")],
      ["Time limit", scenario.t_max !== undefined ? `${scenario.t_max} s (step ${scenario.dt} s)` : "—"],
      ["Terrain", terrainText(scenario, s.aggregate)],
      ["Adapts", s.adapt ?? "—"],
      ["Body", s.body ? bodyText(s.body) : "—"],
      ["Rules", s.rules ? rulesText(s.rules) : "—"],
      ["Attempts", (job.attempts || []).length],
    ];
    const key = JSON.stringify(items);
    const list = $("job-settings");
    if (list.dataset.key === key) return;
    list.dataset.key = key;
    list.replaceChildren(
      ...items.flatMap(([term, value]) => [el("dt", {}, term), el("dd", {}, value ?? "—")]),
    );
  }

  function terrainText(scenario, aggregate) {
    if (Array.isArray(scenario.step_heights)) {
      const heights = scenario.step_heights.join(", ");
      return `terrain set: steps of ${heights} m at ${scenario.step_time} s (${aggregate || "mean"} over the terrains)`;
    }
    return scenario.step_height ? `${scenario.step_height} m at ${scenario.step_time} s` : "flat";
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
    return el(
      "table",
      { class: "rules", id: "best-terrains" },
      el("caption", {}, "Per terrain (step height at the step time)"),
      el(
        "thead",
        {},
        el(
          "tr",
          {},
          el("th", { scope: "col" }, "Step"),
          el("th", { scope: "col" }, "Success rate"),
          el("th", { scope: "col" }, "Mean recovery"),
        ),
      ),
      body,
    );
  }

  async function loadBest(seq, current, generation) {
    if (current.bestBusy) return;
    current.bestBusy = true;
    try {
      const best = await (await api(`${jobPath(current.id)}/best`)).json();
      if (seq !== viewSeq) return;
      current.best = best;
      current.bestGeneration = generation;
      renderBest(best, current.job);
    } catch (error) {
      if (!(error instanceof ApiError && error.status === 404) && seq === viewSeq) showGlobalError(error);
    } finally {
      current.bestBusy = false;
    }
  }

  function describeRule(genes, offset) {
    const mode = (gene) => (gene === 1 ? "Fixed" : "Unfixed");
    return {
      direction: genes[offset] === 1 ? "Increase" : "Decrease",
      rise: `${mode(genes[offset + 1])} ${fixed(genes[offset + 3], 2)}`,
      fall: `${mode(genes[offset + 2])} ${fixed(genes[offset + 4], 2)}`,
    };
  }

  function renderBest(best, job) {
    const genes = best.genome;
    const table = el(
      "table",
      { class: "rules", id: "best-table" },
      el("caption", {}, "Adaptation rules (rise: the learning signal grew, fall: it did not)"),
      el(
        "thead",
        {},
        el(
          "tr",
          {},
          el("th", { scope: "col" }, "Parameter"),
          el("th", { scope: "col" }, "Direction"),
          el("th", { scope: "col" }, "Rise"),
          el("th", { scope: "col" }, "Fall"),
        ),
      ),
    );
    const body = el("tbody");
    for (const [name, offset] of [
      ["Angle of attack", 0],
      ["Leg stiffness", 5],
    ]) {
      const rule = describeRule(genes, offset);
      body.append(
        el(
          "tr",
          {},
          el("th", { scope: "row" }, name),
          el("td", {}, rule.direction),
          el("td", {}, rule.rise),
          el("td", {}, rule.fall),
        ),
      );
    }
    table.append(body);
    const unit = best.recovery_unit || recoveryUnit(job && job.mode);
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
    const terrains = Array.isArray(best.terrains) && best.terrains.length ? [terrainTable(best.terrains, unit)] : [];
    $("best-content").replaceChildren(
      el("p", { class: "rendering mono", id: "best-rendering" }, best.rendering),
      table,
      figures,
      ...terrains,
      el("p", { class: "muted mono small" }, `genome: ${genes.map((g) => String(g)).join(", ")}`),
    );
    $("best-csv").href = `${jobPath(best.job_id)}/best?format=csv`;
    $("best-actions").hidden = false;
  }

  /** fetch → blob → object URL: an <img src> cannot carry the bearer token. */
  async function loadImage(seq, current, imgId, plot, generation) {
    const slot = current.images[imgId];
    const now = Date.now();
    if (slot.busy || slot.generation === generation || now - slot.tried < (slot.tried ? RETRY_MS : 0)) {
      return;
    }
    slot.busy = true;
    slot.tried = now;
    const placeholder = $(imgId === "fitness-img" ? "fitness-placeholder" : "map-placeholder");
    try {
      const url = `${jobPath(current.id)}/plots/${plot}.png?g=${generation}`;
      const blob = await (await api(url)).blob();
      if (seq !== viewSeq) return;
      const objectUrl = URL.createObjectURL(blob);
      const img = $(imgId);
      await new Promise((resolve) => {
        img.onload = img.onerror = resolve;
        img.src = objectUrl;
      });
      if (seq !== viewSeq) {
        URL.revokeObjectURL(objectUrl);
        return;
      }
      if (objectUrls[imgId]) URL.revokeObjectURL(objectUrls[imgId]);
      objectUrls[imgId] = objectUrl;
      img.hidden = false;
      placeholder.hidden = true;
      slot.generation = generation;
      slot.tried = 0;
    } catch (error) {
      if (seq !== viewSeq) return;
      if (error instanceof ApiError && error.status === 404) {
        if (!objectUrls[imgId] && imgId === "map-img") {
          placeholder.textContent = "The stability map is being computed…";
        }
      } else if (!objectUrls[imgId]) {
        placeholder.textContent = `The image could not be loaded: ${error.message}`;
      }
    } finally {
      slot.busy = false;
    }
  }

  function download(name, blob) {
    const url = URL.createObjectURL(blob);
    const link = el("a", { href: url, download: name });
    document.body.append(link);
    link.click();
    link.remove();
    setTimeout(() => URL.revokeObjectURL(url), 1000);
  }

  $("best-download").addEventListener("click", () => {
    if (!page || !page.best) return;
    const text = `${JSON.stringify(page.best, null, 2)}\n`;
    download(`slipevo-${page.id}-best.json`, new Blob([text], { type: "application/json" }));
  });

  $("best-csv").addEventListener("click", async (event) => {
    event.preventDefault(); // the link alone would not carry the token
    if (!page) return;
    try {
      const blob = await (await api(`${jobPath(page.id)}/best?format=csv`)).blob();
      download(`slipevo-${page.id}-best.csv`, blob);
    } catch (error) {
      showGlobalError(error);
    }
  });

  $("job-cancel").addEventListener("click", async () => {
    if (!page) return;
    const button = $("job-cancel");
    button.disabled = true;
    try {
      const job = await (await api(`${jobPath(page.id)}/cancel`, { method: "POST" })).json();
      renderJob(job);
    } catch (error) {
      showGlobalError(error);
    } finally {
      button.disabled = false;
    }
  });

  // ---- start ------------------------------------------------------------------------------

  updateTokenButton();
  route();
})();
