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


"""A guard on the node's hot path that is not a timing test.

The node is built in-process on a private rclpy Context and its joint_states
callback is called directly, with every publisher's ``publish`` replaced by a
recorder: no DDS traffic. The tests check what makes the hot path cheap, so a
later change cannot undo it silently:

- no Python-level loop over joints or matrix entries: a sample of a 14-joint
  model runs exactly as many Python lines as a sample of a 7-joint one;
- no output message allocated per sample: every sample publishes the same
  message objects, whose array fields are the same buffers;
- results identical to the core's :meth:`DynamicsModel.compute`, bit for bit;
- nothing built or published for outputs nobody subscribes to, except ~/torques.
"""

import gc
import itertools
import math
import sys
from unittest import mock

from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from manip_dynamics import DynamicsModel
from manip_dynamics import DynamicsTerms
from manip_dynamics import Friction
from manip_dynamics.core.errors import NonFiniteError
from manip_dynamics.node.dynamics_node import DynamicsNode
from ros_harness import OUTPUT_TOPICS

NAMESPACES = itertools.count()
PANDA = [f'panda_joint{i}' for i in range(1, 8)]
BAXTER = [f'{side}_{j}' for side in ('left', 'right')
          for j in ('s0', 's1', 'e0', 'e1', 'w0', 'w1', 'w2')]
FIELDS = {JointState: ('position', 'velocity', 'effort'), 'Float64MultiArray': ('data',)}


class Harness:
    """A DynamicsNode whose publishers record instead of publishing."""

    def __init__(self, context, robot='panda', joints=None, subscribed=True, **parameters):
        self.model = DynamicsModel.from_robot_name(robot, joints=joints)
        n = self.model.n
        overrides = [Parameter('robot_model', value=robot),
                     Parameter('friction.viscous', value=[0.3] * n),
                     Parameter('friction.coulomb', value=[0.5] * n)]
        if joints:
            overrides.append(Parameter('joints', value=list(joints)))
        overrides += [Parameter(k.replace('__', '.'), value=v) for k, v in parameters.items()]
        self.node = DynamicsNode(context=context, parameter_overrides=overrides,
                                 namespace=f'/hot_path_{next(NAMESPACES)}')
        self.published = []
        self.subscribed = {topic: False for topic in self.node.outputs.publishers}
        self.subscribed.update({topic: subscribed for topic, _ in OUTPUT_TOPICS})
        for topic, publisher in self.node.outputs.publishers.items():
            publisher.publish = lambda msg, t=topic: self.published.append((t, msg))
            publisher.get_subscription_count = lambda t=topic: int(self.subscribed[t])
        self.friction = Friction([0.3] * n, [0.5] * n)

    def sample(self, msg, refresh=False):
        """Run the callback on ``msg``; return {topic: message} of what it published."""
        if refresh:
            self.node.outputs.refresh()  # as after a pause: subscriber counts re-read
        self.published.clear()
        self.node._on_joint_state(msg)
        return dict(self.published)

    def close(self):
        """Destroy the node."""
        self.node.destroy_node()


def state(names, q, qd=None, stamp=(1, 2)):
    """Build a JointState."""
    msg = JointState(name=list(names), position=[float(x) for x in q])
    msg.header.stamp = Time(sec=stamp[0], nanosec=stamp[1])
    if qd is not None:
        msg.velocity = [float(x) for x in qd]
    return msg


def count_lines(call):
    """Return the number of Python line events while running ``call()``.

    The clock the node times itself with is frozen (its running maximum would
    otherwise add a line whenever a sample happens to be the slowest so far)
    and the garbage collector paused (a finalizer of an unrelated object could
    run Python code in the middle): what is left depends on the code path only.
    """
    lines = [0]

    def local(frame, event, arg):
        if event == 'line':
            lines[0] += 1
        return local

    def global_(frame, event, arg):
        return local
    gc.collect()
    gc.disable()
    try:
        with mock.patch('time.perf_counter', lambda: 0.0):
            sys.settrace(global_)
            try:
                call()
            finally:
                sys.settrace(None)
    finally:
        gc.enable()
    return lines[0]


def test_line_count_does_not_grow_with_joints(context):
    """A 14-joint sample runs exactly as many Python lines as a 7-joint one."""
    rng = np.random.default_rng(0)
    counts = {}
    for robot, joints in (('panda', None), ('baxter', BAXTER)):
        harness = Harness(context, robot, joints)
        try:
            names = list(harness.model.joint_names)
            n = len(names)
            msgs = [state(names, rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), (k, 0))
                    for k in range(3)]
            harness.sample(msgs[0], refresh=True)  # first sight of this name list
            counts[robot] = [count_lines(lambda m=m: harness.sample(m, refresh=True))
                             for m in msgs[1:]]
            assert len(harness.published) == len(OUTPUT_TOPICS)
        finally:
            harness.close()
    assert counts['panda'][0] == counts['panda'][1], counts
    assert counts['panda'] == counts['baxter'], (
        f'Python line events per sample, 7 joints {counts["panda"]} vs 14 joints '
        f'{counts["baxter"]}: something on the hot path loops over joints or entries')


