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

"""Tests of the robot's structure at load: massless links, mimic joints, branching trees.

B(q) of the chosen joints is checked against closed forms (rigid bodies about
one axis), mimic joints against a hand-written potential differentiated by
finite differences and against the example-robot-data Panda with both fingers
set, and branching robots' Jacobians against Pinocchio models built straight
from the URDF files.
"""

import numpy as np
import pinocchio as pin
import pytest

from checks import assert_allclose
from checks import example_robot
from checks import gradient
from checks import inertial
from checks import joint
from checks import link
from checks import PANDA_ARM
from checks import robot
from manip_dynamics import DynamicsModel
from manip_dynamics.core import robot_model
from manip_dynamics.core.checks import is_positive_definite
from manip_dynamics.core.errors import AmbiguousChainError
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import MimicJointError
from manip_dynamics.core.errors import SingularInertiaError

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
GOOD = inertial(1.5, '0.2 0 0', (0.01, 0.0, 0.0, 0.02, 0.0, 0.03))
B11 = 0.03 + 1.5 * 0.2 ** 2
"""B of joint 1 for link1 = GOOD alone: izz + m c^2 [kg·m^2]."""


def arm(second, kind='revolute', tool=False):
    """Two joints about z (or joint2 of ``kind``); link2's body is ``second``."""
    parts = [link('base'), link('link1', GOOD), link('link2', second),
             joint('joint1', 'base', 'link1'),
             joint('joint2', 'link1', 'link2', kind, xyz='0.5 0 0')]
    if tool:
        parts += [link('tool'), joint('tool_joint', 'link2', 'tool', 'fixed', axis=None)]
    return robot(*parts)


# -- massless links and a singular B (issue 13, item 2) --------------------------------


@pytest.mark.parametrize('urdf, joint_name, links', [
    (arm(''), 'joint2', ['link2']),
    (arm(inertial(0.0, inertia=(0,) * 6), tool=True), 'joint2', ['link2', 'tool']),
    (arm(inertial(0.0), 'prismatic'), 'joint2', ['link2']),
    (arm(inertial(2.0, '0 0 0', (0,) * 6)), 'joint2', []),
])
def test_joint_moving_no_inertia_is_refused(urdf, joint_name, links):
    """A chosen joint that moves no inertia makes B singular at every q: refused by name.

    Cases: a massless leaf, a massless leaf with a tool frame, a prismatic joint
    moving a body with rotational inertia but no mass, and a point mass on the axis.
    """
    with pytest.raises(SingularInertiaError) as info:
        DynamicsModel.from_urdf(urdf)
    message = str(info.value)
    assert message.startswith('cannot load robot model from robot_description: B(q) is '
                              f"singular at every q: joint '{joint_name}' "), message
    assert info.value.joints == [joint_name]
    assert info.value.links == links
    for name in links:
        assert f"'{name}'" in message, message
    assert f"set armature for '{joint_name}'" in message, message
    assert 'leave it out of joints' in message, message


def test_armature_or_locking_makes_the_massless_leaf_acceptable():
    """With armature on the massless joint, or with that joint locked, the model loads."""
    urdf = arm('')
    with_armature = DynamicsModel.from_urdf(urdf, armature=[0.0, 0.02])
    for q in ([0.0, 0.0], [0.7, -1.9]):
        assert_allclose(with_armature.inertia(q), [[B11, 0.0], [0.0, 0.02]], 1e-12,
                        'B with the massless link2 and armature 0.02 on joint2')
    locked = DynamicsModel.from_urdf(urdf, joints=['joint1'])
    assert_allclose(locked.inertia([0.4]), [[B11]], 1e-12, 'B with joint2 locked')
    assert locked.end_effector_frame == 'link2'


