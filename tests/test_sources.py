"""The code's references to its sources are ones a reader can follow.

Every fact the code relies on is in ``docs/sources.md`` with its public reference; the source
and the scenario files cite it by section title, as ``docs/sources.md, 'DH parameters'``.
Nothing under ``src/`` or ``configs/`` may cite a file outside the repository (the retired
"SPEC section N") or name a path of one machine.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ROOT / "docs" / "sources.md"
SCANNED = (ROOT / "src", ROOT / "configs")
# Third-party files shipped as they are (three.js has 'SPEC' strings of its own).
VENDORED = ROOT / "src" / "bimanual" / "web" / "static" / "vendor"
SKIPPED_DIRS = {"__pycache__", ".mypy_cache", ".ruff_cache"}

# Any "SPEC" at all: the word named a file that is not in the repository, so none is left.
FORBIDDEN = re.compile(r"\bSPEC\b|/work/|/home/|/root/")
# A citation: the page, a comma, then the title in single quotes. The title may wrap onto a
# continued comment line ("#" or "#:"), which is read as one space.
CITATION = re.compile(r"docs/sources\.md,\s*(?:#:?\s*)?'([^']*)'")
MENTION = re.compile(r"docs/sources\.md,")
CONTINUATION = re.compile(r"\s*\n\s*(?:#:?)?\s*")
HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*#*\s*$", re.MULTILINE)


def _scanned_files() -> list[Path]:
    """The text files under ``src/`` and ``configs/``, without vendored or cache files."""
    files = []
    for root in SCANNED:
        for path in sorted(root.rglob("*")):
            if not path.is_file() or VENDORED in path.parents:
                continue
            if SKIPPED_DIRS & set(path.relative_to(root).parts) or ".egg-info" in str(path):
                continue
            data = path.read_bytes()
            if b"\0" not in data:  # binary files are not read
                files.append(path)
    return files


def _headings(markdown: str) -> set[str]:
    """The titles of every heading of a Markdown page (fenced code blocks left out)."""
    prose = re.sub(r"^```.*?^```", "", markdown, flags=re.MULTILINE | re.DOTALL)
    return {match[1] for match in HEADING.finditer(prose)}


def _citations(text: str) -> list[str]:
    """The section titles a text cites as ``docs/sources.md, '<title>'``, wraps joined."""
    return [CONTINUATION.sub(" ", match[1]).strip() for match in CITATION.finditer(text)]


def test_no_private_reference_or_machine_path() -> None:
    files = _scanned_files()
    assert len(files) > 100  # the scan sees the package, not an empty folder
    offenders = [
        f"{path.relative_to(ROOT)}:{text[: match.start()].count(chr(10)) + 1}: {match[0]!r}"
        for path in files
        for text in [path.read_text(encoding="utf-8", errors="replace")]
        for match in FORBIDDEN.finditer(text)
    ]
    assert not offenders, "cite docs/sources.md, '<section>' instead:\n" + "\n".join(offenders)


def test_every_citation_names_a_section_of_sources() -> None:
    headings = _headings(SOURCES.read_text(encoding="utf-8"))
    cited = 0
    problems = []
    for path in _scanned_files():
        text = path.read_text(encoding="utf-8", errors="replace")
        if len(MENTION.findall(text)) != len(CITATION.findall(text)):
            problems.append(f"{path.relative_to(ROOT)}: 'docs/sources.md,' without a title")
        for title in _citations(text):
            cited += 1
            if title not in headings:
                problems.append(f"{path.relative_to(ROOT)}: no section {title!r}")
    assert not problems, "\n".join(problems)
    assert cited >= 20  # the code does cite its sources; losing them all must not pass


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("(docs/sources.md, 'DH parameters').", ["DH parameters"]),
        ("#: (docs/sources.md,\n#: 'Link inertias') and", ["Link inertias"]),
        ("# docs/sources.md, 'Values the paper\n# leaves open'", ["Values the paper leaves open"]),
        ("see docs/sources.md for more", []),
    ],
)
def test_citations_are_read_across_wrapped_lines(text: str, expected: list[str]) -> None:
    assert _citations(text) == expected


def test_headings_skip_code_blocks() -> None:
    page = "# Sources\n\n## Frames\n\n```\n# not a heading\n```\n### Sensors\n"
    assert _headings(page) == {"Sources", "Frames", "Sensors"}
