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


"""dynamics_record --bag over real DDS, fed by demo_joint_states playing an excitation.

The source plays a trajectory file on the simulated arm (what ``make identify`` does);
the bag must hold the stream from its start, readable by the identification's reader,
with metadata.yaml as rosbag2 (Jazzy) writes it.
"""

import os
import subprocess
import sys

import numpy as np
import yaml

from identification_data import arm
from identification_data import motion
from identification_data import PANDA
from manip_dynamics.identification.bag import JointStateBag
from manip_dynamics.identification.excitation import read_trajectory
from manip_dynamics.identification.excitation import trajectory_yaml

JOINTS = tuple(f'panda_joint{i}' for i in range(1, 8))


def script(name):
    """Return the path of one of the package's console scripts."""
    return os.path.join(os.path.dirname(sys.executable), name)


def test_record_the_played_excitation(tmp_path):
    """The bag holds the played trajectory from rest, with the simulated arm's efforts."""
    trajectory = motion()
    path = tmp_path / 'excitation.yaml'
    path.write_text(trajectory_yaml(JOINTS, trajectory, 10.0))
    namespace = f'/record_{os.getpid()}'
    source = subprocess.Popen([script('demo_joint_states'), '--config', PANDA,
                               '--simulated-arm', '1', '--trajectory', str(path), '--rate',
                               '200', '--no-wrench', '--push', '0', '--duration', '60',
                               '--ros-args', '-r', f'__ns:={namespace}'],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        bag = tmp_path / 'bag'
        done = subprocess.run([script('dynamics_record'), '--bag', str(bag), '--topic',
                               f'{namespace}/joint_states', '--duration', '3'],
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stdout + done.stderr
        assert 'messages of' in done.stdout and str(bag) in done.stdout
    finally:
        source.terminate()
        source.wait(10)
    metadata = yaml.safe_load((bag / 'metadata.yaml').read_text())
    info = metadata['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    reader = JointStateBag(str(bag), f'{namespace}/joint_states', JOINTS)
    blocks = list(reader.blocks())
    t = np.concatenate([b.t for b in blocks])
    q = np.vstack([b.q for b in blocks])
    tau = np.vstack([b.tau for b in blocks])
    qd = np.vstack([b.qd for b in blocks])
    assert 400 <= t.size <= 700 and np.all(np.diff(t) > 0.0)
    # Played from its start: the first sample is the start pose, at rest.
    assert np.abs(q[0] - trajectory.q0).max() < 1e-3 and np.abs(qd[0]).max() < 0.01
    # Efforts of the simulated arm at the played states (the file's quintic pieces: at
    # rest exactly at the start, where sign(qd) = 0), to the sensors' noise (0.05 N·m).
    simulated = arm(seed=1, noise=False)
    expected = simulated.torques(*read_trajectory(str(path)).sample(t))
    assert np.abs(tau - expected).max() < 0.3


def test_refusals(tmp_path):
    """An existing directory, or a topic nobody publishes: one line, no bag left."""
    existing = tmp_path / 'there'
    existing.mkdir()
    done = subprocess.run([script('dynamics_record'), '--bag', str(existing)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and done.stderr.count('\n') == 1
    assert 'choose a new directory' in done.stderr
    done = subprocess.run([script('dynamics_record'), '--bag', str(tmp_path / 'none'),
                           '--topic', f'/nobody_{os.getpid()}/joint_states', '--timeout', '1'],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 1 and 'no publisher' in done.stderr
    assert not (tmp_path / 'none').exists()
