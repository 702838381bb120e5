"""Hierarchies as data: which task sits at which rank, with which weight (Sec. IV, Sec. V).

Rank 0 (physical consistency, `controllers.hid.physics`) is fixed and not part of a
`Hierarchy`; `ranks[0]` is rank 1. A small regularisation always closes the cascade.
Hierarchies are immutable: every edit returns a new, validated one, and a rank emptied by an
edit is removed (the ranks below move up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dcm_stepping.controllers.hid.tasks import (
    BaseOrientationTask,
    ComHeightTask,
    ComTask,
    PostureTask,
    SwingFootTask,
    Task,
    task_named,
)


@dataclass(frozen=True)
class TaskEntry:
    """A task at a level, with its weight relative to the other tasks of that level."""

    task: Task
    weight: float = 1.0

    def __post_init__(self) -> None:
        if isinstance(self.task, str):  # a name, as the web page and the command line give it
            object.__setattr__(self, "task", task_named(self.task))
        if not isinstance(self.task, Task):
            raise ValueError(f"a hierarchy holds motion tasks, got {self.task!r}")
        if not (np.isfinite(self.weight) and 1e-6 <= self.weight <= 1e6):
            raise ValueError(f"weight of {self.name} must be in [1e-6, 1e6], got {self.weight}")

    @property
    def name(self) -> str:
        return self.task.name


@dataclass(frozen=True)
class Hierarchy:
    """Ranks 1, 2, ... of the HID; each a tuple of weighted tasks."""

    name: str
    ranks: tuple[tuple[TaskEntry, ...], ...]  # ranks[0] is rank 1

    def __post_init__(self) -> None:
        ranks = tuple(tuple(entries) for entries in self.ranks)
        object.__setattr__(self, "ranks", ranks)
        if not ranks:
            raise ValueError("a hierarchy needs at least one rank with a task")
        seen: set[str] = set()
        for rank, entries in enumerate(ranks, start=1):
            if not entries:
                raise ValueError(f"rank {rank} of hierarchy {self.name!r} is empty")
            for entry in entries:
                if entry.name in seen:
                    raise ValueError(f"task {entry.name!r} appears twice in {self.name!r}")
                seen.add(entry.name)

    @property
    def tasks(self) -> tuple[Task, ...]:
        """Every task of the hierarchy, rank by rank."""
        return tuple(entry.task for entries in self.ranks for entry in entries)

    def rank_of(self, task: str | Task) -> int | None:
        """Rank (1 = highest after physics) of `task`, or None when it is switched off."""
        task = _task_name(task)
        for rank, entries in enumerate(self.ranks, start=1):
            if any(e.name == task for e in entries):
                return rank
        return None

    def weight_of(self, task: str | Task) -> float | None:
        task = _task_name(task)
        for entries in self.ranks:
            for entry in entries:
                if entry.name == task:
                    return entry.weight
        return None

    def without(self, task: str | Task) -> Hierarchy:
        """This hierarchy with `task` switched off (an emptied rank is removed)."""
        task = _task_name(task)
        if self.rank_of(task) is None:
            return self
        ranks = tuple(tuple(e for e in entries if e.name != task) for entries in self.ranks)
        return Hierarchy("custom", tuple(entries for entries in ranks if entries))

    def with_task_at(self, task: str | Task, rank: int, weight: float | None = None) -> Hierarchy:
        """`task` moved (or switched on) at `rank`, counted in this hierarchy as it is now;
        rank = number of ranks + 1 appends a new lowest rank. A rank the move empties is
        removed afterwards."""
        task = _task_name(task)
        weight = weight if weight is not None else (self.weight_of(task) or 1.0)
        entry = TaskEntry(task, weight)
        if not 1 <= rank <= len(self.ranks) + 1:
            raise ValueError(f"rank must be in [1, {len(self.ranks) + 1}], got {rank}")
        ranks = [[e for e in entries if e.name != task] for entries in self.ranks]
        if rank == len(ranks) + 1:
            ranks.append([entry])
        else:
            ranks[rank - 1].append(entry)
        return Hierarchy("custom", tuple(tuple(entries) for entries in ranks if entries))

    def with_task_on_top(self, task: str | Task, weight: float | None = None) -> Hierarchy:
        """`task` alone in a new rank 1, above every other task (moved there if present)."""
        task = _task_name(task)
        weight = weight if weight is not None else (self.weight_of(task) or 1.0)
        ranks = [tuple(e for e in entries if e.name != task) for entries in self.ranks]
        below = (entries for entries in ranks if entries)
        return Hierarchy("custom", ((TaskEntry(task, weight),), *below))

    def with_weight(self, task: str | Task, weight: float) -> Hierarchy:
        """`task` with a new weight inside its rank."""
        task = _task_name(task)
        rank = self.rank_of(task)
        if rank is None:
            raise ValueError(f"task {task!r} is switched off; put it at a rank first")
        ranks = tuple(
            tuple(TaskEntry(e.task, weight) if e.name == task else e for e in entries)
            for entries in self.ranks
        )
        return Hierarchy("custom", ranks)

    def describe(self) -> str:
        lines = ["rank 0: physics (Eq. 9 base and passive rows, Eq. 11, torque limits, friction)"]
        for rank, entries in enumerate(self.ranks, start=1):
            tasks = ", ".join(f"{e.name} ({e.task.equation}, w={e.weight:g})" for e in entries)
            lines.append(f"rank {rank}: {tasks}")
        return "\n".join(lines)


def _task_name(task: str | Task) -> str:
    """The name of `task` (a task or a task's name); an unknown name lists the valid ones."""
    return task.name if isinstance(task, Task) else task_named(task).name


PRESETS: dict[str, Hierarchy] = {
    # Sec. V-A, active ankles: DCM (CoM) and foot tasks at rank 1, posture (and in the paper
    # the base) at rank 2. Here the base orientation sits at rank 1 with a small weight: a
    # CoM-only rank 1 takes whatever angular momentum it wants, and the whole-body CoP drifts
    # to the sole's edge (CHANGELOG.md has the measurements). Move it to rank 2 in the web page
    # to see the paper's literal hierarchy.
    "dcm-first": Hierarchy(
        "dcm-first",
        (
            (
                TaskEntry(ComTask(), 1.0),
                TaskEntry(SwingFootTask(), 1.0),
                TaskEntry(BaseOrientationTask(), 0.1),
            ),
            (TaskEntry(PostureTask(), 1.0),),
        ),
    ),
    # Sec. V-B, passive ankles: foot tasks and posture at rank 1, no DCM task at all. "Posture"
    # here is the upper body's (Eq. 16: the base kept upright) and the joint posture (Eq. 15)
    # fills rank 2. With the joint posture at rank 1 (the literal reading) every motor is held: the
    # robot pivots on its ankle like one rigid body, and after each adjusted landing the posture
    # task pulls the new stance leg back to its nominal angles and kicks the DCM (CHANGELOG.md has
    # the measurements). The swing foot outweighs the base (10:1), so that it lands where step
    # adjustment asks.
    "posture-first": Hierarchy(
        "posture-first",
        (
            (TaskEntry(SwingFootTask(), 10.0), TaskEntry(BaseOrientationTask(), 1.0)),
            (TaskEntry(PostureTask(), 1.0),),
        ),
    ),
    # Point feet (Bolt): no CoP to move, so the horizontal CoM (DCM) is the landing point's
    # business alone (Eq. 6-8), as for passive ankles. A 3-joint stance leg can hold three
    # things: the CoM height (Eq. 14's vertical row, weighted like the swing foot) and the
    # base's tilt, traded by weight against its yaw, which no joint of a point-foot stance leg
    # can turn. Posture below.
    "point-feet": Hierarchy(
        "point-feet",
        (
            (
                TaskEntry(SwingFootTask(), 10.0),
                TaskEntry(ComHeightTask(), 10.0),
                TaskEntry(BaseOrientationTask(), 0.1),
            ),
            (TaskEntry(PostureTask(), 1.0),),
        ),
    ),
}


def get_preset(name: str) -> Hierarchy:
    """The preset hierarchy `name`; an unknown name lists the known ones."""
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(f"unknown hierarchy {name!r}; presets: {', '.join(PRESETS)}") from None
