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

"""Estimates, payload and task-space outputs, each against an independent route.

Forward dynamics against B^-1(...) solved from the node's own published terms;
the external-torque and wrench estimates against a known wrench the "robot"
exerts (its measured efforts made with the core); the payload against a URDF
with the payload welded on; the Jacobian against finite differences of the
end-effector pose; the task-space inertia against (J B^-1 J^T)^-1 of the
published J and B. In-process (test/node/inprocess.py).
"""

import numpy as np
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from checks import rotation_log
from checks import welded_urdf
from inprocess import InProcessNode
from manip_dynamics import DynamicsModel
from manip_dynamics import Friction
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name
from manip_dynamics.node.interface import OUTPUTS
from ros_harness import joint_state
from ros_harness import matrix
from ros_harness import wrench

PANDA = [f'panda_joint{i}' for i in range(1, 8)]
VISCOUS = [0.3, 0.2, 0.2, 0.1, 0.1, 0.05, 0.05]
COULOMB = [0.5, 0.5, 0.4, 0.4, 0.3, 0.2, 0.1]


def start(context, **parameters):
    """A Panda node with friction and the topic reference, every output subscribed."""
    values = {'robot_model': 'panda', 'friction__viscous': VISCOUS,
              'friction__coulomb': COULOMB, 'acceleration_source': 'topic',
              'reference_timeout': 0.0, 'wrench_timeout': 60.0}
    values.update(parameters)
    return InProcessNode(context, subscribed=[o.name for o in OUTPUTS], **values)


def send_reference(node, qdd):
    """Give the node a reference acceleration."""
    node.deliver('~/reference_acceleration', JointTrajectory(
        joint_names=PANDA,
        points=[JointTrajectoryPoint(accelerations=[float(a) for a in qdd])]))


def test_forward_acceleration_is_b_inverse_of_published_terms(context):
    """qdd from ABA equals B^-1(tau_meas - C qd - friction - g - J^T h_e), B from the topic."""
    node = start(context)
    try:
        rng = np.random.default_rng(11)
        q, qd = rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)
        tau_meas = rng.uniform(-5, 5, 7)
        h = np.array([2.0, -1.0, 4.0, 0.2, 0.1, -0.3])
        node.deliver('~/external_wrench', wrench('panda_hand', h))
        core = DynamicsModel.from_robot_name('panda')
        expected_ext = core.compute(q, h_e=h, wrench_frame='panda_hand').external
        out = node.sample(joint_state(PANDA, q, qd, tau_meas, stamp=(31, 4)))
        np.testing.assert_allclose(out['~/external_torques'].effort, expected_ext, atol=1e-9)
        fa = out['~/forward_acceleration']
        B = matrix(out['~/inertia_matrix'], 7)
        rhs = (tau_meas - np.asarray(out['~/coriolis_torques'].effort)
               - np.asarray(out['~/friction_torques'].effort)
               - np.asarray(out['~/gravity_torques'].effort)
               - np.asarray(out['~/external_torques'].effort))
        assert list(fa.joint_names) == PANDA
        assert len(fa.points) == 1
        np.testing.assert_allclose(fa.points[0].accelerations, np.linalg.solve(B, rhs),
                                   atol=1e-9)
        np.testing.assert_allclose(fa.points[0].positions, q, atol=0)
        np.testing.assert_allclose(fa.points[0].velocities, qd, atol=0)
        # and the loop closes: tau of that qdd is the measured effort
        terms = core.compute(q, qd, fa.points[0].accelerations, h_e=h,
                             wrench_frame='panda_hand', friction=Friction(VISCOUS, COULOMB))
        np.testing.assert_allclose(terms.tau, tau_meas, atol=1e-9)
    finally:
        node.close()


def test_external_estimate_recovers_a_known_wrench(context):
    """Efforts of a robot pushing with h_e (in hand axes): tau_ext = J^T h_e, h_e recovered.

    inverse_dynamics with the exact qdd is exact at a single sample (the momentum
    observer needs a stream, see test_external_estimate.py); undamped least squares.
    """
    node = start(context, external_torque_estimator='inverse_dynamics',
                 wrench_estimate_damping=0.0)
    try:
        core = DynamicsModel.from_robot_name('panda')
        friction = Friction(VISCOUS, COULOMB)
        rng = np.random.default_rng(12)
        q, qd, qdd = rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)
        h_hand = np.array([0.0, 5.0, -20.0, 0.5, 0.0, 0.3])
        actual = core.compute(q, qd, qdd, h_e=h_hand, wrench_frame='panda_hand',
                              friction=friction)
        send_reference(node, qdd)
        terms_free = core.compute(q, qd, qdd, friction=friction)
        out = node.sample(joint_state(PANDA, q, qd, actual.tau, stamp=(41, 2)))
        np.testing.assert_allclose(out['~/torques'].effort, terms_free.tau, atol=1e-9,
                                   err_msg='the reference was not used')
        est = out['~/estimated_external_torques']
        np.testing.assert_allclose(est.effort, actual.external, atol=1e-8)
        w = out['~/estimated_wrench']
        assert w.header.frame_id == 'panda_link0'
        R, _ = core.frame_placement(q, 'panda_hand')
        h_base = np.r_[R @ h_hand[:3], R @ h_hand[3:]]
        got = [w.wrench.force.x, w.wrench.force.y, w.wrench.force.z,
               w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z]
        np.testing.assert_allclose(got, h_base, atol=1e-6)
    finally:
        node.close()


