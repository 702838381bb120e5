"""The numbered scripts in examples/ run from a checkout, each in seconds with --quick.

Every ``examples/[0-9]*.py`` there is (03, the HID tick, joins when it is written) is run in
a subprocess with ``--quick``, and ``--out`` / ``--port`` when its ``--help`` offers them; it
must exit 0 within the time limit, print its line, and every file it says it wrote ("wrote
PATH") must exist and not be empty. The examples stay outside the installed distribution.
"""

from __future__ import annotations

import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "examples").glob("[0-9]*.py"))
TIME_LIMIT_S = 30.0  # on the 2-core development machine each takes 1-6 s
EXPECTED = {  # what each example must write into --out, and a line it must print
    "01_lipm_dcm_plan.py": (["01_lipm_dcm_plan.png"], r"Eq. 3 over each step .*: checked"),
    "02_step_adjustment.py": (["02_step_adjustment.png"], r"Eq. 8 +mod"),
    "04_headless_walk.py": (["04_headless_walk.png"], r"^no fall$"),
    "05_viser_loop.py": ([], r"\b1 pushes, \d+ falls"),  # the scripted push, applied
}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run_example(path: Path, args: list[str], cwd: Path, timeout_s: float):
    return subprocess.run(
        [sys.executable, str(path), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout_s,
    )


def test_the_examples_are_there():
    names = [p.name for p in EXAMPLES]
    assert set(EXPECTED) <= set(names), names


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs_quickly_and_writes_what_it_says(path: Path, tmp_path: Path):
    helped = run_example(path, ["--help"], tmp_path, 60.0)
    assert helped.returncode == 0, helped.stderr
    assert "--quick" in helped.stdout
    out = tmp_path / "out"
    args = ["--quick"]
    if "--out" in helped.stdout:
        args += ["--out", str(out)]
    if "--port" in helped.stdout:
        args += ["--port", str(free_port())]
    start = time.perf_counter()
    done = run_example(path, args, tmp_path, 2 * TIME_LIMIT_S)
    wall_s = time.perf_counter() - start
    assert done.returncode == 0, done.stdout + done.stderr
    assert wall_s < TIME_LIMIT_S, f"{path.name} took {wall_s:.1f} s"
    written = [Path(p) for p in re.findall(r"^wrote (\S+)$", done.stdout, re.MULTILINE)]
    files, line = EXPECTED.get(path.name, ([], ""))
    for name in files:
        assert out / name in written, (name, done.stdout)
    assert re.search(line, done.stdout, re.MULTILINE), done.stdout
    for file in written:
        file = file if file.is_absolute() else tmp_path / file
        assert file.is_file() and file.stat().st_size > 0, file


def test_the_examples_are_not_installed():
    """The wheel holds the packages pyproject lists; none of them is examples/."""
    with open(ROOT / "pyproject.toml", "rb") as f:
        setuptools = tomllib.load(f)["tool"]["setuptools"]
    assert "dcm_stepping" in setuptools["packages"]
    assert not [name for name in setuptools["packages"] if "examples" in name]
    assert setuptools["package-dir"] == {"dcm_stepping": "."}  # no "find" that would pick it
    assert not (ROOT / "examples" / "__init__.py").exists()
