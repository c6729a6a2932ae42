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

"""Shared checks for the tests: readable comparisons, finite differences, reference robots.

Everything here is built without manip_dynamics, so that a test comparing the
package with these routines compares two independent routes: Pinocchio models
loaded straight from example-robot-data, the seed's formulas written out by
hand, and central finite differences.
"""

import functools

import example_robot_data
import numpy as np
import pinocchio as pin

EPS = 1e-6
"""Step of the central finite differences [rad or m]."""

PANDA_ARM = tuple(f'panda_joint{i}' for i in range(1, 8))
PANDA_FINGERS = ('panda_finger_joint1', 'panda_finger_joint2')
UR5_ARM = ('shoulder_pan_joint', 'shoulder_lift_joint', 'elbow_joint',
           'wrist_1_joint', 'wrist_2_joint', 'wrist_3_joint')

PLANAR = {
    'a1': 0.7,   # link lengths [m]
    'a2': 0.5,
    'l1': 0.3,   # distance of each CoM from its joint axis [m]
    'l2': 0.22,
    'm1': 3.2,   # masses [kg]
    'm2': 1.9,
    'I1': 0.11,  # inertias about z at the CoM [kg·m^2]
    'I2': 0.045,
    'g': 9.81,   # gravity along -y of the base [m/s^2]
}
"""Parameters of the two-link planar arm (Siciliano et al., Sec. 7.3.2)."""

PLANAR_GRAVITY = (0.0, -PLANAR['g'], 0.0)
"""Gravity of the planar arm: in the plane of motion, along -y of the base [m/s^2]."""


def assert_allclose(actual, expected, atol=1e-9, msg=''):
    """Assert that two arrays have the same shape and agree entry by entry within atol.

    Args:
        actual: The value under test.
        expected: The value from an independent route.
        atol: Largest allowed absolute difference.
        msg: What is being compared, shown first on failure.

    Raises:
        AssertionError: naming the worst entry, both values and the two arrays.
    """
    a = np.asarray(actual, dtype=float)
    b = np.asarray(expected, dtype=float)
    label = f'{msg}: ' if msg else ''
    if a.shape != b.shape:
        raise AssertionError(f'{label}shape {a.shape} differs from expected {b.shape}')
    if a.size == 0:
        return
    err = np.atleast_1d(np.abs(a - b))
    err[np.isnan(err)] = np.inf
    a, b = np.broadcast_to(a, err.shape), np.broadcast_to(b, err.shape)
    worst = np.unravel_index(int(np.argmax(err)), err.shape)
    if err[worst] > atol:
        with np.printoptions(precision=6, suppress=True, linewidth=99):
            raise AssertionError(
                f'{label}max |actual - expected| = {err[worst]:.3e} > atol = {atol:.1e} '
                f'at index {tuple(int(i) for i in worst)} '
                f'(actual {float(a[worst])!r}, expected {float(b[worst])!r})\n'
                f'actual =\n{a}\nexpected =\n{b}')


def partial_derivative(f, x, i, eps=EPS):
    """Return the central difference (f(x + eps e_i) - f(x - eps e_i)) / (2 eps)."""
    x = np.asarray(x, dtype=float)
    step = np.zeros_like(x)
    step[i] = eps
    return (np.asarray(f(x + step)) - np.asarray(f(x - step))) / (2.0 * eps)


def gradient(f, x, eps=EPS):
    """Return the central-difference gradient of a scalar function f at x."""
    return np.array([partial_derivative(f, x, i, eps) for i in range(len(x))])


def rotation_log(R):
    """Return the rotation vector (axis times angle) of a rotation matrix.

    Accurate for angles away from pi, which is all the finite differences need.
    """
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = np.linalg.norm(w)
    c = 0.5 * (np.trace(R) - 1.0)
    angle = np.arctan2(s, c)
    if s < 1e-12:
        return w
    return w * (angle / s)


