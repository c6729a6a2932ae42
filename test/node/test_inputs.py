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

"""How the node uses its inputs over time, in-process (test/node/inprocess.py).

The wrench is latched until wrench_timeout and stays expired; the reference acceleration
must name the model's joints; a differentiated acceleration is the filtered derivative
of the stamped velocities; ~/effort_command follows command_joints; joint states of
another device are ignored quietly while a partial arm is warned about, each kind of
fault throttled on its own; zero and backwards stamps are still samples; and joint
states that stop make the node warn and publish nothing until the next one. The
callbacks are the node's own, called as its executor would; time is the wall clock.
"""

import math
import time

import numpy as np
from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from inprocess import InProcessNode
from inprocess import state
from manip_dynamics import DynamicsModel
from ros_harness import wrench

PANDA = [f'panda_joint{i}' for i in range(1, 8)]


def test_a_wrench_older_than_wrench_timeout_is_no_longer_applied(context):
    """A wrench is applied until wrench_timeout has passed since it arrived, then not."""
    node = InProcessNode(context, subscribed=['~/external_torques'], robot_model='ur5',
                         end_effector_frame='tool0', wrench_timeout=0.3)
    try:
        core = DynamicsModel.from_robot_name('ur5', end_effector_frame='tool0')
        q = np.array([0.1, -1.0, 1.2, -0.4, 0.3, 0.2])
        h = [0.0, 0.0, -20.0, 0.0, 0.0, 0.0]
        node.deliver('~/external_wrench', wrench('world', h))
        arrived = time.monotonic()
        out = node.sample(state(core.joint_names, q))
        np.testing.assert_allclose(out['~/external_torques'].effort,
                                   core.compute(q, h_e=h).external, atol=1e-9)
        assert time.monotonic() - arrived < 0.3, 'too slow to see the wrench applied'
        while time.monotonic() - arrived <= 0.35:  # the wrench ages past its timeout
            time.sleep(0.01)
        out = node.sample(state(core.joint_names, q, stamp=(2, 0)))
        assert not np.any(out['~/external_torques'].effort), 'an expired wrench was applied'
    finally:
        node.close()


def test_an_expired_wrench_does_not_come_back(context):
    """A wrench older than wrench_timeout stays expired when the timeout is set to 0."""
    node = InProcessNode(context, subscribed=['~/external_torques'], robot_model='panda',
                         wrench_timeout=0.1)
    try:
        node.deliver('~/external_wrench', wrench('panda_link0', [0, 0, -20.0, 0, 0, 0]))
        applied = node.sample(state(PANDA, np.full(7, 0.3)))
        assert np.any(applied['~/external_torques'].effort)
        deadline = time.monotonic() + 0.15
        while time.monotonic() < deadline:  # the wrench ages past its timeout
            time.sleep(0.01)
        node.run_timers()  # the periodic check notices the expiry on its own
        result = node.node.set_parameters([Parameter('wrench_timeout', value=0.0)])
        assert result[0].successful
        again = node.sample(state(PANDA, np.full(7, 0.3), stamp=(2, 0)))
        assert not np.any(again['~/external_torques'].effort), 'an expired wrench came back'
    finally:
        node.close()


