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

"""The model from the robot_description topic: waiting, loading, refusing, swapping.

With use_robot_description_topic the node waits for a URDF; it builds each one off the
executor and swaps it in between two samples. A description that is not valid, does
not have the configured joints or is too large is refused and the current model kept.
A new robot takes over everything sized for the model: the per-model parameters get
its values, the latched wrench and reference of the old one are dropped, ~/payload is
published in its frame; a ros2 param dump taken while waiting restarts a node that
waits again. In-process (test/node/inprocess.py), but for the latched topic itself:
one real node over DDS gets a URDF published before and after it subscribed.
"""

import re
import threading
import time

import numpy as np
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint
import yaml

from checks import planar_arm_urdf
from inprocess import command_line_node
from inprocess import InProcessNode
from inprocess import state
from manip_dynamics import DynamicsModel
from manip_dynamics.core.robot_model import MAX_URDF_BYTES
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name
from manip_dynamics.node import served_model
from ros_harness import joint_state
from ros_harness import Probe
from ros_harness import Session
from ros_harness import wrench

PANDA = [f'panda_joint{i}' for i in range(1, 8)]
PANDA_URDF = urdf_from_file(urdf_path_from_robot_name('panda'))
UR5_URDF = urdf_from_file(urdf_path_from_robot_name('ur5'))


def test_a_new_robot_takes_over_everything_sized_for_the_model(context):
    """Topic mode: parameters get the model's values; a new robot drops the old state."""
    node = InProcessNode(context, subscribed=['~/external_torques'],
                         use_robot_description_topic=True, wrench_timeout=0.0,
                         acceleration_source='topic', reference_timeout=0.0,
                         friction__viscous=[0.1] * 7)
    log = node.record_log()
    try:
        node.description(PANDA_URDF)
        names = ('joints', 'end_effector_frame', 'armature', 'command_joints',
                 'friction.viscous', 'friction.coulomb')
        joints, ee, armature, command, viscous, coulomb = node.get_parameters(*names)
        assert joints == PANDA and command == PANDA and ee == 'panda_hand'
        assert armature == [0.0] * 7 and viscous == [0.1] * 7 and coulomb == [0.0] * 7
        node.deliver('~/external_wrench', wrench('panda_link5', [0.0, 0.0, -10.0, 0, 0, 0]))
        node.deliver('~/reference_acceleration', JointTrajectory(
            joint_names=PANDA, points=[JointTrajectoryPoint(accelerations=[1.0] * 7)]))
        out = node.sample(state(PANDA, np.full(7, 0.2)))
        assert np.any(out['~/external_torques'].effort), 'the wrench was not applied'
        node.description(planar_arm_urdf())
        assert log.has('serving 2 joints'), log.lines
        out = node.sample(state(['joint1', 'joint2'], [0.3, -0.4], stamp=(50, 0)))
        assert not np.any(out['~/external_torques'].effort), 'the old wrench was applied'
        planar = DynamicsModel.from_urdf(planar_arm_urdf())
        np.testing.assert_allclose(out['~/torques'].effort, planar.gravity_torques([0.3, -0.4]),
                                   atol=1e-9, err_msg='qdd of the old reference was used')
        joints, ee, armature, command, viscous, coulomb = node.get_parameters(*names)
        assert joints == ['joint1', 'joint2'] and command == joints
        assert viscous == [0.0, 0.0] and armature == [0.0, 0.0]
        assert log.has('friction.viscous is zeros'), log.lines
        diagnostics = node.diagnostics()
        assert any(s.name.endswith(': model') for s in diagnostics.status)
        assert not log.texts('ERROR'), log.lines
    finally:
        node.close()


def test_a_description_is_loaded_off_the_executor(context, monkeypatch):
    """The robot_description is built in another thread and swapped in by the node."""
    threads = []
    real = served_model.load_description

    def recording(urdf, options):
        threads.append(threading.current_thread())
        return real(urdf, options)
    monkeypatch.setattr(served_model, 'load_description', recording)
    node = InProcessNode(context, use_robot_description_topic=True)
    try:
        assert node.sample(state(['joint1', 'joint2'], [0.1, 0.2])) == {}, 'served no model'
        node.deliver('robot_description', String(data=planar_arm_urdf()))
        loader = node.node.loader
        deadline = time.monotonic() + 10.0
        while loader.busy and time.monotonic() < deadline:
            time.sleep(0.01)
        assert threads and threads[0] is not threading.current_thread()
        assert node.node.server.served is None, 'swapped outside the executor'
        node.run_timers()
        assert node.node.server.served.model.n == 2
        assert '~/torques' in node.sample(state(['joint1', 'joint2'], [0.1, 0.2]))
    finally:
        node.close()


def test_a_description_beyond_the_size_limit_is_refused(context):
    """A description larger than MAX_URDF_BYTES is refused by its length, the model stays."""
    node = InProcessNode(context, use_robot_description_topic=True)
    log = node.record_log()
    try:
        node.description(PANDA_URDF)
        node.description('<robot name="big">' + ' ' * (MAX_URDF_BYTES + 1) + '</robot>')
        assert log.has('MAX_URDF_BYTES'), log.lines
        assert node.node.server.served.model.n == 7
    finally:
        node.close()


