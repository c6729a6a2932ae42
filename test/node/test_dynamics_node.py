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


"""dynamics_node over real DDS: every topic, layout, stamp, parameter and failure.

Expected values come from the core (:class:`DynamicsModel`, itself checked
against the seed's identities in test_dynamics.py) and, for the wrench term,
from Pinocchio's Jacobian directly, so that a wrong sign, frame, joint order
or layout in the node fails here.
"""

import math
import signal

import numpy as np
import pinocchio as pin
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from manip_dynamics import DynamicsModel
from manip_dynamics import Friction
from ros_harness import joint_state
from ros_harness import matrix
from ros_harness import run_to_exit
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
    panda.wrenches.publish(wrench(frame, h))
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
    panda.probe.spin_until(applied, 10.0, f'wrench in {frame} applied', panda.node)
    out = panda.exchange(joint_state(PANDA, q))
    terms = core.compute(q, h_e=h, wrench_frame=frame, friction=FRICTION)
    check_terms(out, terms, (12, 345))
    np.testing.assert_allclose(
        out['torques'].effort, core.gravity_torques(q) + expected, atol=1e-9,
        err_msg='tau = g + J^T h_e at rest')
    panda.wrenches.publish(wrench('panda_link0', np.zeros(6)))
    panda.probe.spin_until(
        lambda: not np.any(panda.exchange(joint_state(PANDA, q))['external_torques'].effort),
        10.0, 'zero wrench applied', panda.node)


def test_unknown_and_empty_wrench_frame_rejected(panda):
    """An unknown or empty frame_id is rejected with a warning; the old wrench stays."""
    q = np.zeros(7)
    panda.wrenches.publish(wrench('no_such_frame', [1, 2, 3, 0, 0, 0]))
    panda.wrenches.publish(wrench('', [1, 2, 3, 0, 0, 0]))
    panda.probe.spin_until(lambda: 'no_such_frame' in panda.node.output()
                           and 'empty header.frame_id' in panda.node.output(), 10.0,
                           'warnings about no_such_frame and the empty frame_id', panda.node)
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
    panda.references.publish(extra)
    panda.probe.spin_until(lambda: "unknown joint(s) ['extra']" in panda.node.output(), 10.0,
                           'the rejection of the extra joint', panda.node)
    ref.joint_names = [PANDA[i] for i in order]
    ref.points = [JointTrajectoryPoint(accelerations=[float(qdd[i]) for i in order])]
    panda.references.publish(ref)
    terms = core.compute(q, qd, qdd, friction=FRICTION)

    def applied():
        out = panda.exchange(joint_state(PANDA, q, qd))
        return np.allclose(out['torques'].effort, terms.tau, atol=1e-9)
    panda.probe.spin_until(applied, 10.0, 'reference acceleration applied', panda.node)
    out = panda.exchange(joint_state(PANDA, q, qd))
    check_terms(out, terms, (12, 345))
    # B qdd really is in tau: the same state at zero acceleration differs by B qdd
    np.testing.assert_allclose(
        np.asarray(out['torques'].effort) - core.compute(q, qd, friction=FRICTION).tau,
        terms.B @ qdd, atol=1e-9)
    zero = JointTrajectory(joint_names=PANDA,
                           points=[JointTrajectoryPoint(accelerations=[0.0] * 7)])
    panda.references.publish(zero)
    panda.probe.spin_until(
        lambda: np.allclose(panda.exchange(joint_state(PANDA, q, qd))['torques'].effort,
                            core.compute(q, qd, friction=FRICTION).tau, atol=1e-9),
        10.0, 'zero reference applied', panda.node)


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


