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
    "The robots: what differs": "robots",
    "Compare, rewind, live equations": "compare_and_rewind",
}
GENERATED = {"robots"}  # topics whose file is followed by a table made from the robots' specs


def robots_table() -> str:
    """Markdown table of the robots available here: feet, ankles, mass, w (their specs)."""
    from dcm_stepping.controllers.lipm.pendulum import natural_frequency
    from dcm_stepping.robots.registry import available_robots
    from dcm_stepping.robots.spec import get_robot_spec

    rows = ["| robot | feet | ankles | mass | CoM height | w |", "|---|---|---|---|---|---|"]
    for name in available_robots():
        spec = get_robot_spec(name)
        foot = spec.feet[0]
        feet = (
            f"flat, {2 * foot.half_length_m:.2f} x {2 * foot.half_width_m:.2f} m"
            if foot.contact == "flat"
            else "point"
        )
        ankles = "ankle torque" if spec.has_ankle_torque else "no ankle torque"
        omega = spec.pendulum_frequency_rad_s or natural_frequency(spec.com_height_m)
        rows.append(
            f"| **{name}** ({spec.title}) | {feet} | {ankles} | {spec.mass_kg:.1f} kg "
            f"| {spec.com_height_m:.3f} m | {omega:.2f} rad/s |"
        )
    return "\n".join(rows) + "\n"


def load_topic(name: str) -> str:
    """The markdown of topic `name` (a file stem of `TOPICS`), read from the installed package."""
    if name not in TOPICS.values():
        raise ValueError(f"unknown topic {name!r}; topics: {', '.join(TOPICS.values())}")
    text = resources.files("dcm_stepping.static").joinpath(f"{name}.md").read_text(encoding="utf-8")
    return text + robots_table() if name in GENERATED else text


def topic_title(name: str) -> str:
    for title, stem in TOPICS.items():
        if stem == name:
            return title
    raise ValueError(f"unknown topic {name!r}; topics: {', '.join(TOPICS.values())}")
