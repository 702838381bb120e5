"""A failed QP tick described for a person: when, which level, which rows and which joints.

The cascade says which level failed (its ``infeasible_level`` or ``failed_level``); here that
level becomes its label ("rank 0: inequalities", "rank 1", ...) and, from the solution it left,
the rows that held least: an inequality row by how far C x lies outside [lower, upper], an
equality task by |A x - b|. Rows of the torque and joint-limit bounds are named by their joint,
rows of the contact wrench cones by their foot. The joint-limit bounds that hold exactly are
named too: a limit that asks for more braking than the motors give shows its slack in the
torque rows, not in its own.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dcm_stepping.controllers.hid.contact_wrench_cone import CONE_ROWS
from dcm_stepping.robots.spec import SIDES

MAX_ROWS = 3  # the worst rows named in a report
VIOLATION_TOL = 1e-6  # below this a row held
JOINT_ROW_TASKS = ("torque_limits", "joint_limits")  # one row per actuated joint


@dataclass(frozen=True)
class QpFailure:
    """One failed tick: ``rows`` the worst rows of the failed level, each "task: what by how
    much"; ``limits_held`` the joint-limit bounds it met exactly; ``joints`` the joints of both
    (spec names, the held limits first)."""

    t_s: float
    level: str
    status: str
    rows: tuple[str, ...]
    joints: tuple[str, ...]
    limits_held: tuple[str, ...] = ()

    def line(self) -> str:
        """One line for the command line and the page's status."""
        where = "; ".join(self.rows + tuple(f"joint_limits: {h} held" for h in self.limits_held))
        where = where or self.status
        joints = f" (joints {', '.join(self.joints)})" if self.joints else ""
        return f"t = {self.t_s:.3f} s, {self.level}: {where}{joints}"

    def to_json(self) -> dict:
        return {
            "t_s": round(self.t_s, 4),
            "level": self.level,
            "status": self.status,
            "rows": list(self.rows),
            "limits_held": list(self.limits_held),
            "joints": list(self.joints),
        }


def describe_failure(t_s: float, result, actuated_joints: tuple[str, ...]) -> QpFailure:
    """The :class:`QpFailure` of an unsolved :class:`~controllers.hid.inverse_dynamics.HidResult`
    at time ``t_s``; ``actuated_joints`` in the order of the torque rows."""
    cascade, problem = result.cascade, result.problem
    if cascade is None:  # the solver refused the problem: nothing solved to read rows from
        return QpFailure(t_s, "rank 0", result.status, (), ())
    k = cascade.infeasible_level if cascade.infeasible_level is not None else cascade.failed_level
    if k is None:  # solved, but the torques or the solution were not finite
        return QpFailure(t_s, "torques", result.status, (), ())
    x = cascade.x_after_level[k] if k < len(cascade.x_after_level) else cascade.x
    level = problem.levels[k]
    scored: list[tuple[float, str, str | None]] = []
    held: list[tuple[str, str]] = []
    for task in level.inequalities:
        cx = task.C @ x
        if task.name == "joint_limits":
            held += _limits_held(cx, task.lower, task.upper, actuated_joints)
        violation = np.maximum(task.lower - cx, 0.0) + np.maximum(cx - task.upper, 0.0)
        for i in np.flatnonzero(violation > VIOLATION_TOL):
            which, joint = _row_name(task.name, int(i), cx[i] < task.lower[i], actuated_joints)
            scored.append(
                (float(violation[i]), f"{task.name}: {which} by {violation[i]:.3g}", joint)
            )
    for task in level.equalities:
        residual = float(np.linalg.norm(task.A @ x - task.b))
        if residual > VIOLATION_TOL:
            scored.append((residual, f"{task.name}: |A x - b| = {residual:.3g}", None))
    scored.sort(key=lambda s: -s[0])
    worst = scored[:MAX_ROWS]
    joints = (j for j, _ in held), (j for _, _, j in worst if j is not None)
    return QpFailure(
        t_s,
        problem.labels[k],
        cascade.status,
        tuple(text for _, text, _ in worst),
        tuple(dict.fromkeys(j for group in joints for j in group)),
        tuple(f"{joint} {bound}" for joint, bound in held),
    )


def _limits_held(cx, lower, upper, actuated_joints) -> list[tuple[str, str]]:
    """(joint, "lower/upper bound") of each finite joint-limit bound that C x meets exactly."""
    held = []
    for bound, values in (("lower bound", lower), ("upper bound", upper)):
        near = np.isfinite(values) & (np.abs(cx - values) <= 1e-6 * (1.0 + np.abs(values)))
        held += [(actuated_joints[i], bound) for i in np.flatnonzero(near)]
    return held


def _row_name(task: str, i: int, below: bool, actuated_joints) -> tuple[str, str | None]:
    """What row ``i`` of ``task`` bounds, and its joint if it has one."""
    bound = "lower bound" if below else "upper bound"
    if task in JOINT_ROW_TASKS and i < len(actuated_joints):
        return f"{actuated_joints[i]} {bound}", actuated_joints[i]
    if task == "contact_wrench_cones":
        return f"{SIDES[i // CONE_ROWS]} foot, cone row {i % CONE_ROWS}", None
    return f"row {i} {bound}", None
