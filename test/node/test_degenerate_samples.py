# Copyright 2026 manip_dynamics contributors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Samples the model cannot fully serve: ~/torques still comes, and never a NaN.

An optional output that cannot exist for a model (a 6 x 6 task-space inertia of one
joint), one that fails for a sample (forward dynamics at a singular B) or whose fill
raises is skipped and counted, never stopping ~/torques; huge finite efforts (1e308, of
mixed signs, with contact detection on) publish only finite values. In-process
(test/node/inprocess.py); over DDS: test_dynamics_node.py's huge-efforts test.
"""

import math

from geometry_msgs.msg import WrenchStamped
import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from inprocess import InProcessNode
from inprocess import state
from manip_dynamics import DynamicsModel
from manip_dynamics.node.interface import OUTPUTS

PANDA = [f'panda_joint{i}' for i in range(1, 8)]
EXTRAS = [o.name for o in OUTPUTS if o.name != '~/torques']

#: Two joints whose second link is a thin rod along y through both axes: B(q) is
#: positive definite except at q2 = +-pi/2, where the rod lies along joint 1's axis.
ROD_URDF = """<?xml version="1.0"?>
<robot name="rod">
  <link name="base"/>
  <link name="link1"/>
  <link name="rod">
    <inertial><origin xyz="0 0 0"/><mass value="1.0"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.1"/></inertial>
  </link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="link1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="rod"/>
    <axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
</robot>
"""


def all_finite(msg):
    """Say whether every float of a published message is finite."""
    if isinstance(msg, JointState):
        return all(np.isfinite(a).all() for a in (msg.position, msg.velocity, msg.effort))
    if isinstance(msg, Float64MultiArray):
        return bool(np.isfinite(msg.data).all())
    if isinstance(msg, JointTrajectory):
        p = msg.points[0]
        return all(np.isfinite(a).all() for a in (p.positions, p.velocities, p.accelerations))
    if isinstance(msg, WrenchStamped):
        f, m = msg.wrench.force, msg.wrench.torque
        return bool(np.isfinite([f.x, f.y, f.z, m.x, m.y, m.z]).all())
    return True


def test_an_output_that_cannot_be_computed_never_stops_torques(context):
    """1-DoF model, every extra subscribed, efforts: ~/torques for every sample."""
    node = InProcessNode(context, subscribed=EXTRAS, robot_model='panda',
                         joints=['panda_joint1'])
    try:
        for k, q in enumerate(np.linspace(-1.0, 1.0, 5)):
            out = node.sample(state(['panda_joint1'], [q], [0.3], [1.5], (k, 0)))
            assert '~/torques' in out, f'sample {k}: no ~/torques'
            assert '~/task_space_inertia' not in out  # cannot exist with one joint
            assert all(all_finite(m) for m in out.values())
        skipped = node.node.stats.skipped
        assert skipped.get('~/task_space_inertia') == 5, skipped
    finally:
        node.close()


def test_a_one_joint_model_publishes_the_outputs_that_exist(context):
    """1-DoF: the 6 x 1 Jacobian and an observable wrench direction are published.

    eigenpy hands a 6 x 1 matrix back as a vector of 6; ~/jacobian and the wrench
    estimate then failed for every sample although both exist.
    """
    node = InProcessNode(context, subscribed=EXTRAS, robot_model='panda',
                         joints=['panda_joint1'], wrench_estimate_directions=['force.y'])
    model = DynamicsModel.from_robot_name('panda', joints=['panda_joint1'])
    try:
        out = node.sample(state(['panda_joint1'], [0.0], [0.0], [1.5], (1, 0)))
        assert out['~/jacobian'].layout.dim[1].size == 1
        np.testing.assert_allclose(np.reshape(out['~/jacobian'].data, (6, 1)),
                                   model.jacobian([0.0]), atol=1e-12)
        assert '~/estimated_wrench' in out, node.node.stats.skipped
        J = model.jacobian([0.0])
        assert abs(J[1, 0]) > 0.05  # force.y at the hand turns joint 1
        # Lambda needs rank 6; a mass at the hand does not load joint 1 (vertical axis).
        assert set(node.node.stats.skipped) == {'~/task_space_inertia', '~/payload_capacity'}, \
            node.node.stats.skipped
    finally:
        node.close()


def test_an_output_that_raises_is_skipped_and_counted(context):
    """Whatever an optional output raises, the others and ~/torques are published."""
    node = InProcessNode(context, subscribed=['~/jacobian', '~/gravity_torques'],
                         robot_model='panda')
    try:
        served = node.node.server.served
        msg, _ = served.messages['~/jacobian']

        def broken(terms, sample):
            raise np.linalg.LinAlgError('SVD did not converge')
        served.messages['~/jacobian'] = (msg, broken)
        node.node.outputs._active = None  # rebuild the active entries with the broken fill
        out = node.sample(state(PANDA, np.zeros(7)))
        assert set(out) == {'~/gravity_torques', '~/torques'}
        assert node.node.stats.skipped == {'~/jacobian': 1}
    finally:
        node.close()


def test_a_singular_inertia_matrix_skips_what_solves_with_it(context):
    """At q2 = pi/2 of the rod arm B is singular: no forward dynamics, never NaN."""
    node = InProcessNode(context, subscribed=EXTRAS, robot_description=ROD_URDF)
    try:
        regular = node.sample(state(['j1', 'j2'], [0.2, 0.3], [0.1, 0.1], [0.5, -0.2]))
        assert '~/forward_acceleration' in regular
        singular = node.sample(state(['j1', 'j2'], [0.2, math.pi / 2], [0.1, 0.1],
                                     [0.5, -0.2], (2, 0)))
        assert '~/torques' in singular and '~/forward_acceleration' not in singular
        assert all(all_finite(m) for m in singular.values())
        assert node.node.stats.skipped['~/forward_acceleration'] == 1
    finally:
        node.close()


def test_huge_finite_efforts_never_publish_nan_or_inf(context):
    """Efforts of 1e308: every published output is finite; the estimates are skipped."""
    node = InProcessNode(context, subscribed=EXTRAS, robot_model='panda')
    try:
        for k, effort in enumerate((1e308, -1e308, 1.7e308)):
            out = node.sample(state(PANDA, np.full(7, 0.2), np.full(7, 0.1),
                                    np.full(7, effort), (k, 0)))
            assert '~/torques' in out
            bad = [t for t, m in out.items() if not all_finite(m)]
            assert not bad, f'non-finite values published on {bad}'
    finally:
        node.close()


@pytest.mark.parametrize('estimator', ['inverse_dynamics', 'momentum_observer'])
def test_huge_efforts_of_mixed_sign_with_contact_detection_are_served(context, estimator):
    """[1e308, -1e308, ...] with contact thresholds: ~/torques served, nothing non-finite.

    Each |tau_ext,i| is finite but their sum is not: the contact check once indexed an
    empty list of bad entries and the whole sample was rejected.
    """
    node = InProcessNode(context, subscribed=EXTRAS, robot_model='panda',
                         external_torque_estimator=estimator,
                         contact__torque_thresholds=[5.0] * 7)
    try:
        for k, effort in enumerate(([1e308, -1e308] * 3 + [0.0], [9e307, -9e307] * 3 + [0.0])):
            out = node.sample(state(PANDA, np.full(7, 0.2), np.full(7, 0.1),
                                    np.array(effort), (k, 0)))
            assert '~/torques' in out, 'the sample was rejected'
            bad = [t for t, m in out.items() if not all_finite(m)]
            assert not bad, f'non-finite values published on {bad}'
        assert node.node.stats.rejected_total == 0
    finally:
        node.close()
