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

"""Tests of manip_dynamics.core.wrench: the sign, point and axes of the external wrench h_e.

h_e = [f; mu] is what the end-effector exerts on the environment at its
frame's origin, so the joints must supply +J^T h_e. The torques are checked
by the principle of virtual work with finite differences of the frame's
placement on a reference model, for wrenches given in base axes, in the
end-effector's axes and in a third frame's axes, and by physics: holding a
payload, pressing on a table.
"""

import numpy as np
import pinocchio as pin
import pytest

from checks import assert_allclose
from checks import example_robot
from checks import PLANAR
from checks import planar_arm_urdf
from checks import PLANAR_GRAVITY
from checks import random_states
from checks import reference_model
from checks import reference_placement
from checks import virtual_work_torques
from manip_dynamics import DynamicsModel
from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import NonFiniteError
from manip_dynamics.core.errors import UnknownFrameError
from manip_dynamics.core.wrench import as_wrench
from manip_dynamics.core.wrench import rotate_to_base

ROBOTS = {
    # name: (end-effector frame, third frames whose axes a wrench may be given in)
    'panda': ('panda_hand', ('panda_link3', 'panda_link0', 'panda_joint5')),
    'ur5': ('wrist_3_link', ('base', 'forearm_link', 'base_link')),
    'planar': ('tip', ('link1', 'link2')),
}


class Arm:
    """A DynamicsModel with its reference Pinocchio model and end-effector placement."""

    def __init__(self, name):
        """Build the model and the reference of the robot called name."""
        self.name = name
        self.ee, self.frames = ROBOTS[name]
        if name == 'planar':
            self.model = DynamicsModel.from_urdf(planar_arm_urdf(), gravity=PLANAR_GRAVITY)
            self.ref = pin.buildModelFromXML(planar_arm_urdf())
        else:
            self.model = DynamicsModel.from_robot_name(name)
            self.ref = reference_model(name)
        self.placement = reference_placement(self.ref, self.ee)
        self.states = random_states(self.ref, 3, seed=len(name) + 20)

    def rotation(self, frame, q):
        """Return the orientation of a frame in the base frame at q, from the reference."""
        return reference_placement(self.ref, frame)(q)[0]


@pytest.fixture(scope='module', params=sorted(ROBOTS))
def arm(request):
    """Each robot of the suite with its reference."""
    return Arm(request.param)


def rotated(R, h):
    """Return [R f; R mu] for h = [f; mu]."""
    return np.concatenate([R @ h[:3], R @ h[3:]])


def numerical_jacobian(placement, q):
    """Return [J_P; J_O] column by column, from the virtual work of unit wrenches."""
    return np.array([virtual_work_torques(placement, q, e) for e in np.eye(6)])


# -- virtual work -------------------------------------------------------------------


def test_force_at_end_effector_origin_matches_virtual_work(arm):
    """A force f in base axes gives tau_i = f . dp/dq_i, p the end-effector origin."""
    rng = np.random.default_rng(1)
    for q, qd, qdd in arm.states:
        h_e = np.concatenate([rng.normal(0.0, 10.0, 3), np.zeros(3)])
        terms = arm.model.compute(q, qd, qdd, h_e=h_e)
        assert_allclose(terms.external, virtual_work_torques(arm.placement, q, h_e), 1e-6,
                        f'{arm.name}: J^T [f; 0]')


def test_moment_matches_virtual_work_of_rotation(arm):
    """A moment mu in base axes gives tau_i = mu . omega_i, omega_i from finite rotations."""
    rng = np.random.default_rng(2)
    for q, qd, qdd in arm.states:
        h_e = np.concatenate([np.zeros(3), rng.normal(0.0, 3.0, 3)])
        terms = arm.model.compute(q, qd, qdd, h_e=h_e)
        assert_allclose(terms.external, virtual_work_torques(arm.placement, q, h_e), 1e-6,
                        f'{arm.name}: J^T [0; mu]')


def test_wrench_in_base_axes(arm):
    """A full wrench in base axes, by default or naming the base frame, and J itself."""
    rng = np.random.default_rng(3)
    for q, _, _ in arm.states:
        h_e = rng.normal(0.0, 5.0, 6)
        expected = virtual_work_torques(arm.placement, q, h_e)
        for frame in (None, arm.model.base_frame):
            terms = arm.model.compute(q, h_e=h_e, wrench_frame=frame)
            assert_allclose(terms.external, expected, 1e-6, f'{arm.name}: J^T h_e ({frame})')
            assert_allclose(terms.h_e, h_e, 0.0, 'h_e in base axes')
        J = numerical_jacobian(arm.placement, q)
        assert_allclose(terms.J, J, 1e-6, f'{arm.name}: terms.J')
        assert_allclose(arm.model.jacobian(q), J, 1e-6, f'{arm.name}: jacobian(q)')


