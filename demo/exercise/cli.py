"""`dcm-stepping exercise list|new|check`, and the `--exercise FILE` option of `scenario` and
`serve`: the robot on a student's functions."""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from dcm_stepping.demo.exercise.catalog import EXERCISES, exercise_named


def add_parser(sub) -> None:
    p = sub.add_parser(
        "exercise",
        help="write the paper's equations yourself: list, new NAME, check FILE",
        description="Exercises (exercises/README.md): copy a skeleton, write it, check it, "
        "then run the robot on it with `scenario ... --exercise FILE` or `serve --exercise FILE`.",
    )
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    actions.add_parser("list", help="the exercises, in the order of the paper").set_defaults(
        func=run_list
    )
    new = actions.add_parser("new", help="copy a skeleton to fill in")
    new.add_argument("name", metavar="NAME", help=", ".join(e.key for e in EXERCISES))
    new.add_argument("--out", type=Path, default=Path("."), metavar="DIR", help="folder")
    new.set_defaults(func=run_new)
    check = actions.add_parser("check", help="grade a file against the project's functions")
    check.add_argument("file", type=Path, metavar="FILE")
    check.add_argument("--only", metavar="NAME", help="one exercise or function of the file")
    check.set_defaults(func=run_check)


def add_exercise_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--exercise",
        type=Path,
        metavar="FILE",
        help="run the robot on the functions FILE defines (dcm-stepping exercise list)",
    )


def run_list(args: argparse.Namespace) -> int:
    for exercise in EXERCISES:
        names = ", ".join(f"{f.name} ({f.equation})" for f in exercise.functions)
        print(f"{exercise.key:16s} {exercise.file:24s} {exercise.title}: {names}")
    return 0


def run_new(args: argparse.Namespace) -> int:
    exercise = exercise_named(args.name)
    args.out.mkdir(parents=True, exist_ok=True)
    target = args.out / exercise.file
    if target.exists():
        raise ValueError(f"{target} exists already: pick another --out or remove it")
    shutil.copyfile(exercise.skeleton_path, target)
    print(f"wrote {target}; fill it in, then: dcm-stepping exercise check {target}")
    return 0


def run_check(args: argparse.Namespace) -> int:
    from dcm_stepping.demo.exercise.grader import grade_file

    if not args.file.is_file():
        raise ValueError(f"no file {args.file}")
    report = grade_file(args.file, args.only)
    for result in report.results:
        print(result.line)
    passed = sum(r.passed for r in report.results)
    print(f"{passed} of {len(report.results)} checks passed")
    return 0 if report.passed else 1
