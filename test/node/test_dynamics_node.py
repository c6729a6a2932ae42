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


"""The outputs of a real dynamics_node over real DDS, against the core.

One Panda node serves the module: every always-published output's values, joint names,
stamps and layouts, matched by joint name whatever the order and extra joints; the
wrench in three frames and the reference acceleration; rejected samples; runtime
parameters through the parameter services; huge values and every optional output
crossing DDS; the latched ~/payload for a late subscriber. Two more nodes serve
side by side in namespaces. Expected values come from the core (:class:`DynamicsModel`,
itself checked against the seed's identities in test_dynamics.py) and, for the wrench
term, from Pinocchio's Jacobian directly, so that a wrong sign, frame, joint order or
layout in the node fails here. (The node's logic in-process: test_inputs.py and the
others; start-up errors: test_start_up.py; signals: test_clean_stop.py.)
"""

import math

from geometry_msgs.msg import InertiaStamped
from geometry_msgs.msg import WrenchStamped
import numpy as np
import pinocchio as pin
import pytest
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from manip_dynamics import DynamicsModel
from manip_dynamics import Friction
from manip_dynamics.node.interface import OUTPUTS
from ros_harness import joint_state
from ros_harness import matrix
from ros_harness import Session
from ros_harness import wrench

PANDA = [f'panda_joint{i}' for i in range(1, 8)]
VISCOUS = [0.5, 0.4, 0.3, 0.2, 0.1, 0.05, 0.01]
COULOMB = [1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4]


def shuffled_sample(rng, q, qd):
    """Panda q, qd listed in random order with the fingers and an unrelated joint."""
    names = PANDA + ['panda_finger_joint1', 'panda_finger_joint2', 'some_other_joint']
    pos = list(q) + [0.01, 0.01, 3.0]
    vel = list(qd) + [0.0, 0.0, -1.0]
    order = rng.permutation(len(names))
    return ([names[i] for i in order], [pos[i] for i in order], [vel[i] for i in order])


@pytest.fixture(scope='module')
def panda():
    """A Panda node with friction, the topic acceleration source and a long wrench timeout."""
    session = Session({'robot_model': 'panda', 'friction': {'viscous': VISCOUS,
                                                            'coulomb': COULOMB},
                       'acceleration_source': 'topic', 'reference_timeout': 0.0,
                       'wrench_timeout': 30.0})
    session.link(joint_state(PANDA, np.zeros(7)))
    yield session
    assert session.close() == 0


@pytest.fixture(scope='module')
def core():
    """The core model the node must agree with."""
    return DynamicsModel.from_robot_name('panda')


FRICTION = Friction(VISCOUS, COULOMB)


def check_terms(out, terms, stamp, n=7):
    """Compare one sample's outputs with core terms; check names, stamps and layouts."""
    B = matrix(out['inertia_matrix'], n)
    C = matrix(out['coriolis_matrix'], n)
    np.testing.assert_allclose(B, terms.B, rtol=1e-12, atol=1e-12, err_msg='~/inertia_matrix')
    np.testing.assert_allclose(C, terms.C, rtol=1e-12, atol=1e-12,
                               err_msg='~/coriolis_matrix')
    for name, value in (('gravity_torques', terms.g), ('coriolis_torques', terms.coriolis),
                        ('friction_torques', terms.friction),
                        ('external_torques', terms.external), ('torques', terms.tau)):
        msg = out[name]
        assert list(msg.name) == PANDA[:n], name
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == stamp, name
        np.testing.assert_allclose(msg.effort, value, rtol=1e-12, atol=1e-12,
                                   err_msg=f'~/{name}')
    np.testing.assert_allclose(out['torques'].position, terms.q, rtol=0, atol=0)
    np.testing.assert_allclose(out['torques'].velocity, terms.qd, rtol=0, atol=0)
    energy = out['energy']
    assert [d.label for d in energy.layout.dim] == ['kinetic,potential']
    np.testing.assert_allclose(energy.data, [terms.kinetic, terms.potential], rtol=1e-12)
    np.testing.assert_allclose(out['effort_command'].data, terms.tau, rtol=1e-12, atol=1e-12)


def test_shuffled_joint_states_with_extra_joints(panda, core):
    """Joints are matched by name: a shuffled message with extra joints gives core terms."""
    rng = np.random.default_rng(1)
    for k in range(3):
        q = rng.uniform(-1.0, 1.0, 7)
        qd = rng.uniform(-1.0, 1.0, 7)
        names, pos, vel = shuffled_sample(rng, q, qd)
        out = panda.exchange(joint_state(names, pos, vel, stamp=(100 + k, 7 * k)))
        # acceleration_source is topic and no reference was sent before: qdd = 0
        terms = core.compute(q, qd, None, friction=FRICTION)
        check_terms(out, terms, (100 + k, 7 * k))


