"""A log of the series the paper's figures and the metrics need, one row per control tick."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dcm_stepping.demo.sim.simulation import StepReport

COLUMNS = (
    "t_s",
    "dcm_x",
    "dcm_y",
    "dcm_desired_x",
    "dcm_desired_y",
    "cop_desired_x",
    "cop_desired_y",
    "cop_x",
    "cop_y",
    "com_x",
    "com_y",
    "com_z",
    "left_x",
    "left_y",
    "left_z",
    "right_x",
    "right_y",
    "right_z",
    "landing_nominal_x",
    "landing_nominal_y",
    "landing_x",
    "landing_y",
    "modification_x",
    "modification_y",
    "step_duration",
    "step_index",
    "single_support",
    "swing_is_left",
    "push_force_x",
    "push_force_y",
    "qp_solved",
    "controller_s",
)
_INDEX = {name: k for k, name in enumerate(COLUMNS)}


@dataclass(frozen=True)
class Series:
    """The recorded series as named columns (all of the same length)."""

    data: np.ndarray  # (n_ticks, len(COLUMNS))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, _INDEX[name]]

    def __len__(self) -> int:
        return len(self.data)

    def dcm_error_m(self) -> np.ndarray:
        return np.hypot(
            self["dcm_x"] - self["dcm_desired_x"], self["dcm_y"] - self["dcm_desired_y"]
        )


class Recorder:
    """Appends one row per tick into a preallocated, growing array."""

    def __init__(self, capacity: int = 4096) -> None:
        self._rows = np.zeros((capacity, len(COLUMNS)))
        self._n = 0

    def record(self, report: StepReport) -> None:
        if self._n == len(self._rows):
            self._rows = np.concatenate([self._rows, np.zeros_like(self._rows)])
        o = report.output
        g = o.gait
        adj = g.adjustment
        nan2 = (np.nan, np.nan)
        row = (
            report.t_s,
            *o.dcm_world,
            *g.dcm_desired_world,
            *o.cop.cop_desired_world,
            *o.cop.cop_world,
            *o.p_com_world,
            *o.p_feet_world["left"],
            *o.p_feet_world["right"],
            *(adj.nominal_landing_world if adj is not None else nan2),
            *(adj.landing_world if adj is not None else nan2),
            *(adj.modification_world if adj is not None else (0.0, 0.0)),
            adj.step_duration_s if adj is not None else np.nan,
            g.step_index,
            float(g.swing_side is not None),
            float(g.swing_side == "left"),
            *report.push_force_world[:2],
            float(o.hid.solved),
            o.timing.total_s,
        )
        self._rows[self._n] = row
        self._n += 1

    def series(self) -> Series:
        return Series(self._rows[: self._n].copy())
