"""The package as a user imports it: one name, every module importable on its own (no import
cycle), and the controllers free of the simulation and the web page."""

import os
import subprocess
import sys
from pathlib import Path

import dcm_stepping

ROOT = Path(dcm_stepping.__file__).parent
PACKAGES = ("controllers", "robots", "demo")


def _modules() -> list[str]:
    names = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if path.name == "__main__.py":
                continue
            parts = path.relative_to(ROOT).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            names.append("dcm_stepping." + ".".join(parts))
    return names


SCRIPT = """
import importlib, sys
failed = []
for name in sys.argv[1:]:
    for loaded in [m for m in sys.modules if m == "dcm_stepping" or m.startswith("dcm_stepping.")]:
        del sys.modules[loaded]
    try:
        importlib.import_module(name)
    except Exception as error:  # an import cycle shows up as an ImportError here
        failed.append(f"{name}: {error!r}")
print("\\n".join(failed))
"""


def test_every_module_imports_on_its_own():
    modules = _modules()
    assert len(modules) > 60
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT, *modules], capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "", out.stdout


def test_the_controllers_load_neither_mujoco_nor_viser():
    controllers = [m for m in _modules() if m.startswith("dcm_stepping.controllers")]
    script = (
        "import importlib, sys\n"
        f"for name in {controllers!r}: importlib.import_module(name)\n"
        "print(sorted(m for m in ('mujoco', 'viser', 'trimesh') if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_a_type_checker_follows_every_import():
    # mypy on this interpreter's install (the README's `pip install -e .`, no PYTHONPATH): it
    # finds each dcm_stepping module only when the install is a path (.pth), not an import hook
    source = "\n".join(f"import {name}" for name in _modules())
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    out = subprocess.run(
        [sys.executable, "-m", "mypy", "--python-executable", sys.executable]
        + ["--follow-imports=skip", "--cache-dir", os.devnull, "-c", source],
        capture_output=True,
        text=True,
        cwd="/",
        env=env,
    )
    unresolved = [
        line
        for line in out.stdout.splitlines()
        if "dcm_stepping" in line and ("import-not-found" in line or "import-untyped" in line)
    ]
    assert not unresolved, "\n".join(unresolved[:5])
    assert out.returncode in (0, 1), out.stderr
