"""What a motion task of the HID is (Sec. IV): an affine map A x = b in x = [q'', lambda].

A task knows how many rows it has for a robot (fixed whatever the contact state: a swing task
in double support yields 0 = 0 rows, so a QP level keeps its shapes from tick to tick) and how
to fill them at one tick. The hierarchy (`controllers.hid.hierarchy`) holds task objects by
rank and weight; the HID (`controllers.hid.inverse_dynamics`) gives each task the rows of its
level to fill, so what a task computes is exactly what the cascade solves.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pinocchio as pin

from dcm_stepping.controllers.hid.references import TaskGains, TaskReferences
from dcm_stepping.controllers.hid.whole_body import WholeBodyModel, WholeBodyTerms


@dataclass(frozen=True)
class TaskMap:
    """The affine map of one task at one tick: A x = b, rows the cascade weighs in a level."""

    name: str
    A: np.ndarray  # (rows, n_variables)
    b: np.ndarray  # (rows,)


@dataclass(frozen=True)
class Task(ABC):
    """A motion task: its name, the equation it implements, its rows and how to fill them.

    Tasks hold no state (the gains and references come with every call), so two instances of
    one task class are equal and a hierarchy can be compared and cached by its tasks.
    """

    name: ClassVar[str]  # how the web page, the command line and the hierarchies call it
    equation: ClassVar[str]  # the paper's equation, e.g. "Eq. 14"
    hint: ClassVar[str]  # one line for a student: what the task asks

    @abstractmethod
    def rows(self, model: WholeBodyModel) -> int:
        """Rows of this task for the robot of `model` (fixed whatever the contact state)."""

    @abstractmethod
    def fill(
        self,
        A: np.ndarray,
        b: np.ndarray,
        model: WholeBodyModel,
        terms: WholeBodyTerms,
        refs: TaskReferences,
        gains: TaskGains,
    ) -> None:
        """Write this tick's rows into A (rows x n_variables) and b (rows).

        A and b hold this task's rows of the previous tick (zeros and :meth:`fill_constant`'s
        entries the first time; no other task writes them): entries that never change need
        not be written again."""

    def fill_constant(self, A: np.ndarray, model: WholeBodyModel) -> None:
        """Write the entries of A that are the same at every tick (once, before the first
        :meth:`fill`); none by default."""
        return None

    def compute(
        self,
        model: WholeBodyModel,
        terms: WholeBodyTerms,
        refs: TaskReferences,
        gains: TaskGains,
    ) -> TaskMap:
        """This tick's rows in fresh arrays (to inspect a task alone)."""
        rows = self.rows(model)
        A, b = np.zeros((rows, model.n_variables)), np.zeros(rows)
        self.fill_constant(A, model)
        self.fill(A, b, model, terms, refs, gains)
        return TaskMap(self.name, A, b)


IDENTITY_3 = np.eye(3)
IDENTITY_3.flags.writeable = False


def orientation_error_world(
    rotation_world_current: np.ndarray, rotation_world_desired: np.ndarray | None = None
) -> np.ndarray:
    """Rotation vector (rad, world frame) turning the current orientation into the desired one
    (None: the identity, a level sole or an upright base, where R_d R^T is R^T itself)."""
    if rotation_world_desired is None:
        return pin.log3(rotation_world_current.T)
    return pin.log3(rotation_world_desired @ rotation_world_current.T)