def test_rotational_inertia_without_mass_is_enough_for_a_revolute_joint():
    """A massless body with izz > 0 is a valid revolute load: B = [[B11 + izz, izz], [izz, izz]].
    """
    izz = 0.004
    model = DynamicsModel.from_urdf(arm(inertial(0.0, '0 0 0', (0.001, 0, 0, 0.001, 0, izz))))
    assert_allclose(model.inertia([0.3, 1.1]), [[B11 + izz, izz], [izz, izz]], 1e-12, 'B')


def test_massless_intermediate_link_is_accepted():
    """A massless link1 moved by joint1 together with a heavy link2 keeps B regular."""
    urdf = robot(link('base'), link('link1'), link('link2', GOOD),
                 joint('joint1', 'base', 'link1'), joint('joint2', 'link1', 'link2',
                                                         xyz='0.5 0 0'))
    model = DynamicsModel.from_urdf(urdf)
    q2 = 0.8
    # link2's CoM sits at distance r from joint1's axis: B11 = izz + m r^2.
    r2 = (0.5 + 0.2 * np.cos(q2)) ** 2 + (0.2 * np.sin(q2)) ** 2
    B = [[0.03 + 1.5 * r2, 0.03 + 1.5 * (0.04 + 0.1 * np.cos(q2))], [0.0, B11]]
    B[1][0] = B[0][1]
    assert_allclose(model.inertia([0.2, q2]), B, 1e-12, 'B with a massless link1')


def test_is_positive_definite():
    """B > 0 by Cholesky: true for the Panda's B, false for singular, indefinite or NaN."""
    panda = DynamicsModel.from_robot_name('panda')
    rng = np.random.default_rng(3)
    for _ in range(3):
        assert is_positive_definite(panda.inertia(rng.uniform(-2, 2, 7)))
    assert is_positive_definite(1e-6 * np.eye(3)), 'small but regular'
    assert is_positive_definite(np.array([[2.0]]))
    for B in (np.diag([1.0, 0.0]), np.array([[1.0, 2.0], [2.0, 1.0]]), np.diag([1.0, -1e-3]),
              np.array([[1.0, 1.0], [1.0, 1.0 + 1e-15]]), np.array([[1.0, np.nan], [np.nan, 1.0]]),
              np.zeros((2, 2))):
        assert not is_positive_definite(B), B


# -- mimic joints (issue 13, item 7) ------------------------------------------------


MIMIC = {'k': 0.5, 'o': 0.1, 'a1': 0.6, 'a2': 0.4, 'c': (0.3, 0.2, 0.15),
         'm': (2.0, 1.5, 0.8), 'I': (0.05, 0.03, 0.01), 'g': 9.81}


def mimic_arm():
    """Three joints about z; joint j2 mimics j1: q2 = 0.5 q1 + 0.1. Gravity along -y."""
    p = MIMIC
    bodies = [inertial(m, f'{c} 0 0', (0.01, 0, 0, 0.01, 0, i))
              for m, c, i in zip(p['m'], p['c'], p['I'])]
    return robot(link('base'), link('l1', bodies[0]), link('l2', bodies[1]),
                 link('l3', bodies[2]), joint('j0', 'base', 'l1'),
                 joint('j1', 'l1', 'l2', xyz=f"{p['a1']} 0 0"),
                 joint('j2', 'l2', 'l3', xyz=f"{p['a2']} 0 0",
                       extra=f'<mimic joint="j1" multiplier="{p["k"]}" offset="{p["o"]}"/>'))


def mimic_potential(q0, q1):
    """U(q0) of the mimic arm with j1 at q1 and j2 at k q1 + o, by hand [J]."""
    p = MIMIC
    q2 = p['k'] * q1 + p['o']
    (c1, c2, c3), (m1, m2, m3) = p['c'], p['m']
    y1 = c1 * np.sin(q0)
    y2 = p['a1'] * np.sin(q0) + c2 * np.sin(q0 + q1)
    y3 = p['a1'] * np.sin(q0) + p['a2'] * np.sin(q0 + q1) + c3 * np.sin(q0 + q1 + q2)
    return p['g'] * (m1 * y1 + m2 * y2 + m3 * y3)