def test_wrench_in_end_effector_axes(arm):
    """A wrench in end-effector axes is rotated by the end-effector's R, not moved."""
    rng = np.random.default_rng(4)
    for q, _, _ in arm.states:
        h_ee = rng.normal(0.0, 5.0, 6)
        h_base = rotated(arm.rotation(arm.ee, q), h_ee)
        terms = arm.model.compute(q, h_e=h_ee, wrench_frame=arm.ee)
        assert_allclose(terms.h_e, h_base, 1e-12, f'{arm.name}: h_e in base axes')
        assert_allclose(terms.external, virtual_work_torques(arm.placement, q, h_base), 1e-6,
                        f'{arm.name}: J^T h_e, h_e in end-effector axes')


def test_wrench_in_a_third_frame(arm):
    """A wrench in another frame's axes (links, a rotated base-fixed frame) acts at the EE."""
    rng = np.random.default_rng(5)
    for frame in arm.frames:
        for q, _, _ in arm.states:
            h_f = rng.normal(0.0, 5.0, 6)
            h_base = rotated(arm.rotation(frame, q), h_f)
            terms = arm.model.compute(q, h_e=h_f, wrench_frame=frame)
            assert_allclose(terms.h_e, h_base, 1e-12, f'{arm.name}: h_e from {frame}')
            assert_allclose(terms.external, virtual_work_torques(arm.placement, q, h_base),
                            1e-6, f'{arm.name}: J^T h_e, h_e in {frame} axes')


def test_ur5_base_frame_is_rotated_half_a_turn():
    """The UR5's 'base' frame is fixed to the root but turned by pi: a wrench in it flips x, y."""
    model = DynamicsModel.from_robot_name('ur5')
    q = np.array([0.3, -1.1, 1.4, -0.6, 1.2, 0.2])
    h = np.array([1.0, 2.0, 3.0, 0.4, 0.5, 0.6])
    flipped = np.array([-1.0, -2.0, 3.0, -0.4, -0.5, 0.6])
    assert_allclose(model.compute(q, h_e=h, wrench_frame='base').h_e, flipped, 1e-9, 'h_e')
    assert_allclose(model.compute(q, h_e=h, wrench_frame='base').external,
                    model.compute(q, h_e=flipped).external, 1e-9, 'J^T h_e')


def test_wrench_frame_by_id():
    """A wrench frame may be given by its Pinocchio frame id."""
    arm = Arm('panda')
    q = arm.states[0][0]
    h = np.array([3.0, -1.0, 2.0, 0.3, -0.2, 0.1])
    fid = arm.model.frame_id('panda_link3')
    h_base = rotated(arm.rotation('panda_link3', q), h)
    assert_allclose(arm.model.compute(q, h_e=h, wrench_frame=fid).external,
                    virtual_work_torques(arm.placement, q, h_base), 1e-6, 'J^T h_e by id')


@pytest.mark.parametrize('frame', ['panda_link7', 'panda_hand_tcp'])
def test_end_effector_frame_option(frame):
    """end_effector_frame moves the point of application to that frame's origin."""
    model = DynamicsModel.from_robot_name('panda', end_effector_frame=frame)
    assert model.end_effector_frame == frame
    ref = reference_model('panda')
    placement = reference_placement(ref, frame)
    h_e = np.array([4.0, -3.0, 5.0, 0.5, 0.7, -0.2])
    for q, _, _ in random_states(ref, 2, seed=9):
        assert_allclose(model.compute(q, h_e=h_e).external,
                        virtual_work_torques(placement, q, h_e), 1e-6, f'J^T h_e at {frame}')
        assert_allclose(model.compute(q, h_e=h_e, wrench_frame=frame).h_e,
                        rotated(placement(q)[0], h_e), 1e-12, f'h_e in {frame} axes')


def test_no_wrench_means_no_jacobian():
    """Without h_e, external is zero and J is not computed."""
    arm = Arm('ur5')
    terms = arm.model.compute(arm.states[0][0], wrench_frame='base')
    assert terms.J is None
    assert_allclose(terms.external, np.zeros(6), 0.0, 'external')


# -- the sign, by physics -----------------------------------------------------------


@pytest.mark.parametrize('q', [(0.0, 0.0), (0.6, -1.1), (-0.4, 2.0), (2.2, 0.9)])
def test_pressing_down_on_a_table_needs_torques_towards_the_table(q):
    """The planar tip pushing down (-y) with F needs tau = -F [a1 c1 + a2 c12, a2 c12]."""
    model = DynamicsModel.from_urdf(planar_arm_urdf(), gravity=PLANAR_GRAVITY)
    F = 20.0
    a1, a2 = PLANAR['a1'], PLANAR['a2']
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    terms = model.compute(q, h_e=[0.0, -F, 0.0, 0.0, 0.0, 0.0])
    assert_allclose(terms.external, [-F * (a1 * c1 + a2 * c12), -F * a2 * c12], 1e-12,
                    'J^T h_e of a downward push')
    assert_allclose(terms.tau - terms.g, terms.external, 1e-12, 'tau - g at rest')
    if q == (0.0, 0.0):
        # Stretched out horizontally: both joints turn the tip down, towards the table.
        assert (terms.external < 0.0).all()


