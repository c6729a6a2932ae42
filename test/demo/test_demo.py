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


"""The demo tools over real DDS: joint-state source, live view, recorder and launcher.

The source is checked from an in-process probe: joint names, limits,
stamp spacing and the rate actually received, velocity against the finite
differences of position, the reference accelerations against the finite
differences of velocity, and the switched wrench. The launcher is run as
``make run`` runs it, with its output in a file (so the live view prints
plain blocks): on the demo configs every term of tau is non-zero from the
first tables on, friction is the configured F_v qd + F_s tanh(qd/eps) and
the recorded qdd is the derivative of the recorded qd. Each test uses a
namespace of its own inside this run's DDS domain. Every wait is on a
condition with a deadline. (The live view on a terminal:
test_live_view_terminal.py.)
"""

import os
import re
import signal
import subprocess
import time

from geometry_msgs.msg import WrenchStamped
import numpy as np
import pytest
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from checks import assert_allclose
from manip_dynamics import DynamicsModel
from manip_dynamics.demo import launcher as demo_launcher
from manip_dynamics.demo.plant import DemoEfforts
from manip_dynamics.tools import plot
from manip_dynamics.tools.demo_motion import SAMPLE_WRENCH
from ros_harness import Probe
from tool_process import command
from tool_process import Tool

RATE = 500.0
#: Slack for a loaded two-core CI machine: 90 % of the nominal rate.
MIN_RATE = 250.0
ROW = re.compile(r'^(\S+)((?:\s+-?\d+\.\d+){8,9})$')
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
#: Tables the launcher tests read: at --refresh 5, three seconds, so that the sample
#: wrench (2 s on, 2 s off) is on in some of them whatever the start-up takes.
FIRST_TABLES = 15
HEAD = re.compile(r'input (\d+\.\d) Hz\s+latency (-?\d+\.\d+) ms')


def namespace(what):
    """Return a namespace unique to this test process."""
    return f'{what}_{os.getpid()}'


def tables(text):
    """Parse the live view's plain blocks: list of (rate [Hz], latency [ms], {joint: row})."""
    found = []
    for block in text.split('\n\n'):
        lines = block.strip().split('\n')
        head = HEAD.search(lines[0]) if lines[0].startswith('dynamics_live_view:') else None
        rows = {}
        for line in lines[1:]:
            match = ROW.match(line)
            if match:
                rows[match.group(1)] = np.array(match.group(2).split(), dtype=float)
        if head and rows:
            found.append((float(head.group(1)), float(head.group(2)), rows))
    return found


def demo_friction(robot):
    """Return (F_v, F_s, eps) of config/demo_<robot>.yaml."""
    friction = DemoEfforts(demo_launcher.find_configs(robot)).friction
    return friction.viscous, friction.coulomb, friction.sign_epsilon


def assert_every_term_shown(found, robot, joints):
    """The first tables show B qdd, friction and J^T h_e non-zero, friction as configured.

    Friction (from the joint states' qd) shows from the first table on; B qdd and J^T h_e
    come on topics of their own, which the node may match a little after joint_states.
    """
    first = found[:FIRST_TABLES]
    viscous, coulomb, eps = demo_friction(robot)
    table = np.array([first[0][2][name] for name in joints])
    assert np.abs(table[:, 4]).max() > 0.01, f'friction is zero in the first table:\n{table}'
    for column, what, least in ((6, 'B qdd', 0.01), (5, 'J^T h_e', 0.1)):
        shown = [np.abs(np.array([rows[n] for n in joints])[:, column]).max()
                 for _, _, rows in first]
        assert max(shown) > least, f'{what} zero in all of the first {len(first)} tables'
    for _, _, rows in first:
        table = np.array([rows[name] for name in joints])
        qd = table[:, 1]
        # qd printed to 3 decimals: |d friction / d qd| <= F_v + F_s / eps, times 5e-4.
        slack = (viscous + coulomb / eps) * 5e-4 + 1e-3
        friction = viscous * qd + coulomb * np.tanh(qd / eps)
        assert np.all(np.abs(table[:, 4] - friction) <= slack), \
            f'friction column {table[:, 4]} vs F_v qd + F_s tanh(qd/eps) {friction}'


def started_pids(text):
    """Return {child name: pid} from the launcher's 'started NAME (pid N)' lines."""
    pattern = re.compile(r'started (\S+) \(pid (\d+)\)')
    return {m.group(1): int(m.group(2)) for m in pattern.finditer(text)}


