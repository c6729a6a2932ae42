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


"""Fuzzing a running dynamics_node over DDS with malformed messages of every class.

More than 10,000 bad JointState, WrenchStamped and JointTrajectory messages
go to one node, paced by its answers to a valid sample after every few, so that
it handles every one. Afterwards it must be alive, must have counted each,
must not have published a single NaN or infinity on any topic, must answer the
next valid sample correctly within a second, and must have logged throttled
warnings rather than one line per bad message.
"""

import math
import re
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from manip_dynamics import DynamicsModel
from ros_harness import joint_state
from ros_harness import Session
from ros_harness import wrench

PANDA = [f'panda_joint{i}' for i in range(1, 8)]
MESSAGES = 10_500
HUGE = 100_000
#: Bad messages per topic between two valid markers (the readers keep the last 5).
CHUNK = 4
#: Stamp seconds of the markers (the fuzz's own valid stamps are 0 and 5).
MARKER_SEC = 7


def bad_joint_states(rng):
    """Yield malformed (or hostile but valid) JointState messages, cycling over classes."""
    q = list(rng.uniform(-1.0, 1.0, 7))
    classes = [
        lambda: JointState(name=PANDA, position=q[:-1]),                     # lengths
        lambda: JointState(name=PANDA, position=q, velocity=q[:3]),
        lambda: JointState(name=PANDA, position=[math.nan] + q[1:]),         # NaN / Inf
        lambda: JointState(name=PANDA, position=q, velocity=[math.inf] * 7),
        lambda: JointState(name=PANDA, position=[1e308] * 7, velocity=[1e308] * 7),
        lambda: JointState(name=PANDA, position=q, velocity=[-1e308] * 7),
        lambda: JointState(name=['nobody'] * 7, position=q),                 # names
        lambda: JointState(name=PANDA + [PANDA[0]], position=q + [0.0]),
        lambda: JointState(name=[''] * 7, position=q),
        lambda: JointState(name=[], position=[]),
        lambda: JointState(name=PANDA[1:], position=q[1:]),                  # missing joint
        lambda: JointState(name=PANDA, position=[]),
        lambda: joint_state(PANDA, q, stamp=(0, 0)),                         # zero stamp
        lambda: joint_state(PANDA, q, stamp=(5, 0)),                         # backwards
    ]
    while True:
        for make in classes:
            yield make()


def huge_joint_state():
    """A JointState with 100,000-element arrays (and the configured joints missing)."""
    names = [f'j{i}' for i in range(HUGE)]
    return JointState(name=names, position=np.zeros(HUGE).tolist())


def bad_wrenches():
    """Yield WrenchStamped with NaN, an unknown frame and an empty frame."""
    while True:
        yield wrench('panda_link0', [math.nan, 0, 0, 0, 0, 0])
        yield wrench('no_such_frame', [1, 2, 3, 4, 5, 6])
        yield wrench('', [1, 2, 3, 4, 5, 6])
        yield wrench('panda_hand', [0, 0, 0, math.inf, 0, 0])


def bad_references():
    """Yield JointTrajectory references with wrong names, lengths or values."""
    while True:
        yield JointTrajectory(joint_names=['x'] * 7,
                              points=[JointTrajectoryPoint(accelerations=[1.0] * 7)])
        yield JointTrajectory(joint_names=PANDA,
                              points=[JointTrajectoryPoint(accelerations=[1.0] * 3)])
        yield JointTrajectory(joint_names=PANDA, points=[])
        yield JointTrajectory(joint_names=PANDA,
                              points=[JointTrajectoryPoint(accelerations=[math.nan] * 7)])


def all_finite(msg):
    """Say whether every float in an output message is finite."""
    if isinstance(msg, Float64MultiArray):
        return bool(np.isfinite(np.asarray(msg.data)).all())
    arrays = (msg.position, msg.velocity, msg.effort)
    return all(np.isfinite(np.asarray(a)).all() for a in arrays)


def diagnostics(session):
    """Return the latest joint_states diagnostic values of the session's node, or {}."""
    for msg in reversed(session.probe.received['/diagnostics']):
        for status in msg.status:
            if status.name == f'{session.ns}: joint_states':
                return {kv.key: kv.value for kv in status.values}
    return {}


def wait_drained(session, timeout=20.0):
    """Wait until two consecutive diagnostic reports show the same sample counts."""
    seen = []

    def drained():
        values = diagnostics(session)
        if values:
            counts = (values['samples_accepted'], values['samples_rejected'])
            if not seen or seen[-1][0] != len(session.probe.received['/diagnostics']):
                seen.append((len(session.probe.received['/diagnostics']), counts))
        return len(seen) >= 2 and seen[-1][1] == seen[-2][1]
    session.probe.spin_until(drained, timeout, 'the node to drain its input', session.node)
    return diagnostics(session)


