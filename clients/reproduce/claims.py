"""The report's table: each of the paper's findings against slipevo's numbers (a
:class:`~clients.reproduce.results.Claim` per row, with a stable id and a verdict: agrees,
partly, differs or n/a)."""

from __future__ import annotations

import numpy as np

from clients.reproduce.experiments import CRITERIA, PAPER_STEP
from clients.reproduce.results import (
    BaselinePart,
    Claim,
    ClaimId,
    GARun,
    MapPart,
    Reproduction,
    SweepPart,
    Verdict,
)
from clients.reproduce.robustness_report import robustness_claims
from clients.reproduce.text import claim, duration, link, percent, verdict
from worker.analyses.stability_map import StabilityMapResult
from worker.analyses.trajectory import TrajectoryRun
from worker.fitness import Criterion


def _grid_args(results: Reproduction) -> str:
    """The grid and t_max options of the slipevo commands of this reproduction."""
    config = results.config
    axes = [config["grid"]["angles"], config["grid"]["stiffness"]]
    spans = [f"{a['min']:g}:{a['max']:g}:{a['count']}" for a in axes]
    return f"--angles {spans[0]} --stiffness {spans[1]} --t-max {config['t_max']:g}"


def baseline_claims(results: Reproduction) -> list[Claim]:
    """The non-adapting model's success rate and mean recovery (Fig. 2)."""
    base, args = results.baseline, _grid_args(results)
    rate, recovery, extra = _paper_grid(base)
    where = f"{link(base.figure)}; `slipevo evaluate --mode offline --genome baseline {args}`"
    return [
        claim(
            ClaimId.BASELINE_SUCCESS_RATE,
            "Non-adapting model: success rate",
            "3% (SPEC: 2.81%, 45/1,600)",
            percent(base.success_rate) + extra,
            verdict(abs(rate - 2.81) <= 0.15),
            where,
        ),
        claim(
            ClaimId.BASELINE_MEAN_RECOVERY,
            "Non-adapting model: mean recovery",
            "97 episodes (SPEC: 97.19)",
            f"{base.mean_recovery:.2f} episodes" + (extra and " (above)"),
            verdict(abs(recovery - 97.19) <= 0.2),
            where,
        ),
    ]


def _paper_grid(base: BaselinePart) -> tuple[float, float, str]:
    """The success rate and mean recovery to compare with SPEC's (on SPEC's grid when it was
    evaluated there), and the text that says so."""
    paper = base.paper_grid
    if paper is None:
        return base.success_rate, base.mean_recovery, ""
    extra = f"; SPEC grid, 100 s: {percent(paper.success_rate)}, {paper.mean_recovery:.2f} episodes"
    return paper.success_rate, paper.mean_recovery, extra


def _ga_command(results: Reproduction, run: GARun) -> str:
    config = results.config
    return (
        f"`slipevo evolve --mode {run.mode} --criterion {run.criterion} "
        f"--generations {config['generations']} --population {config['population']} "
        f"--seed {run.seed} {_grid_args(results)}`"
    )


def _best_text(runs: list[GARun], unit: str) -> str:
    """'97.22%, 12.40 episodes (success_rate, seed 1)' per run."""
    return "; ".join(
        f"{r.best.success_rate:.2f}%, {r.best.mean_recovery:.2f} {unit} "
        f"({r.criterion}, seed {r.seed})"
        for r in runs
    )


def _top(runs: list[GARun]) -> tuple[float, float]:
    """(success rate %, −mean recovery) of the best of ``runs``: larger is better."""
    return max((r.best.success_rate, -r.best.mean_recovery) for r in runs)


def _failures_claim(best_map: MapPart) -> Claim:
    """Where the best offline rule set fails: the paper says only on the 90° row."""
    failed = ~np.array(best_map.success)
    top_row = np.isclose(best_map.grid.angles, 90.0)
    on_row = int(failed[top_row].sum())
    text = (
        f"{int(failed.sum())} failed starts, {on_row} of them on the 90° row "
        f"({int(failed[top_row].size)} starts)" if top_row.any() else "the grid has no 90° row"
    )  # fmt: skip
    return claim(
        ClaimId.OFFLINE_FAILURES,
        "Offline best: the only failed starts are at 90°", "yes (Table 1 text)", text,
        verdict(bool(top_row.any()) and on_row == int(failed.sum())), link(best_map.figure),
    )  # fmt: skip


