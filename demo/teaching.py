"""The teaching text of the web page: markdown files shipped in the `static` package."""

from __future__ import annotations

from importlib import resources

# page title -> file in static/ (without .md), in the order the page lists them
TOPICS: dict[str, str] = {
    "What you are looking at": "overview",
    "Experiment A: active ankles, push": "experiment_a",
    "Experiment B: passive ankles, timing": "experiment_b",
    "Step adjustment: off, location, timing": "step_adjustment",
    "Which equation each control changes": "controls",
    "The hierarchy": "hierarchy",
}


def load_topic(name: str) -> str:
    """The markdown of topic `name` (a file stem of `TOPICS`), read from the installed package."""
    if name not in TOPICS.values():
        raise ValueError(f"unknown topic {name!r}; topics: {', '.join(TOPICS.values())}")
    return resources.files("static").joinpath(f"{name}.md").read_text(encoding="utf-8")


def topic_title(name: str) -> str:
    for title, stem in TOPICS.items():
        if stem == name:
            return title
    raise ValueError(f"unknown topic {name!r}; topics: {', '.join(TOPICS.values())}")
