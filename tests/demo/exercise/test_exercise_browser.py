"""The page of `serve --exercise FILE`: it names the student's functions; a file edited to raise
shows the error and its line while the server keeps serving; the fixed file resumes the robot."""

import os
import time
from pathlib import Path

import pytest
from browser_page import UI_TIMEOUT_MS, Page, chromium

from dcm_stepping.demo.cli.main import main

ARGS = "dcm_world, dcm_desired_world, dcm_desired_velocity_world, omega, gain_per_s"
PROJECT = "from dcm_stepping.controllers.planning.dcm_control import desired_cop as project\n"
GOOD = f"{PROJECT}\n\ndef desired_cop({ARGS}):\n    return project({ARGS})\n"
RUNNING = "your code student.py: desired_cop · running"


def shows(page, text: str, timeout_s: float = UI_TIMEOUT_MS / 1000) -> None:
    """Wait until the page's text holds `text` (the status line is rewritten twice a second),
    asking the page from here: its own polling waits on a render loop the tests throttle."""
    deadline = time.monotonic() + timeout_s
    while not page.evaluate("text => document.body.textContent.includes(text)", text):
        assert time.monotonic() < deadline, f"the page never showed {text!r}"
        page.wait_for_timeout(250)


BAD = f"{PROJECT}\n\ndef desired_cop({ARGS}):\n    gain = gain_per_s\n    return gain / 0.0\n"


def save(path: Path, text: str) -> None:
    path.write_text(text)
    stamp = path.stat().st_mtime_ns + 1_000_000_000  # a new time even within one clock tick
    os.utime(path, ns=(stamp, stamp))


@pytest.fixture()
def served(tmp_path):
    from dcm_stepping.demo.web.app import DemoApp

    path = tmp_path / "student.py"
    save(path, GOOD)
    app = DemoApp(host="127.0.0.1", port=0, robot="active", preset="walk", exercise=path)
    app.start()
    yield app, path
    app.stop()


def test_the_page_shows_the_students_code_its_error_and_resumes(served):
    app, path = served
    for browser in chromium():
        page = Page(browser, app.url).page
        shows(page, RUNNING)
        t_running = app.sim.wait_for(lambda s: s.t_s > 0.5, 20.0).t_s
        save(path, BAD)
        shows(page, "student.py: desired_cop · paused, line 6")
        shows(page, "desired_cop: raised ZeroDivisionError: float division by zero")
        snapshot = app.sim.wait_for(lambda s: s.paused and s.exercise.error is not None, 10.0)
        assert snapshot is not None and snapshot.exercise.error_line == 6
        assert app.sim.alive and t_running > 0.5
        save(path, GOOD)
        shows(page, RUNNING)
        resumed = app.sim.wait_for(lambda s: not s.paused and s.t_s > 0.3, 20.0)
        assert resumed is not None and resumed.exercise.error is None and app.sim.alive


def test_exercise_is_refused_off_loopback_and_with_sessions(tmp_path, capsys):
    path = tmp_path / "student.py"
    save(path, GOOD)
    assert main(["serve", "--host", "0.0.0.0", "--exercise", str(path)]) == 2
    assert "--allow-exercises" in capsys.readouterr().err
    assert main(["serve", "--sessions", "2", "--exercise", str(path)]) == 2
    assert "drop --sessions" in capsys.readouterr().err


def test_the_page_takes_no_uploads():
    web = Path(__file__).parents[3] / "demo" / "web"
    assert web.is_dir()
    for module in web.glob("*.py"):
        assert "add_upload_button" not in module.read_text(), module
