"""What robot B differs in, and the paper's comparisons as twin-view presets."""

from __future__ import annotations

from dataclasses import dataclass

from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.sim.snapshot import Snapshot

# the setting B differs in: (label, how to read it from a snapshot, how to set it from text)
SETTINGS = ("step adjustment", "hierarchy", "step time T (s)", "DCM gain K_xi (1/s)")


def setting_value(snapshot: Snapshot, setting: str) -> str:
    """`setting` of `snapshot` as the floor label shows it ("location", "T = 0.75 s")."""
    p = snapshot.parameters
    if setting == "step adjustment":
        return str(p.step_adjustment)
    if setting == "hierarchy":
        return snapshot.hierarchy.name
    if setting == "step time T (s)":
        return f"T = {p.step_duration_s:.2f} s"
    return f"K_xi = {p.dcm_gain_per_s:g}/s"


def setting_command(setting: str, text: str):
    """The command that gives B `setting` = `text`; a ValueError says what is accepted."""
    text = text.strip()
    if setting == "step adjustment":
        return cmd.SetParameter("step_adjustment", text)
    if setting == "hierarchy":
        return cmd.SetHierarchyPreset(text)
    try:
        number = float(text)
    except ValueError:
        raise ValueError(f"{setting}: {text!r} is not a number") from None
    name = "step_duration_s" if setting.startswith("step time") else "dcm_gain_per_s"
    return cmd.SetParameter(name, number)


@dataclass(frozen=True)
class TwinPreset:
    """A comparison: A and B start from page presets; B then gets `b_value` of `setting`; an
    optional push (body weights, degrees, start in simulated s) reaches both."""

    title: str
    preset_a: str
    preset_b: str
    setting: str
    b_value: str | None = None
    push: tuple[float, float, float] | None = None


TWIN_PRESETS = (
    TwinPreset(
        "Fig. 4b: with vs without step adjustment",
        "walk-push",
        "walk-push",
        "step adjustment",
        "off",
    ),
    TwinPreset(
        "Fig. 5b vs 5c: T + 50 % without vs with",
        "step-in-place-slow",
        "step-in-place-slow-adjusted",
        "step adjustment",
    ),
    TwinPreset(
        "location vs timing: a backward push",
        "walk",
        "walk",
        "step adjustment",
        "timing",
        push=(0.12, 180.0, 5.1),
    ),
)
