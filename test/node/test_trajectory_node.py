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

"""~/trajectory in dynamics_node: its outputs, in-process, and the hot path while it works.

The trajectory goes in serialized (as the raw subscription hands it over) and the
recorded outputs are decoded by rclpy; the efforts are compared with DynamicsModel.compute
per point with the payload and friction set by hand. The hot-path test serves a 1 kHz
joint_states stream from the test thread (a keep-last-5 queue, as the subscription has)
while the worker processes a 5000-point trajectory, and counts the samples served. One
test sends a trajectory over DDS to a node in this process (the raw subscription and the
serialized publishers).
"""

import time

from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rclpy.serialization import serialize_message
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from checks import assert_allclose
from checks import PANDA_ARM
from inprocess import InProcessNode
from inprocess import state
from manip_dynamics import DynamicsModel
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.limits import effort_limits
from manip_dynamics.node.dynamics_node import DynamicsNode
from manip_dynamics.node.interface import TRAJECTORY_QOS
from manip_dynamics.node.trajectory_feature import CHECK
from manip_dynamics.node.trajectory_feature import EFFORTS
from manip_dynamics.node.trajectory_feature import RETIMED
from trajectories import PANDA_A
from trajectories import PANDA_B
from trajectories import PANDA_COULOMB
from trajectories import PANDA_VISCOUS
from trajectories import rest_to_rest

OUTPUTS = (CHECK, EFFORTS, RETIMED)
TORQUES = '~/torques'
#: The node's configuration: a heavy payload and the demo friction, smoothed sign.
CONFIG = {'payload__mass': 5.0, 'payload__com': [0.0, 0.0, 0.1],
          'friction__viscous': list(PANDA_VISCOUS), 'friction__coulomb': list(PANDA_COULOMB),
          'friction__sign_epsilon': 0.2}
#: The planner's joint order: reversed, with a finger joint the node does not serve.
PLANNER = ['panda_finger_joint1'] + list(reversed(PANDA_ARM))


def reference(mass=5.0):
    """Return (model, friction) as CONFIG describes them, set by hand."""
    model = DynamicsModel.from_robot_name('panda')
    model.set_payload(mass, (0.0, 0.0, 0.1))
    return model, Friction(PANDA_VISCOUS, PANDA_COULOMB, 0.2)


def planned(duration=1.4, count=29):
    """Return a JointTrajectory in the planner's order (finger values NaN: not read)."""
    t, q, qd, qdd = rest_to_rest(PANDA_A, PANDA_B, duration, count)
    msg = JointTrajectory(joint_names=list(PLANNER))
    msg.header.frame_id = 'panda_link0'
    msg.header.stamp.sec = 42
    points = []
    for i in range(count):
        ns = int(round(t[i] * 1e9))
        point = JointTrajectoryPoint()
        point.positions = [float('nan')] + [float(x) for x in q[i][::-1]]
        point.velocities = [0.0] + [float(x) for x in qd[i][::-1]]
        point.accelerations = [0.0] + [float(x) for x in qdd[i][::-1]]
        point.effort = [1e9] * 8  # ignored
        point.time_from_start.sec, point.time_from_start.nanosec = ns // 10 ** 9, ns % 10 ** 9
        points.append(point)
    msg.points = points
    return msg


class Recorder:
    """The trajectory outputs of an in-process node, recorded; subscribers as chosen."""

    def __init__(self, node, subscribed=OUTPUTS):
        self.feature = node.node.trajectory
        self.published = []
        for topic in OUTPUTS:
            publisher = node.node.topics[topic]
            publisher.publish = lambda msg, t=topic: self.published.append((t, msg))
            publisher.get_subscription_count = lambda t=topic: int(t in subscribed)

    def send(self, msg, timeout=10.0):
        """Hand a message (or bytes) over as the raw subscription does; wait for its check."""
        raw = msg if isinstance(msg, bytes) else serialize_message(msg)
        before = self.feature.answered
        self.feature.on_trajectory(raw)
        deadline = time.monotonic() + timeout
        while self.feature.answered == before or not self.feature.idle():
            assert time.monotonic() < deadline, 'no ~/trajectory_check within the timeout'
            time.sleep(0.005)

    def take(self):
        """Return {topic: message} published since the last take (bytes decoded)."""
        out = {}
        for topic, msg in self.published:
            out[topic] = deserialize_message(msg, JointTrajectory) if isinstance(msg, bytes) \
                else msg
        self.published.clear()
        return out