def mimic_inertia(q1):
    """B of joint j0 with j1, j2 locked: every body turns rigidly about j0's axis [kg·m^2]."""
    p = MIMIC
    q2 = p['k'] * q1 + p['o']
    (c1, c2, c3), (m1, m2, m3) = p['c'], p['m']
    p2 = p['a1'] + c2 * np.exp(1j * q1)
    p3 = p['a1'] + p['a2'] * np.exp(1j * q1) + c3 * np.exp(1j * (q1 + q2))
    return sum(p['I']) + m1 * c1 ** 2 + m2 * abs(p2) ** 2 + m3 * abs(p3) ** 2


@pytest.mark.parametrize('locked', [None, 0.3, -1.2])
def test_mimic_joint_follows_its_locked_master(locked):
    """Master j1 locked (at 0 or a given q1): j2 sits at 0.5 q1 + 0.1, so g = dU/dq0."""
    options = {} if locked is None else {'locked_joint_positions': {'j1': locked}}
    model = DynamicsModel.from_urdf(mimic_arm(), joints=['j0'],
                                    gravity=(0.0, -MIMIC['g'], 0.0), **options)
    q1 = locked or 0.0
    for q0 in (0.0, 0.4, -2.0):
        g = gradient(lambda q: mimic_potential(q[0], q1), np.array([q0]))
        assert_allclose(model.gravity_torques([q0]), g, 1e-7, f'g at q0 = {q0}')
        assert_allclose(model.inertia([q0]), [[mimic_inertia(q1)]], 1e-12, f'B at q0 = {q0}')


def test_mimic_joint_of_a_chosen_joint_is_refused():
    """j2 cannot follow the moving j1: refused naming both joints and the relation."""
    for joints in (None, ['j0', 'j1']):
        with pytest.raises(MimicJointError) as info:
            DynamicsModel.from_urdf(mimic_arm(), joints=joints)
        message = str(info.value)
        assert message.startswith("joints: joint 'j2' mimics 'j1' (q_j2 = 0.5 * q_j1 + 0.1), "
                                  'which is in joints'), message
        assert "leave 'j1' out of joints" in message, message
        assert (info.value.mimic, info.value.master) == ('j2', 'j1')


def test_mimic_joint_as_a_coordinate_is_refused():
    """A mimic joint is not an independent coordinate: refused naming its master."""
    with pytest.raises(MimicJointError) as info:
        DynamicsModel.from_urdf(mimic_arm(), joints=['j0', 'j2'])
    assert str(info.value).startswith(
        "joints: joint 'j2' is a mimic joint (q_j2 = 0.5 * q_j1 + 0.1), not an independent "
        'coordinate'), str(info.value)
    assert "(it then follows 'j1')" in str(info.value)
    # With its master chosen too, leaving the mimic joint out would only meet the other
    # refusal: the advice says so.
    with pytest.raises(MimicJointError) as info:
        DynamicsModel.from_urdf(mimic_arm(), joints=['j0', 'j1', 'j2'])
    assert 'follows' not in str(info.value) and "'j1' too" in str(info.value), str(info.value)


def test_panda_fingers_open_together():
    """panda_finger_joint2 mimics joint1: locking joint1 at 0.04 opens both fingers."""
    full_model = example_robot('panda')[0]
    data = full_model.createData()
    q = np.array([0.5, -0.2, 0.3, -1.8, 0.9, 1.2, 2.1])
    q_full = np.concatenate([q, [0.04, 0.04]])
    B = pin.crba(full_model, data, q_full)[:7, :7]
    g = pin.computeGeneralizedGravity(full_model, data, q_full)[:7]
    given = [{'panda_finger_joint1': 0.04},
             {'panda_finger_joint1': 0.04, 'panda_finger_joint2': 0.04}]
    for locked in given:
        model = DynamicsModel.from_robot_name('panda', locked_joint_positions=locked)
        assert model.joint_names == PANDA_ARM
        assert_allclose(model.inertia(q), np.triu(B) + np.triu(B, 1).T, 1e-10, f'B {locked}')
        assert_allclose(model.gravity_torques(q), g, 1e-10, f'g {locked}')


