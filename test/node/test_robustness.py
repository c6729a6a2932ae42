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

"""Regressions of issue #13: ways a real ROS graph broke the node, each reproduced.

Numbers in the test names are the issue's items. In-process tests call the node's
callbacks directly (test/node/inprocess.py); the others run a real node over DDS.
"""

import math
import signal
import subprocess
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterValue
from rcl_interfaces.srv import GetParameters
from rcl_interfaces.srv import ListParameters
from rcl_interfaces.srv import SetParameters
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint
import yaml

from checks import planar_arm_urdf
from inprocess import InProcessNode
from inprocess import state
from manip_dynamics import DynamicsModel
from manip_dynamics.core.robot_model import MAX_URDF_BYTES
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name
from manip_dynamics.node import served_model
from manip_dynamics.node.interface import OUTPUTS
from ros_harness import joint_state
from ros_harness import node_command
from ros_harness import NodeProcess
from ros_harness import parameter_value
from ros_harness import Probe
from ros_harness import REPO
from ros_harness import run_to_exit
from ros_harness import Session
from ros_harness import topic
from ros_harness import wrench

PANDA = [f'panda_joint{i}' for i in range(1, 8)]
EXTRAS = [o.name for o in OUTPUTS if o.name != '~/torques']
DESCRIPTION_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)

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


def test_1_an_optional_output_that_cannot_be_computed_never_stops_torques(context):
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


def test_1_one_joint_outputs_that_exist_are_published(context):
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


def test_1_a_fill_that_raises_is_skipped_and_counted(context):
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


def test_2_a_singular_inertia_matrix_skips_what_solves_with_it(context):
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


def test_3_huge_finite_efforts_never_publish_nan_or_inf(context):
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
def test_3_huge_efforts_of_mixed_sign_with_contact_detection_are_served(context, estimator):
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


def test_6_an_expired_wrench_does_not_come_back(context):
    """A wrench older than wrench_timeout stays expired when the timeout is set to 0."""
    node = InProcessNode(context, subscribed=['~/external_torques'], robot_model='panda',
                         wrench_timeout=0.1)
    try:
        msg = WrenchStamped()
        msg.header.frame_id = 'panda_link0'
        msg.wrench.force.z = -20.0
        node.node._on_wrench(msg)
        applied = node.sample(state(PANDA, np.full(7, 0.3)))
        assert np.any(applied['~/external_torques'].effort)
        deadline = time.monotonic() + 0.15
        while time.monotonic() < deadline:  # the wrench ages past its timeout
            time.sleep(0.01)
        node.node._check_stale()  # the periodic check notices the expiry on its own
        result = node.node.set_parameters([Parameter('wrench_timeout', value=0.0)])
        assert result[0].successful
        again = node.sample(state(PANDA, np.full(7, 0.3), stamp=(2, 0)))
        assert not np.any(again['~/external_torques'].effort), 'an expired wrench came back'
    finally:
        node.close()


def test_4_a_malformed_parameter_value_is_refused_and_the_node_keeps_serving():
    """set_parameters with ParameterValue.type = 42: a reason, no crash."""
    session = Session({'robot_model': 'panda'}, namespace='malformed')
    try:
        client = session.service(SetParameters, 'set_parameters')
        request = SetParameters.Request(parameters=[
            ParameterMsg(name='wrench_timeout', value=ParameterValue(type=42))])
        results = session.call(client, request).results
        assert len(results) == 1 and not results[0].successful
        assert 'malformed' in results[0].reason, results[0].reason
        # The other standard service takes the same requests, by the same rules.
        atomic = session.service(SetParametersAtomically, 'set_parameters_atomically')
        result = session.call(atomic, SetParametersAtomically.Request(parameters=[
            ParameterMsg(name='wrench_timeout', value=ParameterValue(type=42))])).result
        assert not result.successful and 'malformed' in result.reason, result.reason
        session.publish_until_output(joint_state(PANDA, np.zeros(7)))
        assert session.node.alive()
        assert session.set_parameters(wrench_timeout=2.0)[0].successful
        unchanged_read_only = ParameterMsg(name='robot_model', value=parameter_value('panda'))
        result = session.call(atomic, SetParametersAtomically.Request(parameters=[
            unchanged_read_only,
            ParameterMsg(name='wrench_timeout', value=parameter_value(3.0))])).result
        assert result.successful, result.reason
        assert session.get_parameters('wrench_timeout') == [3.0]
        result = session.call(atomic, SetParametersAtomically.Request(parameters=[
            ParameterMsg(name='wrench_timeout', value=parameter_value(4.0)),
            ParameterMsg(name='joint_state_timeout', value=parameter_value(-1.0))])).result
        assert not result.successful and 'nothing in this request' in result.reason
        assert session.get_parameters('wrench_timeout') == [3.0]
    finally:
        assert session.close() == 0, session.node.output()


