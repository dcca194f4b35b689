"""The repository explains itself: every "SPEC §N" that code, dashboard or docs cite is a section
of docs/MODEL.md (the model's description, whose §1–§7 the code cites as SPEC), and nothing
points at a specification outside the repository.

The files are read as text by a walk of the repository, not by importing anything, so a
citation in a comment, a docstring, a CLI help text, the dashboard's HTML or JS or a doc counts.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "docs" / "MODEL.md"
#: What is read: source, dashboard, docs and configuration files.
SUFFIXES = {".py", ".pyi", ".js", ".html", ".css", ".md", ".txt", ".toml", ".json", ".yml",
            ".yaml", ".cfg", ".ini", ".sh"}  # fmt: skip
NAMES = {"Makefile", "Dockerfile"}
#: What is not the repository's own text.
SKIPPED = {".git", ".venv", "node_modules", "__pycache__", ".mypy_cache", ".ruff_cache",
           ".pytest_cache", "build", "dist"}  # fmt: skip

#: A section number: §4, or §4.2 (a full stop after it ends a sentence).
NUMBER = r"§\s?(\d+(?:\.\d+)?)"
#: A citation: "SPEC §1", "SPEC §1, §3, §4", "SPEC §1–§4", "SPEC §2 and §4".
CITATION = re.compile(rf"SPEC\s+{NUMBER}(?:\s*(?:,|–|-|and|&)\s*{NUMBER})*")
RANGE = re.compile(rf"{NUMBER}\s*[–-]\s*{NUMBER}")
HEADING = re.compile(rf"^#{{1,6}} {NUMBER}\s", re.MULTILINE)
#: How the outside specification was named (written in two parts, so that this file does not
#: name it itself).
OUTSIDE = ("shared/" + "SPEC", "SPEC" + ".md")


def text_files() -> Iterator[Path]:
    """Every text file of the repository's own (the walk skips :data:`SKIPPED`), but this one
    (whose examples are not citations)."""
    pending = [ROOT]
    while pending:
        directory = pending.pop()
        for path in sorted(directory.iterdir()):
            if path.is_dir():
                if path.name not in SKIPPED and not path.name.endswith(".egg-info"):
                    pending.append(path)
            elif (path.suffix in SUFFIXES or path.name in NAMES) and path != Path(__file__):
                yield path


def read(path: Path) -> str:
    return path.read_text(encoding="utf-8", errors="replace")


def sections() -> set[str]:
    """The section numbers of docs/MODEL.md's headings ("## §4 …" gives "4")."""
    return set(HEADING.findall(read(MODEL)))


def cited(text: str) -> set[str]:
    """The section numbers that ``text`` cites as SPEC, every section of a range included."""
    numbers: set[str] = set()
    for citation in CITATION.finditer(text):
        found = citation.group(0)
        numbers.update(re.findall(NUMBER, found))
        for first, last in RANGE.findall(found):
            if first.isdigit() and last.isdigit():
                numbers.update(str(n) for n in range(int(first), int(last) + 1))
    return numbers


def test_the_citation_pattern_reads_every_form_the_code_writes() -> None:
    assert cited("SPEC §4") == {"4"}
    assert cited("(SPEC §1, §3, §4)") == {"1", "3", "4"}
    assert cited("SPEC §1–§4; SPEC §2 and §6.") == {"1", "2", "3", "4", "6"}
    assert cited("as SPEC\n    §5.2 says; SPEC's grid; §9 alone") == {"5.2"}


def test_model_md_numbers_the_sections_the_code_cites() -> None:
    """§1–§7 are the model's contract (SPEC's sections), in order, each heading once."""
    headings = HEADING.findall(read(MODEL))
    assert len(headings) == len(set(headings)), headings
    assert headings[:7] == [str(n) for n in range(1, 8)], headings


def test_every_spec_citation_is_a_section_of_model_md() -> None:
    known = sections()
    citations: dict[str, set[str]] = {}
    for path in text_files():
        numbers = cited(read(path))
        if numbers:
            citations[str(path.relative_to(ROOT))] = numbers
    # the walk found the code's and the docs' citations (the dashboard's form, built from
    # /v1/defaults, cites none of its own)
    assert {Path(name).suffix for name in citations} >= {".py", ".md"}, citations
    assert len(citations) > 20, citations
    unknown = {name: sorted(numbers - known) for name, numbers in citations.items()}
    assert not {name: numbers for name, numbers in unknown.items() if numbers}


def test_model_md_refers_only_to_its_own_sections() -> None:
    referred = set(re.findall(NUMBER, HEADING.sub("", read(MODEL))))
    assert referred <= sections(), sorted(referred - sections())


def test_nothing_names_a_specification_outside_the_repository() -> None:
    named = [
        f"{path.relative_to(ROOT)}: {outside}"
        for path in text_files()
        for outside in OUTSIDE
        if outside in read(path)
    ]
    assert not named
