"""Layout rules of the repository, checked by CI (not behaviour, so not a test): at most 12
modules per folder of the packages, no module over 400 lines, no example over 90."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("controllers", "robots", "demo")
MAX_MODULES_PER_FOLDER = 12
MAX_MODULE_LINES = 400
MAX_EXAMPLE_LINES = 90  # an example is a short script


def problems() -> list[str]:
    found = []
    for package in PACKAGES:
        for folder in [ROOT / package, *(p for p in (ROOT / package).rglob("*") if p.is_dir())]:
            modules = [
                p for p in folder.glob("*.py") if p.name not in ("__init__.py", "__main__.py")
            ]
            if len(modules) > MAX_MODULES_PER_FOLDER:
                found.append(f"{folder.relative_to(ROOT)}: {len(modules)} modules")
            for path in modules:
                lines = len(path.read_text().splitlines())
                if lines > MAX_MODULE_LINES:
                    found.append(f"{path.relative_to(ROOT)}: {lines} lines")
    for path in sorted((ROOT / "examples").glob("*.py")):
        lines = len(path.read_text().splitlines())
        if lines > MAX_EXAMPLE_LINES:
            found.append(f"{path.relative_to(ROOT)}: {lines} lines (an example is a short script)")
    return found


if __name__ == "__main__":
    out = problems()
    print("\n".join(out) or "layout: ok")
    sys.exit(1 if out else 0)