def test_empty_velocity_means_rest(panda, core):
    """An empty velocity array means qd = 0: C qd and friction vanish."""
    q = np.linspace(-0.5, 0.5, 7)
    out = panda.exchange(joint_state(PANDA, q))
    terms = core.compute(q, friction=FRICTION)
    check_terms(out, terms, (12, 345))
    assert not np.any(out['coriolis_torques'].effort)
    assert not np.any(out['friction_torques'].effort)


@pytest.mark.parametrize('frame', ['panda_link0', 'panda_hand', 'panda_link4'])
def test_wrench_frames_and_sign(panda, core, frame):
    """J^T h_e with h_e in base, end-effector and another frame's axes, by Pinocchio's J."""
    q = np.array([0.3, -0.4, 0.2, -1.8, 0.1, 1.5, 0.6])
    h = np.array([3.0, -2.0, 10.0, 0.4, -0.3, 0.2])
    pm = core.pinocchio_model
    data = pm.createData()
    pin.framesForwardKinematics(pm, data, q)
    R = data.oMf[pm.getFrameId(frame)].rotation
    h_base = np.r_[R @ h[:3], R @ h[3:]]
    J = pin.computeFrameJacobian(pm, data, q, pm.getFrameId('panda_hand'),
                                 pin.LOCAL_WORLD_ALIGNED)
    expected = J.T @ h_base

    def applied():
        out = panda.exchange(joint_state(PANDA, q))
        return np.allclose(out['external_torques'].effort, expected, atol=1e-9)
    panda.publish_until(panda.wrenches, wrench(frame, h), applied, f'wrench in {frame} applied')
    out = panda.exchange(joint_state(PANDA, q))
    terms = core.compute(q, h_e=h, wrench_frame=frame, friction=FRICTION)
    check_terms(out, terms, (12, 345))
    np.testing.assert_allclose(
        out['torques'].effort, core.gravity_torques(q) + expected, atol=1e-9,
        err_msg='tau = g + J^T h_e at rest')
    panda.publish_until(
        panda.wrenches, wrench('panda_link0', np.zeros(6)),
        lambda: not np.any(panda.exchange(joint_state(PANDA, q))['external_torques'].effort),
        'zero wrench applied')


def test_unknown_and_empty_wrench_frame_rejected(panda):
    """An unknown or empty frame_id is rejected with a warning; the old wrench stays."""
    q = np.zeros(7)
    panda.publish_until(panda.wrenches, wrench('no_such_frame', [1, 2, 3, 0, 0, 0]),
                        lambda: 'no_such_frame' in panda.node.output(),
                        'the warning about no_such_frame')
    panda.publish_until(panda.wrenches, wrench('', [1, 2, 3, 0, 0, 0]),
                        lambda: 'empty header.frame_id' in panda.node.output(),
                        'the warning about the empty frame_id')
    out = panda.exchange(joint_state(PANDA, q))
    assert not np.any(out['external_torques'].effort)


def test_reference_acceleration(panda, core):
    """With acceleration_source topic, tau includes B qdd of the reference, by name."""
    rng = np.random.default_rng(5)
    q = rng.uniform(-1, 1, 7)
    qd = rng.uniform(-1, 1, 7)
    qdd = rng.uniform(-2, 2, 7)
    ref = JointTrajectory()
    order = rng.permutation(7)
    # a reference naming a joint the model does not have is rejected (README, issue #13)
    extra = JointTrajectory(joint_names=PANDA + ['extra'], points=[JointTrajectoryPoint(
        accelerations=[5.0] * 8)])
    panda.publish_until(panda.references, extra,
                        lambda: "unknown joint(s) ['extra']" in panda.node.output(),
                        'the rejection of the extra joint')
    ref.joint_names = [PANDA[i] for i in order]
    ref.points = [JointTrajectoryPoint(accelerations=[float(qdd[i]) for i in order])]
    terms = core.compute(q, qd, qdd, friction=FRICTION)

    def applied():
        out = panda.exchange(joint_state(PANDA, q, qd))
        return np.allclose(out['torques'].effort, terms.tau, atol=1e-9)
    panda.publish_until(panda.references, ref, applied, 'reference acceleration applied')
    out = panda.exchange(joint_state(PANDA, q, qd))
    check_terms(out, terms, (12, 345))
    # B qdd really is in tau: the same state at zero acceleration differs by B qdd
    np.testing.assert_allclose(
        np.asarray(out['torques'].effort) - core.compute(q, qd, friction=FRICTION).tau,
        terms.B @ qdd, atol=1e-9)
    zero = JointTrajectory(joint_names=PANDA,
                           points=[JointTrajectoryPoint(accelerations=[0.0] * 7)])
    panda.publish_until(
        panda.references, zero,
        lambda: np.allclose(panda.exchange(joint_state(PANDA, q, qd))['torques'].effort,
                            core.compute(q, qd, friction=FRICTION).tau, atol=1e-9),
        'zero reference applied')


