"""The mistakes the grader recognises: for each exercise function, wrong versions a student
is likely to write (a flipped exponent, a swapped frame or argument, a missing term).

When a student's value fails a check, the grader evaluates these on the failing input; the
first that gives the student's value names the likely mistake in the hint.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

Mistake = tuple[str, Callable]


def _arr(*values):
    return [np.asarray(v, dtype=float) for v in values]


def _boundary(u, big_t, omega, sign=-1.0, add_back=True, shift=0):
    u = np.asarray(u, dtype=float)
    decay = math.exp(sign * omega * big_t)
    xi = np.empty_like(u)
    xi[-1] = u[-1]
    for k in range(len(u) - 1, 0, -1):
        base = u[min(k - 1 + shift, len(u) - 1)]
        xi[k - 1] = (xi[k] - base) * decay + (base if add_back else 0.0)
    return xi


def _forward(u, big_t, omega):
    u = np.asarray(u, dtype=float)
    xi = np.empty_like(u)
    xi[0] = u[0]
    for k in range(1, len(u)):
        xi[k] = (xi[k - 1] - u[k - 1]) * math.exp(omega * big_t) + u[k - 1]
    return xi


def _predict(xi, u, omega, exponent, add_back=True):
    xi, u = _arr(xi, u)
    return (xi - u) * math.exp(omega * exponent) + (u if add_back else 0.0)


def _footprint(pred, nxt, omega, big_t, grow_sign=1.0, denominator_sign=1.0):
    pred, nxt = _arr(pred, nxt)
    grow = math.exp(grow_sign * omega * big_t)
    return (nxt - pred * grow) / (denominator_sign * (1.0 - grow))


def _cop(xi, xi_d, xi_d_dot, omega, k, fb=1.0, ff=-1.0, divide=True, base=None):
    xi, xi_d, xi_d_dot = _arr(xi, xi_d, xi_d_dot)
    k = np.asarray(k, dtype=float)
    term = fb * k * (xi - xi_d) + ff * xi_d_dot
    return (xi if base is None else base) + (term / omega if divide else term * omega)


def _com(terms, refs, gains, horizontal_sign=1.0, power=2, height_sign=1.0, height=True):
    x_dd = np.empty(3)
    x_dd[:2] = (
        horizontal_sign
        * refs.omega**power
        * (np.asarray(terms.p_com_world)[:2] - np.asarray(refs.cop_desired_world))
    )
    z, v_z = terms.p_com_world[2], terms.v_com_world[2]
    pd = gains.com_height_kp * (refs.com_height_m - z) - gains.com_height_kd * v_z
    x_dd[2] = height_sign * pd if height else 0.0
    return x_dd


def _timing(problem, sigma, t_sign=-1.0, with_sigma=True, add_back=True):
    xi, u = _arr(problem.dcm_measured_world, problem.stance_world)
    decay = math.exp(t_sign * problem.omega * problem.time_in_step_s)
    return (xi - u) * decay * (sigma if with_sigma else 1.0) + (u if add_back else 0.0)


def _level_step(level, above, settings, **wrong):
    """The project's `solve_level`, then one part of what it hands on undone (``wrong``)."""
    from dataclasses import replace

    from dcm_stepping.controllers.qp.strict_priority import AboveLevel, solve_level

    if wrong.get("drop_held"):
        n = above.x.shape[0]
        above = AboveLevel(above.x, above.Z, np.zeros((0, n)), np.zeros(0), np.zeros(0))
    if wrong.get("ignore_z"):
        above = AboveLevel(
            above.x, np.eye(above.x.shape[0]), above.C_held, above.held_lower, above.held_upper
        )
    step = solve_level(level, above, settings)
    below = step.below
    if wrong.get("keep_z"):
        below = replace(below, Z=above.Z)
    if wrong.get("own_not_held"):
        below = replace(
            below, C_held=above.C_held, held_lower=above.held_lower, held_upper=above.held_upper
        )
    return replace(step, below=below)