def dump(session):
    """Return what ros2 param dump prints, as {name: value}: list, then get every name."""
    client = session.service(ListParameters, 'list_parameters')
    names = list(session.call(client, ListParameters.Request()).result.names)
    values = session.get_parameters(*names)
    assert len(values) == len(names), 'get_parameters answered nothing for some name'
    return dict(zip(names, values))


def test_10_a_dump_before_the_model_arrives_restarts_waiting_for_it(tmp_path):
    """While waiting for robot_description, the dump has every value (not an empty one).

    The per-model parameters (joints, friction.*, ...) have no value yet; listed,
    they made rclpy's get_parameters answer nothing, so ros2 param dump printed an
    empty mapping and a restart from it served the default Panda.
    """
    session = Session({'use_robot_description_topic': True, 'wrench_timeout': 0.7},
                      namespace='early_dump')
    try:
        session.probe.spin_until(lambda: 'waiting for the robot_description topic' in
                                 session.node.output(), 20.0, 'waiting', session.node)
        values = dump(session)
        assert values['use_robot_description_topic'] is True and values['wrench_timeout'] == 0.7
        assert 'joints' not in values, 'a parameter without a value is listed'
    finally:
        assert session.close() == 0, session.node.output()
    params_file = tmp_path / 'dump.yaml'
    params_file.write_text(yaml.safe_dump({'/early_dump/dynamics_node': {
        'ros__parameters': values}}))
    restarted = Session(None, namespace='early_dump', params_file=str(params_file))
    try:
        restarted.probe.spin_until(lambda: 'waiting for the robot_description topic' in
                                   restarted.node.output(), 20.0, 'waiting', restarted.node)
        assert 'serving' not in restarted.node.output(), restarted.node.output()
    finally:
        assert restarted.close() == 0, restarted.node.output()


def config_parameters(path):
    """Flatten a --params-file's ros__parameters into (name, value) pairs."""
    with open(path, encoding='utf-8') as stream:
        (_, section), = yaml.safe_load(stream).items()
    flat = []

    def walk(tree, prefix):
        for key, value in tree.items():
            if isinstance(value, dict):
                walk(value, f'{prefix}{key}.')
            else:
                flat.append((f'{prefix}{key}', value))
    walk(section['ros__parameters'], '')
    return flat


def test_9_loading_a_parameter_file_into_a_running_node_applies_it():
    """ros2 param load of config/panda.yaml (read-only values unchanged) applies the rest."""
    config = f'{REPO}/config/panda.yaml'
    session = Session({'robot_model': 'panda'}, namespace='load')
    try:
        request = {name.replace('.', '__'): value for name, value in config_parameters(config)}
        request['wrench_timeout'] = 7.0  # one runtime change among the unchanged values
        results = session.set_parameters(**request)
        assert all(r.successful for r in results), {r.reason for r in results}
        assert session.get_parameters('wrench_timeout') == [7.0]
        changed = session.set_parameters(joints=PANDA[:3], wrench_timeout=1.0)
        assert not any(r.successful for r in changed), 'a read-only change was accepted'
        assert session.get_parameters('wrench_timeout') == [7.0]
    finally:
        assert session.close() == 0, session.node.output()