def test_faulty_descriptions_are_refused_and_a_valid_one_swaps_between_samples(context):
    """Invalid or incomplete descriptions are refused; a valid one swaps between samples."""
    heavier = re.sub(r'(<link name="forearm_link">.*?<mass value=")([0-9.]+)',
                     lambda m: m.group(1) + str(float(m.group(2)) + 5.0), UR5_URDF, count=1,
                     flags=re.S)
    assert heavier != UR5_URDF
    joints = list(DynamicsModel.from_urdf(UR5_URDF).joint_names)
    node = InProcessNode(context, subscribed=['~/gravity_torques'],
                         use_robot_description_topic=True, joints=joints)
    log = node.record_log()
    try:
        node.description(UR5_URDF)
        q = np.array([0.3, -1.1, 1.4, -0.2, 0.5, 0.1])
        g_old = DynamicsModel.from_urdf(UR5_URDF).gravity_torques(q)
        g_new = DynamicsModel.from_urdf(heavier).gravity_torques(q)
        assert not np.allclose(g_old, g_new)

        def gravity_now(k=0):
            out = node.sample(state(joints, q, stamp=(k, 0)))
            return np.asarray(out['~/gravity_torques'].effort)
        np.testing.assert_allclose(gravity_now(), g_old, atol=1e-12)
        for bad, needle in (('<robot name="x"><link name="a">', 'not valid XML'),
                            (PANDA_URDF, "unknown joint 'shoulder_pan_joint'")):
            node.description(bad)
            assert log.has(needle), log.lines
            np.testing.assert_allclose(gravity_now(), g_old, atol=1e-12)
        # While the heavier arm loads, samples keep coming; each is of one model.
        node.deliver('robot_description', String(data=heavier))
        seen = []
        k = 0
        deadline = time.monotonic() + 20.0
        while not seen or not np.allclose(seen[-1], g_new, atol=1e-12):
            assert time.monotonic() < deadline, 'the heavier arm was never served'
            k += 1
            seen.append(gravity_now(k))
            if k % 5 == 0:
                node.run_timers()  # the executor's timer swaps a loaded model in
        for g in seen:
            assert np.allclose(g, g_old, atol=1e-12) or np.allclose(g, g_new, atol=1e-12), \
                'a sample mixed two models'
    finally:
        node.close()


def test_payload_is_published_when_a_model_arrives(context):
    """No ~/payload before a model; a robot_description brings one, in its frame."""
    node = InProcessNode(context, use_robot_description_topic=True, payload__mass=0.8,
                         payload__com=[0.0, 0.0, 0.02])
    try:
        assert not node.messages('~/payload'), 'a payload message before any model'
        node.description(PANDA_URDF)
        msg = node.messages('~/payload')[-1]
        assert msg.header.frame_id == 'panda_hand'
        i = msg.inertia
        assert (i.m, i.com.x, i.com.y, i.com.z) == (0.8, 0.0, 0.0, 0.02)
    finally:
        node.close()


def test_a_dump_taken_while_waiting_restarts_a_node_that_waits(context, tmp_path, capfd):
    """While waiting for robot_description, the dump has every value (not an empty one).

    The per-model parameters (joints, friction.*, ...) have no value yet: listed, they
    would make get_parameters answer nothing, so ros2 param dump would print an empty
    mapping, and a restart from it would serve the default Panda.
    """
    node = InProcessNode(context, use_robot_description_topic=True, wrench_timeout=0.7)
    try:
        names = node.list_parameters()
        values = node.get_parameters(*names)
        assert len(values) == len(names), 'get_parameters answered nothing for some name'
        dumped = dict(zip(names, values))
        assert dumped['use_robot_description_topic'] is True
        assert dumped['wrench_timeout'] == 0.7
        assert 'joints' not in dumped, 'a parameter without a value is listed'
    finally:
        node.close()
    path = tmp_path / 'dump.yaml'
    path.write_text(yaml.safe_dump({'/**/dynamics_node': {'ros__parameters': dumped}}))
    capfd.readouterr()
    with command_line_node(['--params-file', str(path)]) as restarted:
        assert restarted.node.server.served is None, 'the restart did not wait'
        assert restarted.get_parameters('wrench_timeout') == [0.7]
    assert 'waiting for the robot_description topic' in capfd.readouterr().err


def test_the_latched_description_reaches_a_node_started_after_it_over_dds():
    """Over DDS: a URDF published before the node started is served; a broken one refused.

    The URDF goes out once on a transient-local publisher, as robot_state_publisher's:
    the node, subscribing later, still gets it.
    """
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    core = DynamicsModel.from_urdf(UR5_URDF)
    q = np.full(6, 0.4)
    publisher = Probe()
    try:
        description = publisher.publisher('/description/robot_description', String, latched)
        description.publish(String(data=UR5_URDF))
        session = Session({'use_robot_description_topic': True, 'robot_model': 'panda'},
                          namespace='description')
        try:
            out = session.exchange(joint_state(core.joint_names, q))
            np.testing.assert_allclose(out['gravity_torques'].effort, core.gravity_torques(q),
                                       atol=1e-12)
            description.publish(String(data='<robot name="broken"><link name="a"/>'))
            session.probe.spin_until(lambda: 'robot_description topic rejected' in
                                     session.node.output(), 10.0, 'rejection', session.node)
            out = session.exchange(joint_state(core.joint_names, q, stamp=(20, 0)))
            np.testing.assert_allclose(out['gravity_torques'].effort, core.gravity_torques(q),
                                       atol=1e-12)
        finally:
            assert session.close() == 0, session.node.output()
    finally:
        publisher.close()
