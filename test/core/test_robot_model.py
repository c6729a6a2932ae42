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

"""Tests of manip_dynamics.core.robot_model: loading, joint selection, locking, joint types.

A model with locked joints must equal the full model's sub-blocks at the
locked position; a shuffled joint list must permute every term; continuous
joints must behave like revolute ones at the same angle; prismatic joints
are checked against a cart-pendulum in closed form. The full models are
Pinocchio models loaded by example-robot-data, not by the package.
"""

import pathlib
import xml.etree.ElementTree as ElementTree

import numpy as np
import pinocchio as pin
import pytest

from checks import assert_allclose
from checks import example_robot
from checks import PANDA_ARM
from checks import planar_arm_urdf
from checks import PLANAR_GRAVITY
from checks import reference_model
from checks import UR5_ARM
from manip_dynamics import DynamicsModel
from manip_dynamics.core import robot_model
from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.errors import ModelLoadError
from manip_dynamics.core.errors import UnknownJointError
from manip_dynamics.core.errors import UnsupportedJointError

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
SO_ARM = ('shoulder_pan', 'shoulder_lift', 'elbow_flex', 'wrist_flex', 'wrist_roll', 'gripper')


def panda_urdf():
    """Return the Panda URDF text of example-robot-data."""
    return pathlib.Path(example_robot('panda')[1]).read_text(encoding='utf-8')


def pin_terms(ref, q, qd, qdd, frame):
    """Every term straight from Pinocchio on a reference model, joints in its own order."""
    data = ref.createData()
    zero = np.zeros(ref.nv)
    B = pin.crba(ref, data, q)
    return {
        'B': np.triu(B) + np.triu(B, 1).T,
        'C': pin.computeCoriolisMatrix(ref, data, q, qd).copy(),
        'g': pin.rnea(ref, data, q, zero, zero).copy(),
        'tau': pin.rnea(ref, data, q, qd, qdd).copy(),
        'kinetic': pin.computeKineticEnergy(ref, data, q, qd),
        'potential': pin.computePotentialEnergy(ref, data, q),
        'J': pin.computeFrameJacobian(ref, data, q, ref.getFrameId(frame), LWA).copy(),
    }


def assert_sub_blocks(terms, full, rows, label, potential=True):
    """Assert that a model's terms are the rows/columns ``rows`` of the full model's terms."""
    ix = np.ix_(rows, rows)
    assert_allclose(terms.B, full['B'][ix], 1e-10, f'{label}: B')
    assert_allclose(terms.C, full['C'][ix], 1e-10, f'{label}: C')
    assert_allclose(terms.g, full['g'][rows], 1e-10, f'{label}: g')
    assert_allclose(terms.tau - terms.external, full['tau'][rows], 1e-9, f'{label}: tau')
    assert_allclose(terms.kinetic, full['kinetic'], 1e-10, f'{label}: T')
    if potential:
        assert_allclose(terms.potential, full['potential'], 1e-10, f'{label}: U')
    if terms.J is not None:
        assert_allclose(terms.J, full['J'][:, rows], 1e-10, f'{label}: J')
        assert_allclose(terms.external, full['J'][:, rows].T @ terms.h_e, 1e-10,
                        f'{label}: J^T h_e')


# -- loading and the default arm chain ----------------------------------------------


@pytest.mark.parametrize('name, joints, ee, base', [
    ('panda', PANDA_ARM, 'panda_hand', 'panda_link0'),
    ('ur5', UR5_ARM, 'wrist_3_link', 'world'),
    ('double_pendulum', ('joint1', 'joint2'), 'link2', 'base_link'),
    ('ur10', UR5_ARM, 'wrist_3_link', 'world'),
    ('kinova', tuple(f'j2s6s200_joint_{i}' for i in range(1, 7)), 'j2s6s200_link_6', 'base'),
    ('xarm7', tuple(f'joint{i}' for i in range(1, 8)), 'link_eef', 'world'),
    ('z1', tuple(f'joint{i}' for i in range(1, 7)) + ('jointGripper',), 'gripperMover',
     'world'),
    ('so100', SO_ARM, 'jaw', 'base'),
    ('so101', SO_ARM, 'moving_jaw_so101_v1_link', 'base_link'),
])
def test_default_arm_chain_of_example_robots(name, joints, ee, base):
    """By default the coordinates are the arm joints, the tip link is the end-effector."""
    model = DynamicsModel.from_robot_name(name)
    assert model.joint_names == joints
    assert model.n == len(joints)
    assert model.end_effector_frame == ee
    assert model.base_frame == base
    assert model.source == f"robot_model '{name}'"
    assert ee in model.frame_names and base in model.frame_names