def test_5_10_a_model_swap_owns_everything_sized_for_the_model():
    """Topic mode: parameters get the model's values; a new robot drops the old state."""
    panda = urdf_from_file(urdf_path_from_robot_name('panda'))
    session = Session({'use_robot_description_topic': True, 'wrench_timeout': 0.0,
                       'acceleration_source': 'topic', 'reference_timeout': 0.0,
                       'diagnostics_period': 0.2,
                       'friction': {'viscous': [0.1] * 7}}, namespace='swap')
    session.probe.subscribe('/diagnostics', DiagnosticArray)
    description = session.probe.publisher('/swap/robot_description', String, DESCRIPTION_QOS)
    try:
        description.publish(String(data=panda))
        core = DynamicsModel.from_urdf(panda)
        session.publish_until_output(joint_state(PANDA, np.full(7, 0.2)))
        names = ('joints', 'end_effector_frame', 'armature', 'command_joints',
                 'friction.viscous', 'friction.coulomb')
        joints, ee, armature, command, viscous, coulomb = session.get_parameters(*names)
        assert joints == PANDA and command == PANDA and ee == 'panda_hand'
        assert armature == [0.0] * 7 and viscous == [0.1] * 7 and coulomb == [0.0] * 7
        session.wrenches.publish(wrench('panda_link5', [0.0, 0.0, -10.0, 0.0, 0.0, 0.0]))
        session.references.publish(JointTrajectory(joint_names=PANDA, points=[
            JointTrajectoryPoint(accelerations=[1.0] * 7)]))
        session.probe.spin_until(
            lambda: np.any(session.exchange(joint_state(PANDA, np.full(7, 0.2)))
                           ['external_torques'].effort), 10.0, 'wrench applied', session.node)
        assert np.abs(core.compute(np.full(7, 0.2)).tau).max() > 0
        description.publish(String(data=planar_arm_urdf()))
        session.probe.spin_until(lambda: 'serving 2 joints' in session.node.output(), 10.0,
                                 'the planar arm served', session.node)
        out = session.exchange(joint_state(['joint1', 'joint2'], [0.3, -0.4], stamp=(50, 0)))
        assert not np.any(out['external_torques'].effort), 'the old wrench was applied'
        planar = DynamicsModel.from_urdf(planar_arm_urdf())
        np.testing.assert_allclose(out['torques'].effort, planar.gravity_torques([0.3, -0.4]),
                                   atol=1e-9, err_msg='qdd of the old reference was used')
        joints, ee, armature, command, viscous, coulomb = session.get_parameters(*names)
        assert joints == ['joint1', 'joint2'] and command == joints
        assert viscous == [0.0, 0.0] and armature == [0.0, 0.0]
        assert 'friction.viscous is zeros' in session.node.output()
        session.probe.received['/diagnostics'].clear()
        session.probe.spin_until(lambda: len(session.probe.received['/diagnostics']) >= 2,
                                 10.0, '/diagnostics after the swap', session.node)
        assert 'unexpected' not in session.node.output(), session.node.output()
    finally:
        assert session.close() == 0, session.node.output()


def test_3_estimates_over_dds_stay_finite():
    """Huge efforts over DDS: whatever the estimates publish is finite."""
    session = Session({'robot_model': 'panda'}, namespace='huge')
    for name, msg_type in ((o.name[2:], o.type) for o in OUTPUTS if o.output.needs_efforts):
        session.probe.subscribe(topic(name, session.ns), msg_type)
    session.probe.wait_matched(session.node)
    try:
        for k in range(3):
            session.exchange(joint_state(PANDA, np.full(7, 0.1), np.full(7, 0.1),
                                         np.full(7, 1e308), stamp=(10 + k, 0)))
        session.drain()
        for o in OUTPUTS:
            if o.output.needs_efforts:
                assert all(all_finite(m) for m in session.outputs(o.name[2:])), o.name
    finally:
        assert session.close() == 0, session.node.output()


class Recorder:
    """Stands for the node's logger: keeps (level, text) lines."""

    def __init__(self):
        self.lines = []

    def warning(self, text):
        """Record a warning."""
        self.lines.append(('WARN', text))

    def info(self, text):
        """Record an info line."""
        self.lines.append(('INFO', text))

    def error(self, text):
        """Record an error."""
        self.lines.append(('ERROR', text))


