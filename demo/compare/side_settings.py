"""The settings of one side of a comparison: `KEY=VALUE` words as the `scenario` options.

`--a step-adjustment=location --b step-adjustment=off` gives each side the scenario's overrides
(`demo.experiments.scenarios.scenario_config`); an unknown key or a bad value is a one-line
`ValueError` that names the key and what it accepts.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from dcm_stepping.controllers.hid.hierarchy import PRESETS
from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentMode


def _hierarchy(value: str) -> str:
    if value not in PRESETS:
        raise ValueError(f"unknown preset {value!r}; presets: {', '.join(PRESETS)}")
    return value


def _positive_float(value: str) -> float:
    number = float(value)
    if not number > 0:
        raise ValueError(f"must be > 0, got {value}")
    return number


@dataclass(frozen=True)
class SideKey:
    """One `KEY=VALUE` key: the `ScenarioConfig` field it sets and how its value is read."""

    field: str
    parse: Callable[[str], object]
    accepts: str


SIDE_KEYS: dict[str, SideKey] = {
    "step-adjustment": SideKey(
        "step_adjustment", StepAdjustmentMode.parse, "off, on (= location), location, timing"
    ),
    "hierarchy": SideKey("hierarchy", _hierarchy, ", ".join(PRESETS)),
    "step-duration-scale": SideKey("step_duration_scale", float, "a number in [0.2, 3]"),
    "push-force-fraction": SideKey("push_force_fraction", float, "a number in [0, 5]"),
    "dcm-gain-per-s": SideKey("dcm_gain_per_s", _positive_float, "K_xi in 1/s, in (0, 20]"),
    "duration-s": SideKey("duration_s", float, "seconds in (0, 3600]"),
}


def parse_side(words: Sequence[str], side: str) -> dict[str, object]:
    """`["step-adjustment=off", ...]` as `scenario_config` overrides; `side` ("a" or "b") names
    the option in the messages."""
    overrides: dict[str, object] = {}
    for word in words:
        key, sep, value = word.partition("=")
        key = key.strip().lower().replace("_", "-")
        if not sep or not value.strip():
            raise ValueError(f"--{side} {word!r}: expected KEY=VALUE, e.g. step-adjustment=off")
        if key not in SIDE_KEYS:
            raise ValueError(f"--{side}: unknown key {key!r}; keys: {', '.join(SIDE_KEYS)}")
        spec = SIDE_KEYS[key]
        try:
            overrides[spec.field] = spec.parse(value.strip())
        except ValueError as error:
            raise ValueError(f"--{side} {key}={value}: {error} (accepts {spec.accepts})") from None
    return overrides


def describe_side(overrides: dict[str, object]) -> str:
    """A short label of a side's overrides, for floor labels and legends: "location", "T x1.5"."""
    words = []
    for field, value in overrides.items():
        if field == "duration_s":  # not a difference a student compares
            continue
        if field == "step_adjustment":
            words.append(str(value))
        elif field == "step_duration_scale":
            words.append(f"T x{value:g}")
        elif field == "dcm_gain_per_s":
            words.append(f"K_xi {value:g}/s")
        else:
            words.append(f"{field.replace('_', ' ')} {value}")
    return ", ".join(words) or "scenario defaults"
