"""The control panel: robot and presets, simulation speed, push, walking, hierarchy, status.

Every control sends a command to the simulation thread (`SimThread.submit`), which validates
it; a refused command shows a notification to the client that sent it and the control goes
back to the last good value. Each page has its own panel (`client.gui`); a viewer's panel
(`read_only`) has every control disabled, and a change that reaches it anyway is refused
without a command. All callbacks run on viser's event loop (none needs viser's thread pool).
The push sliders, which only the push button reads, are checked against their own range when
they change (a page can send any value, not only what a slider allows). `sync` keeps the
controls equal to the published state (another client, a preset or a reset may change it),
except a control a user touched a moment ago.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import viser

from dcm_stepping.controllers.hid.hierarchy import PRESETS
from dcm_stepping.controllers.hid.tasks import MOTION_TASKS
from dcm_stepping.controllers.planning.gait_parameters import PARAMETER_RANGES
from dcm_stepping.controllers.planning.step_adjustment import StepAdjustmentMode
from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.sim.process import SimProcess
from dcm_stepping.demo.sim.snapshot import Snapshot
from dcm_stepping.demo.sim.thread import SimThread
from dcm_stepping.demo.web.presets import WEB_PRESETS
from dcm_stepping.robots.registry import available_robots
from dcm_stepping.robots.spec import get_robot_spec

TOUCH_HOLD_S = 1.0  # a control changed this recently is not overwritten by sync
RANK_OPTIONS = ("off", "1", "2", "3", "4")
PUSH_FRACTION_RANGE = (0.0, 1.0)  # body weights
PUSH_DURATION_RANGE_S = (0.05, 1.0)
PUSH_DIRECTION_RANGE_DEG = (-180.0, 180.0)
SLIDERS = {  # gait parameter -> (label, step, hint)
    "step_duration_s": ("Step duration T (s)", 0.01, "T of Eq. 3-7; takes effect at the next step"),
    "step_length_m": ("Step length (m)", 0.01, "forward distance between footprints (Eq. 4-5)"),
    "step_width_m": ("Step width (m)", 0.01, "lateral distance between the footprints (Eq. 4-5)"),
    "turn_rate_deg_per_s": ("Turn rate (deg/s)", 1.0, "the plan turns, left positive; next step"),
    "dcm_gain_per_s": ("DCM gain K_xi (1/s)", 0.1, "K_xi of Eq. 12-13; takes effect at once"),
}
STEP_ADJUSTMENT_MODES = tuple(mode.value for mode in StepAdjustmentMode)
STEP_ADJUSTMENT_HINT = (
    "off: land on the plan; location: Eq. 6-8 move the landing point; timing: landing point "
    "and step time T (a QP every tick); location-qp: that QP with T frozen. Takes effect at once"
)
VIEW_ONLY = "this page only watches the shared robot: its controls change nothing"
CHECKBOXES = {
    "walking": ("Walk", "off: finish the step, then stand on both feet"),
    "two_step_capture": (
        "Two-step capture",
        "location and timing modes: the landing point chosen with the next step, so that the "
        "DCM returns to the plan in two steps instead of Eq. 7's one (beyond the paper)",
    ),
}


def _in_range(value, low: float, high: float) -> bool:
    return (
        isinstance(value, (int, float))
        and not isinstance(value, bool)
        and math.isfinite(value)
        and low <= value <= high
    )


def _same(a, b) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        return math.isclose(float(a), float(b), rel_tol=0, abs_tol=1e-9)
    return a == b


class Controls:
    """Builds the GUI folders on `client` (its own page) and wires them to `sim`."""

    def __init__(
        self, client: viser.ClientHandle, sim: SimThread | SimProcess, read_only: bool = False
    ) -> None:
        self.client, self.sim, self.read_only = client, sim, read_only
        self._synced: dict[str, viser.GuiInputHandle] = {}
        self._read: dict[str, Callable[[Snapshot], object]] = {}
        self._buttons: list[viser.GuiButtonHandle] = []
        gui = client.gui
        snapshot = sim.latest()
        robots = available_robots()
        if snapshot.robot not in robots:  # a robot from a spec file given at start
            robots = (*robots, snapshot.robot)
        with gui.add_folder("Robot and experiment"):
            self._add_synced(
                "robot",
                gui.add_dropdown(
                    "Robot",
                    robots,
                    initial_value=snapshot.robot,
                    hint="; ".join(f"{n}: {get_robot_spec(n).title}" for n in robots),
                ),
                lambda s: s.robot,
                lambda v: cmd.SwitchRobot(str(v)),
            )
            for preset in WEB_PRESETS.values():
                self._button(
                    gui.add_button(preset.title, hint=f"set up '{preset.name}' and reset"),
                    lambda p=preset.name: cmd.LoadScenario(p),
                )
            self._button(
                gui.add_button("Reset", color="red", hint="stand again, same settings"), cmd.Reset
            )
        with gui.add_folder("Simulation"):
            self._add_synced(
                "speed",
                gui.add_slider(
                    "Speed (x real time)",
                    *cmd.SPEED_RANGE,
                    0.05,
                    snapshot.speed,
                    hint="at most this fast; the status shows what the controller reaches",
                ),
                lambda s: s.speed,
                lambda v: cmd.SetSpeed(float(v)),
            )
            self._add_synced(
                "paused",
                gui.add_checkbox("Paused", snapshot.paused, hint="freeze the simulation"),
                lambda s: s.paused,
                lambda v: cmd.SetPaused(bool(v)),
            )
            self._button(
                gui.add_button("Step 10 ms", hint="pause and advance 10 control ticks"),
                lambda: cmd.SingleStep(10),
            )
            self.follow = gui.add_checkbox(
                "Camera follows robot", True, hint="keep the robot in view (off: pan freely)"
            )
        with gui.add_folder("Push"):
            self.push_fraction = gui.add_slider(
                "Force (body weights)",
                *PUSH_FRACTION_RANGE,
                0.01,
                0.1,
                hint="horizontal force on the pelvis as a fraction of m g",
            )
            self.push_newtons = gui.add_markdown("")
            self.push_duration = gui.add_slider(
                "Duration (s)", *PUSH_DURATION_RANGE_S, 0.05, 0.3, hint="how long it acts"
            )
            self.push_direction = gui.add_slider(
                "Direction (deg)",
                *PUSH_DIRECTION_RANGE_DEG,
                5.0,
                90.0,
                hint="0 = forward, 90 = to the robot's left",
            )
            self._check_range(self.push_fraction, *PUSH_FRACTION_RANGE)
            self._check_range(self.push_duration, *PUSH_DURATION_RANGE_S)
            self._check_range(self.push_direction, *PUSH_DIRECTION_RANGE_DEG)
            self.push_button = gui.add_button("Push", color="orange", hint="push now")
            self._button(self.push_button, self._push_command)
            gui.add_markdown("Or drag on the robot: the drag's direction and length set the push.")

            async def show_newtons(_event) -> None:
                self._show_newtons()

            self.push_fraction.on_update(show_newtons)
            self._show_newtons()
        with gui.add_folder("Walking"):
            for name, (label, step, hint) in SLIDERS.items():
                low, high, _, _ = PARAMETER_RANGES[name]
                self._add_param(
                    name,
                    gui.add_slider(
                        label, low, high, step, getattr(snapshot.parameters, name), hint=hint
                    ),
                )
            self._add_synced(
                "step_adjustment",
                gui.add_dropdown(
                    "Step adjustment",
                    STEP_ADJUSTMENT_MODES,
                    initial_value=str(snapshot.parameters.step_adjustment),
                    hint=STEP_ADJUSTMENT_HINT,
                ),
                lambda s: str(s.parameters.step_adjustment),
                lambda v: cmd.SetParameter("step_adjustment", str(v)),
            )
            for name, (label, hint) in CHECKBOXES.items():
                self._add_param(
                    name, gui.add_checkbox(label, getattr(snapshot.parameters, name), hint=hint)
                )
        with gui.add_folder("Hierarchy"):
            self._add_synced(
                "hierarchy_preset",
                gui.add_dropdown(
                    "Preset",
                    (*PRESETS, "custom"),
                    initial_value=_preset_name(snapshot),
                    hint="dcm-first: experiment A; posture-first: experiment B",
                ),
                _preset_name,
                lambda v: None if v == "custom" else cmd.SetHierarchyPreset(str(v)),
            )
            for task, hint in ((t.name, t.hint) for t in MOTION_TASKS):
                self._add_synced(
                    f"rank_{task}",
                    gui.add_dropdown(
                        f"{task} rank",
                        RANK_OPTIONS,
                        initial_value=_rank(snapshot, task),
                        hint=f"{hint}; 1 = highest after physics",
                    ),
                    lambda s, t=task: _rank(s, t),
                    lambda v, t=task: cmd.SetTaskRank(t, None if v == "off" else int(v)),
                )
            self.hierarchy_text = gui.add_markdown("")
        if read_only:
            for handle in self.all_inputs():
                handle.disabled = True

    def all_inputs(self) -> list:
        """Every control of the panel that sends something (the camera follow excepted)."""
        return [
            *self._synced.values(),
            *self._buttons,
            self.push_fraction,
            self.push_duration,
            self.push_direction,
        ]

    @property
    def inputs(self) -> dict[str, viser.GuiInputHandle]:
        """The controls that mirror the simulation's state, by key (parameter name, "robot",
        "speed", "paused", "hierarchy_preset", "rank_<task>")."""
        return dict(self._synced)

    # -- wiring ---------------------------------------------------------------------------
    def _add_param(self, name: str, handle) -> None:
        self._add_synced(
            name,
            handle,
            lambda s, n=name: getattr(s.parameters, n),
            lambda v, n=name: cmd.SetParameter(n, v if isinstance(v, bool) else float(v)),
        )

    def _add_synced(self, key: str, handle, read, make_command) -> None:
        """A control that mirrors `read(snapshot)` and sends `make_command(value)` on change.

        The callback is async: it runs on viser's event loop right after the page's value
        arrived, so it sends that value (a thread-pool callback could read a value `sync` had
        just put back)."""
        self._synced[key], self._read[key] = handle, read

        async def changed(event: viser.GuiEvent) -> None:
            if event.client is None:  # our own sync, not a user
                return
            if self.read_only:
                self._refused(event.client, key, VIEW_ONLY)
                return
            value = handle.value
            try:
                command = make_command(value)
            except (TypeError, ValueError) as error:
                self._refused(event.client, key, f"{handle.label}: {error}")
                return
            if command is not None:
                receipt = self.sim.submit(command)
                if not receipt.accepted:
                    self._refused(event.client, key, receipt.message)

        handle.on_update(changed)

    def _check_range(self, handle, low: float, high: float) -> None:
        """A slider that no command mirrors: refuse values outside [low, high], keep the last
        good one."""
        good = [handle.value]

        async def changed(event: viser.GuiEvent) -> None:
            value = handle.value
            if _in_range(value, low, high) and not self.read_only:
                good[0] = value
                return
            if event.client is not None:
                event.client.add_notification(
                    "Refused",
                    VIEW_ONLY
                    if self.read_only
                    else f"{handle.label} must be a number in [{low:g}, {high:g}], got {value!r}",
                    color="red",
                    auto_close_seconds=6.0,
                )
            handle.value = good[0]

        handle.on_update(changed)

    def _button(self, button: viser.GuiButtonHandle, make_command: Callable[[], object]) -> None:
        self._buttons.append(button)
        button.on_click(self._sender(make_command))

    def _sender(self, make_command: Callable[[], object]):
        async def clicked(event: viser.GuiEvent) -> None:
            if self.read_only:
                self._refused(event.client, None, VIEW_ONLY)
                return
            try:
                command = make_command()
            except (TypeError, ValueError) as error:  # e.g. a slider value that is no number
                self._refused(event.client, None, str(error))
                return
            receipt = self.sim.submit(command)
            if not receipt.accepted:
                self._refused(event.client, None, receipt.message)

        return clicked

    def _refused(self, client, key: str | None, message: str) -> None:
        """Tell `client` why, and put control `key` back to the last good value."""
        if client is not None:
            client.add_notification("Refused", message, color="red", auto_close_seconds=6.0)
        if key is not None:
            self._synced[key].value = self._read[key](self.sim.latest())

    def _push_command(self) -> cmd.ApplyPush:
        weight = self.sim.latest().body_weight_n
        return cmd.ApplyPush(
            float(self.push_fraction.value) * weight,
            float(self.push_direction.value),
            float(self.push_duration.value),
        )

    def _show_newtons(self) -> None:
        try:
            newtons = float(self.push_fraction.value) * self.sim.latest().body_weight_n
        except (TypeError, ValueError):
            return
        self.push_newtons.content = f"= **{newtons:.0f} N** on the pelvis"

    def submit_push(self, client, force_n: float, direction_deg: float) -> None:
        """A push from a drag on the robot, with the Push folder's duration."""
        if self.read_only:
            self._refused(client, None, VIEW_ONLY)
            return
        command = cmd.ApplyPush(force_n, direction_deg, float(self.push_duration.value))
        receipt = self.sim.submit(command)
        if not receipt.accepted:
            self._refused(client, None, receipt.message)
        elif client is not None:
            client.add_notification(
                "Push",
                f"{force_n:.0f} N towards {direction_deg:.0f} deg for {command.duration_s:.2f} s",
                auto_close_seconds=3.0,
            )

    # -- state -> controls ----------------------------------------------------------------
    def sync(self, snapshot: Snapshot) -> None:
        """Controls := published state, except those changed (by a page or by us) a moment
        ago: their command may not have reached a snapshot yet."""
        now = time.time()
        for key, handle in self._synced.items():
            if now - handle.update_timestamp < TOUCH_HOLD_S:
                continue
            value = self._read[key](snapshot)
            if not _same(handle.value, value):
                handle.value = value
        text = "The cascade solved last tick:\n```\n" + snapshot.problem + "\n```"
        if self.hierarchy_text.content != text:
            self.hierarchy_text.content = text


def _preset_name(snapshot: Snapshot) -> str:
    return snapshot.hierarchy.name if snapshot.hierarchy.name in PRESETS else "custom"


def _rank(snapshot: Snapshot, task: str) -> str:
    rank = snapshot.hierarchy.rank_of(task)
    return "off" if rank is None else str(rank)
