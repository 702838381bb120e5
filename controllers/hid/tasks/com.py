"""The CoM tasks (Eq. 14): the DCM law of Eq. 13 reaches the whole body through the CoM.

The LIPM (Eq. 1) turns a desired CoP u_des into the CoM acceleration that realises it,
x''_com = w0^2 (x_com - u_des); the CoM height is held by a PD. For feet that cannot move the
CoP (point feet) only the height row is asked (`ComHeightTask`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dcm_stepping.controllers.hid.references import TaskGains, TaskReferences
from dcm_stepping.controllers.hid.tasks.task import Task
from dcm_stepping.controllers.hid.whole_body import WholeBodyModel, WholeBodyTerms


def com_height_acceleration(terms: WholeBodyTerms, refs: TaskReferences, gains: TaskGains) -> float:
    """z''_ref = Kp (z_d - z) - Kd z': the vertical row of Eq. 14 (the LIPM's height kept)."""
    z, v_z = terms.p_com_world[2], terms.v_com_world[2]
    return gains.com_height_kp * (refs.com_height_m - z) - gains.com_height_kd * v_z


def com_reference_acceleration(
    terms: WholeBodyTerms, refs: TaskReferences, gains: TaskGains
) -> np.ndarray:
    """Implements Eq. 14: x''_ref = [w0^2 (x_com - u_des); z''_ref]."""
    x_dd = np.empty(3)
    x_dd[:2] = refs.omega**2 * (terms.p_com_world[:2] - refs.cop_desired_world)
    x_dd[2] = com_height_acceleration(terms, refs, gains)
    return x_dd


@dataclass(frozen=True)
class ComTask(Task):
    """J_com q'' + J_com' q' = x''_ref (Eq. 14), with u_des from the DCM law (Eq. 13)."""

    name = "com"
    equation = "Eq. 14"
    hint = "DCM tracking through the CoM (Eq. 12-14)"

    def rows(self, model: WholeBodyModel) -> int:
        return 3

    def fill(self, A, b, model, terms, refs, gains) -> None:
        A[:, : model.nv] = terms.com_jacobian  # the wrench columns stay 0
        b[:] = com_reference_acceleration(terms, refs, gains) - terms.com_drift


@dataclass(frozen=True)
class ComHeightTask(Task):
    """Eq. 14's vertical row alone: J_com,z q'' + J_com,z' q' = z''_ref."""

    name = "com_height"
    equation = "Eq. 14 (vertical row)"
    hint = "CoM height alone (Eq. 14's vertical row), for feet that cannot move the CoP"

    def rows(self, model: WholeBodyModel) -> int:
        return 1

    def fill(self, A, b, model, terms, refs, gains) -> None:
        A[0, : model.nv] = terms.com_jacobian[2]
        b[0] = com_height_acceleration(terms, refs, gains) - terms.com_drift[2]
