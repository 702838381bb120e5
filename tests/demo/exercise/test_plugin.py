"""The robot on a student's functions: installed where the controller looks them up, guarded,
loaded again when the file changes; the scenario on a correct file gives the same metrics."""

import importlib
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from dcm_stepping.demo.cli.main import main
from dcm_stepping.demo.exercise.plugin import ExercisePlugin
from dcm_stepping.demo.exercise.status import StudentCodeError
from dcm_stepping.demo.sim.runner import SimRunner
from dcm_stepping.demo.web.presets import default_simulation_factory, robot_setup

dcm_control = importlib.import_module("dcm_stepping.controllers.planning.dcm_control")
HERE = Path(__file__).parent
WALL_CLOCK_KEYS = {"real_time_factor", "controller_tick_median_ms", "controller_tick_p99_ms"}
ARGS = "dcm_world, dcm_desired_world, dcm_desired_velocity_world, omega, gain_per_s"
COP = f"import numpy as np\n\n\ndef desired_cop({ARGS}):\n"


def write(path: Path, body: str) -> None:
    """Write a student's desired_cop, with a new modification time even within one tick."""
    path.write_text(COP + body)
    stamp = path.stat().st_mtime_ns + 1_000_000_000
    os.utime(path, ns=(stamp, stamp))


def test_install_puts_the_guard_where_the_controller_looks_and_uninstall_restores(tmp_path):
    original = dcm_control.desired_cop
    write(tmp_path / "s.py", "    return np.asarray(dcm_world) * 0.0 + 1.0\n")
    plugin = ExercisePlugin(tmp_path / "s.py")
    with plugin.installed():
        assert dcm_control.desired_cop is not original
        assert np.array_equal(dcm_control.desired_cop(np.zeros(2), 0, 0, 3.0, 1.0), [1.0, 1.0])
    assert dcm_control.desired_cop is original


@pytest.mark.parametrize(
    "body, message, line",
    [
        ("    return np.full(2, np.nan)\n", "returned a non-finite value", 4),
        ("    return np.zeros(3)\n", "returned shape (3,), expected (2,)", 4),
        ("    x = 1\n    return x / 0\n", "raised ZeroDivisionError", 6),
    ],
)
def test_the_guard_names_the_mistake_and_the_line(tmp_path, body, message, line):
    write(tmp_path / "s.py", body)
    plugin = ExercisePlugin(tmp_path / "s.py")
    with plugin.installed(), pytest.raises(StudentCodeError) as raised:
        dcm_control.desired_cop(np.zeros(2), np.zeros(2), np.zeros(2), 3.0, 1.0)
    assert message in str(raised.value) and raised.value.line == line
    assert plugin.status().error_line == line


def test_the_runner_pauses_on_the_students_error_and_resumes_when_the_file_is_fixed(tmp_path):
    path = tmp_path / "s.py"
    write(path, "    raise RuntimeError('not yet')\n")
    plugin = ExercisePlugin(path)
    runner = SimRunner(robot_setup("active"), default_simulation_factory, exercise=plugin)
    try:
        assert runner.tick() is False and runner.paused
        event = runner.events[-1]
        assert event.kind == "exercise" and "line 5" in event.message and "not yet" in event.message
        status = runner.snapshot(1, math.nan).exercise
        assert status.functions == ("desired_cop",) and status.error_line == 5
        runner.poll_exercise()  # unchanged file: still paused
        assert runner.paused
        project = "dcm_stepping.controllers.planning.dcm_control"
        write(path, f"    from {project} import desired_cop\n    return desired_cop({ARGS})\n")
        runner.poll_exercise()
        assert not runner.paused and runner.snapshot(2, math.nan).exercise.error is None
        assert all(runner.tick() for _ in range(50))
    finally:
        plugin.uninstall()


def _metrics(out: Path) -> dict:
    return json.loads((out / "metrics.json").read_text())