def test_11_samples_of_another_device_are_ignored_quietly(context):
    """A gripper's own joint states: ignored and counted, no warning; a partial arm: warned."""
    node = InProcessNode(context, robot_model='panda')
    log = node.node.log.logger = Recorder()
    try:
        gripper = state(['panda_finger_joint1', 'panda_finger_joint2'], [0.01, 0.01])
        other_arm = state(['left_j1', 'left_j2', 'left_j3'], [0.0, 0.1, 0.2])
        arm = state(PANDA, np.full(7, 0.1))
        for _ in range(10):
            assert node.sample(gripper) == {}
            assert node.sample(other_arm) == {}
            assert '~/torques' in node.sample(arm)
        stats = node.node.stats
        assert stats.ignored == 20 and stats.rejected_total == 0
        assert not log.lines, log.lines
        node.sample(state(PANDA[:4], np.zeros(4)))  # some but not all configured joints
        assert stats.rejected['missing_joint'] == 1
        assert [level for level, _ in log.lines] == ['WARN']
        figures = stats.report(time.monotonic())
        assert figures['samples_ignored'] == 20
    finally:
        node.close()


def test_12_warnings_are_throttled_per_kind_of_fault(context):
    """A missing-joint flood does not hide a NaN rejection; stale/resumed are throttled."""
    node = InProcessNode(context, robot_model='panda', joint_state_timeout=0.001)
    log = node.node.log.logger = Recorder()
    try:
        for _ in range(20):
            node.sample(state(PANDA[:6], np.zeros(6)))
        node.sample(state(PANDA, [0.0] * 6 + [math.nan]))
        kinds = [text for level, text in log.lines if level == 'WARN']
        assert len(kinds) == 2, kinds
        assert 'missing joint' in kinds[0] and 'non-finite' in kinds[1]
        log.lines.clear()
        for k in range(30):  # the input stalls and resumes 30 times within a second
            node.sample(state(PANDA, np.zeros(7), stamp=(k, 0)))
            node.node.stats.last_sample -= 1.0
            node.node._check_stale()
        assert node.node.staleness.episodes == 30
        stale = [t for level, t in log.lines if 'no joint_states' in t]
        resumed = [t for level, t in log.lines if 'resumed' in t]
        assert len(stale) == 1 and len(resumed) <= 1, log.lines
    finally:
        node.close()


def test_14_a_reference_naming_an_unknown_joint_is_rejected(context):
    """The README says so: a reference with a joint the model does not have is refused."""
    node = InProcessNode(context, robot_model='panda', acceleration_source='topic')
    log = node.node.log.logger = Recorder()
    try:
        node.node._on_reference(JointTrajectory(joint_names=PANDA + ['extra'], points=[
            JointTrajectoryPoint(accelerations=[1.0] * 8)]))
        assert node.node.reference.rejected == 1
        assert "unknown joint(s) ['extra']" in log.lines[-1][1]
        model = DynamicsModel.from_robot_name('panda')
        q = np.full(7, 0.1)
        out = node.sample(state(PANDA, q))
        np.testing.assert_allclose(out['~/torques'].effort, model.gravity_torques(q),
                                   atol=1e-9, err_msg='the rejected reference was used')
    finally:
        node.close()


def test_13_use_sim_time_without_clock_is_reported():
    """use_sim_time and no /clock: /diagnostics still comes, and a warning says why."""
    session = Session({'robot_model': 'panda', 'use_sim_time': True,
                       'diagnostics_period': 0.2}, namespace='simtime')
    session.probe.subscribe('/diagnostics', DiagnosticArray)
    session.probe.wait_matched(session.node)
    try:
        session.publish_until_output(joint_state(PANDA, np.zeros(7)))

        def warned():
            session.states.publish(joint_state(PANDA, np.zeros(7)))
            return 'no /clock has arrived' in session.node.output()
        session.probe.spin_until(warned, 15.0, 'the /clock warning', session.node)
        session.probe.spin_until(
            lambda: any(s.name == '/simtime/dynamics_node: joint_states'
                        for m in session.probe.received['/diagnostics'] for s in m.status),
            10.0, '/diagnostics without /clock', session.node)
    finally:
        assert session.close() == 0, session.node.output()


