"""Output paths checked before a run: a folder (`--out DIR`) or a file can be written, or a
one-line `ValueError` says why not (the command line prints it and exits with 2).

The check writes: it makes the folder (as the run would) and creates and removes a probe file in
it, since permission bits alone do not tell (root passes them; /proc refuses anyway).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def _why(error: OSError) -> str:
    return error.strerror or type(error).__name__


def writable_dir(path: Path | str, option: str = "--out") -> Path:
    """`path` as a folder that exists and takes files (made if missing)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{option} {path}: not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".write-check-"):
            pass
    except OSError as error:
        raise ValueError(f"{option} {path}: cannot write there ({_why(error)})") from None
    return path


def writable_file(path: Path | str, option: str = "output file") -> Path:
    """`path` as a file that can be written (its folder made if missing; an existing file is
    left as it is)."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{option} {path}: is a folder")
    writable_dir(path.parent, option)
    if path.exists():
        if not os.access(path, os.W_OK):
            raise ValueError(f"{option} {path}: cannot write it (permission denied)")
        return path
    try:
        path.touch()
        path.unlink()
    except OSError as error:
        raise ValueError(f"{option} {path}: cannot write it ({_why(error)})") from None
    return path