def offline_claims(results: Reproduction) -> list[Claim]:
    """Table 1: offline rules near 99%; recovery_time beats success_rate; the angle rule."""
    rows = []
    for criterion in CRITERIA:
        runs = results.runs_of("offline", criterion)
        top = max(r.best.success_rate for r in runs)
        rows.append(
            claim(
                ClaimId.offline_ga(criterion),
                f"Offline GA, criterion {criterion}: best rule set's success",
                "~99% (90–100%)",
                _best_text(runs, "episodes"),
                verdict(top >= 90, top >= 70),
                f"{link(runs[0].figure)}; {_ga_command(results, runs[0])}",
            )
        )
    best = {c: _top(results.runs_of("offline", c)) for c in CRITERIA}
    ours, theirs = best[Criterion.RECOVERY_TIME], best[Criterion.SUCCESS_RATE]
    rows.append(claim(
        ClaimId.OFFLINE_CRITERIA,
        "Offline: rules evolved for mean recovery beat those evolved for success rate",
        "yes (Table 1)",
        f"recovery_time {percent(ours[0])}, {-ours[1]:.2f} episodes vs success_rate "
        f"{percent(theirs[0])}, {-theirs[1]:.2f} episodes",
        verdict(ours >= theirs, ours[1] > theirs[1]), "the two rows above",
    ))  # fmt: skip
    rows.append(_failures_claim(results.maps.of("offline")))
    rows.append(_angle_rule_claim(results, "offline"))
    return rows


#: Per mode: the angle rule the paper found (Table 1, 2), as a test of a genome, and its text.
_ANGLE_RULES = {
    "offline": (
        ClaimId.OFFLINE_ANGLE_RULE,
        "Offline top rule sets' angle rule: α increases with the distance, decreases by a "
        "fixed amount",
        "Increase, fall Fixed",
    ),
    "online": (
        ClaimId.ONLINE_ANGLE_RULE,
        "Online top rule sets' angle rule: α moves against ΔKE, by amounts proportional to it",
        "Decrease, Unfixed (all three top rule sets)",
    ),
}


def _angle_rule(mode: str, genome: list[float]) -> tuple[bool, bool]:
    """(the whole angle rule the paper found, its direction) of ``genome`` in ``mode``."""
    if mode == "offline":
        return genome[0] == 1 and genome[2] == 1, genome[0] == 1
    return genome[0] == 0 and genome[1] == 0 and genome[2] == 0, genome[0] == 0


def _angle_rule_claim(results: Reproduction, mode: str) -> Claim:
    """Whether each of the mode's top rule sets has the paper's angle rule (SPEC §7)."""
    maps = results.maps.top(mode)
    found = [_angle_rule(mode, m.genome or []) for m in maps]
    text = "; ".join(f"#{i}: {m.rendering.split(';')[0]}" for i, m in enumerate(maps, 1))
    whole, direction = all(f[0] for f in found), found[0][0] or all(f[1] for f in found)
    claim_id, what, paper = _ANGLE_RULES[mode]
    return claim(claim_id, what, paper, text, verdict(whole, direction), link(maps[0].figure))


def widening(best_map: StabilityMapResult) -> dict[str, int]:
    """Starts only the rule set stabilises, by their side of the 'J' curve: left (a lower α than
    every non-adapting stable start of the nearest stiffness column that has any), right
    (higher) or inside; all ``elsewhere`` when the non-adapting model has no stable start."""
    success, base = np.array(best_map.success), np.array(best_map.baseline_success)
    counts = {"left": 0, "right": 0, "inside": 0, "elsewhere": 0}
    columns = np.flatnonzero(base.any(axis=0))
    for i, j in np.argwhere(success & ~base):
        if not len(columns):
            counts["elsewhere"] += 1
            continue
        stable = np.flatnonzero(base[:, columns[np.argmin(np.abs(columns - j))]])
        counts["left" if i < stable[0] else "right" if i > stable[-1] else "inside"] += 1
    return counts