def test_panda_mimic_finger_at_another_position_is_refused():
    """A locked position for the mimic finger that breaks the mimic relation is refused."""
    with pytest.raises(InvalidParameterError) as info:
        DynamicsModel.from_robot_name('panda', locked_joint_positions={
            'panda_finger_joint1': 0.04, 'panda_finger_joint2': 0.01})
    assert str(info.value).startswith(
        "locked_joint_positions.panda_finger_joint2: 'panda_finger_joint2' mimics "
        "'panda_finger_joint1': its position is 1 * 0.04 + 0 = 0.04"), str(info.value)


@pytest.mark.parametrize('extra, mimic', [('panda_finger_joint1', 'panda_finger_joint2'),
                                          ('panda_finger_joint2', 'panda_finger_joint2')])
def test_panda_with_a_finger_chosen_is_refused(extra, mimic):
    """Choosing a Panda finger joint names the mimic finger instead of locking it at 0."""
    with pytest.raises(MimicJointError, match=f"joint '{mimic}'"):
        DynamicsModel.from_robot_name('panda', joints=list(PANDA_ARM) + [extra])


# -- branching robots (issue 13, item 8) ---------------------------------------------


TIAGO_ARM = tuple(f'arm_{i}_joint' for i in range(1, 8))
BAXTER_LEFT = tuple(f'left_{j}' for j in ('s0', 's1', 'e0', 'e1', 'w0', 'w1', 'w2'))
BAXTER_RIGHT = tuple(j.replace('left', 'right') for j in BAXTER_LEFT)


def reference_jacobian(name, joints, frame, q):
    """The frame's Jacobian (base axes) on a Pinocchio model of the URDF file, others at 0."""
    full = pin.buildModelFromUrdf(robot_model.urdf_path_from_robot_name(name))
    locked = [i for i in range(1, full.njoints) if full.names[i] not in joints]
    model = pin.buildReducedModel(full, locked, pin.neutral(full))
    data = model.createData()
    q_model = np.zeros(model.nq)
    order = [model.getJointId(j) - 1 for j in joints]
    q_model[order] = q
    J = pin.computeFrameJacobian(model, data, q_model, model.getFrameId(frame), LWA)
    return J[:, order]


@pytest.mark.parametrize('name, joints, ee', [
    ('tiago', TIAGO_ARM, 'hand_palm_link'),
    ('tiago', ('torso_lift_joint',) + TIAGO_ARM, 'hand_palm_link'),
    ('tiago_no_hand', TIAGO_ARM, 'wrist_ft_tool_link'),
    ('baxter', BAXTER_LEFT, 'left_gripper_base_link'),
    ('baxter', BAXTER_RIGHT, 'right_gripper_base_link'),
    ('panda', PANDA_ARM[:4], 'panda_hand'),
])
def test_default_end_effector_is_the_tip_of_the_chosen_chain(name, joints, ee):
    """The default end effector ends the chain holding the joints; its J is not zero."""
    model = DynamicsModel.from_robot_name(name, joints=list(joints))
    assert model.end_effector_frame == ee
    q = np.random.default_rng(5).uniform(-1.0, 1.0, len(joints))
    if joints[0] == 'torso_lift_joint':
        q[0] = 0.1
    J = model.jacobian(q)
    assert_allclose(J, reference_jacobian(name, joints, ee, q), 1e-10, f'J of {ee}')
    assert np.linalg.matrix_rank(J[:, :min(6, len(joints))]) == min(6, len(joints))