MISTAKES: dict[str, tuple[Mistake, ...]] = {
    "solve_level": (
        (
            "Z not shrunk: the level's equalities left free for the levels below",
            lambda *a: _level_step(*a, keep_z=True),
        ),
        (
            "the level's own inequalities not held for the levels below",
            lambda *a: _level_step(*a, own_not_held=True),
        ),
        (
            "the held rows of the levels above dropped (they are hard bounds)",
            lambda *a: _level_step(*a, drop_held=True),
        ),
        (
            "x moved in all of R^n, not in the null space Z of the levels above",
            lambda *a: _level_step(*a, ignore_z=True),
        ),
    ),
    "dcm_from_com": (
        ("the sign of x'/w0 flipped (x - x'/w0)", lambda p, v, w: _arr(p)[0] - _arr(v)[0] / w),
        ("x' multiplied by w0 instead of divided", lambda p, v, w: _arr(p)[0] + _arr(v)[0] * w),
        ("the velocity term x'/w0 missing", lambda p, v, w: _arr(p)[0]),
        ("the CoM position x missing", lambda p, v, w: _arr(v)[0] / w),
    ),
    "dcm_boundary_values": (
        ("the sign of the exponent flipped: e^(+w0 T)", lambda u, T, w: _boundary(u, T, w, 1.0)),
        (
            "u_{k-1} not added back after the exponential",
            lambda u, T, w: _boundary(u, T, w, add_back=False),
        ),
        (
            "the wrong footprint: u_k where Eq. 5 has u_{k-1}",
            lambda u, T, w: _boundary(u, T, w, shift=1),
        ),
        ("the recursion run forwards from u_0 instead of backwards from u_n", _forward),
    ),
    "predict_end_of_step_dcm": (
        (
            "the paper's typo: e^(w0 (t - T)) instead of e^(w0 (T - t))",
            lambda xi, u, w, t, T: _predict(xi, u, w, t - T),
        ),
        (
            "e^(w0 t): the time spent instead of the time left",
            lambda xi, u, w, t, T: _predict(xi, u, w, t),
        ),
        ("e^(w0 T): the time already spent ignored", lambda xi, u, w, t, T: _predict(xi, u, w, T)),
        (
            "u_i not added back after the exponential",
            lambda xi, u, w, t, T: _predict(xi, u, w, max(T - t, 0.0), False),
        ),
        (
            "t > T not clipped: the remaining time T - t went negative",
            lambda xi, u, w, t, T: _predict(xi, u, w, T - t),
        ),
    ),
    "footprint_for_boundary": (
        (
            "the sign of the exponent flipped: e^(-w0 T)",
            lambda p, n, w, T: _footprint(p, n, w, T, -1.0),
        ),
        (
            "the denominator's sign: e^(w0 T) - 1 instead of 1 - e^(w0 T)",
            lambda p, n, w, T: _footprint(p, n, w, T, 1.0, -1.0),
        ),
        ("xi_{0,i+2} and xi_es swapped", lambda p, n, w, T: _footprint(n, p, w, T)),
    ),
    "desired_cop": (
        ("the sign of the feedback term K (xi - xi_d) flipped", lambda *a: _cop(*a, fb=-1.0)),
        ("xi_d' added instead of subtracted", lambda *a: _cop(*a, ff=1.0)),
        ("the feed-forward term xi_d' missing", lambda *a: _cop(*a, ff=0.0)),
        ("multiplied by w0 instead of divided", lambda *a: _cop(*a, divide=False)),
        (
            "the planned DCM xi_d where Eq. 13 starts from the measured xi",
            lambda *a: _cop(*a, base=_arr(a[1])[0]),
        ),
    ),
    "com_reference_acceleration": (
        ("x and u_des swapped: w0^2 (u_des - x)", lambda *a: _com(*a, horizontal_sign=-1.0)),
        ("w0 where Eq. 1 has w0^2", lambda *a: _com(*a, power=1)),
        ("the height PD's sign flipped", lambda *a: _com(*a, height_sign=-1.0)),
        ("the vertical row left at 0 (no height PD)", lambda *a: _com(*a, height=False)),
    ),
    "end_of_step_dcm": (
        ("the sign of the exponent flipped: e^(+w0 t)", lambda p, sigma: _timing(p, sigma, 1.0)),
        (
            "sigma missing (the step time not in the expression)",
            lambda p, sigma: _timing(p, sigma, with_sigma=False),
        ),
        ("u_0 not added back", lambda p, sigma: _timing(p, sigma, add_back=False)),
    ),
}


def likely_mistake(name: str, args: tuple, obtained, close: Callable) -> str | None:
    """The first known mistake of ``name`` that gives ``obtained`` on ``args`` (None if none)."""
    for description, wrong in MISTAKES.get(name, ()):
        try:
            if close(obtained, wrong(*args)):
                return description
        except Exception:  # a wrong version that cannot run on these inputs explains nothing
            continue
    return None