def test_no_message_allocated_per_sample(context):
    """Every sample publishes the same message objects with the same array buffers."""
    harness = Harness(context)
    try:
        rng = np.random.default_rng(1)
        first = harness.sample(state(PANDA, rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)))
        assert list(first) == [t for t, _ in OUTPUT_TOPICS], 'every output, ~/torques last'
        buffers = {t: [getattr(m, f) for f in _fields(m)] for t, m in first.items()}
        for k in range(5):
            out = harness.sample(state(PANDA, rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7),
                                       (k, 0)))
            for topic, msg in out.items():
                assert msg is first[topic], f'{topic}: a new message object per sample'
                for field, buffer in zip(_fields(msg), buffers[topic]):
                    assert getattr(msg, field) is buffer, f'{topic}.{field}: a new array'
    finally:
        harness.close()


def _fields(msg):
    return FIELDS[JointState] if isinstance(msg, JointState) else FIELDS['Float64MultiArray']


def _check_identical(out, terms, stamp, command=None):
    """Compare one sample's published messages with core terms, bit for bit."""
    n = terms.q.size
    exact = np.testing.assert_array_equal
    exact(np.asarray(out['~/inertia_matrix'].data).reshape(n, n), terms.B)
    exact(np.asarray(out['~/coriolis_matrix'].data).reshape(n, n), terms.C)
    for topic, value in (('~/gravity_torques', terms.g), ('~/coriolis_torques', terms.coriolis),
                         ('~/friction_torques', terms.friction),
                         ('~/external_torques', terms.external), ('~/torques', terms.tau)):
        exact(out[topic].effort, value, err_msg=topic)
        assert (out[topic].header.stamp.sec, out[topic].header.stamp.nanosec) == stamp
    exact(out['~/torques'].position, terms.q)
    exact(out['~/torques'].velocity, terms.qd)
    exact(out['~/energy'].data, [terms.kinetic, terms.potential])
    exact(out['~/effort_command'].data, terms.tau if command is None else command)


def test_results_identical_to_core(context):
    """Shuffled, extra-joint, wrench and reference-acceleration samples equal compute()."""
    harness = Harness(context, acceleration_source='topic', reference_timeout=0.0,
                      wrench_timeout=0.0)
    try:
        core, friction = harness.model, harness.friction
        rng = np.random.default_rng(2)
        qdd = rng.uniform(-2, 2, 7)
        h = rng.uniform(-5, 5, 6)
        for k in range(6):
            q, qd = rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)
            names = PANDA + ['panda_finger_joint1', 'other']
            pos, vel = list(q) + [0.01, 3.0], list(qd) + [0.0, -1.0]
            order = rng.permutation(len(names))
            msg = state([names[i] for i in order], [pos[i] for i in order],
                        [vel[i] for i in order] if k % 3 else None, (k, 7 * k))
            use_qd = qd if k % 3 else None
            wrench = k >= 2
            if k == 2:
                frame = WrenchStamped()
                frame.header.frame_id = 'panda_link4'
                f, m = frame.wrench.force, frame.wrench.torque
                f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in h)
                harness.node._on_wrench(frame)
            if k == 4:
                harness.node._on_reference(JointTrajectory(
                    joint_names=PANDA, points=[JointTrajectoryPoint(accelerations=list(qdd))]))
            out = harness.sample(msg)
            terms = core.compute(q, use_qd, qdd if k >= 4 else None,
                                 h if wrench else None, 'panda_link4' if wrench else None,
                                 friction)
            _check_identical(out, terms, (k, 7 * k))
    finally:
        harness.close()


def test_command_joints_and_excluded_gravity(context):
    """~/effort_command in command_joints order, tau - g when gravity is excluded."""
    order = PANDA[::-1]
    harness = Harness(context, command_joints=order, command_excludes_gravity=True)
    try:
        rng = np.random.default_rng(3)
        q, qd = rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)
        out = harness.sample(state(PANDA, q, qd))
        terms = harness.model.compute(q, qd, friction=harness.friction)
        _check_identical(out, terms, (1, 2), command=(terms.tau - terms.g)[::-1])
    finally:
        harness.close()