def test_moment_about_the_joint_axes_loads_every_joint_equally():
    """A moment M about z (the planar joints' common axis) needs tau = [M, M]."""
    model = DynamicsModel.from_urdf(planar_arm_urdf(), gravity=PLANAR_GRAVITY)
    for q in ([0.0, 0.0], [1.0, -2.0]):
        assert_allclose(model.compute(q, h_e=[0, 0, 0, 0, 0, 1.5]).external, [1.5, 1.5], 1e-12,
                        'J^T [0; M z]')
        assert_allclose(model.compute(q, h_e=[0, 0, 0, 1.5, -2.0, 0]).external, [0.0, 0.0],
                        1e-12, 'J^T [0; M in plane]')


def panda_urdf_with_payload(mass):
    """Return the Panda URDF with a point mass welded at the panda_hand origin."""
    with open(example_robot('panda')[1], encoding='utf-8') as stream:
        urdf = stream.read()
    payload = (f'<link name="payload"><inertial><mass value="{mass}"/>'
               '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>'
               '<joint name="payload_joint" type="fixed"><parent link="panda_hand"/>'
               '<child link="payload"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>')
    return urdf.replace('</robot>', payload + '</robot>')


def test_holding_a_payload_equals_pushing_it_up():
    """Holding a point mass m at the EE origin adds J^T h_e with h_e = -m g0, pushing it up."""
    mass = 2.5
    cases = [
        (DynamicsModel.from_urdf(planar_arm_urdf(), gravity=PLANAR_GRAVITY),
         DynamicsModel.from_urdf(planar_arm_urdf(payload=mass), gravity=PLANAR_GRAVITY),
         [(0.3, -0.8), (-1.0, 2.1)]),
        (DynamicsModel.from_robot_name('panda'),
         DynamicsModel.from_urdf(panda_urdf_with_payload(mass)),
         [(0.2, -0.5, 0.1, -2.0, 0.3, 1.6, 0.7), (-1.0, 0.6, 0.9, -1.1, -0.8, 2.4, -1.3)]),
    ]
    for bare, loaded, states in cases:
        assert loaded.end_effector_frame == bare.end_effector_frame
        h_e = np.concatenate([-mass * bare.gravity, np.zeros(3)])
        for q in states:
            assert_allclose(loaded.gravity_torques(q) - bare.gravity_torques(q),
                            bare.compute(q, h_e=h_e).external, 1e-9,
                            f'payload torques on {bare.end_effector_frame}')


# -- the helpers and the errors -----------------------------------------------------


def test_rotate_to_base_rotates_force_and_moment_alike():
    """rotate_to_base gives [R f; R mu]: a quarter turn about z maps x to y."""
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    h = np.array([1.0, 0.0, 2.0, 0.0, 3.0, 4.0])
    out = rotate_to_base(h, R)
    assert_allclose(out, [0.0, 1.0, 2.0, -3.0, 0.0, 4.0], 1e-15, 'rotated wrench')
    assert_allclose(h, [1.0, 0.0, 2.0, 0.0, 3.0, 4.0], 0.0, 'input left untouched')


def test_as_wrench_accepts_any_six_numbers():
    """as_wrench turns six numbers (ints, a list, a column) into a float vector."""
    assert_allclose(as_wrench([1, 2, 3, 4, 5, 6]), [1.0, 2.0, 3.0, 4.0, 5.0, 6.0], 0.0, 'list')
    assert as_wrench(np.arange(6).reshape(6, 1)).shape == (6,)


@pytest.mark.parametrize('size', [0, 3, 5, 7, 12])
def test_wrong_length_wrench_raises(size):
    """An h_e of other than 6 values raises DimensionError naming h_e and the length."""
    model = DynamicsModel.from_robot_name('ur5')
    with pytest.raises(DimensionError) as info:
        model.compute(np.zeros(6), h_e=np.ones(size))
    assert str(info.value) == f'h_e (external wrench [f; mu]): expected length 6, got {size}'


@pytest.mark.parametrize('index, label', [(0, 'force.x'), (2, 'force.z'), (4, 'torque.y')])
@pytest.mark.parametrize('bad', [np.nan, np.inf, -np.inf])
def test_non_finite_wrench_raises(index, label, bad):
    """NaN or Inf in h_e raises NonFiniteError naming the component."""
    model = DynamicsModel.from_robot_name('ur5')
    h_e = np.ones(6)
    h_e[index] = bad
    with pytest.raises(NonFiniteError) as info:
        model.compute(np.zeros(6), h_e=h_e)
    assert str(info.value) == (f'h_e (external wrench): non-finite value (NaN or Inf) '
                               f'at index {index} ({label})')


@pytest.mark.parametrize('frame', ['tool_flange', 'Panda_Link3', 10_000, -1])
def test_unknown_wrench_frame_raises(frame):
    """A wrench_frame that names no frame (or an id out of range) raises UnknownFrameError."""
    model = DynamicsModel.from_robot_name('panda')
    with pytest.raises(UnknownFrameError) as info:
        model.compute(np.zeros(7), h_e=np.ones(6), wrench_frame=frame)
    message = str(info.value)
    assert message.startswith(f"wrench frame: unknown frame '{frame}'"), message
    assert 'panda_link3' in message