def assert_gone(pids):
    """Assert that none of the processes exists any more."""
    alive = []
    for name, pid in pids.items():
        try:
            os.kill(pid, 0)
            alive.append(f'{name} ({pid})')
        except ProcessLookupError:
            pass
    assert not alive, f'still running after the launcher exited: {alive}'


def listen_to_source(probe, ns):
    """Subscribe ``probe`` to a demo source's three topics in ``ns``; return their names."""
    deep = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
    names = (f'/{ns}/joint_states', f'/{ns}/dynamics_node/external_wrench',
             f'/{ns}/dynamics_node/reference_acceleration')
    for name, msg_type in zip(names, (JointState, WrenchStamped, JointTrajectory)):
        probe.subscribe(name, msg_type, deep)
    return names


@pytest.mark.parametrize('robot,sig', [('panda', signal.SIGINT), ('ur5', signal.SIGTERM)])
def test_demo_source(robot, sig):
    """demo_joint_states: inside the limits, at the rate, qd = dq/dt, the wrench switched."""
    model = DynamicsModel.from_robot_name(robot)
    lower, upper = model.position_limits
    ns = namespace(f'source_{robot}')
    source = Tool(command('demo_joint_states') + [
        '--robot', robot, '--rate', str(RATE), '--wrench-on', '0.5', '--wrench-off', '0.5',
        '--reference-acceleration', '--ros-args', '-r', f'__ns:=/{ns}'])
    probe = Probe()
    try:
        states, wrenches, references = listen_to_source(probe, ns)
        probe.wait_matched(source, timeout=30.0)
        probe.spin_until(lambda: probe.received[states], 20.0, 'a joint state', source)
        probe.clear()
        start = time.monotonic()
        probe.spin_until(lambda: time.monotonic() - start > 2.5, 10.0, '2.5 s of samples',
                         source)
        elapsed = time.monotonic() - start
        messages = list(probe.received[states])
        received = list(probe.received[wrenches])
        accelerations = list(probe.received[references])
    finally:
        probe.close()
        code = source.stop(sig)
        source.close()
    assert code == 0, f'exit code {code} on {sig!r}:\n{source.output()}'

    assert all(list(m.name) == list(model.joint_names) for m in messages)
    # Integer nanoseconds first: a float of seconds since 1970 resolves only ~0.2 us.
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in messages])
    t = (stamps - stamps[0]) * 1e-9
    q = np.array([m.position for m in messages])
    qd = np.array([m.velocity for m in messages])
    assert len(messages) / elapsed >= MIN_RATE, \
        f'received {len(messages)} joint states in {elapsed:.2f} s'
    dt = np.diff(t)
    assert np.all(dt > 0), 'stamps must increase'
    assert abs(np.median(dt) - 1.0 / RATE) < 1e-9, f'median stamp spacing {np.median(dt)}'
    assert (len(t) - 1) / (t[-1] - t[0]) >= MIN_RATE, 'stamps too far apart'
    assert np.all((q > lower) & (q < upper)), 'a position outside the joint limits'
    assert np.abs(qd).max() > 0.01 and np.ptp(q, axis=0).max() > 0.01, 'the arm does not move'
    # Trapezoidal rule: the mean velocity over a step is the position change (over steps
    # of one period: a sample the busy machine dropped makes a longer, less exact step).
    step = np.flatnonzero(dt < 1.5 / RATE)
    assert step.size > 0.5 * dt.size, 'most samples arrive one period apart'
    assert_allclose((np.diff(q, axis=0) / dt[:, None])[step],
                    (0.5 * (qd[1:] + qd[:-1]))[step], atol=1e-4,
                    msg='velocity vs finite differences of position')

    # Reference accelerations: one per state, same stamp, qdd = d(qd)/dt (trapezoidal rule).
    assert all(list(m.joint_names) == list(model.joint_names) and len(m.points) == 1
               for m in accelerations)
    by_stamp = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec:
                np.array(m.points[0].accelerations) for m in accelerations}
    common = [i for i, t_ns in enumerate(stamps) if t_ns in by_stamp]
    assert len(common) >= 0.9 * len(stamps), f'{len(common)} references for {len(stamps)}'
    qdd = np.array([by_stamp[stamps[i]] for i in common])
    pairs = [j for j in range(len(common) - 1) if common[j + 1] == common[j] + 1]
    step = np.array([dt[common[j]] for j in pairs])[:, None]
    change = np.array([qd[common[j] + 1] - qd[common[j]] for j in pairs])
    assert np.abs(qdd).max() > 0.05, 'the reference accelerations are zero'
    assert_allclose(change / step, 0.5 * (qdd[[j + 1 for j in pairs]] + qdd[pairs]),
                    atol=1e-4, msg='reference accelerations vs finite differences of velocity')

    assert received, 'no wrench message'
    assert {m.header.frame_id for m in received} == {model.base_frame}
    h = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z, m.wrench.torque.x,
                   m.wrench.torque.y, m.wrench.torque.z] for m in received])
    on = np.all(h == np.asarray(SAMPLE_WRENCH), axis=1)
    off = np.all(h == 0.0, axis=1)
    assert np.all(on | off), 'a wrench that is neither the sample nor zero'
    assert on.any() and off.any(), 'the wrench was not switched on and off'


