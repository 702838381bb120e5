"""Where robots come from: the built-in spec files, a spec file's path, installed packages.

`--robot` takes a built-in name or the path of a spec file (TOML). The built-ins `active` and
`passive` are the bipeds written for this project; `talos` is built at run time
from the `example-robot-data` package (an optional extra: none of its files are copied here).
A model file written `package-name:relative/path` in a spec file is found among the installed
files of that distribution (its RECORD), and so are the URDF's `package://` mesh URIs.
"""

from __future__ import annotations

import importlib.metadata
from functools import cache
from pathlib import Path, PurePosixPath

from dcm_stepping.robots.spec_file import SpecError

ROBOTS_DIR = Path(__file__).resolve().parent
ROBOTS: dict[str, Path] = {
    "active": ROBOTS_DIR / "active_ankles" / "robot.toml",
    "passive": ROBOTS_DIR / "passive_ankles" / "robot.toml",
    "talos": ROBOTS_DIR / "talos" / "robot.toml",
    "bolt": ROBOTS_DIR / "bolt" / "robot.toml",
}
EXTRA_OF_PACKAGE = {"example-robot-data": "robots"}


def install_hint(distribution: str) -> str:
    extra = EXTRA_OF_PACKAGE.get(distribution)
    project = f'pip install -e ".[{extra}]" (in this repository) or ' if extra else ""
    return f"install it with {project}pip install {distribution}"


def spec_path(robot: str) -> Path:
    """The spec file of `robot`: a built-in name, or the path of a spec file."""
    if robot in ROBOTS:
        return ROBOTS[robot]
    path = Path(robot).expanduser()
    if path.suffix == ".toml" or path.is_file():
        if not path.is_file():
            raise SpecError(f"robot spec file {path} does not exist")
        return path.resolve()
    raise SpecError(
        f"unknown robot {robot!r}; known robots: {', '.join(sorted(ROBOTS))} "
        "(or the path of a robot spec file, *.toml)"
    )


def validate_robot_argument(robot: str) -> str:
    """For argparse `type=`: the name or path if it names a robot (not yet loading it)."""
    spec_path(robot)
    return robot


@cache
def _distribution_files(distribution: str) -> tuple[tuple[PurePosixPath, Path], ...]:
    try:
        files = importlib.metadata.files(distribution)
    except importlib.metadata.PackageNotFoundError:
        raise SpecError(
            f"this robot needs the package {distribution}: {install_hint(distribution)}"
        ) from None
    return tuple((PurePosixPath(str(f)), Path(str(f.locate()))) for f in files or ())


def distribution_file(distribution: str, relative: str) -> Path:
    """The installed file of `distribution` whose path ends with `relative`."""
    suffix = PurePosixPath(relative).parts
    for recorded, located in _distribution_files(distribution):
        if recorded.parts[-len(suffix) :] == suffix:
            return located
    raise SpecError(f"{distribution} is installed but has no file {relative}")


def package_roots(distribution: str, relative: str) -> dict[str, Path]:
    """The folder `package://NAME/` stands for, NAME the folder holding `relative` in the
    installed distribution (example-robot-data: .../share/example-robot-data)."""
    located = distribution_file(distribution, relative)
    root = located.parents[len(PurePosixPath(relative).parts) - 1]
    return {root.name: root}


def robot_available(robot: str) -> str | None:
    """None when `robot` can be loaded here, else why not (with the install command)."""
    try:
        path = spec_path(robot)
        text = path.read_text()
    except (SpecError, OSError) as error:
        return str(error)
    for distribution in EXTRA_OF_PACKAGE:
        if f'"{distribution}:' in text:
            try:
                _distribution_files(distribution)
            except SpecError as error:
                return str(error)
    return None


def available_robots() -> tuple[str, ...]:
    """The built-in robots that can be loaded here (example-robot-data's only if installed)."""
    return tuple(name for name in ROBOTS if robot_available(name) is None)