@pytest.mark.parametrize('bad', [
    'missing_joint', 'nan_position', 'inf_velocity', 'position_length', 'velocity_length',
    'duplicate'])
def test_rejected_samples_publish_nothing(panda, core, bad):
    """A bad sample publishes nothing, logs a warning, and the next good one is served."""
    q = np.full(7, 0.1)
    names, pos, vel = list(PANDA), list(q), [0.0] * 7
    if bad == 'missing_joint':
        names, pos, vel = names[1:], pos[1:], vel[1:]
    elif bad == 'nan_position':
        pos[3] = math.nan
    elif bad == 'inf_velocity':
        vel[2] = math.inf
    elif bad == 'position_length':
        pos = pos[:-1]
    elif bad == 'velocity_length':
        vel = vel + [0.0]
    elif bad == 'duplicate':
        names, pos, vel = names + [names[0]], pos + [0.5], vel + [0.0]
    msg = JointState(name=names, position=pos, velocity=vel)
    panda.probe.clear()
    panda.states.publish(msg)
    good = joint_state(PANDA, q, stamp=(77, 0))
    out = panda.exchange(good)
    received = [m.header.stamp.sec for m in panda.outputs('torques')]
    assert received == [77], f'a rejected sample was published: {received}'
    for name in ('inertia_matrix', 'gravity_torques'):
        assert len(panda.outputs(name)) == 1
    check_terms(out, core.compute(q, friction=FRICTION), (77, 0))
    assert 'rejected' in panda.node.output()


def test_runtime_parameters(panda, core):
    """Runtime changes apply; invalid ones are rejected with a reason and change nothing."""
    q = np.full(7, 0.2)
    qd = np.full(7, 0.3)
    results = panda.set_parameters(friction__viscous=[1.0] * 7, gravity=[0.0, 0.0, -3.0])
    assert all(r.successful for r in results), [r.reason for r in results]
    model = DynamicsModel.from_robot_name('panda', gravity=[0.0, 0.0, -3.0])
    expected = model.compute(q, qd, friction=Friction([1.0] * 7, COULOMB))
    out = panda.exchange(joint_state(PANDA, q, qd))
    check_terms(out, expected, (12, 345))

    for bad in ({'friction__viscous': [1.0] * 3}, {'friction__coulomb': [-1.0] * 7},
                {'gravity': [0.0, 0.0]}, {'acceleration_source': 'magic'},
                {'wrench_timeout': -1.0}, {'joints': ['panda_joint1']},
                {'friction__viscous': [2.0] * 7, 'friction__coulomb': [-1.0] * 7}):
        results = panda.set_parameters(**bad)
        assert not all(r.successful for r in results), bad
        assert any(r.reason for r in results), bad
    values = panda.get_parameters('friction.viscous', 'friction.coulomb', 'gravity', 'joints',
                                  'acceleration_source')
    assert values == [[1.0] * 7, COULOMB, [0.0, 0.0, -3.0], PANDA, 'topic']
    out = panda.exchange(joint_state(PANDA, q, qd))
    check_terms(out, expected, (12, 345))
    results = panda.set_parameters(friction__viscous=VISCOUS, gravity=[0.0, 0.0, -9.81])
    assert all(r.successful for r in results)


def test_parameter_defaults_are_resolved(panda):
    """Defaults derived from the model are visible as parameter values."""
    values = panda.get_parameters('joints', 'end_effector_frame', 'command_joints',
                                  'armature', 'robot_model', 'wrench_timeout')
    assert values == [PANDA, 'panda_hand', PANDA, [0.0] * 7, 'panda', 30.0]