def test_fuzz_then_serve():
    """10,000+ malformed messages: alive, no NaN out, the next valid sample served right."""
    session = Session({'robot_model': 'panda', 'acceleration_source': 'topic',
                       'reference_timeout': 0.0, 'diagnostics_period': 0.2},
                      namespace='fuzz')
    session.probe.subscribe('/diagnostics', DiagnosticArray)
    session.probe.wait_matched(session.node)
    try:
        core = DynamicsModel.from_robot_name('panda')
        rng = np.random.default_rng(7)
        session.publish_until_output(joint_state(PANDA, np.zeros(7)))
        # The wrench and reference readers too have matched once one rejection of each
        # is counted (re-sent until then: a rejected message changes nothing).
        for publisher, msg, key in (
                (session.wrenches, next(bad_wrenches()), 'rejected_external_wrench'),
                (session.references, next(bad_references()),
                 'rejected_reference_acceleration')):
            session.publish_until(publisher, msg,
                                  lambda: int(diagnostics(session).get(key, 0)) > 0,
                                  f'{key} counted')
        before = wait_drained(session)
        states, wrenches, references = bad_joint_states(rng), bad_wrenches(), bad_references()
        sent = {'joint_states': 0, 'external_wrench': 0, 'reference_acceleration': 0}
        start = time.monotonic()

        def marked():
            """Send a valid sample and wait for its answer: the node took all before it."""
            marker = (MARKER_SEC, len(markers))
            markers.append(marker)
            session.states.publish(joint_state(PANDA, np.zeros(7), stamp=marker))
            session.probe.spin_until(
                lambda: any((m.header.stamp.sec, m.header.stamp.nanosec) == marker
                            for m in session.outputs('torques')), 10.0,
                f'the answer to marker {marker}', session.node)
            session.outputs('torques').clear()
        markers = []
        while sum(sent.values()) < MESSAGES:
            for _ in range(CHUNK):
                session.states.publish(next(states))
                session.wrenches.publish(next(wrenches))
                session.references.publish(next(references))
                for key in sent:
                    sent[key] += 1
            # Paced by the node's answers, no reader (keep-last 5) drops a message.
            marked()
        fuzz_seconds = time.monotonic() - start
        for _ in range(3):
            session.states.publish(huge_joint_state())
        marked()
        after = wait_drained(session)
        assert session.node.alive(), session.node.output()

        def handled(values):
            keys = ('samples_accepted', 'samples_rejected', 'samples_ignored')
            return sum(int(values[k]) for k in keys)
        processed = handled(after) - handled(before)
        assert processed == sent['joint_states'] + len(markers) + 3, (
            f'the node handled {processed} of the {sent["joint_states"]} joint states, '
            f'{len(markers)} markers and 3 huge ones sent')
        assert int(after['rejected.missing_joint']) > 0
        assert int(after['rejected.non_finite']) > 0
        assert int(after['rejected.length_mismatch']) > 0
        assert int(after['rejected.duplicate_joint']) > 0
        assert int(after['rejected.overflow']) > 0
        for topic in ('external_wrench', 'reference_acceleration'):
            rejected = int(after[f'rejected_{topic}']) - int(before[f'rejected_{topic}'])
            assert rejected > 0.5 * sent[topic], f'{rejected} of {sent[topic]} {topic} rejected'

        outputs = [m for topic, msgs in session.probe.received.items()
                   if topic != '/diagnostics' for m in msgs]
        assert outputs, 'the valid zero/backwards-stamped samples were not served'
        assert all(all_finite(m) for m in outputs), 'a NaN or Inf was published'

        q = rng.uniform(-1.0, 1.0, 7)
        qd = rng.uniform(-1.0, 1.0, 7)
        good = joint_state(PANDA, q, qd, stamp=(4242, 1))
        t0 = time.monotonic()
        out = session.exchange(good)
        latency = time.monotonic() - t0
        terms = core.compute(q, qd)
        np.testing.assert_allclose(out['torques'].effort, terms.tau, atol=1e-9)
        np.testing.assert_allclose(out['external_torques'].effort, 0.0, atol=0.0)
        # liveness, not speed (speed is bench/'s): the node is not stuck behind the fuzz
        assert latency < 1.0, f'next valid sample answered after {latency * 1e3:.1f} ms'

        log = session.node.output()
        warnings = [line for line in log.splitlines() if 'WARN' in line]
        limit = 12 * (fuzz_seconds / 2.0 + 2)
        assert len(warnings) <= limit, (
            f'{len(warnings)} warning lines for {sum(sent.values())} bad messages in '
            f'{fuzz_seconds:.1f} s: not throttled')
        assert re.search(r'joint_states sample rejected \(\d+ so far\)', log)
        assert 'Traceback' not in log
    finally:
        assert session.close() == 0, session.node.output()
