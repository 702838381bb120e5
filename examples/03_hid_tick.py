"""One tick of the hierarchical inverse dynamics (Sec. IV), printed level by level.

What it shows:
- the decision vector x = [q'', lambda] (Eq. 9) and the tasks as affine maps A x = b
  (Eq. 10, 14-16), each task an object with its equation and its rows;
- the strict-priority cascade the HID builds: rank 0 (Eq. 9's floating-base and passive rows,
  Eq. 11's contacts, then torque limits, friction and CoP as inequalities), one level per rank
  of the hierarchy, a small regularisation;
- how each level was solved by the cascade as the textbook states it
  (`controllers/qp/strict_priority.py`) and what it left: the residual |A x - b| of its tasks,
  and the same levels solved by the OSQP back end (`controllers/qp/cascade.py`);
- the torques from Eq. 9's actuated rows, tau = M_a q'' + N_a - Jc_a^T lambda.

    python examples/03_hid_tick.py [--robot active] [--hierarchy dcm-first] [--quick]
"""

import argparse

import numpy as np

from dcm_stepping.controllers.hid.hierarchy import get_preset
from dcm_stepping.controllers.hid.inverse_dynamics import HierarchicalInverseDynamics
from dcm_stepping.controllers.hid.references import TaskReferences
from dcm_stepping.controllers.hid.whole_body import WholeBodyModel
from dcm_stepping.controllers.lipm.pendulum import natural_frequency
from dcm_stepping.controllers.qp import hierarchy_solver
from dcm_stepping.robots.model import load_robot

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--robot", default="active", help="a built-in robot or a spec file")
parser.add_argument("--hierarchy", default=None, help="a preset (default: the robot's own)")
parser.add_argument("--quick", action="store_true", help="accepted for CI; this is quick anyway")
args = parser.parse_args()

models = load_robot(args.robot)
model = WholeBodyModel(models.pin_model, models.spec)
hierarchy = get_preset(args.hierarchy or models.spec.default_hierarchy)
hid = HierarchicalInverseDynamics(model, hierarchy)

# The robot standing on both feet at its nominal posture, at rest, with the CoM 1 cm to the
# left of where it should be: the CoM task (Eq. 14) asks for a CoP that brings it back.
q, v = model.nominal_q(), np.zeros(model.nv)
terms = model.compute(q, v)
cop_desired = terms.p_com_world[:2] + [0.0, -0.01]
refs = TaskReferences(
    stance_sides=("left", "right"),
    cop_desired_world=cop_desired,
    com_height_m=models.spec.com_height_m,
    omega=natural_frequency(models.spec.com_height_m),
    posture_joint_positions_rad=np.asarray(models.spec.nominal_joint_positions_rad),
)

print(f"{models.spec.title}: x = [q'' ({model.nv}), lambda ({model.n_forces})]")
print(f"hierarchy {hierarchy.name!r}:")
for entries in hierarchy.ranks:
    for entry in entries:
        print(f"  {entry.name:17s} {entry.task.equation:22s} {entry.task.hint}")

result = hid.solve(terms, refs)  # build() then the cascade: result.problem is what it solved
print("\nthe cascade, level by level:")
print(result.problem.describe(result.cascade))

print(f"\nsolved: {result.solved} ({result.status})")
# the same levels by the OSQP back end, which solves rank 0's equations as a level of its own
osqp = hierarchy_solver("osqp", model.n_variables, hid.cascade.settings)
gap = np.abs(osqp.solve(result.problem.levels).x - result.cascade.x).max()
print(f"the OSQP cascade on the same levels: the same x to {gap:.1e}")
wrench = result.contact_wrenches
print(f"vertical contact forces: left {wrench[0, 2]:.1f} N, right {wrench[1, 2]:.1f} N")
print(f"their sum {wrench[:, 2].sum():.1f} N against the weight {models.spec.mass_kg * 9.81:.1f} N")
joint_of_v = {
    joint.idx_v: name
    for joint, name in zip(models.pin_model.joints, models.pin_model.names, strict=True)
}
names = [joint_of_v[int(i)] for i in model.v_index_actuated]
print("torques (Eq. 9, actuated rows), N m:")
for name, tau in zip(names, result.tau, strict=True):
    print(f"  {name:24s} {tau:8.2f}")
