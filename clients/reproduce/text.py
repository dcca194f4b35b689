"""Small text helpers of the claims and the report: durations, percentages, links, verdicts."""

from __future__ import annotations

from pathlib import Path

from clients.reproduce.results import Claim, ClaimId, Verdict


def duration(seconds: float) -> str:
    """'42 s', '7.5 min' or '2.3 h'."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.1f} min" if seconds < 7200 else f"{seconds / 3600:.1f} h"


def percent(value: float) -> str:
    return f"{value:.2f}%"


def verdict(ok: bool, partly: bool = False) -> Verdict:
    """agrees when ``ok``, else partly when ``partly``, else differs."""
    return Verdict.AGREES if ok else (Verdict.PARTLY if partly else Verdict.DIFFERS)


def link(path: str) -> str:
    """A Markdown link to ``path`` named by its file name."""
    return f"[{Path(path).name}]({path})"


def claim(
    claim_id: ClaimId, text: str, paper: str, slipevo: str, judged: Verdict, where: str
) -> Claim:
    """A row of the table (the columns in the table's order)."""
    return Claim(id=claim_id, claim=text, paper=paper, slipevo=slipevo, verdict=judged, where=where)