def gripper_arm_urdf():
    """The planar arm with a camera on link1 and a two-finger gripper (one mimic) at its tip."""
    extra = """
  <link name="camera"/>
  <joint name="camera_joint" type="fixed">
    <parent link="link1"/><child link="camera"/><origin xyz="0.2 0.05 0" rpy="0 0 1"/>
  </joint>
  <link name="left_finger"><inertial><mass value="0.1"/>
    <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>
  <link name="right_finger"><inertial><mass value="0.1"/>
    <inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>
  <joint name="left_finger_joint" type="prismatic">
    <parent link="tip"/><child link="left_finger"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/>
  </joint>
  <joint name="right_finger_joint" type="prismatic">
    <parent link="tip"/><child link="right_finger"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="10" velocity="0.1"/>
    <mimic joint="left_finger_joint"/>
  </joint>
</robot>"""
    return planar_arm_urdf().replace('</robot>', extra)


def test_default_arm_chain_stops_before_a_gripper():
    """The walk skips a fixed side branch (camera) and stops where the fingers branch off."""
    urdf = gripper_arm_urdf()
    assert robot_model.default_arm_chain(urdf) == (['joint1', 'joint2'], 'tip')
    model = DynamicsModel.from_urdf(urdf, gravity=PLANAR_GRAVITY)
    assert model.joint_names == ('joint1', 'joint2')
    assert model.end_effector_frame == 'tip'
    assert model.source == 'robot_description'


def test_every_loading_route_gives_the_same_model(tmp_path):
    """from_robot_name, from_urdf and from_urdf_file (str or Path) build the same dynamics."""
    text = panda_urdf()
    path = tmp_path / 'panda.urdf'
    path.write_text(text, encoding='utf-8')
    models = [DynamicsModel.from_robot_name('panda'), DynamicsModel.from_urdf(text),
              DynamicsModel.from_urdf_file(str(path)), DynamicsModel.from_urdf_file(path)]
    assert models[2].source == f"urdf file '{path}'"
    q = np.array([0.2, -0.6, 0.4, -2.1, 0.3, 1.7, -0.5])
    qd = np.linspace(-1.0, 1.0, 7)
    full = pin_terms(reference_model('panda'), q, qd, np.zeros(7), 'panda_hand')
    for model in models:
        assert model.joint_names == PANDA_ARM
        assert_sub_blocks(model.compute(q, qd), full, list(range(7)), model.source)


def test_example_robot_names_lists_loadable_robots():
    """The list of example-robot-data names holds the Panda, the UR5 and the pendulums."""
    names = robot_model.example_robot_names()
    for name in ('panda', 'ur5', 'double_pendulum', 'double_pendulum_continuous'):
        assert name in names


def test_position_limits_match_the_urdf():
    """position_limits are the URDF's <limit lower upper>, in joint order."""
    root = ElementTree.fromstring(panda_urdf())
    limits = {j.get('name'): (float(j.find('limit').get('lower')),
                              float(j.find('limit').get('upper')))
              for j in root.findall('joint') if j.find('limit') is not None}
    joints = ['panda_joint4', 'panda_joint1', 'panda_joint7']
    model = DynamicsModel.from_robot_name('panda', joints=joints)
    lower, upper = model.position_limits
    assert_allclose(lower, [limits[j][0] for j in joints], 1e-12, 'lower limits')
    assert_allclose(upper, [limits[j][1] for j in joints], 1e-12, 'upper limits')