def online_claims(results: Reproduction) -> list[Claim]:
    """Fig. 10: a smaller gain than offline, to lower angles; the angle against ΔKE."""
    online, offline = results.maps.of("online"), results.maps.of("offline")
    runs = results.runs_of("online")
    rows = [
        claim(
            ClaimId.ONLINE_GA,
            "Online GA: best rule set's success (far above non-adapting, below offline)",
            "Fig. 10 (table lost): a far smaller gain than offline",
            _best_text(runs, "s") + f" [offline best {offline.success_rate:.2f}%]",
            verdict(offline.success_rate > online.success_rate > online.baseline_success_rate),
            f"{link(runs[0].figure)}; {_ga_command(results, runs[0])}",
        )
    ]
    rows.append(_widening_claim(results))
    rows.append(_angle_rule_claim(results, "online"))
    return rows


def _widening_claim(results: Reproduction) -> Claim:
    """Fig. 10: each top online rule set widens the stable region to lower angles only."""
    maps = results.maps.top("online")
    sides = [widening(m) for m in maps]
    text = "; ".join(
        f"#{i}: {sum(side.values())} starts gained, {side['left']} left of the J curve, "
        f"{side['right']} right, {side['inside']} inside"
        for i, side in enumerate(sides, start=1)
    )
    only_left = all(sum(side.values()) > 0 and side["right"] == 0 for side in sides)
    mostly_left = all(side["left"] > side["right"] for side in sides)
    return claim(
        ClaimId.ONLINE_WIDENING,
        "Online top rule sets: the stable region widens to lower angles only",
        "yes, all three (Fig. 10)",
        text + " (by the nearest stiffness with non-adapting stable starts)",
        verdict(only_left, mostly_left),
        link(maps[0].figure),
    )


def ablation_claims(results: Reproduction) -> list[Claim]:
    """Fig. 12: the angle half keeps the success rate, stiffness alone is much weaker."""
    ablation = results.ablation
    v = {str(x.adapt): x for x in ablation.variants}
    rate = {name: x.success_rate for name, x in v.items()}
    where = link(ablation.figure)
    keeps = rate["angle"] >= 0.8 * rate["both"]
    weaker = rate["stiffness"] <= 0.75 * rate["both"] and rate["stiffness"] < rate["angle"]
    slower = v["angle"].mean_recovery > v["both"].mean_recovery
    text = ", ".join(f"{name} {percent(r)}" for name, r in rate.items())
    return [
        claim(
            ClaimId.ABLATION_SUCCESS,
            "Online ablation: α-only keeps the success rate; k-only much less successful",
            "yes (Fig. 12)",
            text,
            verdict(keeps and weaker, keeps or weaker),
            where,
        ),
        claim(
            ClaimId.ABLATION_RECOVERY,
            "Online ablation: α-only recovers more slowly than α and k",
            "yes (Fig. 12, 13)",
            f"α only {v['angle'].mean_recovery:.2f} s vs both {v['both'].mean_recovery:.2f} s",
            verdict(slower),
            where,
        ),
    ]


def _ends(run: TrajectoryRun) -> str:
    """'final α 89.1°, k 16,000 kN/m' of one traced run."""
    return f"final α {run.final_alpha:.1f}°, k {run.final_k / 1000:,.0f} kN/m"


def step_claims(results: Reproduction) -> list[Claim]:
    """Fig. 14: from (69°, 26 kN/m) facing −2.5 m, online survives, offline fails each time."""
    step = results.step
    on, off = step.online.runs[0], step.offline.runs[0]
    episodes = int(max(off.episode, default=0))
    where = link(step.figure)
    online = (
        f"survived, recovery {on.recovery:.2f} s" if on.success
        else f"fell at x = {on.distance:.1f} m"
    )  # fmt: skip
    offline = (
        f"survived after {off.recovery:g} failed episodes" if off.success
        else f"failed all {episodes} episodes"
    )  # fmt: skip
    return [
        claim(ClaimId.STEP_ONLINE,
               "Step −2.5 m from (69°, 26 kN/m): online best survives on the first attempt",
               "yes (Fig. 14)", f"{online} ({_ends(on)})", verdict(on.success), where),
        claim(ClaimId.STEP_OFFLINE,
               "… the offline best fails at the step in every episode", "yes (Fig. 14)",
               f"{offline} ({_ends(off)})", verdict(not off.success), where),
    ]  # fmt: skip


