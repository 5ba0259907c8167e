"""The repository stands alone: nothing in it cites a document or a path outside it.

A user who clones the repo has only the repo. So no tracked file may cite the developers' shared
folder beside the repository (by its relative path, or its documents, test bags or seed texts) or
name the outside documents the package was first specified in (the uppercase equations, design
and style sheets, with or without their ".md");
the package's own documents are ``docs/equations.md`` and ``docs/interface.md``, and test data
cite ``test/data/rosbag2/PROVENANCE.md``. Every ``docs/<file>.md`` cited anywhere must exist, and
every ``docs/equations.md §N`` (or ``§N.M``) cited must be a section of that file.

Files come from ``git ls-files`` (the tree walked when git or the repository is absent); binary
files (the MCAP bags, test data) are skipped.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
EQUATIONS_DOC = DOCS / "equations.md"

# Built from parts so that this file does not cite what it forbids.
_SHARED = "sha" + "red"
_OUTSIDE_DOCS = ("EQUA" + "TIONS", "DES" + "IGN", "STY" + "LE")
_FORBIDDEN = re.compile(
    "|".join(
        [
            re.escape("../" + _SHARED),
            *(re.escape(f"{_SHARED}/{d}") for d in (*_OUTSIDE_DOCS, "interop", "seed")),
            *(re.escape(f"{d}.md") for d in _OUTSIDE_DOCS),
            # The outside documents named without ".md" (a section sign or "'s rules" after).
            r"\b(?:" + "|".join(_OUTSIDE_DOCS) + r")\b",
        ]
    )
)
_DOC_PATH = re.compile(r"\bdocs/([A-Za-z0-9_.-]+\.md)\b")
_SECTION_LIST = re.compile(
    r"\bdocs/equations\.md\s+(§\d+(?:\.\d+)*(?:\s*(?:,|and|or|–|-)\s*§\d+(?:\.\d+)*)*)"
)
_SECTION = re.compile(r"§(\d+(?:\.\d+)*)")
_HEADING = re.compile(r"^#{2,6}\s+§(\d+(?:\.\d+)*)\b", re.MULTILINE)
_SKIP_DIRS = {".git", ".venv", "build", "install", "log", "__pycache__", ".pytest_cache"}


def _tracked_files() -> list[Path]:
    """The tracked files (``git ls-files``), or every file of the tree without git."""
    git = shutil.which("git")
    if git is not None and (ROOT / ".git").exists():
        r = subprocess.run(
            [git, "-C", str(ROOT), "ls-files", "-z"],
            capture_output=True,
            check=False,
        )
        if r.returncode == 0:
            names = [n for n in r.stdout.decode("utf-8", "surrogateescape").split("\0") if n]
            return [ROOT / n for n in names if (ROOT / n).is_file()]
    out = []
    for p in ROOT.rglob("*"):
        rel = p.relative_to(ROOT)
        if p.is_file() and not any(
            part in _SKIP_DIRS or part.endswith(".egg-info") for part in rel.parts
        ):
            out.append(p)
    return out


def _text(path: Path) -> str | None:
    """The file as text, or None for a binary file (a NUL byte, or not UTF-8)."""
    data = path.read_bytes()
    if b"\0" in data[:8192]:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def _texts() -> dict[str, str]:
    out = {}
    for p in _tracked_files():
        text = _text(p)
        if text is not None:
            out[p.relative_to(ROOT).as_posix()] = text
    return out


def outside_citations(text: str) -> list[tuple[int, str]]:
    """(line number, line) of every line that cites a path or document outside the repo."""
    return [
        (i, line.strip()) for i, line in enumerate(text.splitlines(), 1) if _FORBIDDEN.search(line)
    ]


def cited_sections(text: str) -> list[str]:
    """The section numbers cited as ``docs/equations.md §N`` (also ``§N, §M`` and ``§N.M``)."""
    found = []
    for m in _SECTION_LIST.finditer(text):
        found += _SECTION.findall(m.group(1))
    return found


def equation_sections() -> list[str]:
    """The section numbers of docs/equations.md, from its ``## §N`` (and deeper) headings."""
    return _HEADING.findall(EQUATIONS_DOC.read_text("utf-8"))


def _report(offences: dict[str, list[tuple[int, str]]]) -> str:
    return "\n".join(f"{f}:{i}: {line}" for f, hits in offences.items() for i, line in hits)


# ------------------------------------------------------------------ the detectors themselves


@pytest.mark.parametrize(
    "line",
    [
        "see " + "../" + _SHARED + "/interop/rosbag2",
        "written from " + _OUTSIDE_DOCS[0] + ".md, not from the code",
        "# " + _OUTSIDE_DOCS[0] + " §12",
        "the " + _OUTSIDE_DOCS[1] + " contract",
        "(the poliastro pattern of " + _OUTSIDE_DOCS[2] + ".md)",
        "copied from " + _SHARED + "/seed",
    ],
)
def test_an_outside_citation_is_found(line):
    assert outside_citations(f"first line\n{line}\n") == [(2, line)]


@pytest.mark.parametrize(
    "line",
    [
        "the corrected statement in docs/equations.md §5",
        "the ROS contract: docs/interface.md",
        "see test/data/rosbag2/PROVENANCE.md",
        _OUTSIDE_DOCS[1] + "_OUTPUTS = {...}  # an identifier, not a citation",
        "design, equations and style in lower case are words",
    ],
)
def test_an_inside_citation_is_not_flagged(line):
    assert outside_citations(line) == []


def test_cited_sections_are_parsed():
    text = (
        "x (docs/equations.md §5) y docs/equations.md §5, §7 and §8 z\n"
        "docs/equations.md §11.1; but not a bare §3 nor EQ §4"
    )
    assert cited_sections(text) == ["5", "5", "7", "8", "11.1"]


# ------------------------------------------------------------------ the repository


def test_docs_exist_with_the_stable_section_numbers():
    assert (DOCS / "interface.md").is_file()
    top = [s for s in equation_sections() if "." not in s]
    assert top == [str(n) for n in range(14)], f"§0..§13 in order, got {top}"


def test_docs_cite_nothing_outside_the_repo():
    offences = {
        f: hits
        for f, text in _texts().items()
        if f.startswith("docs/") and (hits := outside_citations(text))
    }
    assert not offences, "docs/ cites outside the repo:\n" + _report(offences)


def test_no_tracked_file_cites_outside_the_repo():
    offences = {f: hits for f, text in _texts().items() if (hits := outside_citations(text))}
    assert not offences, (
        "these lines cite a path or document outside the repository (use docs/equations.md §N, "
        "docs/interface.md, test/data/rosbag2/PROVENANCE.md):\n" + _report(offences)
    )


def test_every_cited_doc_exists():
    missing = {
        f"{f}: docs/{name}"
        for f, text in _texts().items()
        for name in _DOC_PATH.findall(text)
        if not (DOCS / name).is_file()
    }
    assert not missing, "cited but not in docs/:\n" + "\n".join(sorted(missing))


def test_every_cited_equation_section_exists():
    sections = set(equation_sections())
    missing = {
        f"{f}: docs/equations.md §{s}"
        for f, text in _texts().items()
        for s in cited_sections(text)
        if s not in sections
    }
    assert not missing, "no such section in docs/equations.md:\n" + "\n".join(sorted(missing))