def test_15_a_second_node_of_the_same_name_is_warned_about():
    """Two nodes with the same fully qualified name: the one started last warns."""
    first = Session({'robot_model': 'panda'}, namespace='twin')
    second = None
    try:
        second = Session({'robot_model': 'panda'}, namespace='twin')
        second.probe.spin_until(lambda: 'another node named /twin/dynamics_node' in
                                second.node.output() + first.node.output(), 15.0,
                                'the twin warning', second.node)
    finally:
        codes = [first.close()] + ([second.close()] if second else [])
        assert codes == [0] * len(codes)


def run_args(args, timeout=20.0):
    """Run dynamics_node with ``args`` after --ros-args; return (exit code, output)."""
    done = subprocess.run(node_command() + ['--ros-args'] + list(args), capture_output=True,
                          text=True, timeout=timeout)
    return done.returncode, done.stdout + done.stderr


def write_text(tmp_path, name, text):
    """Write a file under tmp_path; return its path."""
    path = tmp_path / name
    path.write_text(text, encoding='utf-8')
    return str(path)


def test_16_mixed_integer_and_double_arrays_are_accepted(tmp_path):
    """The README's own `gravity: [0, 0, -9.81]`, in a file and with -p, is served."""
    params = write_text(tmp_path, 'mixed.yaml', '/**/dynamics_node:\n  ros__parameters:\n'
                        '    gravity: [0, 0, -9.81]\n    wrench_timeout: 1\n')
    node = NodeProcess(params_file=params, namespace='mixed',
                       extra_args=['-p', 'payload.com:=[0, 0.01, 0]'])
    probe = Probe()
    try:
        client = probe.node.create_client(GetParameters, '/mixed/dynamics_node/get_parameters')
        probe.spin_until(client.service_is_ready, 20.0, 'the node', node)
        future = client.call_async(GetParameters.Request(names=['gravity', 'payload.com']))
        probe.spin_until(future.done, 10.0, 'parameters', node)
        values = [list(v.double_array_value) for v in future.result().values]
        assert values == [[0.0, 0.0, -9.81], [0.0, 0.01, 0.0]]
        assert "integers in ['/**/dynamics_node.ros__parameters.gravity'] read as doubles" \
            in node.output() or 'read as doubles' in node.output()
    finally:
        probe.close()
        assert node.stop() == 0, node.output()


@pytest.mark.parametrize('name, content, args, needle', [
    ('syntax.yaml', '/**/dynamics_node:\n  ros__parameters:\n    gravity: [0, 0\n', (),
     'is not valid YAML (line'),
    ('list.yaml', '- just\n- a list\n', (), 'expected a mapping of node names'),
    (None, None, ['-p', 'robot_description:=<robot name="x"><!-- a: b --></robot>'],
     '-p robot_description: the value is not valid YAML'),
    (None, None, ['-p', 'joints:=[a, b'], '-p joints: the value is not valid YAML'),
    # Arrays of more than one kind: no parameter type holds them (rcl blamed integers).
    ('kinds.yaml', '/**/dynamics_node:\n  ros__parameters:\n    gravity: [0, 0.5, true]\n',
     (), "parameter 'gravity': the array [0, 0.5, True] mixes bool and number entries"),
    (None, None, ['-p', 'joints:=[panda_joint1, 2]'],
     "parameter 'joints': the array ['panda_joint1', 2] mixes number and string entries"),
])
def test_16_yaml_errors_are_one_configuration_line(tmp_path, name, content, args, needle):
    """A YAML error in a file or a -p value: exit 1 with one line, no traceback."""
    argv = list(args)
    if name:
        argv = ['--params-file', write_text(tmp_path, name, content)] + argv
    code, output = run_args(argv)
    assert code == 1, output
    assert needle in output, output
    assert 'Traceback' not in output and output.count('configuration error') == 1, output


def test_16_a_urdf_with_p_says_how_to_pass_it():
    """The UR5's URDF (a comment holds ': ') given with -p: the hint names the ways."""
    urdf = urdf_from_file(urdf_path_from_robot_name('ur5'))
    code, output = run_args(['-p', f'robot_description:={urdf}'])
    assert code == 1 and 'Traceback' not in output, output
    assert 'params file' in output and 'urdf_path' in output, output