def test_demo_source_efforts_are_the_config_model_with_the_announced_wrench():
    """--config: each state's effort is tau of the config's model, friction and wrench.

    The wrench message comes with every state, stamped the same; before the first
    push (2.5 s into the stream) effort = B qdd + C qd + F + g + J^T h_known exactly.
    """
    configs = demo_launcher.find_configs('ur5')
    efforts = DemoEfforts(configs)
    model = efforts.model
    ns = namespace('source_efforts')
    source = Tool(command('demo_joint_states') + [
        '--robot', 'ur5', '--rate', str(RATE), '--config', configs[0], '--config', configs[1],
        '--reference-acceleration', '--ros-args', '-r', f'__ns:=/{ns}'])
    probe = Probe()
    try:
        states, wrenches, references = listen_to_source(probe, ns)
        probe.wait_matched(source, timeout=30.0)
        probe.spin_until(lambda: len(probe.received[states]) >= 0.5 * RATE, 20.0,
                         '1 s of joint states', source)
        messages = list(probe.received[states])
        by_stamp = {}
        for kind in (wrenches, references):
            for m in probe.received[kind]:
                by_stamp.setdefault((m.header.stamp.sec, m.header.stamp.nanosec), {})[kind] = m
    finally:
        probe.close()
        assert source.stop(signal.SIGINT) == 0, source.output()
        source.close()
    checked = 0
    for m in messages[:int(2.0 * RATE)]:
        inputs = by_stamp.get((m.header.stamp.sec, m.header.stamp.nanosec), {})
        if len(inputs) < 2:
            continue  # a message still in flight when the probe stopped
        w = inputs[wrenches].wrench
        h = np.array([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z])
        qdd = np.array(inputs[references].points[0].accelerations)
        expected = model.compute(np.array(m.position), np.array(m.velocity), qdd,
                                 h_e=h, friction=efforts.friction).tau
        assert_allclose(np.array(m.effort), expected, atol=1e-9, msg='effort')
        checked += 1
    assert checked >= 0.4 * RATE, f'only {checked} states met their wrench and reference'