@pytest.fixture
def node(context):
    """An in-process node with CONFIG, closed afterwards."""
    created = InProcessNode(context, **CONFIG)
    yield created
    created.close()


def values(status):
    """Return a DiagnosticStatus's values as a dict."""
    return {kv.key: kv.value for kv in status.values}


def test_efforts_check_and_retimed(node):
    """The three outputs of a trajectory over the limits, against the seed's route."""
    recorder = Recorder(node)
    msg = planned()
    recorder.send(msg)
    out = recorder.take()
    assert list(out) == [EFFORTS, RETIMED, CHECK], 'the check comes last'
    check = out[CHECK]
    assert check.level == DiagnosticStatus.ERROR
    assert check.name == f'{node.node.get_fully_qualified_name()}: trajectory'
    v = values(check)
    assert v['points'] == '29' and v['worst_joint'] == 'panda_joint2'
    k = float(v['time_scale'])
    assert 1.3 < k < 1.4
    model, friction = reference()
    efforts = out[EFFORTS]
    assert list(efforts.joint_names) == list(PANDA_ARM)
    assert efforts.header == msg.header
    worst = 0.0
    for i, (sent, got) in enumerate(zip(msg.points, efforts.points)):
        q = np.array(sent.positions)[:0:-1]
        assert list(got.positions) == list(q)
        assert got.time_from_start == sent.time_from_start
        tau = model.compute(q, np.array(sent.velocities)[:0:-1],
                            np.array(sent.accelerations)[:0:-1], friction=friction).tau
        assert_allclose(got.effort, tau, 1e-9, f'effort of point {i}')
        ratio = np.abs(tau) / effort_limits(model)
        worst = max(worst, ratio.max())
        if ratio.max() == worst:
            worst_point = i
    assert float(v['worst_ratio']) == pytest.approx(worst, rel=1e-12)
    assert int(v['worst_point']) == worst_point
    retimed = out[RETIMED]
    assert retimed.header == msg.header and len(retimed.points) == 29
    for point in retimed.points:
        tau = model.compute(point.positions, point.velocities, point.accelerations,
                            friction=friction).tau
        assert (np.abs(tau) <= effort_limits(model)).all()
        assert_allclose(point.effort, tau, 1e-9, 'retimed effort')


def test_time_optimal_on_a_parameter_change(node):
    """trajectory.retiming switches at run time; retimed_duration joins the check."""
    recorder = Recorder(node)
    result = node.node.set_parameters([Parameter('trajectory.retiming',
                                                 value='time_optimal')])
    assert result[0].successful
    recorder.send(planned())
    out = recorder.take()
    duration = float(values(out[CHECK])['retimed_duration'])
    last = out[RETIMED].points[-1].time_from_start
    assert abs(last.sec + 1e-9 * last.nanosec - duration) < 1e-6
    assert duration < float(values(out[CHECK])['time_scale']) * 1.4


def test_outputs_only_while_subscribed(node):
    """Nobody subscribes: only the check is published."""
    recorder = Recorder(node, subscribed=())
    recorder.send(planned())
    assert list(recorder.take()) == [CHECK]


@pytest.mark.parametrize('change, expected', [
    (lambda m: m.joint_names.__setitem__(1, 'panda_joint1'), "'panda_joint1' appears twice"),
    (lambda m: m.points[3].velocities.pop(), 'point 3: velocities has 7 entries for 8'),
    (lambda m: [setattr(p, 'accelerations', []) for p in m.points],
     'point 0: accelerations has 0 entries for 8 joint_names'),
    (lambda m: m.points[5].accelerations.__setitem__(2, float('inf')),
     "point 5: accelerations of 'panda_joint6' is not finite"),
    (lambda m: setattr(m.points[7], 'time_from_start', m.points[6].time_from_start),
     'point 7: time_from_start'),
])
def test_refused_trajectories_get_one_error_check(node, change, expected):
    """A trajectory that cannot be served: one ERROR check naming it, nothing else."""
    recorder = Recorder(node)
    msg = planned()
    change(msg)
    recorder.send(msg)
    out = recorder.take()
    assert list(out) == [CHECK]
    assert out[CHECK].level == DiagnosticStatus.ERROR
    assert expected in out[CHECK].message, out[CHECK].message


