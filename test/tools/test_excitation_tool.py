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


"""dynamics_excitation: the file it writes, its refusals, and --publish over DDS."""

import contextlib
import io
import os
import subprocess
import sys
import time

import numpy as np
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from checks import assert_allclose
from identification_data import PANDA
from manip_dynamics.identification import excitation
from manip_dynamics.node.config import load_config
from manip_dynamics.tools import excitation as tool
from ros_harness import Probe

JOINTS = [f'panda_joint{i}' for i in range(1, 8)]


def run(*args):
    """Run dynamics_excitation in process; return (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = tool.main(['dynamics_excitation'] + [str(a) for a in args])
    return code, out.getvalue(), err.getvalue()


def test_written_excitation(tmp_path):
    """The file starts and ends at rest at the start pose, within every limit."""
    path = tmp_path / 'excitation.yaml'
    pose = [0.1, -0.3, 0.0, -2.0, 0.0, 1.8, 0.4]
    code, stdout, stderr = run('--params-file', PANDA, '--duration', '20', '--iterations', '0',
                               '--pose', *pose, '--output', path)
    assert code == 0, stderr
    assert 'condition number' in stdout and f'wrote {path}' in stdout
    assert path.read_text().startswith('# dynamics_excitation')
    played = excitation.read_trajectory(str(path), JOINTS)
    assert played.duration == 20.0
    for t in (0.0, 20.0):
        q, qd, qdd = played.sample(t)
        assert_allclose(q, pose, 1e-6, f'pose at {t}')
    config = load_config([PANDA])
    limits = excitation.limits_of(config.model)
    t = np.linspace(0.0, 20.0, 2001)
    q, qd, qdd = played.sample(t)
    assert np.all(q >= limits.lower - 1e-6) and np.all(q <= limits.upper + 1e-6)
    assert np.all(np.abs(qd) <= limits.velocity * 1.01)
    tau = excitation.torques(config.model, config.friction, q, qd, qdd)
    assert np.all(np.abs(tau) <= limits.effort * 1.01)


def test_refusals(tmp_path):
    """A pose of the wrong size, or efforts it cannot stay within: one line, exit 2."""
    code, _, stderr = run('--params-file', PANDA, '--pose', '0', '0', '--output',
                          tmp_path / 'x.yaml')
    assert code == 2 and stderr.strip().count('\n') == 0 and '--pose: 2 values' in stderr
    code, _, stderr = run('--params-file', PANDA, '--effort-fraction', '0.01', '--iterations',
                          '0', '--output', tmp_path / 'x.yaml')
    assert code == 2 and 'cannot hold its start pose' in stderr
    assert not (tmp_path / 'x.yaml').exists()


def test_publish_from_the_current_pose():
    """--publish starts at the pose on joint_states and reaches the controller's topic."""
    namespace = f'/excite_{os.getpid()}'
    probe = Probe()
    received = []
    probe.node.create_subscription(JointTrajectory, f'{namespace}/trajectory',
                                   received.append, 10)
    states = probe.publisher(f'{namespace}/joint_states', JointState)
    pose = [0.2, -0.5, 0.1, -2.2, 0.0, 1.6, 0.3]
    script = os.path.join(os.path.dirname(sys.executable), 'dynamics_excitation')
    process = subprocess.Popen([script, '--params-file', PANDA, '--duration', '10',
                                '--iterations', '0', '--publish', f'{namespace}/trajectory',
                                '--current-pose', f'{namespace}/joint_states'],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        msg = JointState(name=['panda_finger_joint1'] + JOINTS, position=[0.04] + pose)
        deadline = time.monotonic() + 60.0
        while not received and time.monotonic() < deadline and process.poll() is None:
            states.publish(msg)
            probe.executor.spin_once(timeout_sec=0.05)
        out, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
        probe.close()
    assert process.returncode == 0 and received, out + err
    trajectory = received[0]
    assert list(trajectory.joint_names) == JOINTS and len(trajectory.points) == 101
    assert_allclose(np.array(trajectory.points[0].positions), pose, 1e-9, 'start')
    assert_allclose(np.array(trajectory.points[-1].positions), pose, 1e-9, 'end')
    assert trajectory.points[-1].time_from_start.sec == 10
    assert 'published 101 points' in out and 'current, from' in out