def virtual_work_torques(placement, q, h_e, eps=EPS):
    """Joint torques balancing a wrench at a frame origin, by the principle of virtual work.

    For h_e = [f; mu] in base axes acting at the frame origin p(q) with
    orientation R(q): tau_i = f . dp/dq_i + mu . omega_i, with omega_i =
    R log(R^T R(q + eps e_i)) / eps (central differences here).

    Args:
        placement: Function q -> (R, p) of the frame in the base frame.
        q: Joint positions.
        h_e: Wrench [f; mu] in base axes [N, N·m].
        eps: Finite-difference step.

    Returns:
        tau [N·m], one entry per joint.
    """
    q = np.asarray(q, dtype=float)
    h_e = np.asarray(h_e, dtype=float)
    R, _ = placement(q)
    tau = np.empty(len(q))
    for i in range(len(q)):
        step = np.zeros(len(q))
        step[i] = eps
        R_plus, p_plus = placement(q + step)
        R_minus, p_minus = placement(q - step)
        dp = (p_plus - p_minus) / (2.0 * eps)
        omega = R @ (rotation_log(R.T @ R_plus) - rotation_log(R.T @ R_minus)) / (2.0 * eps)
        tau[i] = h_e[:3] @ dp + h_e[3:] @ omega
    return tau


@functools.lru_cache(maxsize=None)
def example_robot(name):
    """Return (Pinocchio model, URDF path) of an example-robot-data robot, loaded by it.

    Cached: example-robot-data also loads the meshes, which takes a while.
    """
    robot = example_robot_data.load(name)
    return robot.model, robot.urdf


def reference_model(name):
    """Return a Pinocchio model of an example-robot-data robot, built without manip_dynamics.

    The Panda's two finger joints are locked at 0, leaving the 7 arm joints.
    """
    model = example_robot(name)[0].copy()
    if name == 'panda':
        locked = [model.getJointId(j) for j in PANDA_FINGERS]
        model = pin.buildReducedModel(model, locked, pin.neutral(model))
    return model


def reference_placement(model, frame):
    """Return a function q -> (R, p) giving a frame's placement in a Pinocchio model."""
    data = model.createData()
    fid = model.getFrameId(frame)

    def placement(q):
        pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
        return data.oMf[fid].rotation.copy(), data.oMf[fid].translation.copy()

    return placement


def planar_arm_urdf(payload=0.0):
    """URDF of the two-link planar arm of :data:`PLANAR`, rotating about z.

    Args:
        payload: Point mass [kg] welded at the tip (frame ``tip``); 0 for none.

    The links carry non-zero Ixx, Iyy and cross terms: they must not enter the
    planar dynamics, which only sees Izz about the CoM.
    """
    p = PLANAR
    tip_inertial = ''
    if payload:
        tip_inertial = (f'<inertial><mass value="{payload}"/>'
                        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'
                        '</inertial>')
    return f"""<?xml version="1.0"?>
<robot name="planar_two_link">
  <link name="base"/>
  <link name="link1">
    <inertial>
      <origin xyz="{p['l1']} 0 0" rpy="0 0 0"/>
      <mass value="{p['m1']}"/>
      <inertia ixx="0.021" ixy="0.001" ixz="0.003" iyy="0.13" iyz="-0.002" izz="{p['I1']}"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="{p['l2']} 0 0" rpy="0 0 0"/>
      <mass value="{p['m2']}"/>
      <inertia ixx="0.013" ixy="-0.002" ixz="0.001" iyy="0.05" iyz="0.004" izz="{p['I2']}"/>
    </inertial>
  </link>
  <link name="tip">{tip_inertial}</link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="100" velocity="5"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="{p['a1']} 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" effort="100" velocity="5"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/>
    <child link="tip"/>
    <origin xyz="{p['a2']} 0 0" rpy="0 0 0"/>
  </joint>
</robot>
"""


# -- small URDFs written element by element: the loading tests break exactly the link
# or joint they need (a negative mass, a zero axis, an undeclared parent).


def inertial(mass=1.5, com='0.2 0 0', inertia=(0.01, 0.0, 0.0, 0.02, 0.0, 0.03)):
    """Return an <inertial> element (mass [kg], CoM [m], ixx ixy ixz iyy iyz izz [kg·m^2])."""
    keys = ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz')
    entries = ' '.join(f'{k}="{v}"' for k, v in zip(keys, inertia))
    return (f'<inertial><origin xyz="{com}" rpy="0 0 0"/><mass value="{mass}"/>'
            f'<inertia {entries}/></inertial>')


def link(name, body=''):
    """Return a <link> element holding ``body`` (e.g. an :func:`inertial`; '' for massless)."""
    return f'<link name="{name}">{body}</link>'