def test_wrench_timeout():
    """A wrench older than wrench_timeout is no longer applied."""
    session = Session({'robot_model': 'ur5', 'end_effector_frame': 'tool0',
                       'wrench_timeout': 0.3}, namespace='timeout')
    try:
        core = DynamicsModel.from_robot_name('ur5', end_effector_frame='tool0')
        q = np.array([0.1, -1.0, 1.2, -0.4, 0.3, 0.2])
        h = [0.0, 0.0, -20.0, 0.0, 0.0, 0.0]
        expected = core.compute(q, h_e=h).external
        session.publish_until_output(joint_state(core.joint_names, q))
        session.wrenches.publish(wrench('world', h))
        session.probe.spin_until(
            lambda: np.allclose(session.exchange(joint_state(core.joint_names, q))
                                ['external_torques'].effort, expected, atol=1e-9),
            10.0, 'wrench applied', session.node)
        session.probe.spin_until(
            lambda: not np.any(session.exchange(joint_state(core.joint_names, q))
                               ['external_torques'].effort),
            5.0, 'wrench expired after 0.3 s', session.node)
    finally:
        assert session.close() == 0, session.node.output()


def test_command_joints_and_gravity_exclusion():
    """~/effort_command follows command_joints and leaves g out when asked."""
    command = list(reversed(PANDA))
    session = Session({'robot_model': 'panda', 'command_joints': command,
                       'command_excludes_gravity': True}, namespace='command')
    try:
        core = DynamicsModel.from_robot_name('panda')
        q = np.linspace(0.1, 0.7, 7)
        qd = np.linspace(-0.3, 0.3, 7)
        session.publish_until_output(joint_state(PANDA, q, qd))
        out = session.exchange(joint_state(PANDA, q, qd))
        terms = core.compute(q, qd)
        dims = out['effort_command'].layout.dim
        assert [d.size for d in dims] == [7]
        np.testing.assert_allclose(out['effort_command'].data, (terms.tau - terms.g)[::-1],
                                   atol=1e-12)
        np.testing.assert_allclose(out['torques'].effort, terms.tau, atol=1e-12)
        results = session.set_parameters(command_excludes_gravity=False)
        assert results[0].successful
        out = session.exchange(joint_state(PANDA, q, qd))
        np.testing.assert_allclose(out['effort_command'].data, terms.tau[::-1], atol=1e-12)
    finally:
        assert session.close() == 0, session.node.output()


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


def test_differentiated_acceleration():
    """acceleration_source differentiate: qdd from stamped velocities, filtered."""
    cutoff = 5.0
    session = Session({'robot_model': 'panda', 'acceleration_source': 'differentiate',
                       'acceleration_filter_cutoff': cutoff}, namespace='differentiate')
    try:
        core = DynamicsModel.from_robot_name('panda')
        q = np.full(7, 0.1)
        first = joint_state(PANDA, q, np.zeros(7), stamp=(10, 0))
        session.publish_until_output(first)
        out = session.exchange(joint_state(PANDA, q, np.zeros(7), stamp=(11, 0)))
        np.testing.assert_allclose(out['torques'].effort, core.gravity_torques(q), atol=1e-9)
        qd = np.full(7, 0.01)
        out = session.exchange(joint_state(PANDA, q, qd, stamp=(11, 10_000_000)))
        dt = 0.01
        alpha = dt / (dt + 1.0 / (2 * math.pi * cutoff))
        qdd = alpha * qd / dt
        np.testing.assert_allclose(out['torques'].effort, core.compute(q, qd, qdd).tau,
                                   atol=1e-9)
        # a non-increasing stamp gives qdd = 0
        out = session.exchange(joint_state(PANDA, q, qd, stamp=(11, 0)))
        np.testing.assert_allclose(out['torques'].effort, core.compute(q, qd).tau, atol=1e-9)
    finally:
        assert session.close() == 0, session.node.output()


