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

"""Efforts along a trajectory against two independent routes, and how the parts scale.

Route 1: Pinocchio's rnea on the example-robot-data URDF with the payload welded to the
hand (no manip_dynamics), plus the friction written out. Route 2: the seed's
B(q) qdd + C(q, qd) qd + g(q) from DynamicsModel's own B, C and g, plus friction.
"""

import numpy as np
import pinocchio as pin
import pytest

from checks import assert_allclose
from checks import PANDA_ARM
from checks import planar_arm_urdf
from checks import reference_model_from_urdf
from checks import welded_urdf
from manip_dynamics import DynamicsModel
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name
from manip_dynamics.core.trajectory import efforts as efforts_module
from manip_dynamics.core.trajectory.efforts import PathDynamics
from manip_dynamics.core.trajectory.points import Trajectory
from trajectories import PANDA_A
from trajectories import PANDA_B
from trajectories import PANDA_COULOMB
from trajectories import PANDA_VISCOUS
from trajectories import rest_to_rest

MASS, COM, INERTIA = 2.5, (0.01, -0.02, 0.08), (0.004, 0.0, 0.0, 0.005, 0.0, 0.003)


def random_trajectory(n, count, seed):
    """Return a trajectory of random states (not a smooth path: every point independent)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-2.0, 2.0, (count, n))
    qd = rng.normal(size=(count, n)) * 1.5
    qd[::7] = 0.0  # rows at rest: sign(0) = 0 for the exact sign
    qdd = rng.normal(size=(count, n)) * 4.0
    return q, qd, qdd


def friction_terms(qd, eps):
    """F_v qd + F_s sign(qd) written out (tanh(qd / eps) for eps > 0)."""
    sign = np.tanh(qd / eps) if eps > 0 else np.sign(qd)
    return np.array(PANDA_VISCOUS) * qd + np.array(PANDA_COULOMB) * sign


@pytest.mark.parametrize('eps', [0.0, 0.2])
def test_efforts_match_rnea_of_the_welded_urdf(eps):
    """tau at 600 points equals Pinocchio's rnea with the payload welded, plus friction."""
    model = DynamicsModel.from_robot_name('panda')
    model.set_payload(MASS, COM, INERTIA)
    dynamics = PathDynamics(model, Friction(PANDA_VISCOUS, PANDA_COULOMB, eps))
    q, qd, qdd = random_trajectory(7, 600, 1)
    traj = Trajectory(model.joint_names, np.arange(600) * 0.01, q, qd, qdd)
    tau = dynamics.split(traj).efforts()
    urdf = urdf_from_file(urdf_path_from_robot_name('panda'))
    reference = reference_model_from_urdf(welded_urdf(urdf, 'panda_hand', MASS, COM, INERTIA),
                                          PANDA_ARM)
    data = reference.createData()
    expected = np.array([pin.rnea(reference, data, q[i], qd[i], qdd[i]) for i in range(600)])
    assert_allclose(tau, expected + friction_terms(qd, eps), 1e-9, 'tau vs welded rnea')


def test_efforts_match_the_seed_terms_in_any_joint_order():
    """tau = B qdd + C qd + g + friction from DynamicsModel's B, C, g, joints reversed."""
    model = DynamicsModel.from_robot_name('panda', joints=list(reversed(PANDA_ARM)))
    model.set_payload(MASS, COM, INERTIA)
    friction = Friction(PANDA_VISCOUS[::-1], PANDA_COULOMB[::-1], 0.0)
    dynamics = PathDynamics(model, friction)
    q, qd, qdd = random_trajectory(7, 40, 2)
    split = dynamics.split(Trajectory(model.joint_names, np.arange(40.0), q, qd, qdd))
    for i in range(40):
        B = model.inertia(q[i])
        C = model.coriolis_matrix(q[i], qd[i])
        g = model.gravity_torques(q[i])
        assert_allclose(split.gravity[i], g, 1e-10, f'g at point {i}')
        assert_allclose(split.inertial[i], B @ qdd[i] + C @ qd[i], 1e-9,
                        f'B qdd + C qd at point {i}')
        expected = B @ qdd[i] + C @ qd[i] + g + friction.torques(qd[i])
        assert_allclose(split.efforts()[i], expected, 1e-9, f'tau at point {i}')


