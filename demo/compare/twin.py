"""The twin view: robot B beside the page's robot A, the same push on both at one instant.

B runs in a process of its own (`demo.sim.process.SimProcess`) and differs from A in one
setting. Starting a comparison pauses both, loads both presets and sets B's difference; then a
driver thread (`demo.compare.twin_driver`) steps both by the same chunk of ticks, waits until
both have done them and holds real time: one simulated clock for both. A push is sent to both
with one start time in simulated seconds (`ApplyPush.start_s`) just after the clock, so it
reaches both at the same tick. Each robot resets alone when it falls (its clock then starts
again at 0); "Reset both" starts both again together. The Rewind tab acts on both
(`demo.compare.twin_rewind`): scrubbing shows B at A's instant, "try again from here" restores
both at it and the driver runs them on from there on one clock.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import replace

import viser

from dcm_stepping.demo.compare.twin_driver import CHUNK_TICKS, MAX_CHUNK_TICKS, OneClockDriver
from dcm_stepping.demo.compare.twin_plots import TwinPlots
from dcm_stepping.demo.compare.twin_rewind import TwinHistory, instant_of
from dcm_stepping.demo.compare.twin_setups import (
    SETTINGS,
    TWIN_PRESETS,
    setting_command,
    setting_value,
)
from dcm_stepping.demo.recording.page import TwinFrames, kept_frames
from dcm_stepping.demo.sim import commands as cmd
from dcm_stepping.demo.sim.process import SimProcess
from dcm_stepping.demo.sim.snapshot import PlotSeries, Snapshot
from dcm_stepping.demo.web.scene import SceneView

log = logging.getLogger(__name__)
# a push starts this far after the later clock of the two: past the chunk under way
PUSH_LEAD_S = MAX_CHUNK_TICKS * 1e-3 + 0.02
ROBOT_WIDTHS_APART = 1.5  # the gap between A and B


class TwinView:
    def __init__(
        self, gui: viser.GuiApi, client, sim_a, models, controls, read_only: bool = False
    ) -> None:
        self.client, self.sim_a, self._models, self.controls = client, sim_a, models, controls
        self.sim_b: SimProcess | None = None
        self.scene_b: SceneView | None = None
        self.setting = "step adjustment"
        self._starting = False
        self.kept = TwinHistory(CHUNK_TICKS * 1e-3)  # B's snapshots and the shared clock
        self.driver = OneClockDriver(self._both, self.kept.clock.record)
        self._trying = threading.Lock()  # one "try again from here" on both at a time
        gui.add_markdown("Robot **B** beside robot **A**, one setting apart, one push for both.")
        self.preset = gui.add_dropdown("Comparison", [p.title for p in TWIN_PRESETS])
        self.start = gui.add_button("Compare", hint="start B beside A with this comparison")
        self.differs = gui.add_dropdown("B differs in", SETTINGS)
        self.value = gui.add_text("B's value", "off", hint="e.g. off, posture-first, 0.75, 6")
        self.apply = gui.add_button("Apply to B")
        self.push = gui.add_button("Push both", hint="the Push folder's force and direction")
        self.reset = gui.add_button("Reset both")
        self.pause_b = gui.add_button("Pause both", hint="stop the shared clock (Rewind scrubs)")
        self.resume_b = gui.add_button("Resume both", hint="run both on from where they stand")
        self.stop_b = gui.add_button("Stop comparing")
        self.status = gui.add_markdown("B: not started")
        self.plots = TwinPlots(gui)
        self.label_a = client.scene.add_label("/twin/label_a", "A", position=(0, 0.35, 0.02))
        self.label_a.visible = False
        self.start.on_click(lambda e: self._start(e, TWIN_PRESETS[self._preset_index()]))
        self.apply.on_click(self._apply)
        self.push.on_click(lambda e: self.push_both(e.client, *self._push_folder()))
        self.reset.on_click(lambda e: self._reset_both())
        self.pause_b.on_click(lambda e: self.pause())
        self.resume_b.on_click(lambda e: self.resume(e.client))
        self.stop_b.on_click(lambda e: self.close())
        if read_only:  # a viewer's page: every control disabled, as the Controls tab's
            inputs = (self.preset, self.start, self.differs, self.value, self.apply, self.push)
            for handle in (*inputs, self.reset, self.pause_b, self.resume_b, self.stop_b):
                handle.disabled = True

    @property
    def active(self) -> bool:
        return self.sim_b is not None

    def _both(self) -> tuple | None:
        sim_b = self.sim_b  # one read: "Stop comparing" may run meanwhile
        return None if sim_b is None else (self.sim_a, sim_b)

    # -- starting and stopping B -----------------------------------------------------------
    def _preset_index(self) -> int:
        titles = [p.title for p in TWIN_PRESETS]
        return titles.index(self.preset.value) if self.preset.value in titles else 0

    def _start(self, event, preset) -> None:
        if self._starting:
            return
        self._starting = True
        self.status.content = "B: starting ..."
        threading.Thread(target=self._start_b, args=(event.client, preset), daemon=True).start()

    def _start_b(self, client, preset) -> None:
        try:
            if self.sim_b is None:
                a = self.sim_a.latest()
                sim_b = SimProcess(a.robot, preset.preset_b)
                sim_b.start()
                self._draw_b()
                self.sim_b = sim_b
            self.setting = preset.setting
            self._restart_both(preset)
        except Exception as error:
            log.exception("twin view: robot B did not start")
            self._tell(client, f"robot B did not start ({error})")
            self.close()
        finally:
            self._starting = False

    def _draw_b(self) -> None:
        a = self.sim_a.latest()
        models = self._models(a.robot)
        spec = models.spec
        width = spec.gait.step_width_m + 2 * spec.feet[0].half_width_m
        offset = -(1.0 + ROBOT_WIDTHS_APART) * width
        self.client.scene.add_frame("/twin_b", position=(0.0, offset, 0.0), show_axes=False)
        self.scene_b = SceneView(self.client, root="/twin_b")
        foot = spec.feet[0]
        robot = self.scene_b.set_robot(
            a.robot, models.mj_model, (2 * foot.half_length_m, 2 * foot.half_width_m)
        )
        for mesh in robot.meshes:
            mesh.on_drag("left")(self._on_drag_b)
        self.label_b = self.client.scene.add_label("/twin_b/label", "B", position=(0, -0.35, 0.02))
        self.label_a.visible = True

    def _restart_both(self, preset) -> None:
        self.driver.stop()
        sim_a, sim_b = self.sim_a, self.sim_b  # B may be closed meanwhile (another thread)
        if sim_b is None:
            return
        self.kept.clear()
        for sim in (sim_a, sim_b):
            sim.submit(cmd.SetPaused(True))
        sim_a.submit(cmd.LoadScenario(preset.preset_a))
        sim_b.submit(cmd.LoadScenario(preset.preset_b))
        if preset.b_value is not None:
            sim_b.submit(setting_command(preset.setting, preset.b_value))
        self._unpause_together(preset.push)

    def _unpause_together(self, push=None, fresh: bool = True) -> None:
        """Start the driver once both are paused (`fresh`: and at the start of a run)."""
        sims = (self.sim_a, self.sim_b)
        if sims[1] is None:  # "Stop comparing" came first
            return
        for sim in sims:
            sim.wait_for(lambda s: s.paused and (not fresh or s.t_s < 0.05), 10.0)
        if push is not None:
            fraction, direction, start_s = push
            weight = self.sim_a.latest().body_weight_n
            for sim in sims:
                sim.submit(cmd.ApplyPush(fraction * weight, direction, 0.3, start_s))
        self.driver.start()

    def pause(self) -> None:
        """Stop the shared clock (both robots stay paused where they stand)."""
        self.driver.stop()

    def resume(self, client=None) -> None:
        """Run both on from where they stand, on one clock."""
        if self.sim_b is None:
            self._tell(client, "start a comparison first (Compare)")
            return
        args = (self._unpause_together, None, False)
        threading.Thread(target=self._logged, args=args, daemon=True).start()

    def b_instant_text(self, a: Snapshot) -> str:
        b = self.kept.b_at(a)
        return "" if b is None else f"; B at t = {b.t_s:.3f} s (run {b.counters.resets})"

    def try_again_from(self, client, a: Snapshot) -> bool:
        """Restore A at kept instant `a` and B at the same instant of the shared clock, and run
        both on from there; False (and the page told) when B has no such instant or a try is
        under way."""
        instant_b = self.kept.clock.b_instant(instant_of(a))
        if self.sim_b is None or instant_b is None:
            self._tell(client, f"B has no instant at A's t = {a.t_s:.2f} s kept", "Rewind")
            return False
        if not self._trying.acquire(blocking=False):
            self._tell(client, "a try again on both is under way", "Rewind")
            return False
        args = (client, instant_of(a), instant_b)
        threading.Thread(target=self._try_again_both, args=args, daemon=True).start()
        return True

    def _try_again_both(self, client, instant_a, instant_b) -> None:
        try:
            self.driver.stop()
            sims = (self.sim_a, self.sim_b)
            if sims[1] is None:
                return
            for name, sim, instant in zip("AB", sims, (instant_a, instant_b), strict=True):
                resets = sim.latest().counters.resets
                receipt = sim.submit(cmd.TryAgainFrom(instant.run, instant.t_s))
                restored = receipt.accepted and sim.wait_for(
                    lambda s, r=resets: s.counters.resets != r, 30.0
                )
                if not restored:  # refused (its message says why): both stay paused
                    why = receipt.message or "its instant is no longer kept"
                    self._tell(client, f"{name} was not restored ({why}); Reset both", "Rewind")
                    return
            self._unpause_together(fresh=False)
        except Exception:  # B stopped under it: A stays as it is
            log.exception("twin view: try again on both failed")
        finally:
            self._trying.release()

    def _reset_both(self) -> None:
        sim_b = self.sim_b  # one read: "Stop comparing" may run meanwhile
        if sim_b is None:
            self.sim_a.submit(cmd.Reset())
            return
        self.driver.stop()
        for sim in (self.sim_a, sim_b):
            sim.submit(cmd.SetPaused(True))
            sim.submit(cmd.Reset())
        threading.Thread(target=self._logged, args=(self._unpause_together,), daemon=True).start()

    @staticmethod
    def _logged(function, *args) -> None:
        try:
            function(*args)
        except Exception:  # B stopped under it: A runs on
            log.exception("twin view: both robots did not restart")

    def close(self) -> None:
        """Stop B (the page left, or "Stop comparing"); A runs on by itself."""
        self.driver.stop()
        sim_b, self.sim_b = self.sim_b, None
        scene_b, self.scene_b = self.scene_b, None  # no frame draws it from now on
        if scene_b is not None and scene_b.robot is not None:
            scene_b.robot.remove()
            self.client.scene.remove_by_name("/twin_b")
        self.label_a.visible = False
        self.status.content = "B: not started"
        if sim_b is not None:
            threading.Thread(target=sim_b.stop, daemon=True).start()
            self.sim_a.submit(cmd.SetPaused(False))

    # -- pushes and settings --------------------------------------------------------------
    def _push_folder(self) -> tuple[float, float]:
        weight = self.sim_a.latest().body_weight_n
        return float(self.controls.push_fraction.value) * weight, float(
            self.controls.push_direction.value
        )

    def push_both(self, client, force_n: float, direction_deg: float) -> None:
        """One push on A and B, starting at one simulated instant just after both clocks."""
        duration = float(self.controls.push_duration.value)
        sims = [self.sim_a] + ([self.sim_b] if self.sim_b is not None else [])
        start_s = max(s.latest().t_s for s in sims) + PUSH_LEAD_S
        for sim in sims:
            receipt = sim.submit(cmd.ApplyPush(force_n, direction_deg, duration, start_s))
            if not receipt.accepted:
                self._tell(client, receipt.message)
                return
        self._tell(
            client,
            f"{force_n:.0f} N towards {direction_deg:.0f} deg at t = {start_s:.3f} s",
            "Push both",
        )

    async def _on_drag_b(self, event) -> None:
        from dcm_stepping.demo.web.view import drag_point, drag_to_push

        start, end = drag_point(event.start_position), drag_point(event.end_position)
        if event.phase != "end" or start is None or end is None:
            return
        push = drag_to_push(start, end, self.sim_a.latest().body_weight_n)
        if push.force_n >= 1.0:
            self.push_both(event.client, push.force_n, push.direction_deg)

    def _apply(self, event) -> None:
        sim_b = self.sim_b  # one read: "Stop comparing" may run meanwhile
        if sim_b is None:
            self._tell(event.client, "start a comparison first (Compare)")
            return
        try:
            command = setting_command(str(self.differs.value), str(self.value.value))
        except ValueError as error:
            self._tell(event.client, str(error))
            return
        receipt = sim_b.submit(command)
        if not receipt.accepted:
            self._tell(event.client, receipt.message)
            return
        self.setting = str(self.differs.value)

    def _tell(self, client, message: str, title: str = "Compare") -> None:
        if client is not None:
            client.add_notification(title, message, auto_close_seconds=6.0)

    # -- drawing ---------------------------------------------------------------------------
    def recording_frames(self, frames_a) -> TwinFrames | None:
        """B's newest kept run as recording frames on A's clock, beside A's `frames_a` of A's
        current run (None: no B, or B never ran beside that run of A)."""
        sim_b = self.sim_b
        if sim_b is None or not len(self.kept.snapshots):
            return None
        frames_b = kept_frames(self.kept.snapshots)
        b = self.kept.snapshots.at(len(self.kept.snapshots) - 1)
        a = self.sim_a.latest()
        offset = self.kept.clock.offset_s(a.counters.resets, b.counters.resets)
        if offset is None or not frames_b:
            return None
        on_a = tuple(replace(f, t_s=f.t_s + offset) for f in frames_b)
        on_a = tuple(f for f in on_a if f.t_s >= frames_a[0].t_s - 1e-9)
        if len(on_a) < 2:
            return None
        label = f"A: {setting_value(a, self.setting)}", f"B: {setting_value(b, self.setting)}"
        return TwinFrames(*label, on_a)

    def keep(self) -> None:
        """Keep B's latest snapshot for rewinding (called at every frame of the page)."""
        sim_b = self.sim_b
        if sim_b is not None:
            self.kept.snapshots.add(sim_b.latest())

    def _shown_b(self, sim_b, shown_a: Snapshot | None) -> Snapshot | None:
        """B live, or B at A's rewound instant `shown_a` (None: B has none kept)."""
        return sim_b.latest() if shown_a is None else self.kept.b_at(shown_a)

    def frame(self, shown_a: Snapshot | None = None) -> None:
        scene_b, sim_b = self.scene_b, self.sim_b  # one read: "Stop comparing" may run meanwhile
        if scene_b is None or sim_b is None:
            return
        b = self._shown_b(sim_b, shown_a)
        if b is None:
            return
        try:
            scene_b.update(b)
        except RuntimeError:  # its handles removed under this frame by close(): nothing to draw
            if self.scene_b is scene_b:
                raise

    def slow_update(self, shown_a: Snapshot | None = None, series_a: PlotSeries | None = None):
        """Labels, status and charts, live or at A's rewound instant `shown_a` (whose plot
        window is `series_a`)."""
        sim_b = self.sim_b
        if sim_b is None:
            return
        a = shown_a or self.sim_a.latest()
        b = self._shown_b(sim_b, shown_a)
        if b is None:
            return
        text_a = f"A: {setting_value(a, self.setting)}"
        text_b = f"B: {setting_value(b, self.setting)}"
        self.label_a.text, self.label_b.text = text_a, text_b
        self.label_a.position = (float(a.com_world[0]), 0.35, 0.02)
        self.label_b.position = (float(b.com_world[0]), -0.35, 0.02)
        self.status.content = (
            f"**{text_a}**: falls {a.counters.falls}, DCM error {a.dcm_error_m:.3f} m, "
            f"t = {a.t_s:.2f} s  \n**{text_b}**: falls {b.counters.falls}, DCM error "
            f"{b.dcm_error_m:.3f} m, t = {b.t_s:.2f} s; one clock, real-time factor "
            f"{self.driver.real_time_factor:.2f}"
        )
        series_b = b.series if shown_a is None else self.kept.snapshots.series_at(b)
        offset = self.kept.clock.offset_s(a.counters.resets, b.counters.resets)
        self.plots.update(a.series if series_a is None else series_a, series_b, offset)