def test_unsubscribed_outputs_are_skipped(context):
    """Only ~/torques goes out while nobody listens; a subscriber is seen after a pause."""
    harness = Harness(context, subscribed=False)
    try:
        q = np.full(7, 0.1)
        assert list(harness.sample(state(PANDA, q), refresh=True)) == ['~/torques']
        harness.subscribed['~/inertia_matrix'] = True
        assert list(harness.sample(state(PANDA, q), refresh=True)) == \
            ['~/inertia_matrix', '~/torques']
        harness.subscribed['~/inertia_matrix'] = False
        assert list(harness.sample(state(PANDA, q), refresh=True)) == ['~/torques']
    finally:
        harness.close()


def test_rejected_sample_publishes_nothing_and_keeps_last_state(context):
    """An overflowing sample is rejected after compute: nothing out, diagnostics unharmed."""
    harness = Harness(context)
    try:
        q, qd = np.full(7, 0.2), np.full(7, 0.1)
        harness.sample(state(PANDA, q, qd))
        assert harness.sample(state(PANDA, np.full(7, 0.3), np.full(7, 1e308))) == {}
        last_q, last_qd = harness.node.server.last_state
        np.testing.assert_array_equal(last_q, q)
        np.testing.assert_array_equal(last_qd, qd)
        out = harness.sample(state(PANDA, q, qd, (5, 5)))
        _check_identical(out, harness.model.compute(q, qd, friction=harness.friction), (5, 5))
    finally:
        harness.close()


def test_compute_into_fills_in_place_and_matches_compute():
    """compute_into writes into the caller's arrays and equals compute() exactly."""
    model = DynamicsModel.from_robot_name('ur5')
    out = DynamicsTerms.empty(model.n)
    names = ('q', 'qd', 'qdd', 'B', 'C', 'g', 'coriolis', 'friction', 'external', 'tau', 'h_e')
    arrays = {name: getattr(out, name) for name in names}
    rng = np.random.default_rng(4)
    friction = Friction(rng.uniform(0, 1, 6), rng.uniform(0, 1, 6), 0.05)
    for k in range(4):
        q, qd, qdd = (rng.uniform(-1, 1, 6) for _ in range(3))
        h = rng.uniform(-1, 1, 6) if k % 2 else None
        got = model.compute_into(out, q, qd, qdd, h, model.end_effector_frame, friction)
        want = model.compute(q, qd, qdd, h, model.end_effector_frame, friction)
        assert got is out
        for name, array in arrays.items():
            assert getattr(out, name) is array, f'{name} was replaced, not filled'
            np.testing.assert_array_equal(array, getattr(want, name), err_msg=name)
        assert (out.kinetic, out.potential) == (want.kinetic, want.potential)
    before = out.tau.copy()
    with pytest.raises(NonFiniteError):
        model.compute_into(out, np.full(6, math.nan))
    np.testing.assert_array_equal(out.tau, before)


def test_only_torques_subscribed_computes_tau_alone_with_the_same_numbers(context):
    """Nobody listens but to ~/torques: the plan is tau alone (one RNEA pass), and tau,
    with friction, a wrench and a reference acceleration, agrees with all outputs
    subscribed to 1e-12."""
    alone = Harness(context, subscribed=False, acceleration_source='topic',
                    reference_timeout=0.0, wrench_timeout=0.0)
    every = Harness(context, subscribed=True, acceleration_source='topic',
                    reference_timeout=0.0, wrench_timeout=0.0)
    try:
        rng = np.random.default_rng(5)
        h = WrenchStamped()
        h.header.frame_id = 'panda_hand'
        f, m = h.wrench.force, h.wrench.torque
        f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in rng.uniform(-5, 5, 6))
        reference = JointTrajectory(joint_names=PANDA, points=[JointTrajectoryPoint(
            accelerations=[float(a) for a in rng.uniform(-2, 2, 7)])])
        for harness in (alone, every):
            harness.node._on_wrench(h)
            harness.node._on_reference(reference)
        for k in range(4):
            msg = state(PANDA, rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7), (k, 1))
            few = alone.sample(msg, refresh=True)
            assert list(few) == ['~/torques']
            assert alone.node.outputs.active(alone.node.server.served, 0.0).plan.wanted == \
                {'tau'}
            tau = np.array(few['~/torques'].effort)
            many = every.sample(msg, refresh=True)
            assert len(many) == len(OUTPUT_TOPICS)
            expected = np.array(many['~/torques'].effort)
            assert np.abs(tau - expected).max() <= 1e-12 * (1 + np.abs(expected).max())
            assert np.array_equal(few['~/torques'].position, many['~/torques'].position)
    finally:
        alone.close()
        every.close()


