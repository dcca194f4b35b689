// A job's settings as the job page lists them.

import { $, el } from "./dom.js";

function bodyText(b) {
  const start = `start ${b.start_height} m at ${b.start_speed} m/s`;
  return `${b.mass} kg, leg ${b.leg_length} m, g ${b.gravity} m/s², ${start}`;
}

function rulesText(r) {
  const fixed = `fixed ${r.fixed_step_angle}° / ${r.fixed_step_stiffness} N/m`;
  const gain = `gain ${r.gain_angle}° / ${r.gain_stiffness} N/m`;
  return `${fixed}, ${gain}, threshold ${r.threshold}, ${r.max_episodes} episodes`;
}

function terrainText(scenario, aggregate) {
  if (Array.isArray(scenario.step_heights)) {
    const heights = scenario.step_heights.join(", ");
    return `terrain set: steps of ${heights} m at ${scenario.step_time} s (${aggregate || "mean"} over the terrains)`;
  }
  return scenario.step_height ? `${scenario.step_height} m at ${scenario.step_time} s` : "flat";
}

/** Fill the job page's settings list (only when they changed). */
export function renderSettings(job) {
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
  list.replaceChildren(...items.flatMap(([term, value]) => [el("dt", {}, term), el("dd", {}, value ?? "—")]));
}