def test_payload_matches_a_welded_urdf_and_is_validated(context):
    """payload.* at runtime changes every term like a URDF with the payload welded on."""
    node = start(context, friction__viscous=[0.0] * 7, friction__coulomb=[0.0] * 7)
    try:
        mass, com, inertia = 2.5, [0.01, 0.02, 0.08], [0.02, 0.001, 0.0, 0.015, 0.0, 0.01]
        q = np.array([0.2, -0.5, 0.3, -2.0, 0.1, 1.6, 0.4])
        qd = np.linspace(-0.5, 0.5, 7)
        results = node.set_parameters(payload__mass=mass, payload__com=com,
                                      payload__inertia=inertia)
        assert all(r.successful for r in results), [r.reason for r in results]
        urdf = welded_urdf(urdf_from_file(urdf_path_from_robot_name('panda')), 'panda_hand',
                           mass, com, inertia)
        welded = DynamicsModel.from_urdf(urdf, joints=PANDA)
        expected = welded.compute(q, qd)
        out = node.sample(joint_state(PANDA, q, qd, stamp=(51, 0)))
        np.testing.assert_allclose(out['~/gravity_torques'].effort, expected.g, atol=1e-10)
        np.testing.assert_allclose(matrix(out['~/inertia_matrix'], 7), expected.B, atol=1e-10)
        np.testing.assert_allclose(out['~/coriolis_torques'].effort, expected.coriolis,
                                   atol=1e-10)
        for bad in ({'payload__mass': -1.0},
                    {'payload__inertia': [0.01, 0.0, 0.0, 0.01, 0.0, 0.05]},   # triangle
                    {'payload__inertia': [0.01, 0.02, 0.0, 0.01, 0.0, 0.01]},  # not PD
                    {'payload__com': [0.0, 0.0]}):
            results = node.set_parameters(**bad)
            assert not any(r.successful for r in results), bad
        out = node.sample(joint_state(PANDA, q, qd, stamp=(52, 0)))
        np.testing.assert_allclose(out['~/gravity_torques'].effort, expected.g, atol=1e-10)
        results = node.set_parameters(payload__mass=0.0, payload__inertia=[0.0] * 6)
        assert all(r.successful for r in results)
        plain = DynamicsModel.from_robot_name('panda').gravity_torques(q)
        out = node.sample(joint_state(PANDA, q, qd, stamp=(53, 0)))
        np.testing.assert_allclose(out['~/gravity_torques'].effort, plain, atol=1e-10)
    finally:
        node.close()


def test_jacobian_and_task_space_inertia(context):
    """~/jacobian moves the hand origin as finite differences do; Lambda = (J B^-1 J^T)^-1."""
    node = start(context)
    try:
        core = DynamicsModel.from_robot_name('panda')
        q = np.array([0.4, -0.3, 0.2, -1.9, 0.3, 1.4, -0.2])
        out = node.sample(joint_state(PANDA, q, stamp=(61, 0)))
        J = matrix_6(out['~/jacobian'], 7)
        eps = 1e-6
        R, _ = core.frame_placement(q, 'panda_hand')
        for i in range(7):
            step = np.zeros(7)
            step[i] = eps
            Rp, pp = core.frame_placement(q + step, 'panda_hand')
            Rm, pm = core.frame_placement(q - step, 'panda_hand')
            np.testing.assert_allclose(J[:3, i], (pp - pm) / (2 * eps), atol=1e-6)
            omega = R @ (rotation_log(R.T @ Rp) - rotation_log(R.T @ Rm)) / (2 * eps)
            np.testing.assert_allclose(J[3:, i], omega, atol=1e-6)
        B = matrix(out['~/inertia_matrix'], 7)
        L = out['~/task_space_inertia']
        assert [d.size for d in L.layout.dim] == [6, 6]
        Lambda = np.asarray(L.data).reshape(6, 6)
        np.testing.assert_allclose(Lambda, np.linalg.inv(J @ np.linalg.solve(B, J.T)),
                                   rtol=1e-8, atol=1e-8)
    finally:
        node.close()


def matrix_6(msg, n):
    """Check a 6 x n row-major layout and return the matrix."""
    dims = msg.layout.dim
    assert [d.label for d in dims] == ['rows', 'cols']
    assert [d.size for d in dims] == [6, n]
    assert [d.stride for d in dims] == [6 * n, n]
    return np.asarray(msg.data).reshape(6, n)
