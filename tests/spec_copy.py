"""The active robot's spec file copied into a test's folder, its model paths made absolute."""

from __future__ import annotations

from pathlib import Path

from dcm_stepping.robots.registry import ROBOTS

ACTIVE = ROBOTS["active"]


def active_spec_copy(
    tmp_path: Path,
    replace: tuple[str, str] | None = None,
    append: str = "",
    own_step_timing: bool = True,
) -> Path:
    """tmp_path/robot.toml: the active robot's spec, `replace` applied, `append` added; without
    its own [step_timing] table (the file's last) when ``own_step_timing`` is False."""
    text = ACTIVE.read_text()
    if not own_step_timing:
        text = text.split("\n[step_timing]")[0]
    text = text.replace('mjcf = "biped.xml"', f'mjcf = "{ACTIVE.parent / "biped.xml"}"')
    text = text.replace('scene = "scene.xml"', f'scene = "{ACTIVE.parent / "scene.xml"}"')
    if replace is not None:
        assert replace[0] in text
        text = text.replace(*replace)
    path = tmp_path / "robot.toml"
    path.write_text(text + append)
    return path