def test_configuration_of_revolute_joints_is_q_in_urdf_order():
    """For revolute joints Pinocchio's configuration is q itself, put back in URDF order."""
    joints = ['panda_joint3', 'panda_joint1', 'panda_joint2']
    model = DynamicsModel.from_robot_name('panda', joints=joints)
    assert_allclose(model.configuration([0.3, 0.1, 0.2]), [0.1, 0.2, 0.3], 0.0, 'configuration')


# -- locked joints ------------------------------------------------------------------


def test_locked_arm_joint_equals_full_model_sub_blocks():
    """Panda joint 4 locked at -1.2: every term equals the full model's at q4 = -1.2, qd4 = 0."""
    joints = [j for j in PANDA_ARM if j != 'panda_joint4']
    model = DynamicsModel.from_robot_name(
        'panda', joints=joints, locked_joint_positions={'panda_joint4': -1.2})
    assert model.joint_names == tuple(joints)
    ref = reference_model('panda')
    rows = [0, 1, 2, 4, 5, 6]
    rng = np.random.default_rng(7)
    for _ in range(3):
        q, qd, qdd = rng.uniform(-1.5, 1.5, 6), rng.normal(0, 1, 6), rng.normal(0, 1, 6)
        q_full, qd_full, qdd_full = np.zeros(7), np.zeros(7), np.zeros(7)
        q_full[rows], qd_full[rows], qdd_full[rows] = q, qd, qdd
        q_full[3] = -1.2
        full = pin_terms(ref, q_full, qd_full, qdd_full, 'panda_hand')
        terms = model.compute(q, qd, qdd, h_e=rng.normal(0, 5, 6))
        assert_sub_blocks(terms, full, rows, 'panda_joint4 locked at -1.2')
    # The lock position matters: at the neutral 0 the model is a different one.
    neutral = DynamicsModel.from_robot_name('panda', joints=joints)
    assert np.abs(neutral.inertia(q) - model.inertia(q)).max() > 1e-3


def test_locked_base_joint_equals_full_model_up_to_constant_potential():
    """Panda joint 1 locked at 0.7: terms and rotated wrenches match; U shifts by a constant.

    Locking the joint next to the base welds link 1 to the base; its constant
    potential energy then leaves U, which is defined up to a constant anyway.
    """
    joints = list(PANDA_ARM[1:])
    model = DynamicsModel.from_robot_name(
        'panda', joints=joints, locked_joint_positions={'panda_joint1': 0.7})
    ref = reference_model('panda')
    rows = list(range(1, 7))
    rng = np.random.default_rng(8)
    offsets = []
    for _ in range(3):
        q, qd, qdd = rng.uniform(-1.5, 1.5, 6), rng.normal(0, 1, 6), rng.normal(0, 1, 6)
        q_full = np.concatenate([[0.7], q])
        full = pin_terms(ref, q_full, np.concatenate([[0.0], qd]),
                         np.concatenate([[0.0], qdd]), 'panda_hand')
        data = ref.createData()
        pin.framesForwardKinematics(ref, data, q_full)
        for frame in ('panda_link1', 'panda_link2', 'panda_link0'):
            h = rng.normal(0, 5, 6)
            R = data.oMf[ref.getFrameId(frame)].rotation
            terms = model.compute(q, qd, qdd, h_e=h, wrench_frame=frame)
            assert_allclose(terms.h_e, np.concatenate([R @ h[:3], R @ h[3:]]), 1e-12,
                            f'h_e given in {frame} axes')
            assert_sub_blocks(terms, full, rows, 'panda_joint1 locked', potential=False)
        offsets.append(terms.potential - full['potential'])
    assert_allclose(offsets, [offsets[0]] * 3, 1e-9, 'U offset is constant')


