"""The grader: skeletons fail with a clear message, solutions pass, each deliberate mistake
fails with the check and the hint that name it; the command line's exit codes."""

from pathlib import Path

import pytest

from dcm_stepping.demo.cli.main import main
from dcm_stepping.demo.exercise.catalog import EXERCISES, all_functions
from dcm_stepping.demo.exercise.grader import grade_file

HERE = Path(__file__).parent
CORRECT, WRITTEN = HERE / "correct.py", HERE / "written_solution.py"
CASCADE = HERE / "correct_cascade.py"

# (marked line's tag, the text replaced, its mistake, the hint the grader must give)
MISTAKES = [
    ("dcm", "np.asarray(p_com) + np.asarray(v_com)", "np.asarray(p_com) - np.asarray(v_com)",
     "dcm_from_com", "the sign of x'/w0 flipped"),
    ("plan", "math.exp(-omega * step_duration_s)", "math.exp(omega * step_duration_s)",
     "dcm_boundary_values", "the sign of the exponent flipped: e^(+w0 T)"),
    ("predict", "max(step_duration_s - time_in_step_s, 0.0)", "time_in_step_s - step_duration_s",
     "predict_end_of_step_dcm", "the paper's typo: e^(w0 (t - T))"),
    ("footprint", "math.exp(omega * step_duration_s)", "math.exp(-omega * step_duration_s)",
     "footprint_for_boundary", "the sign of the exponent flipped: e^(-w0 T)"),
    ("cop", "(xi - xi_d)", "(xi_d - xi)", "desired_cop", "the sign of the feedback term"),
    ("com", "(terms.p_com_world[:2] - refs.cop_desired_world)",
     "(refs.cop_desired_world - terms.p_com_world[:2])",
     "com_reference_acceleration", "x and u_des swapped"),
    ("timing", "math.exp(-problem.omega", "math.exp(problem.omega",
     "end_of_step_dcm", "the sign of the exponent flipped: e^(+w0 t)"),
    ("cascade", "Z @ Z_null", "Z", "solve_level", "Z not shrunk"),
]  # fmt: skip


@pytest.mark.parametrize("exercise", EXERCISES, ids=lambda e: e.key)
def test_every_skeleton_fails_with_a_clear_message(exercise):
    report = grade_file(exercise.skeleton_path)
    assert not report.passed
    assert {r.function for r in report.results} == {f.name for f in exercise.functions}
    for result in report.results:
        assert not result.passed and "raised NotImplementedError: exercise" in result.detail


def test_a_solution_from_the_project_functions_passes_every_check():
    report = grade_file(CORRECT)
    assert report.passed, "\n".join(r.line for r in report.results if not r.passed)
    assert {r.function for r in report.results} == set(all_functions()) - {"solve_level"}
    logged = [r for r in report.results if r.check.startswith("states logged")]
    assert len(logged) == len(all_functions()) - 1  # each meets the scenarios' states
    cascade = grade_file(CASCADE)
    assert cascade.passed and {r.function for r in cascade.results} == {"solve_level"}


def test_a_solution_written_from_the_equations_passes_every_check():
    report = grade_file(WRITTEN)
    assert report.passed, "\n".join(r.line for r in report.results if not r.passed)
    assert {r.function for r in report.results} == set(all_functions())


@pytest.mark.parametrize(
    "tag, right, wrong, function, hint", MISTAKES, ids=[m[0] for m in MISTAKES]
)
def test_a_deliberate_mistake_fails_with_the_check_that_names_it(
    tmp_path, tag, right, wrong, function, hint
):
    lines = WRITTEN.read_text().splitlines()
    marked = [k for k, line in enumerate(lines) if line.endswith(f"# MARK {tag}")]
    assert len(marked) == 1 and right in lines[marked[0]]
    lines[marked[0]] = lines[marked[0]].replace(right, wrong)
    path = tmp_path / "student.py"
    path.write_text("\n".join(lines) + "\n")
    report = grade_file(path, only=function)
    failed = [r for r in report.results if not r.passed]
    assert failed and not report.passed and {r.function for r in report.results} == {function}
    assert all("expected" in r.detail and "obtained" in r.detail for r in failed)
    assert any(f"Hint: looks like {hint}" in r.detail for r in failed), failed[0].line


def test_a_missing_term_is_named(tmp_path):
    source = WRITTEN.read_text().replace(
        "(feedback - np.asarray(dcm_desired_velocity_world)) / omega", "feedback / omega"
    )
    (tmp_path / "student.py").write_text(source)
    report = grade_file(tmp_path / "student.py", only="desired-cop")
    assert not report.passed
    assert any("the feed-forward term xi_d' missing" in r.detail for r in report.results)


def test_the_command_line_exits_0_only_when_all_pass(tmp_path, capsys):
    assert main(["exercise", "check", str(CORRECT), "--only", "dcm_from_com"]) == 0
    out = capsys.readouterr().out
    assert "PASS dcm_from_com" in out and "predict" not in out
    assert main(["exercise", "new", "desired-cop", "--out", str(tmp_path)]) == 0
    copy = tmp_path / "04_desired_cop.py"
    assert copy.read_text() == EXERCISES[3].skeleton_path.read_text()
    assert main(["exercise", "check", str(copy)]) == 1
    assert "FAIL desired_cop" in capsys.readouterr().out
    assert main(["exercise", "new", "desired-cop", "--out", str(tmp_path)]) == 2  # exists
    assert main(["exercise", "new", "nope"]) == 2
    assert main(["exercise", "list"]) == 0
    assert "step-adjustment" in capsys.readouterr().out


def test_a_file_that_does_not_load_or_has_the_wrong_signature_says_where(tmp_path):
    broken = tmp_path / "broken.py"
    broken.write_text("import numpy as np\n\ndef dcm_from_com(p_com, v_com):\n    return p_com\n")
    (result,) = grade_file(broken).results
    assert (
        not result.passed and "line 3" in result.detail and "(p_com, v_com, omega)" in result.detail
    )
    broken.write_text("def dcm_from_com(p_com, v_com, omega)\n    return p_com\n")
    (result,) = grade_file(broken).results
    assert "does not load (SyntaxError" in result.detail and "line 1" in result.detail
    broken.write_text("def something_else():\n    pass\n")
    (result,) = grade_file(broken).results
    assert "defines none of the exercise functions" in result.detail


def test_the_skeletons_and_logged_states_are_installed_with_the_package():
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    setup = tomllib.loads((HERE.parents[2] / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert {"dcm_stepping.exercises", "dcm_stepping.demo.exercise"} <= set(setup["packages"])
    data = setup["package-data"]
    assert (
        "*.py" in data["dcm_stepping.exercises"] and "README.md" in data["dcm_stepping.exercises"]
    )
    assert "*.npz" in data["dcm_stepping.demo.exercise"]
    assert all(e.skeleton_path.is_file() for e in EXERCISES)
