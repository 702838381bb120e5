"""Builds a `Snapshot` from the simulation thread's state (runs on that thread only)."""

from __future__ import annotations

import time

import mujoco
import numpy as np

from dcm_stepping.controllers.capture.capture_check import check_capture
from dcm_stepping.demo.exercise.status import ExerciseStatus
from dcm_stepping.demo.lessons.equations import live_equations
from dcm_stepping.demo.sim.simulation import Simulation
from dcm_stepping.demo.sim.snapshot import (
    BodyPoses,
    Counters,
    PlotSeries,
    SimEvent,
    Snapshot,
    frozen,
)
from dcm_stepping.robots.spec import SIDES

_NAMES: dict[int, tuple[str, ...]] = {}


def body_names(model: mujoco.MjModel) -> tuple[str, ...]:
    key = id(model)
    if key not in _NAMES:
        _NAMES[key] = tuple(
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
            for b in range(model.nbody)
        )
    return _NAMES[key]


def _feet_from_data(sim: Simulation) -> dict[str, np.ndarray]:
    """Each sole frame's position: an MJCF site, or a body (a URDF link) of that name."""
    feet = {}
    for side in SIDES:
        name = sim.models.spec.foot(side).sole_frame
        site = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_SITE, name)
        if site >= 0:
            feet[side] = frozen(sim.data.site_xpos[site])
        else:
            body = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, name)
            feet[side] = frozen(sim.data.xpos[body])
    return feet


def build_snapshot(
    *,
    seq: int,
    sim: Simulation,
    output,
    push_force_world: np.ndarray | None,
    scenario: str,
    paused: bool,
    speed: float,
    real_time_factor: float,
    controller_ms: float,
    series: PlotSeries,
    counters: Counters,
    events: tuple[SimEvent, ...],
    exercise: ExerciseStatus | None = None,
) -> Snapshot:
    """The published state; `output` is the last `ControlOutput` (None right after a reset)."""
    data, spec = sim.data, sim.models.spec
    controller = sim.controller
    bodies = BodyPoses(body_names(sim.model), frozen(data.xpos), frozen(data.xquat))
    zeros2 = frozen(np.zeros(2))
    if output is None:  # nothing computed since the reset: the standing state
        com = frozen(data.subtree_com[sim.pelvis_id])
        dcm = dcm_desired = cop = cop_desired = frozen(com[:2])
        feet = _feet_from_data(sim)
        phase, swing_side, footprints, adjustment = "stand", None, np.zeros((0, 2)), None
        region, capture = None, None
        dcm_error_m, qp_solved = 0.0, True
        problem = controller.hierarchy.describe()
    else:
        gait = output.gait
        com, dcm = frozen(output.p_com_world), frozen(output.dcm_world)
        dcm_desired = frozen(gait.dcm_desired_world)
        cop, cop_desired = frozen(output.cop.cop_world), frozen(output.cop.cop_desired_world)
        feet = {side: frozen(p) for side, p in output.p_feet_world.items()}
        phase, swing_side, adjustment = gait.phase, gait.swing_side, gait.adjustment
        region = gait.region
        capture = check_capture(controller.gait, gait, output.dcm_world)
        footprints = (
            gait.footprints_world if gait.footprints_world is not None else np.zeros((0, 2))
        )
        dcm_error_m, qp_solved = output.dcm_error_m, bool(output.hid.solved)
        problem = output.hid.problem.describe(output.hid.cascade)
    return Snapshot(
        seq=seq,
        wall_time_s=time.time(),
        t_s=sim.t_s,
        robot=spec.name,
        robot_title=spec.title,
        scenario=scenario,
        parameters=controller.parameters,
        hierarchy=controller.hierarchy,
        problem=problem,
        paused=paused,
        speed=speed,
        real_time_factor=real_time_factor,
        body_weight_n=spec.mass_kg * 9.81,
        phase=phase,
        steps=controller.gait.steps_completed,
        swing_side=swing_side,
        bodies=bodies,
        com_world=com,
        dcm_world=dcm,
        dcm_desired_world=dcm_desired,
        cop_world=cop,
        cop_desired_world=cop_desired,
        feet_world=feet,
        footprints_planned_world=frozen(footprints),
        landing_nominal_world=None
        if adjustment is None
        else frozen(adjustment.nominal_landing_world),
        landing_adjusted_world=None if adjustment is None else frozen(adjustment.landing_world),
        modification_world=zeros2 if adjustment is None else frozen(adjustment.modification_world),
        landing_clipped=bool(adjustment is not None and adjustment.clipped),
        step_duration_s=(
            controller.parameters.step_duration_s
            if adjustment is None
            else float(adjustment.step_duration_s)
        ),
        reachable_region_world=None if region is None else frozen(region.vertices_world),
        push_force_world=frozen(np.zeros(3) if push_force_world is None else push_force_world),
        push_point_world=frozen(data.xpos[sim.pelvis_id]),
        dcm_error_m=dcm_error_m,
        qp_solved=qp_solved,
        controller_ms=controller_ms,
        series=series,
        counters=counters,
        events=events,
        capture_region_world=None if capture is None else frozen(capture.region.vertices_world),
        capture_gap_m=0.0 if capture is None else capture.gap_m,
        exercise=exercise,
        equations=None
        if output is None or output.v_com_world is None
        else live_equations(output, controller.omega, controller.parameters.dcm_gain_per_s),
    )
