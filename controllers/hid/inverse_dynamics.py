"""Hierarchical inverse dynamics (Sec. IV): tasks by rank -> QP cascade -> joint torques.

Each tick: rank 0 (physics) from `controllers.hid.physics`, then one level per rank of
the `Hierarchy`, then a small regularisation level (smallest accelerations and contact forces,
so the solution is unique and the load is shared by the feet). The torques come from the
actuated rows of Eq. 9, tau = M_a q'' + N_a - Jc_a^T lambda.

A failed or inaccurate solve is never used silently; `failures` counts every one, and the
result says which fallback acted: when a task level (rank 1 or lower) fails, the solution of
the levels above it is applied (it still satisfies rank 0 and every higher priority); when rank
0 fails or is infeasible, or the solution is not finite, the previous tick's torques are
applied. A robot with joint limits in the QP has them in rank 0 as a soft part: a tick on
which rank 0 is infeasible with them and feasible without them is solved without them, and
counted (`joint_limits_dropped`).

`build` writes this tick's rows into the cascade's levels and returns them: the problem that
`solve` solves, the same objects (`HidProblem`). The levels are persistent (one set per
hierarchy in use): only their values change from tick to tick, so a back end's level solvers
keep their shapes and warm starts; each task fills its own rows (`controllers.hid.tasks`).
The cascade is the readable one (`controllers.qp.strict_priority`) unless `set_qp_solver` picks
an OSQP-based back end. Rank 0's first level (its equations) is not solved by the cascade but
eliminated from its known structure (`controllers.hid.rank0_nullspace`): the tasks start in the
null space of the contact and floating-base equations, r = actuated joints less passive ones
(12 or 8) unknowns.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from dcm_stepping.controllers.hid.hierarchy import Hierarchy
from dcm_stepping.controllers.hid.physics import PhysicsLevels
from dcm_stepping.controllers.hid.references import TaskGains, TaskReferences
from dcm_stepping.controllers.hid.tasks import Task
from dcm_stepping.controllers.hid.whole_body import WholeBodyModel, WholeBodyTerms
from dcm_stepping.controllers.qp import (
    CascadeResult,
    CascadeSettings,
    EqualityTask,
    Level,
    hierarchy_solver,
)
from dcm_stepping.controllers.qp.backends.registry import DEFAULT_SOLVER, QPProblemError

PHYSICAL_LEVELS = 2  # rank 0 is two cascade levels: equations, then inequalities
TASK_LEVEL_CACHE = 8  # hierarchies whose persistent levels are kept (the web page edits them)
REGULARIZATION_WEIGHT_ACCELERATION = 1e-4
REGULARIZATION_WEIGHT_FORCE = 1e-4


@dataclass(frozen=True)
class HidProblem:
    """One tick's cascade: rank 0's two levels, one level per rank, the regularisation.

    `labels[k]` names `levels[k]` for a student ("rank 0: equations", "rank 1", ...). The
    levels are the HID's persistent ones: read them before the next `build`.
    """

    levels: tuple[Level, ...]
    labels: tuple[str, ...]

    def describe(self, result: CascadeResult | None = None) -> str:
        """Level by level, one task a line with its rows and weight (what the cascade solves);
        with the cascade's `result` of these levels (read before the next tick), how each
        level was solved and what it left: |A x - b| of its tasks, the slack of its bounds."""
        lines = []
        outcomes = result.levels if result is not None else (None,) * len(self.levels)
        for label, level, outcome in zip(self.labels, self.levels, outcomes, strict=True):
            lines.append(label if outcome is None else f"{label}, {outcome.method}")
            for task in level.equalities:
                lines.append(f"  {task.name:22s} {task.A.shape[0]:2d} rows  w {task.weight[0]:g}")
            for task in level.inequalities:
                lines.append(f"  {task.name:22s} {task.C.shape[0]:2d} bounds")
            if outcome is not None and outcome.method not in ("empty", "skipped"):
                if level.equalities:
                    lines.append(f"  |A x - b| = {outcome.equality_residual_norm:.2g}")
                if level.inequalities:
                    lines.append(f"  slack = {outcome.inequality_slack_norm:.2g}")
        return "\n".join(lines)


class TaskLevels:
    """The ranks of one hierarchy as persistent cascade levels whose rows the tasks fill."""

    def __init__(
        self, model: WholeBodyModel, hierarchy: Hierarchy, physics: PhysicsLevels, last: Level
    ) -> None:
        self.model = model
        ranks = [
            [(entry.name, entry.task.rows(model), entry.weight) for entry in entries]
            for entries in hierarchy.ranks
        ]
        self.levels = Level.group_from_buffers(model.n_variables, [(rank,) for rank in ranks])
        labels = tuple(f"rank {k}" for k in range(1, len(ranks) + 1))
        # the whole cascade, under rank 0's two levels and over `last` (the regularisation):
        # persistent levels, the same objects every tick
        self.problem = HidProblem(
            (physics.equations, physics.inequalities, *self.levels, last),
            ("rank 0: equations", "rank 0: inequalities", *labels, "regularization"),
        )
        self._fills: list[tuple[Task, np.ndarray, np.ndarray]] = [
            (entry.task, row.A, row.b)
            for entries, persistent in zip(hierarchy.ranks, self.levels, strict=True)
            for entry, row in zip(entries, persistent.equalities, strict=True)
        ]
        for task, A, _ in self._fills:
            task.fill_constant(A, model)

    def update(
        self, terms: WholeBodyTerms, refs: TaskReferences, gains: TaskGains
    ) -> tuple[Level, ...]:
        for task, A, b in self._fills:
            task.fill(A, b, self.model, terms, refs, gains)
        return self.levels


# a per-tick record: not frozen (a frozen dataclass's __init__ costs 3x)
@dataclass
class HidResult:
    """One tick of the HID. `tau` is what to apply (the fallback's torques when not solved)."""

    tau: np.ndarray  # (n_actuated,) N m, in the spec's actuated-joint order
    qdd: np.ndarray  # (nv,) the cascade's accelerations (zeros when it failed)
    contact_wrenches: np.ndarray  # (2, 6) N and N m: sole wrenches (force, moment), left first
    solved: bool
    used_fallback: bool
    status: str
    cascade: CascadeResult | None
    problem: HidProblem  # the levels the cascade was given (this tick's rows)
    assembly_time_s: float
    solve_time_s: float


class HierarchicalInverseDynamics:
    """Turns task references into torques through the strict-priority cascade."""

    def __init__(
        self,
        model: WholeBodyModel,
        hierarchy: Hierarchy,
        gains: TaskGains | None = None,
        cascade_settings: CascadeSettings | None = None,
    ) -> None:
        self.model = model
        self.hierarchy = hierarchy
        self.gains = gains if gains is not None else TaskGains()
        if cascade_settings is None:
            # rank-0 rows are torques (N m) and contact wrench rows (N, N m): a violation of
            # 1e-2 of either is numerical noise of the null space and OSQP, not infeasibility.
            # No copies of the rows in the results: their residual norms are read (by tests
            # and diagnostics) right after the tick, never after the next one.
            cascade_settings = CascadeSettings(
                physical_levels=PHYSICAL_LEVELS, infeasible_slack_tol=1e-2, copy_rows=False
            )
        self.cascade = hierarchy_solver(DEFAULT_SOLVER, model.n_variables, cascade_settings)
        self._cascade_without_joint_limits = None  # made at its first use
        self.failures = 0
        self.joint_limits_dropped = 0  # ticks solved without the joint limits (solve)
        self._last_tau = np.zeros(len(model.v_index_actuated))
        n = model.n_variables
        weights = np.full(n, REGULARIZATION_WEIGHT_ACCELERATION)
        weights[model.nv :] = REGULARIZATION_WEIGHT_FORCE
        self._regularization = Level(
            equalities=(EqualityTask("regularization", np.eye(n), np.zeros(n), weights),)
        )
        self._physics = PhysicsLevels(model, self.gains)
        self._task_levels: dict[tuple, TaskLevels] = {}  # by the hierarchy's tasks and weights
        self._last_tasks: tuple[Hierarchy, TaskLevels] | None = None
        # rank 0's equations by their structure (controllers.hid.rank0_nullspace); off: by the
        # cascade's generic level (the same solution, to rounding)
        self.eliminate_rank0_equations = True

    def set_qp_solver(self, name: str) -> None:
        """A fresh cascade (nothing warm started) by `name`: see :func:`hierarchy_solver`."""
        self.cascade = hierarchy_solver(name, self.model.n_variables, self.cascade.settings)
        self._cascade_without_joint_limits = None

    def _task_levels_of(self, hierarchy: Hierarchy) -> TaskLevels:
        """The persistent levels of `hierarchy` (kept for the last few hierarchies in use)."""
        key = tuple(tuple((e.task, e.weight) for e in entries) for entries in hierarchy.ranks)
        tasks = self._task_levels.get(key)
        if tasks is None:
            if len(self._task_levels) >= TASK_LEVEL_CACHE:
                self._task_levels.pop(next(iter(self._task_levels)))
            tasks = self._task_levels[key] = TaskLevels(
                self.model, hierarchy, self._physics, self._regularization
            )
        return tasks

    def build(self, terms: WholeBodyTerms, refs: TaskReferences) -> HidProblem:
        """This tick's cascade, rows filled: exactly the problem `solve` solves next."""
        hierarchy = self.hierarchy
        if self._last_tasks is None or self._last_tasks[0] is not hierarchy:
            self._last_tasks = (hierarchy, self._task_levels_of(hierarchy))
        tasks = self._last_tasks[1]
        tasks.update(terms, refs, self.gains)
        self._physics.update(terms, refs)  # refills tasks.problem's first two levels
        return tasks.problem

    def reset(self) -> None:
        """Forget the fallback torques (e.g. after the simulation was reset)."""
        self._last_tau[:] = 0.0

    def solve(self, terms: WholeBodyTerms, refs: TaskReferences) -> HidResult:
        """Torques for this tick (Eq. 9-16), with the fallbacks of the module docstring."""
        t0 = time.perf_counter()
        problem = self.build(terms, refs)
        t1 = time.perf_counter()
        eliminate = self._physics.null_space_start if self.eliminate_rank0_equations else None
        try:
            result = self.cascade.solve(problem.levels, eliminate)
            if self.model.joint_limits and PHYSICAL_LEVELS - 1 in (
                result.infeasible_level,
                result.failed_level,
            ):
                # rank 0 cannot meet the joint limits this tick (a hard landing near one): the
                # tick without them, if that is feasible (docs/qp-failures.md)
                levels = problem.levels
                without = HidProblem(
                    (levels[0], self._physics.without_joint_limits(), *levels[2:]), problem.labels
                )
                retry = self._without_joint_limits().solve(without.levels, eliminate)
                if retry.infeasible_level is None and retry.failed_level != PHYSICAL_LEVELS - 1:
                    self.joint_limits_dropped += 1
                    problem, result = without, retry
        except QPProblemError as error:
            # a solver refusing its problem (e.g. a lower bound above an upper one, from an
            # impossible torque limit) is a failed QP like any other: the fallback acts
            self.failures += 1
            return self._fallback(
                f"QP solver error: {error}", None, problem, t1 - t0, time.perf_counter() - t1
            )
        t2 = time.perf_counter()
        finite = math.isfinite(sum(result.x.tolist()))  # NaN or inf anywhere
        physics_held = result.infeasible_level is None and (
            result.failed_level is None or result.failed_level >= PHYSICAL_LEVELS
        )
        if finite and physics_held:
            # solved, or a task level failed: then x is the optimum of the levels above it,
            # which still satisfies rank 0 and every higher priority
            nv = self.model.nv
            limits = self.model.torque_limits
            tau = np.minimum(np.maximum(self._physics.torques(result.x, terms), -limits), limits)
            if not math.isfinite(sum(tau.tolist())):  # e.g. infinite torque limits
                self.failures += 1
                return self._fallback("non-finite torques", result, problem, t1 - t0, t2 - t1)
            if not result.solved:
                self.failures += 1
            self._last_tau = tau
            wrenches = (self.model.wrench_scale * result.x[nv:]).reshape(-1, 6)
            return HidResult(
                tau=tau,
                qdd=result.x[:nv],
                contact_wrenches=wrenches,
                solved=result.solved,
                used_fallback=not result.solved,
                status=result.status,
                cascade=result,
                problem=problem,
                assembly_time_s=t1 - t0,
                solve_time_s=t2 - t1,
            )
        self.failures += 1
        return self._fallback(result.status, result, problem, t1 - t0, t2 - t1)

    def _without_joint_limits(self):
        """The cascade of the ticks solved without the joint limits (its own warm starts)."""
        if self._cascade_without_joint_limits is None:
            cascade = type(self.cascade)  # the back end in use: QPCascade or the textbook's
            n, settings = self.model.n_variables, self.cascade.settings
            self._cascade_without_joint_limits = cascade(n, settings)
        return self._cascade_without_joint_limits

    def _fallback(self, why: str, result, problem, assembly_s: float, solve_s: float) -> HidResult:
        """The previous tick's torques, for a tick whose QP gave nothing physical."""
        return HidResult(
            self._last_tau.copy(),
            np.zeros(self.model.nv),
            np.zeros((self.model.n_forces // 6, 6)),
            False,
            True,
            f"{why}; previous torques applied",
            result,
            problem,
            assembly_s,
            solve_s,
        )
