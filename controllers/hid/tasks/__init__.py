"""The motion tasks of the HID (Eq. 10, 14-16), each an affine map A x = b in x = [q'', lambda].

`MOTION_TASKS` holds one of each; `task_named` finds one by the name the web page and the
command line use.
"""

from dcm_stepping.controllers.hid.tasks.base_orientation import BaseOrientationTask
from dcm_stepping.controllers.hid.tasks.com import ComHeightTask, ComTask
from dcm_stepping.controllers.hid.tasks.posture import PostureTask
from dcm_stepping.controllers.hid.tasks.swing_foot import SwingFootTask
from dcm_stepping.controllers.hid.tasks.task import Task, TaskMap

MOTION_TASKS: tuple[Task, ...] = (
    ComTask(),
    SwingFootTask(),
    PostureTask(),
    BaseOrientationTask(),
    ComHeightTask(),
)


def task_named(name: str) -> Task:
    """The motion task called `name`; an unknown name lists the valid ones."""
    for task in MOTION_TASKS:
        if task.name == name:
            return task
    valid = ", ".join(t.name for t in MOTION_TASKS)
    raise ValueError(f"unknown task {name!r}; valid tasks: {valid}")


__all__ = [
    "MOTION_TASKS",
    "BaseOrientationTask",
    "ComHeightTask",
    "ComTask",
    "PostureTask",
    "SwingFootTask",
    "Task",
    "TaskMap",
    "task_named",
]
