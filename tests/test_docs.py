"""The texts a user reads agree with each other: every measured number that the Learn tab states
is one that the README or docs/ state too, and every link between them resolves."""

import re
from pathlib import Path

import dcm_stepping

ROOT = Path(dcm_stepping.__file__).parent
LEARN_TEXTS = sorted((ROOT / "static").glob("*.md"))
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]

# A number followed by a unit: a measurement or a setting the text quotes.
QUANTITY = re.compile(
    r"(?<![\w.^/])(\d+\.\d+|\d+)(?:\s?(?:-|to)\s?(\d+\.\d+|\d+))?"
    r"\s?(%|s\b|cm\b|mm\b|m/s\b|rad/s\b|kg\b|m\b|ms\b|deg\b|of body weight)"
)
NUMBER = re.compile(r"(?<![\w.])\d+(?:\.\d+)?(?![\w])")


def _numbers_in(paths: list[Path]) -> set[str]:
    return {n for path in paths for n in NUMBER.findall(path.read_text())}


def test_the_learn_texts_quote_only_numbers_the_docs_hold():
    documented = _numbers_in(DOCS)
    stale = []
    for path in LEARN_TEXTS:
        text = re.sub(r"\s+", " ", path.read_text())
        for match in QUANTITY.finditer(text):
            for number in (g for g in match.groups()[:2] if g):
                if number not in documented:
                    stale.append(f"{path.name}: {match.group(0)!r}")
    assert LEARN_TEXTS and not stale, "numbers the README and docs/ do not hold: " + ", ".join(
        stale
    )


def test_every_relative_link_of_the_readme_and_docs_resolves():
    broken = []
    for path in DOCS:
        for target in re.findall(r"\]\(([^)#\s]+)[^)]*\)", path.read_text()):
            if "://" in target:
                continue
            if not (path.parent / target).exists():
                broken.append(f"{path.relative_to(ROOT)} -> {target}")
    assert not broken, broken