def test_locked_fingers_open():
    """Fingers locked open change the hand's inertia as the 9-joint model says.

    panda_finger_joint2 mimics panda_finger_joint1, so both fingers open.
    """
    full_model = example_robot('panda')[0]
    model = DynamicsModel.from_robot_name(
        'panda', locked_joint_positions={'panda_finger_joint1': 0.04})
    q = np.array([0.5, -0.2, 0.3, -1.8, 0.9, 1.2, 2.1])
    qd = np.linspace(1.0, -1.0, 7)
    full = pin_terms(full_model, np.concatenate([q, [0.04, 0.04]]),
                     np.concatenate([qd, [0.0, 0.0]]), np.zeros(9), 'panda_hand')
    assert_sub_blocks(model.compute(q, qd), full, list(range(7)), 'fingers open')
    closed = DynamicsModel.from_robot_name('panda')
    assert np.abs(closed.inertia(q) - model.inertia(q)).max() > 1e-5


def test_shuffled_and_locked_joints():
    """Joints chosen out of URDF order, two locked: terms are the permuted sub-blocks."""
    joints = ['panda_joint6', 'panda_joint2', 'panda_joint1', 'panda_joint7', 'panda_joint3']
    locked = {'panda_joint4': -2.0, 'panda_joint5': 0.8}
    model = DynamicsModel.from_robot_name('panda', joints=joints, locked_joint_positions=locked)
    rows = [PANDA_ARM.index(j) for j in joints]
    q = np.array([1.1, -0.4, 0.6, -0.9, 0.25])
    qd = np.array([0.3, -1.2, 0.8, 0.1, -0.6])
    qdd = np.array([1.0, 0.5, -0.5, 2.0, -1.0])
    q_full, qd_full, qdd_full = np.zeros(7), np.zeros(7), np.zeros(7)
    q_full[rows], qd_full[rows], qdd_full[rows] = q, qd, qdd
    q_full[3], q_full[4] = -2.0, 0.8
    full = pin_terms(reference_model('panda'), q_full, qd_full, qdd_full, 'panda_hand')
    terms = model.compute(q, qd, qdd, h_e=[1.0, -2.0, 3.0, -0.3, 0.2, 0.1])
    assert_sub_blocks(terms, full, rows, 'shuffled and locked')


# -- shuffled joint lists -----------------------------------------------------------


@pytest.mark.parametrize('name, order', [
    ('panda', [4, 0, 6, 2, 5, 1, 3]),
    ('ur5', [5, 4, 3, 2, 1, 0]),
])
def test_shuffled_joints_permute_every_term(name, order):
    """joint_names in any order: vectors and matrices permute, armature follows its joint."""
    urdf_joints = PANDA_ARM if name == 'panda' else UR5_ARM
    ee = 'panda_hand' if name == 'panda' else 'wrist_3_link'
    joints = [urdf_joints[i] for i in order]
    n = len(joints)
    armature = np.linspace(0.1, 0.7, n)
    model = DynamicsModel.from_robot_name(name, joints=joints, armature=armature)
    assert model.joint_names == tuple(joints)
    assert_allclose(model.armature, armature, 0.0, 'armature in joint_names order')
    ref = reference_model(name)
    ref.armature = np.zeros(n)
    ref.armature[order] = armature
    lower, upper = model.position_limits
    assert_allclose(lower, ref.lowerPositionLimit[order], 0.0, 'lower limits')
    assert_allclose(upper, ref.upperPositionLimit[order], 0.0, 'upper limits')
    rng = np.random.default_rng(12)
    for _ in range(3):
        q, qd, qdd = rng.uniform(-2, 2, n), rng.normal(0, 1, n), rng.normal(0, 1, n)
        q_ref, qd_ref, qdd_ref = np.zeros(n), np.zeros(n), np.zeros(n)
        q_ref[order], qd_ref[order], qdd_ref[order] = q, qd, qdd
        full = pin_terms(ref, q_ref, qd_ref, qdd_ref, ee)
        terms = model.compute(q, qd, qdd, h_e=rng.normal(0, 5, 6))
        assert_sub_blocks(terms, full, order, f'{name} shuffled')
        assert_allclose(model.configuration(q), q_ref, 0.0, 'configuration in URDF order')
        assert_allclose(model.jacobian(q, ee), full['J'][:, order], 1e-10, 'jacobian()')


