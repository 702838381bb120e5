"""Exercises: a student's versions of the paper's functions, checked and run on the robot.

`catalog` (which project function each exercise stands in for), `plugin` (a student's file
loaded and put where the controller looks its functions up, guarded), `status` (what the page
and the runner see of it), `cases` and `mistakes` (the grader's inputs and the mistakes it
recognises), `grader` (the checks), `cli` (`dcm-stepping exercise ...` and `--exercise`),
`log_states` (the script that logs the grader's scenario states).
"""