def sweep_claims(results: Reproduction) -> list[Claim]:
    """Fig. 15–16: non-adapting at 0% by −0.5 m and no step up; the online rule holds."""
    sweep = results.sweep.best
    heights = sweep.step_heights
    rule = dict(zip(heights, sweep.success_rate, strict=True))
    base = dict(zip(heights, sweep.baseline_success_rate, strict=True))
    up = [h for h in heights if h > 0]
    where = link(results.sweep.figure)
    rows = []
    if -0.5 in base:
        deeper = base.get(-1.0)
        text = percent(base[-0.5]) + ("" if deeper is None else f"; at −1 m {percent(deeper)}")
        rows.append(claim(
            ClaimId.SWEEP_BASELINE_DOWN,
            "Non-adapting model at a −0.5 m step", "0% (SPEC §7: 0% by 0.5–1 m)", text,
            verdict(base[-0.5] == 0.0, deeper == 0.0), where,
        ))  # fmt: skip
    if up:
        rows.append(
            claim(
                ClaimId.SWEEP_BASELINE_UP,
                "Non-adapting model: no step up at all",
                "0% for every step up",
                ", ".join(f"+{h:g} m: {percent(base[h])}" for h in up),
                verdict(all(base[h] == 0.0 for h in up)),
                where,
            )
        )
    if PAPER_STEP in rule and 0.0 in rule:
        flat, down = rule[0.0], rule[PAPER_STEP]
        others = "".join(
            f"; #{i}: flat {percent(_at(s, 0.0))}, −2.5 m {percent(_at(s, PAPER_STEP))}"
            for i, s in enumerate(results.sweep.rule_sets[1:], start=2)
        )
        rows.append(
            claim(
                ClaimId.SWEEP_ONLINE_DOWN,
                "Online best keeps its flat-ground success rate down to −2.5 m",
                "yes (Fig. 16)",
                f"#1: flat {percent(flat)}, −2.5 m {percent(down)}{others}",
                verdict(down >= flat - 1.0, down >= 0.5 * flat),
                where,
            )
        )
    if up:
        top = max(up)
        rows.append(
            claim(
                ClaimId.SWEEP_ONLINE_UP,
                f"Online best takes a +{top:g} m step up from some starts",
                "yes, up to +0.3 m",
                ", ".join(f"+{h:g} m: {percent(rule[h])}" for h in up),
                verdict(rule[top] > 0.0, any(rule[h] > 0 for h in up)),
                where,
            )
        )
    return rows


def _at(sweep: SweepPart, height: float) -> float:
    """The rule set's success rate (%) at ``height`` m."""
    return sweep.success_rate[sweep.step_heights.index(height)]


def run_wall_s(run: GARun) -> float | None:
    """The run's wall time (s), from the generations this tool timed (None if none)."""
    if run.wall_s is None or not run.timed_generations:
        return None
    return run.wall_s / run.timed_generations * len(run.history)


def timing_claims(results: Reproduction) -> list[Claim]:
    """The paper's run times (single-threaded C++, i7-6700, paper scale) against ours."""
    rows = []
    scale = "paper scale" if results.setting == "full" else f"{results.setting} setting"
    for mode, paper in (("offline", "~48 h"), ("online", "~4 h")):
        walls = [w for r in results.runs_of(mode) if (w := run_wall_s(r)) is not None]
        text = (
            f"{duration(min(walls))}–{duration(max(walls))} ({scale}, {len(walls)} runs timed "
            f"here, {results.workers}, {results.machine.cores} cores)"
            if walls
            else "not timed here: the runs were made by `slipevo evolve` (BENCHMARKS.md times one)"
        )
        rows.append(
            claim(
                ClaimId.timing(mode),
                f"Wall time of one {mode} GA run",
                f"{paper} (paper scale)",
                text,
                Verdict.NOT_APPLICABLE,
                "header",
            )
        )
    return rows


def claims(results: Reproduction) -> list[Claim]:
    """Every row of the report's table, in order."""
    makers = (
        baseline_claims,
        offline_claims,
        online_claims,
        ablation_claims,
        step_claims,
        sweep_claims,
        robustness_claims,
        timing_claims,
    )
    return [row for make in makers for row in make(results)]