# -- continuous joints --------------------------------------------------------------


@pytest.mark.parametrize('joints', [None, ['joint2', 'joint1']])
def test_continuous_joints_behave_like_revolute_at_the_same_angle(joints):
    """double_pendulum_continuous and double_pendulum agree at the same angles, beyond pi too."""
    continuous = DynamicsModel.from_robot_name('double_pendulum_continuous', joints=joints)
    revolute = DynamicsModel.from_robot_name('double_pendulum', joints=joints)
    assert continuous.joint_names == revolute.joint_names
    lower, upper = continuous.position_limits
    assert np.all(lower == -np.inf) and np.all(upper == np.inf)
    h_e = np.array([0.5, -1.0, 2.0, 0.1, 0.05, -0.2])
    for q, qd, qdd in (([0.3, -0.8], [1.0, 2.0], [0.5, -0.5]),
                       ([3.9, -4.4], [-1.5, 0.7], [1.0, 2.0]),
                       ([-7.0, 10.0], [0.2, -0.1], [0.0, 3.0])):
        a = continuous.compute(q, qd, qdd, h_e=h_e)
        b = revolute.compute(q, qd, qdd, h_e=h_e)
        for name in ('B', 'C', 'g', 'coriolis', 'tau', 'kinetic', 'potential', 'J',
                     'external'):
            assert_allclose(getattr(a, name), getattr(b, name), 1e-10, f'continuous {name}')
        assert_allclose(a.q, q, 0.0, 'q kept as angles')


def test_continuous_configuration_is_cos_sin():
    """A continuous joint's angle becomes Pinocchio's (cos, sin) pair, in URDF order."""
    model = DynamicsModel.from_robot_name('double_pendulum_continuous',
                                          joints=['joint2', 'joint1'])
    assert_allclose(model.configuration([2.0, -0.5]),
                    [np.cos(-0.5), np.sin(-0.5), np.cos(2.0), np.sin(2.0)], 1e-15,
                    'configuration')


def test_locked_continuous_joint():
    """A continuous joint locked at an angle equals the revolute model's sub-block there."""
    locked = DynamicsModel.from_robot_name('double_pendulum_continuous', joints=['joint2'],
                                           locked_joint_positions={'joint1': 2.5})
    ref = example_robot('double_pendulum')[0]
    for q2, qd2 in ((0.4, 1.0), (-2.0, -0.5)):
        full = pin_terms(ref, np.array([2.5, q2]), np.array([0.0, qd2]), np.zeros(2), 'link2')
        assert_sub_blocks(locked.compute([q2], [qd2]), full, [1], 'joint1 locked at 2.5',
                          potential=False)


# -- a prismatic joint: a cart with a pendulum, in closed form -----------------------


CART = {'m0': 4.0, 'm': 1.3, 'l': 0.35, 'L': 0.6, 'I': 0.02}


def cart_pendulum_urdf():
    """A cart sliding along x (prismatic) carrying a pendulum hinged about z."""
    c = CART
    return f"""<?xml version="1.0"?>
<robot name="cart_pendulum">
  <link name="rail"/>
  <link name="cart">
    <inertial>
      <origin xyz="0.05 0.02 0.1" rpy="0 0 0"/>
      <mass value="{c['m0']}"/>
      <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.15"/>
    </inertial>
  </link>
  <link name="pole">
    <inertial>
      <origin xyz="{c['l']} 0 0" rpy="0 0 0"/>
      <mass value="{c['m']}"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.021" iyz="0" izz="{c['I']}"/>
    </inertial>
  </link>
  <link name="pole_tip"/>
  <joint name="slider" type="prismatic">
    <parent link="rail"/>
    <child link="cart"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="1.2" effort="50" velocity="2"/>
  </joint>
  <joint name="hinge" type="revolute">
    <parent link="cart"/>
    <child link="pole"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="5" velocity="5"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="pole"/>
    <child link="pole_tip"/>
    <origin xyz="{c['L']} 0 0" rpy="0 0 0"/>
  </joint>
</robot>
"""