@pytest.mark.parametrize('parameters, needle', [
    ({'joints': []}, None),
    ({'gravity': [0.0, 0.0, 1e308]}, 'gravity[2]: must be in [-1000.0, 1000.0]'),
    ({'urdf_path': '/'}, 'is a directory'),
    ({'gravity': []}, 'gravity: expected length 3, got 0'),
])
def test_17_start_up_messages_say_what_is_wrong(parameters, needle):
    """joints: [] is the arm chain; absurd gravity, a directory, empty gravity are named."""
    if needle is None:
        session = Session(parameters, namespace='emptyjoints')
        try:
            assert session.get_parameters('joints') == [PANDA]
        finally:
            assert session.close() == 0
        return
    code, output, _ = run_to_exit(parameters)
    assert code == 1 and needle in output, output


def test_17_a_misspelled_parameter_is_warned_about():
    """wrench_timout in the file: a warning naming the closest parameter."""
    session = Session({'robot_model': 'panda', 'wrench_timout': 2.0}, namespace='typo')
    try:
        assert "unknown parameter 'wrench_timout' ignored (did you mean wrench_timeout?)" in \
            session.node.output()
    finally:
        assert session.close() == 0


def test_18_a_description_is_loaded_off_the_executor(context, monkeypatch):
    """The robot_description is built in another thread and swapped in by the node."""
    threads = []
    real = served_model.load_description

    def recording(urdf, options):
        threads.append(threading.current_thread())
        return real(urdf, options)
    monkeypatch.setattr(served_model, 'load_description', recording)
    node = InProcessNode(context, use_robot_description_topic=True)
    try:
        node.node._on_description(String(data=planar_arm_urdf()))
        loader = node.node.loader
        deadline = time.monotonic() + 10.0
        while loader.busy and time.monotonic() < deadline:
            time.sleep(0.01)
        assert threads and threads[0] is not threading.current_thread()
        assert node.node.server.served is None, 'swapped outside the executor'
        node.node._check_stale()
        assert node.node.server.served.model.n == 2
        assert '~/torques' in node.sample(state(['joint1', 'joint2'], [0.1, 0.2]))
    finally:
        node.close()


def test_18_a_description_beyond_the_size_limit_is_refused(context):
    """A description larger than MAX_URDF_BYTES is refused by its length, the model stays."""
    node = InProcessNode(context, robot_model='panda')
    log = node.node.log.logger = Recorder()
    node.node.get_logger = lambda: log
    try:
        big = '<robot name="big">' + ' ' * (MAX_URDF_BYTES + 1) + '</robot>'
        node.node._on_description(String(data=big))
        deadline = time.monotonic() + 10.0
        while node.node.loader.busy and time.monotonic() < deadline:
            time.sleep(0.01)
        node.node._check_stale()
        assert any('MAX_URDF_BYTES' in text for _, text in log.lines), log.lines
        assert node.node.server.served.model.n == 7
    finally:
        node.close()


def catches(pid, sig):
    """Say whether process ``pid`` has a handler for ``sig`` (/proc/<pid>/status SigCgt)."""
    try:
        with open(f'/proc/{pid}/status', encoding='ascii') as stream:
            for line in stream:
                if line.startswith('SigCgt:'):
                    return bool(int(line.split()[1], 16) >> (sig - 1) & 1)
    except OSError:
        pass
    return False


