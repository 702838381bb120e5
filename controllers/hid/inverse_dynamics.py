"""Hierarchical inverse dynamics (Sec. IV): tasks by rank -> QP cascade -> joint torques.

Each tick: rank 0 (physics) from `controllers.hid.physics`, then one level per rank of
the `Hierarchy`, then a small regularisation level (smallest accelerations and contact forces,
so the solution is unique and the load is shared by the feet). The torques come from the
actuated rows of Eq. 9, tau = M_a q'' + N_a - Jc_a^T lambda.

A failed or inaccurate solve is never used silently; `failures` counts every one, and the
result says which fallback acted: when a task level (rank 1 or lower) fails, the solution of
the levels above it is applied (it still satisfies rank 0 and every higher priority); when rank
0 fails or is infeasible, or the solution is not finite, the previous tick's torques are
applied.

`levels` builds the cascade's levels afresh from the task functions (readable, checked, for
inspection and tests); `solve` writes the same rows into persistent buffers
(`PhysicsLevels`, `TaskLevels`: one set per hierarchy in use) and only their values change
from tick to tick, so the cascade's level solvers keep their shapes and warm starts. Rank 0's
first level (its equations) is not solved by the cascade but eliminated from its known
structure (`controllers.hid.rank0_nullspace`): the tasks start in the null space of the contact
and floating-base equations, r = actuated joints less passive ones (12 or 8) unknowns.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from dcm_stepping.controllers.hid.hierarchy import Hierarchy
from dcm_stepping.controllers.hid.physics import PhysicsLevels, physics_levels
from dcm_stepping.controllers.hid.references import TaskGains, TaskReferences
from dcm_stepping.controllers.hid.tasks.motion import (
    TaskLevels,
    TaskMap,
    base_orientation_task,
    com_height_task,
    com_task,
    posture_task,
    swing_foot_task,
)
from dcm_stepping.controllers.hid.whole_body import WholeBodyModel, WholeBodyTerms
from dcm_stepping.controllers.qp.backends.registry import QPProblemError
from dcm_stepping.controllers.qp.cascade import (
    CascadeResult,
    CascadeSettings,
    EqualityTask,
    Level,
    QPCascade,
    hierarchy_solver,
)
from dcm_stepping.controllers.records import frozen_record

PHYSICAL_LEVELS = 2  # rank 0 is two cascade levels: equations, then inequalities
TASK_LEVEL_CACHE = 8  # hierarchies whose persistent levels are kept (the web page edits them)
REGULARIZATION_WEIGHT_ACCELERATION = 1e-4
REGULARIZATION_WEIGHT_FORCE = 1e-4


@dataclass(frozen=True)
class HidResult:
    """One tick of the HID. `tau` is what to apply (the fallback's torques when not solved)."""

    tau: np.ndarray  # (n_actuated,) N m, in the spec's actuated-joint order
    qdd: np.ndarray  # (nv,) the cascade's accelerations (zeros when it failed)
    contact_wrenches: np.ndarray  # (2, 6) N and N m: sole wrenches (force, moment), left first
    solved: bool
    used_fallback: bool
    status: str
    cascade: CascadeResult | None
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
        self.cascade = QPCascade(model.n_variables, cascade_settings)
        self.failures = 0
        self._last_tau = np.zeros(len(model.v_index_actuated))
        n = model.n_variables
        weights = np.full(n, REGULARIZATION_WEIGHT_ACCELERATION)
        weights[model.nv :] = REGULARIZATION_WEIGHT_FORCE
        self._regularization = Level(
            equalities=(EqualityTask("regularization", np.eye(n), np.zeros(n), weights),)
        )
        self._physics = PhysicsLevels(model, self.gains)
        self._task_levels: dict[tuple, TaskLevels] = {}
        self._last_tasks: tuple[Hierarchy, TaskLevels] | None = None
        # rank 0's equations by their structure (controllers.hid.rank0_nullspace); off: by the
        # cascade's generic level (the same solution, to rounding)
        self.eliminate_rank0_equations = True

    def set_qp_solver(self, name: str) -> None:
        """Solve every level with the QP back end `name` ("osqp", or an installed optional
        extra: "daqp", "proxsuite"), or the whole hierarchy in one DAQP call
        ("daqp-hierarchy"); a fresh solver, so nothing is warm started."""
        self.cascade = hierarchy_solver(name, self.model.n_variables, self.cascade.settings)

    def _persistent_levels(self, terms: WholeBodyTerms, refs: TaskReferences) -> list[Level]:
        """The same levels as `levels`, written into this HID's persistent buffers."""
        hierarchy = self.hierarchy
        last = self._last_tasks
        if last is not None and last[0] is hierarchy:  # hierarchies are immutable
            tasks = last[1]
        else:
            key = tuple(tuple((e.name, e.weight) for e in level) for level in hierarchy.levels)
            tasks = self._task_levels.get(key)
            if tasks is None:
                if len(self._task_levels) >= TASK_LEVEL_CACHE:
                    self._task_levels.pop(next(iter(self._task_levels)))
                tasks = self._task_levels[key] = TaskLevels(self.model, key)
            self._last_tasks = (hierarchy, tasks)
        rank0 = self._physics.update(terms, refs)
        return [*rank0, *tasks.update(terms, refs, self.gains), self._regularization]

    def reset(self) -> None:
        """Forget the fallback torques (e.g. after the simulation was reset)."""
        self._last_tau[:] = 0.0

    def task_maps(self, terms: WholeBodyTerms, refs: TaskReferences) -> dict[str, TaskMap]:
        """The affine map of every task at this tick (only those the hierarchy uses)."""
        builders = {
            "com": lambda: com_task(self.model, terms, refs, self.gains),
            "com_height": lambda: com_height_task(self.model, terms, refs, self.gains),
            "swing_foot": lambda: swing_foot_task(
                self.model, terms, refs, self.gains, self.model.spec.has_ankle_torque
            ),
            "posture": lambda: posture_task(self.model, terms, refs, self.gains),
            "base_orientation": lambda: base_orientation_task(self.model, terms, refs, self.gains),
        }
        used = [e.name for level in self.hierarchy.levels for e in level]
        return {name: builders[name]() for name in used}

    def levels(self, terms: WholeBodyTerms, refs: TaskReferences) -> list[Level]:
        """Rank 0, the hierarchy's ranks, and the closing regularisation, as cascade levels."""
        maps = self.task_maps(terms, refs)
        levels = list(physics_levels(self.model, terms, refs, self.gains))
        for level in self.hierarchy.levels:
            tasks = tuple(
                EqualityTask(e.name, maps[e.name].A, maps[e.name].b, e.weight) for e in level
            )
            levels.append(Level(equalities=tasks))
        levels.append(self._regularization)
        return levels

    def solve(self, terms: WholeBodyTerms, refs: TaskReferences) -> HidResult:
        """Torques for this tick (Eq. 9-16), with the fallbacks of the module docstring."""
        t0 = time.perf_counter()
        levels = self._persistent_levels(terms, refs)
        t1 = time.perf_counter()
        eliminate = self._physics.null_space_start if self.eliminate_rank0_equations else None
        try:
            result = self.cascade.solve(levels, eliminate)
        except QPProblemError as error:
            # a solver refusing its problem (e.g. a lower bound above an upper one, from an
            # impossible torque limit) is a failed QP like any other: the fallback acts
            self.failures += 1
            return self._fallback(
                f"QP solver error: {error}", None, t1 - t0, time.perf_counter() - t1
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
                return self._fallback("non-finite torques", result, t1 - t0, t2 - t1)
            if not result.solved:
                self.failures += 1
            self._last_tau = tau
            wrenches = (self.model.wrench_scale * result.x[nv:]).reshape(-1, 6)
            return frozen_record(
                HidResult,
                tau=tau,
                qdd=result.x[:nv],
                contact_wrenches=wrenches,
                solved=result.solved,
                used_fallback=not result.solved,
                status=result.status,
                cascade=result,
                assembly_time_s=t1 - t0,
                solve_time_s=t2 - t1,
            )
        self.failures += 1
        return self._fallback(result.status, result, t1 - t0, t2 - t1)

    def _fallback(self, why: str, result, assembly_s: float, solve_s: float) -> HidResult:
        """The previous tick's torques, for a tick whose QP gave nothing physical."""
        return HidResult(
            self._last_tau.copy(),
            np.zeros(self.model.nv),
            np.zeros((self.model.n_forces // 6, 6)),
            False,
            True,
            f"{why}; previous torques applied",
            result,
            assembly_s,
            solve_s,
        )
