"""A solution made of the project's own functions (each called, not copied): the grader must
pass it, and the robot on it must behave exactly as on the project."""

from dcm_stepping.controllers.hid.tasks.com import com_reference_acceleration as _com
from dcm_stepping.controllers.lipm.pendulum import dcm_from_com as _dcm
from dcm_stepping.controllers.planning.dcm_control import desired_cop as _cop
from dcm_stepping.controllers.planning.dcm_plan import dcm_boundary_values as _plan
from dcm_stepping.controllers.planning.step_adjustment import footprint_for_boundary as _foot
from dcm_stepping.controllers.planning.step_adjustment import predict_end_of_step_dcm as _pred
from dcm_stepping.controllers.planning.step_timing import end_of_step_dcm as _timing


def dcm_from_com(p_com, v_com, omega):
    return _dcm(p_com, v_com, omega)


def dcm_boundary_values(footprints_world, step_duration_s, omega):
    return _plan(footprints_world, step_duration_s, omega)


def predict_end_of_step_dcm(dcm_measured_world, cop_world, omega, time_in_step_s, step_duration_s):
    return _pred(dcm_measured_world, cop_world, omega, time_in_step_s, step_duration_s)


def footprint_for_boundary(
    predicted_end_dcm_world, next_boundary_dcm_world, omega, step_duration_s
):
    return _foot(predicted_end_dcm_world, next_boundary_dcm_world, omega, step_duration_s)


def desired_cop(dcm_world, dcm_desired_world, dcm_desired_velocity_world, omega, gain_per_s):
    return _cop(dcm_world, dcm_desired_world, dcm_desired_velocity_world, omega, gain_per_s)


def com_reference_acceleration(terms, refs, gains):
    return _com(terms, refs, gains)


def end_of_step_dcm(problem, sigma):
    return _timing(problem, sigma)