def test_the_payload_is_the_one_configured_at_arrival(node):
    """A payload change after the trajectory arrived does not reach its efforts."""
    recorder = Recorder(node)
    feature = recorder.feature
    with feature._ready:  # the worker waits until the change is made
        feature.on_trajectory(serialize_message(planned()))
        assert node.node.set_parameters([Parameter('payload.mass', value=0.0)])[0].successful
    recorder.send(planned())
    first, second = [m for t, m in recorder.published if t == EFFORTS]
    model, friction = reference(5.0)
    light, _ = reference(0.0)
    point = deserialize_message(first, JointTrajectory).points[20]
    args = (point.positions, point.velocities, point.accelerations)
    assert_allclose(point.effort, model.compute(*args, friction=friction).tau, 1e-9, '5 kg')
    point = deserialize_message(second, JointTrajectory).points[20]
    assert_allclose(point.effort, light.compute(*args, friction=friction).tau, 1e-9, '0 kg')


def serve_at_1khz(node, sample, busy, limit=5.0):
    """Serve joint_states arriving at 1 kHz (keep-last 5) while busy(): (served, arrived)."""
    arrived = served = 0
    start = time.monotonic()
    next_arrival = start + 0.001
    while busy():
        assert time.monotonic() - start < limit, 'the outputs took more than 5 s'
        now = time.monotonic()
        due = 0
        while next_arrival <= now:
            due += 1
            next_arrival += 0.001
        arrived += due
        for _ in range(min(due, 5)):  # keep-last 5: older samples are dropped
            assert TORQUES in node.sample(sample)
            served += 1
        time.sleep(0.0002)
    return served, arrived


def test_the_hot_path_keeps_serving_during_a_5000_point_trajectory(node):
    """Samples arriving at 1 kHz are served while the worker processes the trajectory.

    Processing on the executor would serve none of them until it is done. The share served
    is compared with the share served in a window without a trajectory just before, so that
    a machine busy with other work does not decide the outcome.
    """
    recorder = Recorder(node)
    big = serialize_message(planned(duration=5.0, count=5000))
    sample = state(PANDA_ARM, PANDA_A, np.zeros(7))
    for _ in range(100):
        node.sample(sample)
    end = time.monotonic() + 0.3
    served0, arrived0 = serve_at_1khz(node, sample, lambda: time.monotonic() < end)
    feature = recorder.feature
    feature.on_trajectory(big)
    served, arrived = serve_at_1khz(node, sample,
                                    lambda: feature.answered == 0 or not feature.idle())
    assert arrived >= 20, 'the trajectory was processed too fast to tell anything'
    quiet = served0 / max(arrived0, 1)
    assert served / arrived >= 0.5 * quiet, \
        f'{served} of {arrived} samples served while it ran, {served0} of {arrived0} before'
    out = recorder.take()
    assert values(out[CHECK])['points'] == '5000' and len(out[EFFORTS].points) == 5000


def test_over_dds(context):
    """A trajectory published to a node in this process: its check and efforts arrive."""
    node = DynamicsNode(context=context, namespace='/trajectory_dds', parameter_overrides=[
        Parameter(k.replace('__', '.'), value=v) for k, v in CONFIG.items()])
    probe = Node('trajectory_probe', context=context)
    got = {}
    probe.create_subscription(DiagnosticStatus, '/trajectory_dds/dynamics_node' + CHECK[1:],
                              lambda m: got.setdefault(CHECK, m), TRAJECTORY_QOS)
    probe.create_subscription(JointTrajectory, '/trajectory_dds/dynamics_node' + EFFORTS[1:],
                              lambda m: got.setdefault(EFFORTS, m), TRAJECTORY_QOS)
    publisher = probe.create_publisher(JointTrajectory, '/trajectory_dds/dynamics_node/'
                                       'trajectory', TRAJECTORY_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(probe)
    try:
        deadline = time.monotonic() + 15.0
        while publisher.get_subscription_count() == 0 or \
                node.topics[EFFORTS].get_subscription_count() == 0:
            assert time.monotonic() < deadline, 'discovery timed out'
            executor.spin_once(timeout_sec=0.01)
        publisher.publish(planned())
        while len(got) < 2:
            assert time.monotonic() < deadline, f'only {list(got)} arrived'
            executor.spin_once(timeout_sec=0.01)
    finally:
        executor.shutdown()
        node.destroy_node()
        probe.destroy_node()
    assert got[CHECK].level == DiagnosticStatus.ERROR
    assert len(got[EFFORTS].points) == 29 and got[EFFORTS].points[0].effort
