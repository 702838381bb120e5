"""The grader's inputs for each exercise function: random ones, edge cases, and states logged
from the paper's scenarios (``logged_states.npz``, written by `demo.exercise.log_states`).

An input is the tuple of arguments of one call. Objects (the CoM task's terms, references and
gains; the step timing problem) are namespaces with only the attributes the exercise names.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from dcm_stepping.controllers.planning.dcm_plan import dcm_boundary_values

LOGGED_STATES = Path(__file__).parent / "logged_states.npz"
N_RANDOM = 200
OBJECT_ATTRIBUTES = {  # the attributes an exercise may read of its object arguments
    "terms": ("p_com_world", "v_com_world"),
    "refs": ("cop_desired_world", "omega", "com_height_m"),
    "gains": ("com_height_kp", "com_height_kd"),
    "problem": ("dcm_measured_world", "stance_world", "omega", "time_in_step_s"),
    "level": ("stacked",),  # (A, b, w, C, lower, upper, slack_weight), stored item by item
    "above": ("x", "Z", "C_held", "held_lower", "held_upper"),
    "settings": ("regularization", "rank_tol", "hold_tol"),
}


@dataclass(frozen=True)
class Check:
    """One named group of inputs, and the hint when one of them fails (unless a known
    mistake explains the value better, `demo.exercise.mistakes`)."""

    name: str
    inputs: tuple[tuple, ...]
    hint: str


def _xy(rng, scale=0.5) -> np.ndarray:
    return rng.uniform(-scale, scale, 2)


def _omega(rng) -> float:
    return float(rng.uniform(2.0, 6.0))


def _plan(rng, n: int, big_t: float, omega: float) -> tuple[np.ndarray, np.ndarray]:
    """Random footprints u_0 .. u_n and their boundary values (the project's Eq. 4-5)."""
    u = np.cumsum(rng.uniform(-0.3, 0.3, (n + 1, 2)), axis=0)
    return u, dcm_boundary_values(u, big_t, omega)


def _dcm_from_com(rng) -> list[Check]:
    rand = [(_xy(rng), rng.uniform(-1, 1, 2), _omega(rng)) for _ in range(N_RANDOM)]
    rest = [(_xy(rng), np.zeros(2), _omega(rng)) for _ in range(10)]
    return [
        Check("random CoM states", tuple(rand), "xi = x + x' / w0, per axis"),
        Check("CoM at rest (xi = x)", tuple(rest), "with x' = 0 the DCM is the CoM itself"),
    ]


def _dcm_boundary_values(rng) -> list[Check]:
    rand = []
    for _ in range(N_RANDOM):
        n, big_t = int(rng.integers(1, 5)), float(rng.uniform(0.2, 1.0))
        rand.append((_plan(rng, n, big_t, 1.0)[0], big_t, _omega(rng)))
    single = [(rng.uniform(-1, 1, (1, 2)), 0.5, _omega(rng)) for _ in range(5)]
    same = [(np.tile(_xy(rng), (4, 1)), 0.5, _omega(rng)) for _ in range(5)]
    return [
        Check("random footprints", tuple(rand), "backwards from xi_{0,n} = u_n, e^(-w0 T)"),
        Check("one footprint, n = 0 (xi = u)", tuple(single), "with n = 0 the plan is u_0"),
        Check("the same footprint repeated", tuple(same), "on one spot the DCM stays on it"),
    ]


def _step_times(rng) -> tuple[float, float, float]:
    big_t = float(rng.uniform(0.2, 1.0))
    return _omega(rng), float(rng.uniform(0.0, big_t)), big_t


def _predict(rng) -> list[Check]:
    rand = [(_xy(rng), _xy(rng), *_step_times(rng)) for _ in range(N_RANDOM)]
    edges = []
    for t_fraction in (0.0, 1.0, 1.3):  # t = 0, t = T, past the end
        omega, _, big_t = _step_times(rng)
        edges.append((_xy(rng), _xy(rng), omega, t_fraction * big_t, big_t))
    on_plan = []
    for _ in range(20):
        omega, t, big_t = _step_times(rng)
        u, xi = _plan(rng, 3, big_t, omega)
        xi_t = (xi[0] - u[0]) * math.exp(omega * t) + u[0]  # Eq. 3: the DCM on its plan
        on_plan.append((xi_t, u[0], omega, t, big_t))
    return [
        Check("random states", tuple(rand), "Eq. 3 run for the time left, T - t"),
        Check("t = 0, t = T and t > T", tuple(edges), "at t = T nothing is left to run"),
        Check("the DCM on its plan (ends on xi_{0,1})", tuple(on_plan), "Eq. 3 from u_i"),
    ]


def _footprint(rng) -> list[Check]:
    rand = [(_xy(rng), _xy(rng), _omega(rng), float(rng.uniform(0.2, 1.0))) for _ in range(200)]
    on_plan = []
    for _ in range(20):
        omega, big_t = _omega(rng), float(rng.uniform(0.2, 1.0))
        u, xi = _plan(rng, 3, big_t, omega)
        on_plan.append((xi[1], xi[2], omega, big_t))  # the answer is u_1
    return [
        Check("random boundary values", tuple(rand), "Eq. 3 over one step solved for u"),
        Check("the DCM on its plan (lands on u_{i+1})", tuple(on_plan), "mod = 0 on the plan"),
    ]


def _desired_cop(rng) -> list[Check]:
    def args(gain):
        return (_xy(rng), _xy(rng), rng.uniform(-1, 1, 2), _omega(rng), gain)

    rand = [args(float(rng.uniform(0.5, 10))) for _ in range(N_RANDOM)]
    axes = [args(rng.uniform(0.5, 10, 2)) for _ in range(20)]
    on_plan = [(xi, xi.copy(), *rest) for xi, _, *rest in rand[:20]]
    return [
        Check("random DCM errors", tuple(rand), "u_des = xi + (K (xi - xi_d) - xi_d') / w0"),
        Check("a per-axis gain (shape (2,))", tuple(axes), "K_xi multiplies per axis"),
        Check("the DCM on its plan", tuple(on_plan), "no error: u_des = xi - xi_d' / w0"),
    ]


def _com_args(p_com, v_com, cop, omega, height, kp=100.0, kd=20.0) -> tuple:
    return (
        SimpleNamespace(p_com_world=np.asarray(p_com), v_com_world=np.asarray(v_com)),
        SimpleNamespace(cop_desired_world=np.asarray(cop), omega=omega, com_height_m=height),
        SimpleNamespace(com_height_kp=kp, com_height_kd=kd),
    )


def _com(rng) -> list[Check]:
    def p3():
        return np.array([*_xy(rng), rng.uniform(0.5, 1.0)])

    rand = [
        _com_args(
            p3(),
            rng.uniform(-1, 1, 3),
            _xy(rng),
            _omega(rng),
            rng.uniform(0.5, 1.0),
            rng.uniform(10, 200),
            rng.uniform(1, 40),
        )
        for _ in range(N_RANDOM)
    ]
    level = []
    for _ in range(10):
        p = p3()
        level.append(_com_args(p, np.zeros(3), p[:2].copy(), _omega(rng), float(p[2])))
    return [
        Check("random CoM states", tuple(rand), "w0^2 (x - u_des) and a PD on the height"),
        Check("CoM above u_des at its height, at rest", tuple(level), "then x''_ref = 0"),
    ]


def _timing_args(xi, u0, omega, t, sigma) -> tuple:
    problem = SimpleNamespace(
        dcm_measured_world=np.asarray(xi),
        stance_world=np.asarray(u0),
        omega=omega,
        time_in_step_s=t,
    )
    return (problem, sigma)


def _timing(rng) -> list[Check]:
    rand = []
    for _ in range(N_RANDOM):
        omega, t, big_t = _step_times(rng)
        rand.append(_timing_args(_xy(rng), _xy(rng), omega, t, math.exp(omega * big_t)))
    edges = []
    for _ in range(10):
        omega, t, _ = _step_times(rng)
        edges.append(_timing_args(_xy(rng), _xy(rng), omega, t, math.exp(omega * t)))  # T = t
        edges.append(_timing_args(_xy(rng), _xy(rng), omega, 0.0, math.exp(omega * 0.5)))
        for sigma in (1.0, 2.0):  # where the QP reads its equality row
            edges.append(_timing_args(_xy(rng), _xy(rng), omega, t, sigma))
    return [
        Check(
            "random states and step times", tuple(rand), "xi_T = (xi - u_0) e^(-w0 t) sigma + u_0"
        ),
        Check(
            "T = t (xi_T = xi_mea), t = 0, sigma = 1 and 2 (the QP's row)",
            tuple(edges),
            "at T = t, sigma e^(-w0 t) = 1",
        ),
    ]


GENERATORS: dict[str, Callable] = {
    "dcm_from_com": _dcm_from_com,
    "dcm_boundary_values": _dcm_boundary_values,
    "predict_end_of_step_dcm": _predict,
    "footprint_for_boundary": _footprint,
    "desired_cop": _desired_cop,
    "com_reference_acceleration": _com,
    "end_of_step_dcm": _timing,
}


def logged_inputs(name: str) -> tuple[tuple, ...]:
    """The calls of ``name`` logged from the scenarios (empty if none were logged)."""
    if not LOGGED_STATES.is_file():
        return ()
    with np.load(LOGGED_STATES) as data:
        keys = [k for k in data.files if k.startswith(name + ".")]
        calls: dict[int, dict[int, object]] = {}
        for key in keys:
            _, i, j, *attribute = key.split(".")
            value = data[key]
            value = float(value) if value.ndim == 0 else value
            slot = calls.setdefault(int(i), {})
            if not attribute:
                slot[int(j)] = value
                continue
            target = slot.setdefault(int(j), SimpleNamespace())
            if len(attribute) == 1:
                setattr(target, attribute[0], value)
            else:  # an item of a tuple attribute (a level's stacked arrays)
                items = getattr(target, attribute[0], {})
                items[int(attribute[1])] = value
                setattr(target, attribute[0], items)
    for slot in calls.values():
        for value in slot.values():
            for attribute, items in (
                vars(value).items() if isinstance(value, SimpleNamespace) else ()
            ):
                if isinstance(items, dict):
                    setattr(value, attribute, tuple(items[k] for k in sorted(items)))
    return tuple(tuple(c[j] for j in sorted(c)) for _, c in sorted(calls.items()))


def _cascade(rng) -> list[Check]:
    from dcm_stepping.demo.exercise.cases_cascade import checks

    return checks(rng)


GENERATORS["solve_level"] = _cascade


def checks_for(name: str, seed: int = 0) -> list[Check]:
    """The checks of exercise function ``name``: its random and edge cases, then the logged."""
    checks = GENERATORS[name](np.random.default_rng(seed))
    logged = logged_inputs(name)
    if logged:
        checks.append(Check("states logged from the paper's scenarios", logged, "see the values"))
    return checks