def test_walk_push_on_a_correct_file_gives_the_same_metrics_and_a_wrong_eq7_falls(tmp_path):
    args = ["scenario", "walk-push", "--duration-s", "5.6"]
    assert main([*args, "--out", str(tmp_path / "project")]) == 0
    correct = ["--exercise", str(HERE / "correct.py")]
    assert main([*args, "--out", str(tmp_path / "student"), *correct]) == 0
    project, student = _metrics(tmp_path / "project"), _metrics(tmp_path / "student")
    assert project["push_force_n"] > 0 and project["push_start_s"] < 5.5 and not project["fell"]
    for key in set(project) - WALL_CLOCK_KEYS:
        assert json.dumps(student[key]) == json.dumps(project[key]), key
    wrong = (HERE / "written_solution.py").read_text()
    right = "math.exp(omega * step_duration_s)  # MARK footprint"
    (tmp_path / "wrong.py").write_text(wrong.replace(right, "math.exp(-omega * step_duration_s)"))
    wrong_args = ["--out", str(tmp_path / "wrong"), "--exercise", str(tmp_path / "wrong.py")]
    assert main([*args, *wrong_args]) == 0
    assert _metrics(tmp_path / "wrong")["fell"]


def test_a_twin_in_a_process_of_its_own_runs_the_projects_functions(tmp_path):
    """The Compare tab's robot B (demo.compare.twin) is a SimProcess: beside a robot A on a
    student's file that raises, B walks on the project's functions."""
    from dcm_stepping.demo.sim.process import SimProcess
    from dcm_stepping.demo.sim.thread import SimThread

    write(tmp_path / "s.py", "    raise RuntimeError('not yet')\n")
    a = SimThread("active", "walk", exercise=ExercisePlugin(tmp_path / "s.py"))
    b = SimProcess("active", "walk")
    try:
        a.start()
        b.start()
        assert a.wait_for(lambda s: s.paused and s.exercise.error is not None, 30.0) is not None
        walked = b.wait_for(lambda s: s.t_s > 1.0, 60.0)
        assert walked is not None and walked.exercise is None and walked.counters.errors == 0
    finally:
        a.stop()
        b.stop()
    assert dcm_control.desired_cop.__module__ == dcm_control.__name__  # the project's, back


WRONG_TIMING = """import math


def end_of_step_dcm(problem, sigma):
    decay = math.exp(problem.omega * problem.time_in_step_s)  # the sign flipped
    offset = problem.dcm_measured_world - problem.stance_world
    return offset * decay * sigma + problem.stance_world
"""


def test_the_timing_qps_equality_is_the_students_end_of_step_dcm(tmp_path):
    """In the timing mode the QP's equality row comes from end_of_step_dcm: the student's
    correct one walks as the project does, to the last digit; one with the exponent's sign
    flipped moves the feet (or fells the robot)."""
    args = ["scenario", "walk", "--step-adjustment", "timing", "--duration-s", "4"]
    assert main([*args, "--out", str(tmp_path / "project")]) == 0
    correct = ["--exercise", str(HERE / "correct.py")]
    assert main([*args, "--out", str(tmp_path / "student"), *correct]) == 0
    project, student = _metrics(tmp_path / "project"), _metrics(tmp_path / "student")
    assert not project["fell"] and project["steps_taken"] >= 3
    for key in set(project) - WALL_CLOCK_KEYS:
        assert json.dumps(student[key]) == json.dumps(project[key]), key
    (tmp_path / "wrong.py").write_text(WRONG_TIMING)  # only this function: the rest are ours
    wrong_args = ["--out", str(tmp_path / "wrong"), "--exercise", str(tmp_path / "wrong.py")]
    assert main([*args, *wrong_args]) == 0
    moved = _metrics(tmp_path / "wrong")
    assert moved["fell"] or (
        abs(moved["max_step_modification_m"] - project["max_step_modification_m"]) > 0.01
    )