def test_a_continuous_joint():
    """A continuous joint (cos, sin in Pinocchio's q) is served from its angle."""
    urdf = planar_arm_urdf().replace('<joint name="joint2" type="revolute">',
                                     '<joint name="joint2" type="continuous">')
    model = DynamicsModel.from_urdf(urdf, gravity=(0.0, -9.81, 0.0))
    assert model.pinocchio_model.nq == 3
    friction = Friction([0.3, 0.1], [0.5, 0.2], 0.05)
    dynamics = PathDynamics(model, friction)
    q, qd, qdd = random_trajectory(2, 30, 3)
    tau = dynamics.split(Trajectory(model.joint_names, np.arange(30.0), q, qd, qdd)).efforts()
    for i in range(30):
        assert_allclose(tau[i], model.compute(q[i], qd[i], qdd[i], friction=friction).tau,
                        1e-10, f'tau at point {i}')


@pytest.mark.parametrize('eps', [0.0, 0.2])
def test_parts_scale_with_the_stretch(eps):
    """efforts(k) of the split equals the efforts of the stretched trajectory, recomputed."""
    model = DynamicsModel.from_robot_name('panda')
    dynamics = PathDynamics(model, Friction(PANDA_VISCOUS, PANDA_COULOMB, eps))
    traj = Trajectory(model.joint_names, *rest_to_rest(PANDA_A, PANDA_B, 0.8, 81))
    split = dynamics.split(traj)
    for k in (1.0, 1.7, 4.0, 25.0):
        fresh = dynamics.split(traj.stretched(k)).efforts()
        assert_allclose(split.efforts(k), fresh, 1e-10, f'efforts at k = {k}')


def test_the_copy_keeps_the_payload_it_was_built_with():
    """A payload set on the model afterwards does not reach an existing PathDynamics."""
    model = DynamicsModel.from_robot_name('panda')
    model.set_payload(MASS, COM, INERTIA)
    dynamics = PathDynamics(model)
    traj = Trajectory(model.joint_names, *rest_to_rest(PANDA_A, PANDA_B, 1.0, 11))
    before = dynamics.split(traj).efforts()
    model.set_payload(0.0)
    assert_allclose(dynamics.split(traj).efforts(), before, 0.0, 'efforts after the change')
    assert not np.allclose(PathDynamics(model).split(traj).efforts(), before)


def test_work_comes_in_chunks(monkeypatch):
    """between_chunks runs once per batch of each of the two passes."""
    monkeypatch.setattr(efforts_module, 'CHUNK_POINTS', 16)
    model = DynamicsModel.from_robot_name('panda')
    dynamics = PathDynamics(model)
    traj = Trajectory(model.joint_names, *rest_to_rest(PANDA_A, PANDA_B, 1.0, 100))
    calls = []
    chunked = dynamics.split(traj, lambda: calls.append(1)).efforts()
    assert len(calls) == 2 * 7
    monkeypatch.setattr(efforts_module, 'CHUNK_POINTS', 4096)
    assert_allclose(chunked, dynamics.split(traj).efforts(), 0.0, 'chunked efforts')


def test_limits_are_the_urdf_ones():
    """Effort and velocity limits come from the URDF, in the model's joint order."""
    model = DynamicsModel.from_robot_name('panda', joints=list(reversed(PANDA_ARM)))
    dynamics = PathDynamics(model)
    assert_allclose(dynamics.effort_limits, [12, 12, 12, 87, 87, 87, 87], 0.0, 'effort')
    assert_allclose(dynamics.velocity_limits, [2.61, 2.61, 2.61, 2.175, 2.175, 2.175, 2.175],
                    1e-12, 'velocity')