@pytest.mark.parametrize('x, theta, xd, thetad', [
    (0.0, 0.0, 0.0, 0.0), (0.3, 0.7, 1.2, -2.0), (-0.5, -2.4, -0.4, 1.1), (1.0, 1.6, 2.0, 3.0)])
def test_prismatic_joint_cart_pendulum_closed_form(x, theta, xd, thetad):
    """B, C, g, U, T and J^T h_e of a prismatic + revolute chain equal the closed form."""
    gx, gy = -2.0, -9.81
    model = DynamicsModel.from_urdf(cart_pendulum_urdf(), gravity=(gx, gy, 0.0))
    assert model.joint_names == ('slider', 'hinge')
    assert model.end_effector_frame == 'pole_tip'
    lower, upper = model.position_limits
    assert_allclose(lower, [-0.8, -3.0], 0.0, 'lower limits')
    assert_allclose(upper, [1.2, 3.0], 0.0, 'upper limits')
    m0, m, l, L, inertia = (CART[k] for k in ('m0', 'm', 'l', 'L', 'I'))
    c, s = np.cos(theta), np.sin(theta)
    q, qd, qdd = np.array([x, theta]), np.array([xd, thetad]), np.array([0.7, -1.3])
    B = np.array([[m0 + m, -m * l * s], [-m * l * s, inertia + m * l**2]])
    C = np.array([[0.0, -m * l * c * thetad], [0.0, 0.0]])
    g = np.array([-(m0 + m) * gx, m * l * (gx * s - gy * c)])
    # The cart's CoM sits at (x + 0.05, 0.02, 0.1) and the pole's at (x + l c, l s, 0).
    U = -m0 * (gx * (x + 0.05) + gy * 0.02) - m * (gx * (x + l * c) + gy * l * s)
    h_e = np.array([5.0, -3.0, 1.0, 0.2, -0.4, 0.8])
    J = np.array([[1.0, -L * s], [0.0, L * c], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],
                  [0.0, 1.0]])
    terms = model.compute(q, qd, qdd, h_e=h_e)
    assert_allclose(terms.B, B, 1e-12, 'B')
    assert_allclose(terms.C, C, 1e-12, 'C')
    assert_allclose(terms.g, g, 1e-12, 'g')
    assert_allclose(terms.potential, U, 1e-12, 'U')
    assert_allclose(terms.kinetic, 0.5 * qd @ B @ qd, 1e-12, 'T')
    assert_allclose(terms.J, J, 1e-12, 'J')
    assert_allclose(terms.external, [5.0, -L * s * 5.0 - L * c * 3.0 + 0.8], 1e-12, 'J^T h_e')
    assert_allclose(terms.tau, B @ qdd + C @ qd + g + J.T @ h_e, 1e-12, 'tau')
    R, p = model.frame_placement(q, 'cart')
    assert_allclose(p, [x, 0.0, 0.0], 1e-15, 'the cart translates along x')
    assert_allclose(R, np.eye(3), 1e-15, 'without turning')


# -- errors -------------------------------------------------------------------------


def test_unknown_joint_raises():
    """A joint name the URDF does not have raises UnknownJointError naming it."""
    with pytest.raises(UnknownJointError) as info:
        DynamicsModel.from_robot_name('panda', joints=['panda_joint1', 'panda_joint9'])
    message = str(info.value)
    assert message.startswith("joints: unknown joint 'panda_joint9'; known: ["), message
    assert 'panda_joint7' in message


def test_fixed_joint_is_not_a_coordinate():
    """A fixed joint cannot be a coordinate: it is refused by name."""
    with pytest.raises(UnknownJointError, match="unknown joint 'panda_hand_joint'"):
        DynamicsModel.from_robot_name('panda', joints=['panda_joint1', 'panda_hand_joint'])