def test_robot_description_topic():
    """With use_robot_description_topic, the node waits, then serves the published URDF."""
    from rclpy.qos import DurabilityPolicy
    from rclpy.qos import QoSProfile
    from rclpy.qos import ReliabilityPolicy

    from manip_dynamics.core.robot_model import urdf_from_file
    from manip_dynamics.core.robot_model import urdf_path_from_robot_name

    urdf = urdf_from_file(urdf_path_from_robot_name('ur5'))
    session = Session({'use_robot_description_topic': True, 'robot_model': 'panda'},
                      namespace='description')
    try:
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        core = DynamicsModel.from_urdf(urdf)
        q = np.full(6, 0.4)
        session.probe.clear()
        session.states.publish(joint_state(core.joint_names, q))
        session.probe.spin_until(lambda: 'waiting for the robot_description' in
                                 session.node.output(), 10.0, 'waiting log', session.node)
        assert not session.outputs('torques'), 'computed before the description arrived'
        description = session.probe.publisher('/description/robot_description', String, qos)
        description.publish(String(data='<robot name="broken"><link name="a"/>'))
        session.probe.spin_until(lambda: 'robot_description topic rejected' in
                                 session.node.output(), 10.0, 'rejection', session.node)
        description.publish(String(data=urdf))
        session.publish_until_output(joint_state(core.joint_names, q))
        out = session.exchange(joint_state(core.joint_names, q))
        np.testing.assert_allclose(out['gravity_torques'].effort, core.gravity_torques(q),
                                   atol=1e-12)
    finally:
        assert session.close() == 0, session.node.output()


@pytest.mark.parametrize('parameters, needle', [
    ({'joints': ['panda_joint1', 'no_such_joint']}, "joints: unknown joint 'no_such_joint'"),
    ({'friction': {'viscous': [0.1, 0.2]}}, 'friction.viscous: expected length 7'),
    ({'friction': {'coulomb': [0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0]}},
     'friction.coulomb[3] (panda_joint4): must be finite and >= 0'),
    ({'armature': [0.1] * 3}, 'armature: expected length 7'),
    ({'gravity': [0.0, -9.81]}, 'gravity: expected length 3'),
    ({'end_effector_frame': 'no_frame'}, "end_effector_frame: unknown frame 'no_frame'"),
    ({'urdf_path': '/no/such/robot.urdf'},
     "urdf_path: cannot load robot model from urdf file '/no/such/robot.urdf': no such file"),
    ({'robot_description': '<robot name="x"><link name="a"/>'}, 'robot_description: '),
    ({'robot_description': '<notarobot/>'}, 'expected <robot>'),
    ({'robot_model': 'no_such_robot'},
     "robot_model: cannot load robot model from robot_model 'no_such_robot': unknown"),
    ({'acceleration_source': 'guess'},
     'acceleration_source: must be one of zero, topic, differentiate'),
    ({'command_joints': ['panda_joint9']}, "command_joints: unknown joint 'panda_joint9'"),
    ({'joints': 3}, "parameter 'joints': expected type STRING_ARRAY"),
])
def test_bad_yaml_exits_nonzero(parameters, needle):
    """Each bad configuration exits non-zero within seconds with one clear message."""
    code, output, seconds = run_to_exit(parameters)
    assert code != 0, output
    assert seconds < 10.0
    assert needle in output, output
    assert 'Traceback' not in output, output
    assert output.count('configuration error') == 1, output


def test_integer_yaml_lists_are_accepted():
    """YAML integers for double arrays ([0, 0, -9]) are accepted as doubles."""
    session = Session({'robot_model': 'ur5', 'gravity': [0, 0, -5], 'wrench_timeout': 1},
                      namespace='integers')
    try:
        assert session.get_parameters('gravity', 'wrench_timeout') == [[0.0, 0.0, -5.0], 1.0]
        core = DynamicsModel.from_robot_name('ur5', gravity=[0.0, 0.0, -5.0])
        q = np.full(6, 0.2)
        session.publish_until_output(joint_state(core.joint_names, q))
        out = session.exchange(joint_state(core.joint_names, q))
        np.testing.assert_allclose(out['gravity_torques'].effort, core.gravity_torques(q),
                                   atol=1e-12)
    finally:
        assert session.close() == 0, session.node.output()


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signals_exit_cleanly(sig):
    """SIGINT and SIGTERM end the node with exit code 0 and no traceback."""
    session = Session({'robot_model': 'panda'}, namespace='signals')
    session.publish_until_output(joint_state(PANDA, np.zeros(7)))
    session.probe.close()
    code = session.node.stop(sig, timeout=5.0)
    assert code == 0, session.node.output()
    assert 'Traceback' not in session.node.output()
