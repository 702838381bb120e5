"""The contact wrench cone of a flat rectangular sole (Sec. IV-C), as rows on x's wrenches.

Unilateral contact, a friction pyramid and the CoP inside the sole are linear in the sole's
wrench w = [f, m] expressed in the sole frame: G w_sole <= 0 (:func:`contact_wrench_rows`).
x holds each sole's wrench in world-aligned axes, scaled (:mod:`controllers.hid.whole_body`), so
the rows on x are G blockdiag(R^T, R^T) times the scale; :func:`fill_cones` writes them for
both soles in one product, through a strided view of the rows (:func:`cone_view`).
"""

from __future__ import annotations

import numpy as np

from dcm_stepping.controllers.hid.references import TaskGains
from dcm_stepping.controllers.hid.whole_body import WRENCH_SIZE, WholeBodyModel
from dcm_stepping.robots.spec import SIDES, RobotSpec

CONE_ROWS = 11  # rows of `contact_wrench_rows` per foot


def cop_half_sizes_m(spec: RobotSpec) -> tuple[float, float]:
    """Half length and half width of the rectangle the CoP may use: the sole shrunk by the
    spec's ``cop_margin_m`` on every side (what the wrench cone and Eq. 13's projection use)."""
    foot = spec.feet[0]
    margin = spec.cop_margin_m
    return max(foot.half_length_m - margin, 0.0), max(foot.half_width_m - margin, 0.0)


def contact_wrench_rows(
    half_length_m: float, half_width_m: float, mu: float, cop_half_sizes_m=None
) -> np.ndarray:
    """Rows G with G w_sole <= 0 for a wrench w = [f, m] in the sole frame (Sec. IV-C):
    fz >= 0; |fx|, |fy| <= mu fz (friction pyramid); CoP inside the rectangle
    ``cop_half_sizes_m`` (default: the sole), |m_x| <= its half width fz and |m_y| <= its half
    length fz; |m_z| <= mu * half_width fz (the whole sole's torsional friction)."""
    cop_length, cop_width = cop_half_sizes_m or (half_length_m, half_width_m)
    return np.array(
        [
            [0, 0, -1, 0, 0, 0],
            [1, 0, -mu, 0, 0, 0],
            [-1, 0, -mu, 0, 0, 0],
            [0, 1, -mu, 0, 0, 0],
            [0, -1, -mu, 0, 0, 0],
            [0, 0, -cop_width, 1, 0, 0],
            [0, 0, -cop_width, -1, 0, 0],
            [0, 0, -cop_length, 0, 1, 0],
            [0, 0, -cop_length, 0, -1, 0],
            [0, 0, -mu * half_width_m, 0, 0, 1],
            [0, 0, -mu * half_width_m, 0, 0, -1],
        ],
        dtype=float,
    )


def cone_rows(model: WholeBodyModel, gains: TaskGains) -> np.ndarray:
    """The wrench rows of one sole, force part then moment part, each scaled like x's wrench
    columns (a scalar per part): shape (1, 2, CONE_ROWS, 3), for :func:`fill_cones`."""
    foot, mu = model.spec.feet[0], gains.friction_coefficient
    g = contact_wrench_rows(foot.half_length_m, foot.half_width_m, mu, cop_half_sizes_m(model.spec))
    scale = model.wrench_scale[:WRENCH_SIZE]
    if not (np.all(scale[:3] == scale[0]) and np.all(scale[3:] == scale[3])):
        raise ValueError("the wrench scale must be one number for forces, one for moments")
    return np.stack([g[:, :3] * scale[0], g[:, 3:] * scale[3]])[None]


def cone_view(c: np.ndarray, nv: int) -> np.ndarray:
    """The nonzero blocks of the cone rows c (2 CONE_ROWS x n, C order) as one strided view
    (foot, force or moment, row, axis): foot k's rows hold its own wrench columns only."""
    n = c.shape[1]
    item = c.itemsize
    return np.lib.stride_tricks.as_strided(
        c[:, nv:],
        shape=(len(SIDES), 2, CONE_ROWS, 3),
        strides=((CONE_ROWS * n + WRENCH_SIZE) * item, 3 * item, n * item, item),
        writeable=True,
    )


def fill_cones(view, terms, rows, rotations_t=None) -> None:
    """Implements Sec. IV-C's wrench rows for both soles: G w_sole with w_sole =
    blockdiag(R^T, R^T) w_world, i.e. (G_f R^T, G_m R^T), in one product written through the
    strided `view` of the cone rows; `rows` from :func:`cone_rows`, `rotations_t` a
    (2, 1, 3, 3) buffer for the soles' R^T."""
    if rotations_t is None:
        rotations_t = np.empty((len(SIDES), 1, 3, 3))
    for k, side in enumerate(SIDES):
        rotations_t[k, 0] = terms.feet[side].rotation_world_sole.T
    np.matmul(rows, rotations_t, out=view)