def start_node(namespace):
    """Start dynamics_node (default model) in ``namespace``, its output on a pipe."""
    return subprocess.Popen(node_command() + ['--ros-args', '-r', f'__ns:=/{namespace}'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def wait_until_caught(proc, sig, timeout=20.0):
    """Wait until ``proc`` has a handler for ``sig`` (or exits, or ``timeout`` passes)."""
    deadline = time.monotonic() + timeout
    while not catches(proc.pid, sig) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.001)


def exit_of(proc, timeout=10.0):
    """Return (exit code, output) of ``proc``; the code is None if it had to be killed."""
    try:
        output, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        output, _ = proc.communicate()
        return None, output
    return proc.returncode, output


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize('since, after', [('python', 0.1), ('python', 0.2), ('python', 0.3),
                                          ('python', 0.4), ('handler', 0.0),
                                          ('handler', 0.3), ('handler', 0.8)])
def test_19_a_signal_at_any_moment_of_the_start_is_a_clean_stop(sig, since, after):
    """SIGINT/SIGTERM while importing or starting: exit 0, no traceback, no hang.

    ``after`` counts from the moment the interpreter is up ('python': it catches SIGINT,
    as Python does from its start; the imports of rclpy and Pinocchio then take about
    0.4 s) or from the moment the process catches SIGTERM ('handler'). Before the
    interpreter is up no Python code can handle a signal at all.
    """
    proc = start_node('early')
    watched = signal.SIGINT if since == 'python' else signal.SIGTERM
    wait_until_caught(proc, watched)
    assert catches(proc.pid, watched), f'the process never caught {watched!r}'
    deadline = time.monotonic() + after
    while time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.005)
    proc.send_signal(sig)
    code, output = exit_of(proc)
    assert code is not None, f'still running 10 s after {sig!r} at {after} s:\n{output}'
    assert code == 0, f'exit {code} after {sig!r} at {after} s:\n{output}'
    assert 'Traceback' not in output, output


@pytest.mark.parametrize('second', [signal.SIGINT, signal.SIGTERM])
def test_19_a_second_signal_during_the_stop_is_still_a_clean_stop(second):
    """Ctrl-C twice (or Ctrl-C then SIGTERM) in the first half second: exit 0 every time.

    The first signal starts the stop; the interpreter then restores the default action
    of every handled signal while it finalizes, and a second signal in that window
    ended the process by the signal (exit -2 in 6 of 20 trials at 0.30-0.45 s).
    """
    failures = []
    for k, after in enumerate([0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5]):
        proc = start_node(f'twice{k}')
        wait_until_caught(proc, signal.SIGTERM)
        time.sleep(after)
        proc.send_signal(signal.SIGINT)
        for _ in range(40):  # the second signal somewhere in the stop, until it is over
            time.sleep(0.005)
            if proc.poll() is not None:
                break
            proc.send_signal(second)
        code, output = exit_of(proc)
        if code is None:
            failures.append(f'{after} s: still running 10 s after the signals')
        elif code != 0 or 'Traceback' in output:
            failures.append(f'{after} s: exit {code}\n{output}')
    assert not failures, '\n'.join(failures)


def test_8_joints_off_the_end_effector_branch_are_named_at_start_up():
    """Both Baxter arms in joints: the end effector ends one, the other arm is named."""
    left = ['left_s0', 'left_s1', 'left_e0', 'left_e1', 'left_w0', 'left_w1', 'left_w2']
    right = [name.replace('left', 'right') for name in left]
    node = NodeProcess({'robot_model': 'baxter', 'joints': left + right},
                       namespace='two_arms')
    try:
        deadline = time.monotonic() + 30.0
        while 'do not move end_effector_frame' not in node.output() and node.alive() and \
                time.monotonic() < deadline:
            time.sleep(0.05)
        output = node.output()
        assert 'end effector right_gripper_base_link' in output, output
        assert f"joints {left} do not move end_effector_frame 'right_gripper_base_link'" in \
            output, output
    finally:
        assert node.stop() == 0, node.output()


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_19_a_signal_just_as_serving_starts_is_a_clean_stop(sig):
    """A signal 0-5 ms after the 'serving' line, as the executor starts: exit 0 every time.

    rclpy's own handler shut the context down from another thread while the
    EventsExecutor started; destroyed, it then aborted the process ('Destroying callback
    manager with callbacks remaining', exit -6) in about 1 of 12 trials.
    """
    failures = []
    for k in range(24):
        proc = start_node(f'serving{k}')
        head = ''
        while 'serving' not in head and proc.poll() is None:
            head += proc.stdout.readline()
        time.sleep((k % 6) * 0.001)
        proc.send_signal(sig)
        code, output = exit_of(proc)
        if code is None:
            failures.append(f'trial {k}: still running 10 s after {sig!r}')
        elif code != 0 or 'Traceback' in output or 'Error' in output:
            failures.append(f'trial {k}: exit {code}\n{head}{output}')
    assert not failures, '\n'.join(failures)