def test_namespaced_instances_side_by_side():
    """Two instances under namespaces serve their own robots on their own topics."""
    left = Session({'robot_model': 'panda'}, namespace='left')
    right = Session({'robot_model': 'ur5'}, namespace='right')
    try:
        panda_core = DynamicsModel.from_robot_name('panda')
        ur5_core = DynamicsModel.from_robot_name('ur5')
        q7, q6 = np.full(7, 0.3), np.full(6, -0.3)
        left.publish_until_output(joint_state(PANDA, q7))
        right.publish_until_output(joint_state(ur5_core.joint_names, q6))
        out_left = left.exchange(joint_state(PANDA, q7))
        out_right = right.exchange(joint_state(ur5_core.joint_names, q6))
        np.testing.assert_allclose(out_left['gravity_torques'].effort,
                                   panda_core.gravity_torques(q7), atol=1e-12)
        np.testing.assert_allclose(out_right['gravity_torques'].effort,
                                   ur5_core.gravity_torques(q6), atol=1e-12)
        assert len(out_right['torques'].effort) == 6
    finally:
        assert left.close() == 0
        assert right.close() == 0


def all_finite(msg):
    """Say whether every float of an output message is finite."""
    if isinstance(msg, Float64MultiArray):
        return bool(np.isfinite(msg.data).all())
    if isinstance(msg, JointTrajectory):
        p = msg.points[0]
        return all(np.isfinite(a).all() for a in (p.positions, p.velocities, p.accelerations))
    if isinstance(msg, JointState):
        return all(np.isfinite(a).all() for a in (msg.position, msg.velocity, msg.effort))
    if isinstance(msg, WrenchStamped):
        f, m = msg.wrench.force, msg.wrench.torque
        return bool(np.isfinite([f.x, f.y, f.z, m.x, m.y, m.z]).all())
    if isinstance(msg, Float64):
        return math.isfinite(msg.data)
    return True


#: The outputs the session does not listen to by default: switched on by a parameter,
#: or published only for samples with efforts (or where a joint has an effort limit).
OPTIONAL = [(o.name[2:], o.type) for o in OUTPUTS
            if o.output.needs_efforts or o.output.enabled_by is not None
            or o.name == '~/payload_capacity']


def test_every_optional_output_crosses_dds(panda, core):
    """A sample with efforts: each optional output arrives, stamped as the sample."""
    for name, msg_type in OPTIONAL:
        panda.subscribe(name, msg_type, wait=False)
    panda.probe.wait_matched(panda.node)
    q = np.array([0.3, -0.4, 0.2, -1.8, 0.1, 1.5, 0.6])
    msg = joint_state(PANDA, q, np.zeros(7), core.gravity_torques(q), stamp=(70, 1))
    panda.probe.clear()
    # Re-sent until each publisher of the node has matched the probe and answered.
    panda.publish_until(panda.states, msg,
                        lambda: all(panda.outputs(name) for name, _ in OPTIONAL),
                        f'every optional output {[name for name, _ in OPTIONAL]}')
    for name, msg_type in OPTIONAL:
        received = panda.outputs(name)[-1]
        assert isinstance(received, msg_type), name
        if hasattr(received, 'header'):
            assert (received.header.stamp.sec, received.header.stamp.nanosec) == (70, 1), name


def test_huge_efforts_cross_dds_finite(panda):
    """Efforts of 1e308 over DDS: whatever the estimates publish is finite."""
    for name, msg_type in OPTIONAL:
        panda.subscribe(name, msg_type, wait=False)
    panda.probe.wait_matched(panda.node)
    for k in range(3):
        panda.exchange(joint_state(PANDA, np.full(7, 0.1), np.full(7, 0.1), np.full(7, 1e308),
                                   stamp=(80 + k, 0)))
    panda.drain()
    for name, _ in OPTIONAL:
        assert all(all_finite(m) for m in panda.outputs(name)), name


def test_the_payload_is_latched_for_a_late_subscriber(panda):
    """A subscriber that comes late gets the payload in use, then each change."""
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    panda.subscribe('payload', InertiaStamped, latched)
    payloads = panda.outputs('payload')
    panda.probe.spin_until(lambda: payloads, 10.0, 'the latched ~/payload', panda.node)
    assert payloads[-1].header.frame_id == 'panda_hand' and payloads[-1].inertia.m == 0.0
    try:
        assert all(r.successful for r in panda.set_parameters(payload__mass=1.5))
        panda.probe.spin_until(lambda: payloads[-1].inertia.m == 1.5, 10.0,
                               '~/payload with 1.5 kg', panda.node)
    finally:
        assert all(r.successful for r in panda.set_parameters(payload__mass=0.0))