def test_a_wrench_expires_while_samples_keep_coming(context):
    """A 500 Hz stream: the wrench stops being applied after wrench_timeout, for good."""
    node = InProcessNode(context, subscribed=['~/external_torques'], robot_model='panda',
                         wrench_timeout=0.2)
    try:
        q = np.full(7, 0.2)
        node.sample(state(PANDA, q, stamp=(0, 0)))
        received = time.monotonic()  # the node takes its own time of arrival after this
        node.deliver('~/external_wrench', wrench('panda_link0', [0, 0, -30.0, 0, 0, 0]))
        samples = []   # (sent, answered [s] since received, applied)
        timers = received
        k = 0
        while time.monotonic() - received < 0.6:
            k += 1
            sent = time.monotonic()
            out = node.sample(state(PANDA, q, stamp=(k // 500, (k % 500) * 2_000_000)))
            samples.append((sent - received, time.monotonic() - received,
                            bool(np.any(out['~/external_torques'].effort))))
            if time.monotonic() - timers >= 0.05:  # the node's 50 ms timer meanwhile
                node.run_timers()
                timers = time.monotonic()
            time.sleep(max(0.0, k / 500.0 - (time.monotonic() - received)))
        flags = [a for _, _, a in samples]
        assert flags[0], 'the wrench was not applied to the first sample'
        first_off = flags.index(False)
        assert not any(flags[first_off:]), 'applied again after it expired'
        # Applied: the node saw it at most 0.2 s old, so it was sent before 0.2 s had
        # passed; not applied: more than 0.2 s old, so answered after 0.2 s.
        assert samples[first_off - 1][0] <= 0.2 + 1e-3, samples[first_off - 1]
        assert samples[first_off][1] > 0.2, samples[first_off]
    finally:
        node.close()


def test_command_joints_order_the_effort_command_and_can_leave_gravity_out(context):
    """~/effort_command follows command_joints and leaves g out when asked."""
    command = list(reversed(PANDA))
    node = InProcessNode(context, subscribed=['~/effort_command'], robot_model='panda',
                         command_joints=command, command_excludes_gravity=True)
    try:
        core = DynamicsModel.from_robot_name('panda')
        q = np.linspace(0.1, 0.7, 7)
        qd = np.linspace(-0.3, 0.3, 7)
        out = node.sample(state(PANDA, q, qd))
        terms = core.compute(q, qd)
        dims = out['~/effort_command'].layout.dim
        assert [d.size for d in dims] == [7]
        np.testing.assert_allclose(out['~/effort_command'].data, (terms.tau - terms.g)[::-1],
                                   atol=1e-12)
        np.testing.assert_allclose(out['~/torques'].effort, terms.tau, atol=1e-12)
        results = node.set_parameters(command_excludes_gravity=False)
        assert results[0].successful
        out = node.sample(state(PANDA, q, qd, stamp=(2, 0)))
        np.testing.assert_allclose(out['~/effort_command'].data, terms.tau[::-1], atol=1e-12)
    finally:
        node.close()


def test_a_differentiated_acceleration_is_the_filtered_derivative_of_velocity(context):
    """acceleration_source differentiate: qdd from stamped velocities, filtered."""
    cutoff = 5.0
    node = InProcessNode(context, robot_model='panda', acceleration_source='differentiate',
                         acceleration_filter_cutoff=cutoff)
    try:
        core = DynamicsModel.from_robot_name('panda')
        q = np.full(7, 0.1)
        node.sample(state(PANDA, q, np.zeros(7), stamp=(10, 0)))
        out = node.sample(state(PANDA, q, np.zeros(7), stamp=(11, 0)))
        np.testing.assert_allclose(out['~/torques'].effort, core.gravity_torques(q), atol=1e-9)
        qd = np.full(7, 0.01)
        out = node.sample(state(PANDA, q, qd, stamp=(11, 10_000_000)))
        dt = 0.01
        alpha = dt / (dt + 1.0 / (2 * math.pi * cutoff))
        qdd = alpha * qd / dt
        np.testing.assert_allclose(out['~/torques'].effort, core.compute(q, qd, qdd).tau,
                                   atol=1e-9)
        # a non-increasing stamp gives qdd = 0
        out = node.sample(state(PANDA, q, qd, stamp=(11, 0)))
        np.testing.assert_allclose(out['~/torques'].effort, core.compute(q, qd).tau, atol=1e-9)
    finally:
        node.close()


def test_a_reference_naming_an_unknown_joint_is_rejected(context):
    """A reference with a joint the model does not have is refused (and not used)."""
    node = InProcessNode(context, robot_model='panda', acceleration_source='topic')
    log = node.record_log()
    try:
        node.deliver('~/reference_acceleration', JointTrajectory(
            joint_names=PANDA + ['extra'],
            points=[JointTrajectoryPoint(accelerations=[1.0] * 8)]))
        assert node.node.reference.rejected == 1
        assert "unknown joint(s) ['extra']" in log.lines[-1][1]
        model = DynamicsModel.from_robot_name('panda')
        q = np.full(7, 0.1)
        out = node.sample(state(PANDA, q))
        np.testing.assert_allclose(out['~/torques'].effort, model.gravity_torques(q),
                                   atol=1e-9, err_msg='the rejected reference was used')
    finally:
        node.close()


def test_samples_of_another_device_are_ignored_quietly(context):
    """A gripper's own joint states: ignored and counted, no warning; a partial arm: warned."""
    node = InProcessNode(context, robot_model='panda')
    log = node.record_log()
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


def test_warnings_are_throttled_per_kind_of_fault(context):
    """A missing-joint flood does not hide a NaN rejection; stale/resumed are throttled."""
    node = InProcessNode(context, robot_model='panda', joint_state_timeout=0.001)
    log = node.record_log()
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
            node.run_timers()
        assert node.node.staleness.episodes == 30
        stale = [t for level, t in log.lines if 'no joint_states' in t]
        resumed = [t for level, t in log.lines if 'resumed' in t]
        assert len(stale) == 1 and len(resumed) <= 1, log.lines
    finally:
        node.close()


def test_zero_and_backwards_stamps_are_served(context):
    """Zero and backwards stamps are still valid samples: served, with the stamp copied."""
    node = InProcessNode(context, robot_model='panda')
    try:
        for stamp in ((100, 0), (0, 0), (50, 0)):
            out = node.sample(state(PANDA, np.full(7, 0.2), stamp=stamp))
            assert (out['~/torques'].header.stamp.sec,
                    out['~/torques'].header.stamp.nanosec) == stamp
    finally:
        node.close()


def test_stale_joint_states_warn_and_publish_nothing(context):
    """joint_states stopping: a warning and a stale diagnostic; nothing until the next one."""
    node = InProcessNode(context, robot_model='panda', joint_state_timeout=0.2,
                         diagnostics_period=0.1)
    log = node.record_log()
    try:
        for k in range(10):
            node.sample(state(PANDA, np.zeros(7), stamp=(1, k)))
        last = time.monotonic()
        while time.monotonic() - last <= 0.25:  # joint_states stop for longer than 0.2 s
            time.sleep(0.01)
        node.published.clear()
        diagnostics = node.diagnostics()
        assert any('no joint_states for' in text for text in log.texts()), log.lines
        assert not node.published, 'published without a new sample'
        status = next(s for s in diagnostics.status if s.name.endswith(': joint_states'))
        assert status.level == status.WARN and status.message.startswith('stale'), status
        out = node.sample(state(PANDA, np.zeros(7), stamp=(9, 9)))
        assert out['~/torques'].header.stamp.sec == 9
        assert any('joint_states resumed' in text for text in log.texts()), log.lines
    finally:
        node.close()