@pytest.mark.parametrize('name, joints, frame', [
    ('tiago', TIAGO_ARM, 'base_link'),
    ('tiago', TIAGO_ARM, 'head_2_link'),
    ('baxter', BAXTER_LEFT, 'right_gripper_base_link'),
    ('panda', PANDA_ARM[3:], 'panda_link3'),
])
def test_end_effector_that_no_chosen_joint_moves_is_refused(name, joints, frame):
    """A frame whose Jacobian is zero for every chosen joint is refused as end effector."""
    with pytest.raises(InvalidParameterError) as info:
        DynamicsModel.from_robot_name(name, joints=list(joints), end_effector_frame=frame)
    message = str(info.value)
    assert message.startswith(f"end_effector_frame: frame '{frame}' moves with none of the "
                              f'joints {list(joints)}'), message
    assert message.endswith(f'; got {frame!r}'), message


def test_end_effector_moved_by_one_chosen_joint_is_accepted():
    """Panda joint 1 moves panda_link1: that frame is a valid end effector of joint 1 alone."""
    model = DynamicsModel.from_robot_name('panda', joints=['panda_joint1'],
                                          end_effector_frame='panda_link1')
    assert model.end_effector_frame == 'panda_link1'


@pytest.mark.parametrize('name, chains', [
    ('baxter', [['head_pan'], list(BAXTER_RIGHT), list(BAXTER_LEFT)]),
    ('tiago', [['wheel_right_joint'], ['torso_lift_joint'], list(TIAGO_ARM)]),
    ('tiago_no_hand', [['torso_lift_joint'], ['head_1_joint', 'head_2_joint'],
                       list(TIAGO_ARM)]),
])
def test_branching_robot_without_joints_lists_its_chains(name, chains):
    """Without joints, a branching robot's error lists its chains, not 'no movable joint'."""
    with pytest.raises(AmbiguousChainError) as info:
        DynamicsModel.from_robot_name(name)
    message = str(info.value)
    assert message.startswith(f"joints: robot_model '{name}' branches into several chains at "
                              'link '), message
    assert 'no movable joint' not in message
    found = [joints for joints, _, _ in info.value.chains]
    for joints in chains:
        assert joints in found, (joints, found)
        assert '[' + ', '.join(joints) + ']' in message, message


@pytest.mark.parametrize('first, second, tip', [
    (BAXTER_LEFT, BAXTER_RIGHT, 'right_gripper_base_link'),
    (BAXTER_RIGHT, BAXTER_LEFT, 'left_gripper_base_link'),
])
def test_two_arms_default_to_the_branch_listed_last(first, second, tip):
    """Joints of both Baxter arms: the default end effector ends the arm listed last."""
    model = DynamicsModel.from_robot_name('baxter', joints=list(first + second))
    assert model.end_effector_frame == tip
    q = np.random.default_rng(6).uniform(-1.0, 1.0, 14)
    J = model.jacobian(q)
    assert_allclose(J[:, :7], np.zeros((6, 7)), 0.0, 'the first arm does not move the tip')
    assert_allclose(J[:, 7:], reference_jacobian('baxter', second, tip, q[7:]), 1e-10, 'J')
    # Named, so that the node can say so (its columns are zero at every q).
    assert model.joints_not_moving_end_effector == tuple(first)
    assert DynamicsModel.from_robot_name(
        'baxter', joints=list(second)).joints_not_moving_end_effector == ()


def test_two_arms_with_an_end_effector_on_the_first():
    """end_effector_frame picks the other hand; its Jacobian has the first arm's columns."""
    joints = list(BAXTER_LEFT + BAXTER_RIGHT)
    model = DynamicsModel.from_robot_name('baxter', joints=joints,
                                          end_effector_frame='left_gripper_base_link')
    q = np.random.default_rng(7).uniform(-1.0, 1.0, 14)
    J = model.jacobian(q)
    assert_allclose(J[:, 7:], np.zeros((6, 7)), 0.0, 'the right arm does not move the left hand')
    assert model.joints_not_moving_end_effector == tuple(BAXTER_RIGHT)
    assert_allclose(J[:, :7], reference_jacobian('baxter', BAXTER_LEFT,
                                                 'left_gripper_base_link', q[:7]),
                    1e-10, 'left arm J')