def test_launcher_live_view_recording_and_stop(tmp_path):
    """dynamics_demo: changing torques in the live view, a recording, then SIGINT stops all."""
    ns = namespace('demo')
    model = DynamicsModel.from_robot_name('panda')
    # 100 Hz: the recorder takes seven topics, one message per executor step; at the demo's
    # 500 Hz a busy two-core machine leaves it too little CPU to keep whole samples.
    launcher = Tool(command('dynamics_demo') + ['--robot', 'panda', '--namespace', ns,
                                                '--refresh', '5', '--rate', '100'])
    try:
        def changing():
            found = tables(launcher.stdout())
            return len(found) >= FIRST_TABLES and not np.array_equal(
                found[0][2]['panda_joint2'], found[-1][2]['panda_joint2'])
        launcher.wait_for(changing, 60.0, f'{FIRST_TABLES} live view tables with changing '
                          'torques')
        pids = started_pids(launcher.stderr())
        assert set(pids) == {'dynamics_node', 'demo_joint_states', 'dynamics_live_view'}

        recording = tmp_path / 'demo.npz'
        done = subprocess.run(command('dynamics_record') + [
            '--node', f'/{ns}/dynamics_node', '--duration', '1.5', '--output', str(recording)],
            capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stdout + done.stderr
        found = tables(launcher.stdout())
    finally:
        code = launcher.stop(signal.SIGINT)
        launcher.close()
    assert code == 0, f'launcher exit code {code}:\n{launcher.output()}'
    assert 'dynamics_demo: stopped' in launcher.stderr()
    assert 'config/demo_panda.yaml' in launcher.stderr()
    assert_gone(pids)
    assert_every_term_shown(found, 'panda', model.joint_names)

    rate, latency, rows = found[-1]
    assert set(rows) == set(model.joint_names)
    assert rate > 50.0, f'the node served only {rate} Hz'
    assert 0.0 <= latency < 1000.0, f'latency {latency} ms'
    lower, upper = model.position_limits
    for _, _, rows in found:
        table = np.array([rows[name] for name in model.joint_names])
        q, terms, tau = table[:, 0], table[:, 2:7], table[:, 7]
        assert np.all((q > lower) & (q < upper))
        # Columns g, C qd, friction, J^T h_e, B qdd add up to tau (printed to 3 decimals).
        assert_allclose(terms.sum(axis=1), tau, atol=4e-3, msg='live view columns')

    data = plot.load_recording(recording)
    assert data['joint_names'] == list(model.joint_names)
    assert data['t'].size >= 50, f'{data["t"].size} samples in 1.5 s at 100 Hz'
    assert np.all(np.diff(data['t']) > 0)
    assert np.all((data['q'] > lower) & (data['q'] < upper))
    total = sum(data[key] for key, _, _ in plot.TERMS)
    assert_allclose(total, data['tau'], atol=1e-9, msg='recorded terms vs tau')
    viscous, coulomb, eps = demo_friction('panda')
    assert_allclose(data['friction'], viscous * data['qd'] + coulomb * np.tanh(data['qd'] / eps),
                    atol=1e-9, msg='recorded friction vs the demo config')
    # B qdd from the source's analytic qdd (acceleration_source: topic): the qdd it implies
    # is the time derivative of the recorded qd. The node serves each state with the latest
    # reference it has, which a busy machine can deliver out of step with the states (a
    # burst), so the bulk is checked, not every sample.
    with np.load(recording) as raw:
        qdd = raw['qdd'][1:-1]
    derivative = np.gradient(data['qd'], data['t'], axis=0)[1:-1]
    error = np.abs(qdd - derivative).max(axis=1)
    assert np.abs(qdd).max() > 0.1, 'the recorded qdd is zero'
    assert np.median(error) < 0.01 and np.mean(error < 0.05) > 0.9, (
        f'qdd vs d(qd)/dt: median error {np.median(error):.3g} rad/s^2, '
        f'{np.mean(error < 0.05):.0%} of samples within 0.05')
    with np.load(recording) as raw:
        assert raw['energy_residual'].max() < 1e-9, 'energy/inertia not matched to samples'
        B = raw['B']
        k = B.shape[0] // 2
        assert_allclose(B[k], model.inertia(data['q'][k]), atol=1e-9, msg='recorded B')
        assert_allclose(raw['kinetic'][k], 0.5 * data['qd'][k] @ B[k] @ data['qd'][k],
                        atol=1e-9, msg='recorded T')
    output = tmp_path / 'demo.png'
    assert plot.main(['--from-recording', str(recording), '--output', str(output)]) == 0
    assert output.stat().st_size > 30_000


def test_launcher_ur5_sigterm():
    """dynamics_demo --robot ur5 serves the UR5's joints; SIGTERM stops all with exit 0."""
    ns = namespace('demo_ur5')
    model = DynamicsModel.from_robot_name('ur5')
    launcher = Tool(command('dynamics_demo') + ['--robot', 'ur5', '--namespace', ns,
                                                '--refresh', '5'])
    try:
        launcher.wait_for(lambda: len([t for t in tables(launcher.stdout())
                                       if 'wrist_3_joint' in t[2]]) >= FIRST_TABLES,
                          60.0, f'{FIRST_TABLES} live view tables of the UR5')
        pids = started_pids(launcher.stderr())
        found = tables(launcher.stdout())
    finally:
        code = launcher.stop(signal.SIGTERM)
        launcher.close()
    assert code == 0, f'launcher exit code {code}:\n{launcher.output()}'
    assert_gone(pids)
    assert 'config/demo_ur5.yaml' in launcher.stderr()
    assert_every_term_shown(found, 'ur5', model.joint_names)


def test_launcher_unknown_robot():
    """An unknown --robot exits 2 naming the configs there are."""
    done = subprocess.run(command('dynamics_demo') + ['--robot', 'nosuch'],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done.stdout + done.stderr
    assert "no config for robot 'nosuch'" in done.stderr
    assert 'available: panda, ur5' in done.stderr