@pytest.mark.parametrize('topic', [t for t, _ in OUTPUT_TOPICS if t != '~/torques'])
def test_each_output_alone_matches_the_core(context, topic):
    """One output subscribed (besides ~/torques): its values are the core's, to 1e-12."""
    harness = Harness(context, subscribed=False, command_excludes_gravity=True)
    try:
        harness.subscribed[topic] = True
        rng = np.random.default_rng(6)
        q, qd = rng.uniform(-1, 1, 7), rng.uniform(-1, 1, 7)
        out = harness.sample(state(PANDA, q, qd), refresh=True)
        assert list(out) == [topic, '~/torques']
        terms = harness.model.compute(q, qd, friction=harness.friction)
        expected = {'~/inertia_matrix': terms.B.reshape(-1), '~/coriolis_matrix':
                    terms.C.reshape(-1), '~/gravity_torques': terms.g,
                    '~/coriolis_torques': terms.coriolis, '~/friction_torques': terms.friction,
                    '~/external_torques': terms.external,
                    '~/energy': [terms.kinetic, terms.potential],
                    '~/effort_command': terms.tau - terms.g}[topic]
        msg = out[topic]
        got = msg.effort if isinstance(msg, JointState) else msg.data
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12, err_msg=topic)
        np.testing.assert_allclose(out['~/torques'].effort, terms.tau, rtol=1e-12, atol=1e-12)
    finally:
        harness.close()


ESTIMATE_TOPICS = ('~/estimated_external_torques', '~/estimated_wrench', '~/contact')


def estimate_harness(context, robot, joints, estimator):
    """A Harness listening to every output, the estimates too, contact detection on."""
    n = DynamicsModel.from_robot_name(robot, joints=joints).n
    harness = Harness(context, robot, joints, external_torque_estimator=estimator,
                      contact__torque_thresholds=[1e6] * n, contact__force_threshold=1e6)
    for topic in ESTIMATE_TOPICS:
        harness.subscribed[topic] = True
    return harness


#: Regular poses (the wrench estimate is not refused near them).
POSES = {7: np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.7, 0.5]), 14: np.linspace(-0.8, 0.9, 14)}


def effort_state(names, rng, k):
    """A JointState with efforts near a regular pose, stamped k ms after a wall-clock second."""
    n = len(names)
    q = POSES[n] + rng.uniform(-0.1, 0.1, n)
    msg = state(names, q, rng.uniform(-1, 1, n), (1_700_000_000, k * 10**6))
    msg.effort = [float(x) for x in rng.uniform(-5, 5, n)]
    return msg


@pytest.mark.parametrize('estimator', ['momentum_observer', 'inverse_dynamics'])
def test_estimates_line_count_does_not_grow_with_joints(context, estimator):
    """With the estimates, contact detection and the wrench estimate: 7 joints = 14 joints."""
    rng = np.random.default_rng(7)
    counts = {}
    for robot, joints in (('panda', None), ('baxter', BAXTER)):
        harness = estimate_harness(context, robot, joints, estimator)
        try:
            names = list(harness.model.joint_names)
            msgs = [effort_state(names, rng, k) for k in range(4)]
            harness.sample(msgs[0], refresh=True)
            harness.sample(msgs[1], refresh=True)
            counts[robot] = [count_lines(lambda m=m: harness.sample(m, refresh=True))
                             for m in msgs[2:]]
            published = [topic for topic, _ in harness.published]
            assert published[-1] == '~/torques' and set(ESTIMATE_TOPICS) <= set(published)
            assert published.index('~/contact') < published.index('~/torques')
            assert harness.node.server.served.external_torques.samples == 4
        finally:
            harness.close()
    assert counts['panda'][0] == counts['panda'][1], counts
    assert counts['panda'] == counts['baxter'], (
        f'Python line events per sample with the estimates, 7 joints {counts["panda"]} vs '
        f'14 joints {counts["baxter"]}: something on the hot path loops over joints')


def test_estimate_messages_are_not_allocated_per_sample(context):
    """The estimate outputs publish the same message objects and buffers every sample."""
    harness = estimate_harness(context, 'panda', None, 'momentum_observer')
    try:
        rng = np.random.default_rng(8)
        first = harness.sample(effort_state(PANDA, rng, 0), refresh=True)
        assert set(ESTIMATE_TOPICS) <= set(first)
        effort = first['~/estimated_external_torques'].effort
        for k in range(1, 6):
            out = harness.sample(effort_state(PANDA, rng, k))
            for topic in ESTIMATE_TOPICS:
                assert out[topic] is first[topic], f'{topic}: a new message object per sample'
            assert out['~/estimated_external_torques'].effort is effort, 'a new effort array'
    finally:
        harness.close()