def joint(name, parent, child, kind='revolute', axis='0 0 1', xyz='0 0 0', extra=''):
    """Return a <joint> element; revolute and prismatic joints get a +-3 limit."""
    limit = ''
    if kind in ('revolute', 'prismatic'):
        limit = '<limit lower="-3" upper="3" effort="10" velocity="2"/>'
    axis_element = f'<axis xyz="{axis}"/>' if axis is not None else ''
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="0 0 0"/>{axis_element}'
            f'{limit}{extra}</joint>')


def robot(*elements, name='test_robot'):
    """Return a URDF text made of the given elements."""
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n' + '\n'.join(elements) + \
        '\n</robot>\n'


def chain(n, kind='revolute', tail_fixed=0):
    """Return a serial chain of ``n`` joints ``j1..jn`` (links l0..ln), then fixed frames.

    Args:
        n: Number of joints of type ``kind``.
        kind: Their URDF type.
        tail_fixed: Number of fixed joints (``f1``...) appended after the chain.
    """
    parts = [link('l0')]
    for i in range(1, n + 1):
        parts.append(link(f'l{i}', inertial(1.0, '0.05 0 0', (0.01, 0, 0, 0.01, 0, 0.01))))
        parts.append(joint(f'j{i}', f'l{i - 1}', f'l{i}', kind, xyz='0.1 0 0'))
    for i in range(1, tail_fixed + 1):
        parent = f'l{n}' if i == 1 else f't{i - 1}'
        parts.append(link(f't{i}'))
        parts.append(joint(f'f{i}', parent, f't{i}', 'fixed', axis=None, xyz='0.01 0 0'))
    return robot(*parts, name='chain')


def random_states(model, count, seed):
    """Draw (q, qd, qdd) states inside a Pinocchio model's position limits (clipped to +-2.5).

    Returns:
        A list of ``count`` tuples of arrays of length model.nv.
    """
    rng = np.random.default_rng(seed)
    lower = np.maximum(model.lowerPositionLimit, -2.5)
    upper = np.minimum(model.upperPositionLimit, 2.5)
    return [(rng.uniform(lower, upper), rng.normal(0.0, 1.5, model.nv),
             rng.normal(0.0, 2.0, model.nv)) for _ in range(count)]


def welded_urdf(urdf, parent, mass, com, inertia):
    """Return the URDF with a payload link welded to ``parent``."""
    ixx, ixy, ixz, iyy, iyz, izz = inertia
    link = (f'<link name="payload"><inertial><origin xyz="{com[0]} {com[1]} {com[2]}" '
            f'rpy="0 0 0"/><mass value="{mass}"/><inertia ixx="{ixx}" ixy="{ixy}" '
            f'ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/></inertial></link>'
            f'<joint name="payload_joint" type="fixed"><parent link="{parent}"/>'
            '<child link="payload"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>')
    return urdf.replace('</robot>', link + '</robot>')


def reference_model_from_urdf(urdf, joints):
    """Return a Pinocchio model of URDF text with only ``joints`` movable, without manip_dynamics.

    Every other joint is locked at its neutral position.
    """
    model = pin.buildModelFromXML(urdf)
    locked = [model.getJointId(name) for name in model.names[1:] if name not in joints]
    if locked:
        model = pin.buildReducedModel(model, locked, pin.neutral(model))
    return model


def welded_torques(urdf, joints, ee, mass, q):
    """Gravity torques of the URDF with a point mass welded at ee, by Pinocchio alone."""
    reference = reference_model_from_urdf(welded_urdf(urdf, ee, mass, (0, 0, 0), (0,) * 6),
                                          joints)
    return pin.computeGeneralizedGravity(reference, reference.createData(), q)


def bisected_capacity(urdf, joints, ee, limits, q):
    """Return the largest welded point mass whose gravity torques stay within the limits."""
    def holds(mass):
        return bool(np.all(np.abs(welded_torques(urdf, joints, ee, mass, q)) <= limits))

    if not holds(0.0):
        return 0.0
    low, high = 0.0, 1.0
    while holds(high):
        low, high = high, 2.0 * high
        assert high < 1e6, 'no limit reached'
    for _ in range(60):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if holds(middle) else (low, middle)
    return low
