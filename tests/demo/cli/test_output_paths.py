"""Every output path is checked before a run: a folder or file that cannot be written is a
one-line error and exit code 2, never a traceback after minutes of simulation."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from dcm_stepping.demo.cli.main import main
from dcm_stepping.demo.cli.paths import writable_dir, writable_file
from dcm_stepping.demo.experiments import fig5a, timing_sweep
from dcm_stepping.demo.web import screenshot


@pytest.fixture
def blocked(tmp_path) -> Path:
    """A folder path below a plain file: no one can make it, root included."""
    (tmp_path / "a_file").write_text("x")
    return tmp_path / "a_file" / "out"


@pytest.mark.parametrize(
    "command",
    (["scenario", "walk"], ["bench"], ["push-sweep"], ["soak", "--minutes", "0.1"]),
    ids=lambda c: c[0],
)
def test_a_folder_that_cannot_be_written_is_a_one_line_error(command, blocked, capsys):
    start = time.monotonic()
    assert main([*command, "--out", str(blocked)]) == 2
    assert time.monotonic() - start < 5.0  # refused before any run
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert lines == [f"dcm-stepping: error: --out {blocked}: cannot write there (Not a directory)"]
    assert "Traceback" not in captured.out + captured.err


def test_proc_is_refused_too(capsys):
    assert main(["scenario", "walk", "--out", "/proc/forbidden"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("dcm-stepping: error: --out /proc/forbidden: cannot write there")
    assert "\n" not in err


@pytest.mark.parametrize("module", (timing_sweep, fig5a), ids=lambda m: m.__name__)
def test_the_experiment_scripts_check_their_folder(module, blocked, capsys):
    with pytest.raises(SystemExit) as exit_info:
        module.main(["--out", str(blocked)])
    assert exit_info.value.code == 2
    assert f"--out {blocked}: cannot write there" in capsys.readouterr().err


def test_the_screenshot_checks_its_file(blocked, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        screenshot.main([str(blocked / "shot.png")])
    assert exit_info.value.code == 2
    assert "cannot write there" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        screenshot.main([str(tmp_path)])  # a folder, not a file
    assert f"out {tmp_path}: is a folder" in capsys.readouterr().err


def test_a_writable_folder_is_made_and_left_clean(tmp_path):
    out = writable_dir(tmp_path / "new" / "deeper")
    assert out.is_dir() and list(out.iterdir()) == []
    target = writable_file(tmp_path / "other" / "shot.png")
    assert target.parent.is_dir() and not target.exists()
    plain = tmp_path / "plain.txt"
    plain.write_text("")
    with pytest.raises(ValueError, match="not a folder"):
        writable_dir(plain)
