"""This tick's numbers under each equation of the panel, as short Markdown lines (m, s, 1/s)."""

from __future__ import annotations

import numpy as np

from dcm_stepping.demo.lessons.equations import LiveEquations, timing_qp_applies


def vec(v) -> str:
    """A 2-vector as "(x, y)" in metres, to the millimetre."""
    x, y = np.asarray(v, dtype=float)[:2]
    return f"({x:+.3f}, {y:+.3f})"


def equation_numbers(eq: LiveEquations | None) -> dict[str, str]:
    """The numbers line of every panel equation (`typeset.EQUATIONS` keys) for `eq`."""
    if eq is None:
        text = "*(no controller tick yet)*"
        return dict.fromkeys(("eq2", "eq6", "eq7", "eq8", "eq13", "timing"), text)
    w0 = f"w0 = {eq.omega:.3f} 1/s"
    k_xi = eq.dcm_gain_per_s
    gain = f"{k_xi[0]:g}" if k_xi[0] == k_xi[1] else f"({k_xi[0]:g}, {k_xi[1]:g})"
    out = {
        "eq2": f"t = {eq.t_s:.3f} s: x = {vec(eq.com_world)}, x' = {vec(eq.com_velocity_world)}, "
        f"{w0} -> **xi = {vec(eq.dcm_world)}**",
        "eq13": f"xi = {vec(eq.dcm_measured_world)}, xi_d = {vec(eq.dcm_desired_world)}, "
        f"xi_d' = {vec(eq.dcm_desired_velocity_world)}, K_xi = {gain} 1/s -> "
        f"**u_des = {vec(eq.cop_desired_world)}**",
    }
    step = eq.step
    if step is None:
        idle = f"*{eq.phase.replace('_', ' ')}: no swing foot, no step to adjust*"
        out.update(eq6=idle, eq7=idle, eq8=idle, timing=idle)
        return out
    out["eq6"] = (
        f"xi_mea = {vec(eq.dcm_measured_world)}, u_0 = {vec(step.stance_world)}, "
        f"t = {step.time_in_step_s:.3f} s, T = {step.step_duration_s:.3f} s, {w0} -> "
        f"**xi_es = {vec(step.predicted_end_dcm_world)}**"
    )
    xi_next = (
        "u_1,es = xi_es (one previewed step)"
        if step.next_boundary_dcm_world is None
        else (f"xi_0,2 = {vec(step.next_boundary_dcm_world)}")
    )
    out["eq7"] = f"{xi_next} -> **u_1,es = {vec(step.landing_estimate_world)}**"
    applied = f"the foot goes to **{vec(step.landing_world)}** (mod {vec(step.modification_world)})"
    if step.mode == "off":
        applied = f"step adjustment off: the foot goes to u_1 = {vec(step.nominal_landing_world)}"
    elif not step.decided_this_tick:
        applied = f"swing frozen: the landing decided before stands, {vec(step.landing_world)}"
    out["eq8"] = (
        f"u_1 = {vec(step.nominal_landing_world)} -> **mod = "
        f"{vec(step.modification_estimate_world)}**; {applied}"
    )
    if timing_qp_applies(step):
        out["timing"] = (
            f"**adapted T = {step.step_duration_s:.3f} s** (nominal "
            f"{step.nominal_step_duration_s:.3f} s), landing u_T = {vec(step.landing_world)}"
        )
    else:
        out["timing"] = f"*mode {step.mode}: T = {step.step_duration_s:.3f} s, not adapted*"
    return out
