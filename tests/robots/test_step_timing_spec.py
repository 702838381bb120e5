"""The step timing QP's weights from a robot's spec file ([step_timing]; defaults otherwise)."""

import pytest
from spec_copy import active_spec_copy

from dcm_stepping.controllers.planning.step_timing import StepTimingLimits, StepTimingWeights
from dcm_stepping.controllers.walking import WalkingController
from dcm_stepping.robots.model import load_robot, load_robot_spec
from dcm_stepping.robots.spec import StepTimingSpec
from dcm_stepping.robots.spec_file import SpecError


def _active_with(tmp_path, table: str):
    """The active robot's spec with `table` as its [step_timing] (in place of its own)."""
    table = "\n[step_timing]\n" + table
    return str(active_spec_copy(tmp_path, append=table, own_step_timing=False))


def test_the_weights_come_from_the_spec_and_default_to_the_qps(tmp_path):
    assert load_robot_spec("passive").step_timing == StepTimingSpec()  # nothing given
    assert load_robot_spec("active").step_timing == StepTimingSpec(
        landing_per_m2=100.0, step_time=0.5
    )
    table = "landing_per_m2 = 100.0\nstep_time = 1.0\nmin_duration_s = 0.1\nmax_duration_s = 0.3\n"
    models = load_robot(_active_with(tmp_path, table))
    qp = WalkingController(models.pin_model, models.spec).gait.timing_qp
    assert qp.weights == StepTimingWeights(landing_per_m2=100.0, step_time=1.0)
    assert qp.weights.dcm_offset_per_m2 == StepTimingWeights().dcm_offset_per_m2
    assert qp.limits == StepTimingLimits(min_duration_s=0.1, max_duration_s=0.3)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ("step_time = -1.0\n", r"\[step_timing\]: step_time must be"),
        ("tau = 1.0\n", r"'tau' is now 'step_time'"),  # the field's old name
        ("alpha_u = 1.0\n", r"\[step_timing\].*alpha_u.*landing_per_m2"),
        ("min_duration_s = 0.5\nmax_duration_s = 0.3\n", r"min_duration_s = 0.5 is above"),
    ],
)
def test_a_bad_weight_names_the_table_and_the_field(tmp_path, table, message):
    with pytest.raises(SpecError, match=message):
        load_robot_spec(_active_with(tmp_path, table))
