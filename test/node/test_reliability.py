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

"""Reliability of a running dynamics_node: bursts, faults, stale inputs and shutdown.

Each test runs the real node over DDS. Long runs are shortened for CI through
MANIP_DYNAMICS_BURST_SECONDS (default 3 s; the issue's full run is 10 s) but
keep their structure and assertions.
"""

import os
import re
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
import numpy as np
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import SetParameters
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from std_msgs.msg import String

from manip_dynamics import DynamicsModel
from manip_dynamics import Friction
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name
from ros_harness import joint_state
from ros_harness import parameter_value
from ros_harness import Session
from ros_harness import wrench

PANDA = [f'panda_joint{i}' for i in range(1, 8)]
BURST_SECONDS = float(os.environ.get('MANIP_DYNAMICS_BURST_SECONDS', '3'))


def rss_kib(pid):
    """Return the resident set size of a process [KiB]."""
    with open(f'/proc/{pid}/status') as stream:
        for line in stream:
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    raise AssertionError('no VmRSS')


def index_of(msg):
    """Return the sample index that stamp_for encoded in a message's stamp."""
    return msg.header.stamp.sec * 1_000_000 + msg.header.stamp.nanosec // 1000


def stamp_for(i):
    """Encode sample index i in a stamp, recoverable by index_of."""
    return (i // 1_000_000, (i % 1_000_000) * 1000)


def stream(session, rate, seconds, make, on_tick=None):
    """Publish make(i) on joint_states at ``rate`` Hz for ``seconds``; return the count sent.

    The probe is spun every millisecond or so to keep receiving outputs.
    """
    start = time.monotonic()
    i = 0
    while True:
        now = time.monotonic()
        if now - start >= seconds:
            return i
        target = int((now - start) * rate)
        while i <= target:
            session.states.publish(make(i))
            i += 1
        for _ in range(10):
            session.probe.executor.spin_once(timeout_sec=0.0)
        if on_tick is not None:
            on_tick(i)
        ahead = (i / rate) - (time.monotonic() - start)
        if ahead > 0:
            time.sleep(min(ahead, 0.001))


def test_burst_keeps_latest_state_and_bounded_memory():
    """A 10 kHz burst: the node stays up, never falls behind, RSS bounded, latency recovers."""
    # Only ~/torques, shallow: the probe must not become the bottleneck it measures.
    session = Session({'robot_model': 'panda'}, namespace='burst', outputs=['torques'],
                      depth=10)
    try:
        session.states.publish(joint_state(PANDA, np.zeros(7)))
        session.probe.spin_until(lambda: session.outputs('torques'), 10.0, 'a first answer',
                                 session.node)
        pid = session.node.proc.pid
        rss_before = rss_kib(pid)
        q = np.linspace(-0.5, 0.5, 7)
        lags = []

        def record(i):
            for msg in session.outputs('torques'):
                lags.append(i - index_of(msg))
            session.outputs('torques').clear()

        def make(i):
            return joint_state(PANDA, q, np.zeros(7), stamp=stamp_for(i))
        sent = stream(session, 10_000.0, BURST_SECONDS, make, record)
        achieved = sent / BURST_SECONDS
        assert session.node.alive(), session.node.output()
        assert lags, 'no output during the burst'
        # bounded lag: keep-last 5 on the node plus what is in flight, not the whole burst
        tail = lags[len(lags) // 2:]
        assert max(tail) < 0.25 * achieved, (
            f'fell behind: lag {max(tail)} samples at {achieved:.0f} Hz')
        assert np.median(tail) <= np.median(lags[:len(lags) // 2]) + 0.02 * achieved, \
            'the lag grows during the burst'
        rss_after = rss_kib(pid)
        assert rss_after - rss_before < 50 * 1024, f'RSS grew {rss_after - rss_before} KiB'

        # back to a gentle stream: each sample is answered, and once the queue has been
        # drained only the new samples are (no backlog of the burst is served late)
        session.probe.clear()
        late = []
        for k in range(30):
            msg = make(10_000_000 + k)
            session.states.publish(msg)
            session.probe.spin_until(
                lambda: any(index_of(m) == 10_000_000 + k for m in session.outputs('torques')),
                10.0, 'an answer after the burst', session.node)
            if k >= 5:
                late += [index_of(m) for m in session.outputs('torques')
                         if index_of(m) < 10_000_000]
            session.outputs('torques').clear()
        assert not late, f'burst samples served after the burst: {late[:10]}'
        print(f'burst: {achieved:.0f} Hz for {BURST_SECONDS} s, {len(lags)} answers, '
              f'max lag {max(lags)}, RSS {rss_before} -> {rss_after} KiB')
    finally:
        assert session.close() == 0, session.node.output()


def test_runtime_parameter_rejections_leave_everything_unchanged():
    """Wrong type, length, sign or a read-only name: rejected with a reason, nothing changes."""
    session = Session({'robot_model': 'panda'}, namespace='params')
    names = ['friction.viscous', 'friction.coulomb', 'friction.sign_epsilon', 'gravity',
             'wrench_timeout', 'acceleration_source', 'joints', 'robot_model',
             'joint_state_timeout', 'command_excludes_gravity']
    try:
        before = session.get_parameters(*names)
        cases = [
            {'friction__viscous': 'fast'},                       # wrong type
            {'friction__viscous': [1, 1, 1, 1, 1, 1, 1]},        # integers at runtime
            {'gravity': [0.0, 0.0]},                             # wrong length
            {'friction__coulomb': [-0.1] * 7},                   # negative
            {'friction__sign_epsilon': -1.0},
            {'joints': PANDA[:3]},                               # read-only
            {'robot_model': 'ur5'},
            {'acceleration_source': 'psychic'},
            {'joint_state_timeout': 0.0},
            {'friction__viscous': [0.5] * 7, 'gravity': [0.0, 0.0]},  # valid + invalid
            {'command_excludes_gravity': True, 'robot_model': 'ur5'},
        ]
        for case in cases:
            results = session.set_parameters(**case)
            assert results and not any(r.successful for r in results), case
            assert all(r.reason for r in results), case
            assert session.get_parameters(*names) == before, f'{case} changed something'
    finally:
        assert session.close() == 0, session.node.output()


def test_concurrent_parameter_changes_never_half_apply():
    """Toggling two friction arrays in one request during a 1 kHz stream: never a mix."""
    session = Session({'robot_model': 'panda'}, namespace='concurrent')
    try:
        q = np.linspace(-0.3, 0.3, 7)
        qd = np.linspace(0.2, 0.8, 7)
        session.publish_until_output(joint_state(PANDA, q, qd))
        a = Friction([1.0] * 7, [0.0] * 7).torques(qd)
        b = Friction([0.0] * 7, [2.0] * 7).torques(qd)
        allowed = [np.zeros(7), a, b]
        client = session.service(SetParameters, 'set_parameters')
        pending = []

        def toggle(i):
            if i % 25 == 0:
                viscous, coulomb = ([1.0] * 7, [0.0] * 7) if (i // 25) % 2 else \
                    ([0.0] * 7, [2.0] * 7)
                request = SetParameters.Request(parameters=[
                    ParameterMsg(name='friction.viscous', value=parameter_value(viscous)),
                    ParameterMsg(name='friction.coulomb', value=parameter_value(coulomb))])
                pending.append(client.call_async(request))
        stream(session, 1000.0, 2.0, lambda i: joint_state(PANDA, q, qd, stamp=stamp_for(i)),
               toggle)
        session.probe.spin_until(lambda: all(f.done() for f in pending), 10.0,
                                 'parameter responses', session.node)
        assert all(r.successful for f in pending for r in f.result().results)
        outputs = session.outputs('friction_torques')
        assert len(outputs) > 500
        seen = set()
        for msg in outputs:
            match = [k for k, v in enumerate(allowed) if np.allclose(msg.effort, v, atol=1e-12)]
            assert match, f'half-applied friction: {list(msg.effort)}'
            seen.add(match[0])
        assert {1, 2} <= seen, 'the toggling never showed both settings'
    finally:
        assert session.close() == 0, session.node.output()


def test_robot_description_faults_keep_serving_and_swap_atomically():
    """Invalid or incomplete descriptions are rejected; a valid one swaps between samples."""
    ur5 = urdf_from_file(urdf_path_from_robot_name('ur5'))
    heavier = re.sub(r'(<link name="forearm_link">.*?<mass value=")([0-9.]+)',
                     lambda m: m.group(1) + str(float(m.group(2)) + 5.0), ur5, count=1,
                     flags=re.S)
    assert heavier != ur5
    joints = list(DynamicsModel.from_urdf(ur5).joint_names)
    session = Session({'use_robot_description_topic': True, 'joints': joints},
                      namespace='swap')
    try:
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        description = session.probe.publisher('/swap/robot_description', String, qos)
        description.publish(String(data=ur5))
        q = np.array([0.3, -1.1, 1.4, -0.2, 0.5, 0.1])
        session.publish_until_output(joint_state(joints, q))
        g_old = DynamicsModel.from_urdf(ur5).gravity_torques(q)
        g_new = DynamicsModel.from_urdf(heavier).gravity_torques(q)
        assert not np.allclose(g_old, g_new)

        def gravity_now():
            return np.asarray(session.exchange(joint_state(joints, q))['gravity_torques'].effort)
        np.testing.assert_allclose(gravity_now(), g_old, atol=1e-12)

        panda = urdf_from_file(urdf_path_from_robot_name('panda'))
        for bad, needle in (('<robot name="x"><link name="a">', 'not valid XML'),
                            (panda, "unknown joint 'shoulder_pan_joint'")):
            description.publish(String(data=bad))
            session.probe.spin_until(lambda: needle in session.node.output(), 10.0,
                                     f'rejection "{needle}"', session.node)
            np.testing.assert_allclose(gravity_now(), g_old, atol=1e-12)

        description.publish(String(data=heavier))
        session.probe.clear()
        stream(session, 500.0, 0.2, lambda i: joint_state(joints, q, stamp=stamp_for(i)))
        session.probe.spin_until(
            lambda: np.allclose(gravity_now(), g_new, atol=1e-12), 10.0, 'the swap',
            session.node)
        for msg in session.outputs('gravity_torques'):
            assert np.allclose(msg.effort, g_old, atol=1e-12) or \
                np.allclose(msg.effort, g_new, atol=1e-12), 'a sample mixed two models'
    finally:
        assert session.close() == 0, session.node.output()


def test_stale_joint_states_warn_and_publish_nothing():
    """joint_states stopping: a warning and a stale diagnostic; nothing from old data."""
    session = Session({'robot_model': 'panda', 'joint_state_timeout': 0.2,
                       'diagnostics_period': 0.1}, namespace='stale')
    session.probe.subscribe('/diagnostics', DiagnosticArray)
    session.probe.wait_matched(session.node)
    try:
        session.publish_until_output(joint_state(PANDA, np.zeros(7)))
        stream(session, 500.0, 0.3, lambda i: joint_state(PANDA, np.zeros(7),
                                                          stamp=stamp_for(i)))
        session.probe.spin_until(lambda: 'no joint_states for' in session.node.output(), 5.0,
                                 'the stale warning', session.node)
        session.drain()
        session.probe.clear()

        def stale_status():
            for msg in session.probe.received['/diagnostics']:
                for status in msg.status:
                    if status.name == f'{session.ns}: joint_states' and \
                            status.level == DiagnosticStatus.WARN and \
                            status.message.startswith('stale'):
                        return True
            return False
        session.probe.spin_until(stale_status, 5.0, 'a stale diagnostic', session.node)
        assert not session.outputs('torques'), 'published without a new sample'
        out = session.exchange(joint_state(PANDA, np.zeros(7), stamp=(9, 9)))
        assert out['torques'].header.stamp.sec == 9
        session.probe.spin_until(lambda: 'joint_states resumed' in session.node.output(),
                                 5.0, 'resumed log', session.node)
    finally:
        assert session.close() == 0, session.node.output()


def test_wrench_expiry_during_stream():
    """A wrench older than wrench_timeout stops being applied while samples keep coming."""
    session = Session({'robot_model': 'panda', 'wrench_timeout': 0.2}, namespace='expiry')
    try:
        q = np.full(7, 0.2)
        session.publish_until_output(joint_state(PANDA, q))
        session.wrenches.publish(wrench('panda_link0', [0.0, 0.0, -30.0, 0.0, 0.0, 0.0]))
        applied = []

        def watch(i):
            for msg in session.outputs('external_torques'):
                applied.append((index_of(msg), bool(np.any(msg.effort))))
            session.outputs('external_torques').clear()
        stream(session, 500.0, 1.0, lambda i: joint_state(PANDA, q, stamp=stamp_for(i)), watch)
        flags = [a for _, a in applied]
        assert True in flags, 'the wrench was never applied'
        first_off = flags.index(False, flags.index(True))
        assert not any(flags[first_off:]), 'applied again after it expired'
        # The stream sends at most 500 samples per second of wall clock, so the samples
        # the wrench was applied to span at most 0.2 s of sending, plus the few that were
        # queued (keep-last 5) when it arrived: counted in samples, not in receive times,
        # which a busy machine stretches.
        on = [i for i, a in applied if a]
        assert on[-1] - on[0] <= 0.2 * 500 + 20, f'applied to samples {on[0]}..{on[-1]}'
    finally:
        assert session.close() == 0, session.node.output()


def test_signals_during_a_stream_exit_promptly():
    """SIGINT and SIGTERM during a 1 kHz stream: exit 0 within 4 s, no traceback."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        session = Session({'robot_model': 'panda'}, namespace='shutdown')
        try:
            session.publish_until_output(joint_state(PANDA, np.zeros(7)))
            stream(session, 1000.0, 0.5, lambda i: joint_state(PANDA, np.zeros(7)))
            session.node.proc.send_signal(sig)
            t0 = time.monotonic()
            stream(session, 1000.0, 0.2, lambda i: joint_state(PANDA, np.zeros(7)))
            code = session.node.proc.wait(timeout=5.0)
            elapsed = time.monotonic() - t0
            assert code == 0, session.node.output()
            assert elapsed < 4.0, f'{sig!r}: exit took {elapsed:.2f} s'
            assert 'Traceback' not in session.node.output()
        finally:
            session.probe.close()
