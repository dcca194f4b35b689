"""The robustness experiment's claim row and report section
(:mod:`clients.reproduce.robustness` computes it).

The question: does SPEC's model admit online rules that hold their flat-ground success on a
−2.5 m step? The goal to beat, at paper scale: a rule set with at least 27% success on flat
ground and 24% at −2.5 m (the first flat-ground rule set studied had 29.375% and 6.12%). At
another setting the goal is scaled by F / 29.375, F the flat success of that setting's best
flat-ground rule set.
"""

from __future__ import annotations

from clients.reproduce.results import (
    Claim,
    ClaimId,
    GARun,
    Reproduction,
    Robustness,
    SweepPart,
    Verdict,
)
from clients.reproduce.text import claim, link, percent, verdict
from worker.results import Result

STEP = -2.5  # m: the step of the question
GOAL = (27.0, 24.0)  # %: flat and at STEP, at paper scale
GOAL_FLAT = 29.375  # %: the flat success of the rule set the goal was set against


class Answer(Result):
    """The numbers of the answer: flat and at STEP (%) of each best rule set, and the goal."""

    flat: tuple[float, float]
    rough: tuple[float, float] | None
    goal: tuple[float, float]

    @property
    def met(self) -> bool:
        """Whether the terrain-set best reaches the goal on both grounds."""
        return self.rough is not None and all(
            have >= want for have, want in zip(self.rough, self.goal, strict=True)
        )


def _figures(sweep: SweepPart) -> tuple[float, float]:
    heights = sweep.step_heights
    return sweep.success_rate[heights.index(0.0)], sweep.success_rate[heights.index(STEP)]


def answer(part: Robustness, paper_scale: bool) -> Answer | None:
    """The answer's numbers; None when the sweep lacks the flat ground or the −2.5 m step."""
    if not {0.0, STEP} <= set(part.flat.step_heights):
        return None
    flat = _figures(part.flat)
    scale = 1.0 if paper_scale else flat[0] / GOAL_FLAT
    goal = (round(GOAL[0] * scale, 2), round(GOAL[1] * scale, 2))
    rough = None if part.rough is None else _figures(part.rough)
    return Answer(flat=flat, rough=rough, goal=goal)


def _text(numbers: Answer) -> str:
    flat = numbers.flat
    text = f"Evolved on flat ground: flat {percent(flat[0])}, −2.5 m {percent(flat[1])}"
    if numbers.rough is not None:
        rough = numbers.rough
        text += (
            f"; evolved on the terrain set: flat {percent(rough[0])}, −2.5 m {percent(rough[1])}"
        )
    goal = numbers.goal
    return text + f" (goal: ≥ {percent(goal[0])} flat and ≥ {percent(goal[1])} at −2.5 m)"


def robustness_claims(results: Reproduction) -> list[Claim]:
    """The row of the question (none without the experiment or the −2.5 m step)."""
    part = results.robustness
    numbers = None if part is None else answer(part, results.setting == "full")
    if part is None or numbers is None:
        return []
    if numbers.rough is None:
        text = _text(numbers) + f"; no terrain-set runs yet: {part.missing}"
        judged = Verdict.NOT_APPLICABLE
    else:
        improved = numbers.rough[1] > numbers.flat[1]
        text, judged = _text(numbers), verdict(numbers.met, improved)
    return [
        claim(
            ClaimId.ROBUSTNESS,
            "Online rules (here: evolved on a terrain set) hold their flat success at −2.5 m",
            "yes (Fig. 16)",
            text,
            judged,
            link(part.figure),
        )
    ]


def _runs_text(runs: list[GARun], names: list[str]) -> str:
    """Each run's best rule set: its GA figures and, over a terrain set, those per terrain."""
    rows = [run for run in runs if run.name in names]
    return "; ".join(
        f"`{r.name}` {percent(r.best.success_rate)}, {r.best.mean_recovery:.2f} s" + _per_terrain(r)
        for r in rows
    )


def _per_terrain(run: GARun) -> str:
    if len(run.best.terrains) < 2:
        return ""
    return " (" + ", ".join(f"{t.step_height:g} m: {percent(t.success_rate)}"
                            for t in run.best.terrains) + ")"  # fmt: skip


def robustness_section(results: Reproduction) -> str | None:
    """The report's section: the figure, the runs and the answer with its numbers."""
    part = results.robustness
    if part is None:
        return None
    terrain = ", ".join(f"{h:g}" for h in part.terrain)
    lines = [
        "## Robustness: rules evolved on a terrain set\n",
        f"Online GA runs (criterion success_rate) evolved on flat ground and on the terrain set "
        f"{{{terrain}}} m (a step of each height at t_max / 2; fitness: the {part.aggregate} over "
        "them), the best rule set of each kind swept over the step heights against the "
        "non-adapting model.\n",
        f"![Robustness step sweep]({part.figure})\n",
        f"- flat-ground runs (GA fitness: flat): {_runs_text(results.runs, part.flat_runs)}",
    ]
    if part.rough is None:
        lines.append(
            f"- terrain-set runs: **not there yet** ({part.missing}); the figure shows the "
            "flat-ground best only. They are `online_success_rate_rough_sSEED` in the runs "
            "folder; the next run of the protocol makes them."
        )
    else:
        lines.append(
            f"- terrain-set runs (GA fitness: the {part.aggregate} over the set): "
            + _runs_text(results.runs, part.rough_runs)
            + (f" (**not all there yet**: {part.missing})" if part.missing else "")
        )
    numbers = answer(part, results.setting == "full")
    if numbers is not None:
        lines += ["", "**The answer.** " + _answer_text(numbers)]
    return "\n".join(lines)


def _answer_text(numbers: Answer) -> str:
    """Whether SPEC's model admits online rules that hold their flat success at −2.5 m."""
    said = _text(numbers) + "."
    if numbers.rough is None:
        return said + " Without terrain-set runs the question stays open."
    if numbers.met:
        return "Yes. " + said + " Evolving on steps finds rules that keep their success."
    if numbers.rough[1] > numbers.flat[1]:
        return (
            "Not to the goal. " + said + " Evolving on steps makes the rules more robust, "
            "but not as robust as the paper's at the same flat success."
        )
    return "No. " + said + " Evolving on steps did not make the rules more robust."
