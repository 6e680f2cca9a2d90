"""The docs' links hold: every relative link and every backticked ``docs/`` path names a file.

Read from README.md, CHANGELOG.md and every Markdown file under docs/. A relative link
``](path)`` is resolved from the file's own folder (an ``#anchor`` after it is ignored); a
backticked path that starts with ``docs/`` is resolved from the repository's root. A path may name
a set of files (``docs/robustness/NAME.{md,csv,png}``, ``docs/robustness/x-*-AXIS.*``): braces are
expanded, and NAME, AXIS, METHOD, LEVEL or ``*`` stands for any part of a name; such
a path must match at least one file.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LINK = re.compile(r"\]\(([^)\s]+)\)")
BACKTICKED = re.compile(r"`(docs/[^`\s]*)`")
PLACEHOLDER = re.compile(r"\b(?:NAME|AXIS|METHOD|LEVEL)\b")


def doc_files() -> list[Path]:
    """README.md, CHANGELOG.md and every Markdown file under docs/."""
    files = [ROOT / "README.md", ROOT / "CHANGELOG.md", *sorted((ROOT / "docs").rglob("*.md"))]
    return [path for path in files if path.is_file()]


def expand_braces(pattern: str) -> list[str]:
    """``a{b,c}d`` -> ``[abd, acd]``, the first group first, recursively."""
    match = re.search(r"\{([^{}]*)\}", pattern)
    if match is None:
        return [pattern]
    head, tail = pattern[: match.start()], pattern[match.end() :]
    return [out for choice in match.group(1).split(",") for out in expand_braces(head + choice + tail)]


def exists(base: Path, target: str) -> bool:
    """Whether ``target`` (a path, or a pattern as the module says) names a file under ``base``."""
    target = target.rstrip(".,;:")
    for pattern in expand_braces(target):
        pattern = re.sub(r"\*+", "*", PLACEHOLDER.sub("*", pattern))
        if "*" in pattern or "?" in pattern:
            if not any(base.glob(pattern)):
                return False
        elif not (base / pattern).exists():
            return False
    return True


def broken_links(path: Path) -> list[str]:
    """The targets in ``path`` that name no file, each as ``line: target``."""
    broken = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        for target in LINK.findall(line):
            if re.match(r"[a-z][a-z0-9+.-]*:", target) or target.startswith("#"):
                continue  # a URL or an anchor in the same page
            if not exists(path.parent, target.split("#", 1)[0]):
                broken.append(f"{number}: ]({target})")
        for target in BACKTICKED.findall(line):
            if not exists(ROOT, target):
                broken.append(f"{number}: `{target}`")
    return broken


@pytest.mark.parametrize("path", doc_files(), ids=lambda path: str(path.relative_to(ROOT)))
def test_every_link_names_a_file(path: Path) -> None:
    """Each relative link and each backticked docs/ path of the page points to an existing file."""
    assert broken_links(path) == []


def test_the_readme_stays_short() -> None:
    """The README is read in minutes: at most about 200 lines, each command cell one short line."""
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 210
    commands = [line for line in lines if line.startswith("| `peg-search")]
    assert commands, "the README's command table"
    assert all(len(line) <= 130 for line in commands), [line for line in commands if len(line) > 130]