def test_duplicate_joints_raise():
    """A joint listed twice raises InvalidParameterError naming the repeated joint."""
    with pytest.raises(InvalidParameterError) as info:
        DynamicsModel.from_robot_name('ur5', joints=['elbow_joint', 'wrist_1_joint',
                                                     'elbow_joint'])
    assert str(info.value).startswith("joints: names must be unique (['elbow_joint'] repeat)")


def test_floating_joint_is_unsupported():
    """A multi-DoF (floating) joint as a coordinate raises UnsupportedJointError naming it."""
    urdf = ('<robot name="r"><link name="a"/><link name="b"><inertial><mass value="1"/>'
            '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>'
            '<joint name="drift" type="floating"><parent link="a"/><child link="b"/></joint>'
            '</robot>')
    with pytest.raises(UnsupportedJointError, match="joint 'drift' of type JointModelFreeFlyer"):
        DynamicsModel.from_urdf(urdf, joints=['drift'])
    with pytest.raises(InvalidParameterError, match='has no movable joint'):
        DynamicsModel.from_urdf(urdf)


@pytest.mark.parametrize('locked, error, expected', [
    ({'panda_joint10': 0.1}, UnknownJointError,
     "locked_joint_positions: unknown joint 'panda_joint10'"),
    ({'panda_joint2': 0.1}, InvalidParameterError,
     'locked_joint_positions.panda_joint2: a joint listed in joints cannot also be locked'),
    ({'panda_finger_joint1': float('nan')}, InvalidParameterError,
     'locked_joint_positions.panda_finger_joint1: must be a finite number'),
    ({'panda_finger_joint1': 'open'}, InvalidParameterError,
     'locked_joint_positions.panda_finger_joint1: must be a finite number'),
])
def test_invalid_locked_joint_positions_raise(locked, error, expected):
    """Locking an unknown joint, a coordinate, or at a non-finite position is refused."""
    with pytest.raises(error) as info:
        DynamicsModel.from_robot_name('panda', locked_joint_positions=locked)
    assert str(info.value).startswith(expected), str(info.value)


@pytest.mark.parametrize('urdf, reason', [
    ('this is <not xml', 'not valid XML'),
    ('<html><body/></html>', 'root element is <html>, expected <robot>'),
    ('<?xml version="1.0"?><sdf version="1.6"><model name="m"/></sdf>',
     'root element is <sdf>, expected <robot>'),
    ('   ', 'empty URDF'),
    ('<robot name="r"/>', 'URDF has no <link>'),
    ('<robot name="r"><link name="a"/><link name="b"/></robot>',
     "one root link (a link that is no joint's child), found 2 root links 'a', 'b'"),
    ('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
     '<parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint></robot>',
     "joint 'j': a revolute joint needs <limit lower upper effort velocity>"),
])
def test_urdf_that_does_not_parse_raises(urdf, reason):
    """Garbage, non-robot XML and broken URDFs raise ModelLoadError saying why."""
    with pytest.raises(ModelLoadError) as info:
        DynamicsModel.from_urdf(urdf)
    message = str(info.value)
    assert message.startswith('cannot load robot model from robot_description: '), message
    assert reason in message


def test_missing_urdf_file_raises(tmp_path):
    """A path that is no file (missing, or a directory) raises ModelLoadError naming it."""
    for path, reason in ((tmp_path / 'missing.urdf', 'no such file'),
                         (tmp_path, 'is a directory, not a URDF file')):
        with pytest.raises(ModelLoadError) as info:
            DynamicsModel.from_urdf_file(path)
        assert str(info.value) == f"cannot load robot model from urdf file '{path}': {reason}"


def test_unknown_example_robot_raises():
    """An unknown example-robot-data name raises ModelLoadError naming it and the known ones."""
    with pytest.raises(ModelLoadError) as info:
        DynamicsModel.from_robot_name('panda_mk2')
    message = str(info.value)
    assert message.startswith("cannot load robot model from robot_model 'panda_mk2': "), message
    assert 'unknown example-robot-data robot' in message
    assert 'ur5' in message
