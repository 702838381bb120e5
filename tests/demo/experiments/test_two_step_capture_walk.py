"""A push the one-step answer does not recover, and the two-step capture does.

0.1 of body weight for 0.3 s to the left, starting at 75 % of step 3 (standing on the right foot;
the push goes on after touch-down, on the left foot, towards it), in the timing mode with the
active robot's own weights; its mirror image, to the right at 75 % of step 2, behaves the same
(docs/push-map.md, the two-step capture).
"""

from dataclasses import replace

from dcm_stepping.demo.experiments.scenarios import run_scenario, scenario_config


def _pushed(two_step_capture: bool):
    config = scenario_config(
        "walk-push",
        step_adjustment="timing",
        push_step=3,
        push_phase=0.75,
        two_step_capture=two_step_capture,
    )
    push = config.push()
    return run_scenario(replace(config, duration_s=push.start_s + push.duration_s + 2.5))


def test_the_two_step_capture_recovers_a_push_that_one_step_does_not():
    one_step = _pushed(False)
    assert one_step.fell, "the timing QP's one step was expected to fall here"
    two_steps = _pushed(True)
    assert not two_steps.fell, two_steps.fall_reason


def test_the_scenario_command_line_sets_the_push_moment_and_the_option():
    from dcm_stepping.demo.cli.main import build_parser
    from dcm_stepping.demo.cli.scenario import scenario_config_from

    argv = ["scenario", "walk-push", "--push-step", "6", "--push-phase", "0.75"]
    config = scenario_config_from(build_parser().parse_args([*argv, "--two-step-capture"]))
    assert (config.push_step, config.push_phase) == (6, 0.75)
    assert config.gait_parameters.two_step_capture
    assert not scenario_config_from(build_parser().parse_args(argv)).two_step_capture
