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


"""Joint states from rosbag2 files: every form, name matching, and every refusal."""

import shutil

import numpy as np
import pytest

from checks import assert_allclose
from manip_dynamics.identification.bag import BagWriter
from manip_dynamics.identification.bag import JointStateBag
from manip_dynamics.identification.errors import IdentificationError

JOINTS = ('a', 'b', 'c')


def write(path, count=50, storage='mcap', names=JOINTS, effort=True, stamps=True,
          other=False, nan_at=None):
    """A bag of ``count`` JointStates: q = k + j/10, qd = -q, tau = 2q (j in JOINTS order)."""
    with BagWriter(str(path), storage) as writer:
        for k in range(count):
            values = {j: k + i / 10 for i, j in enumerate(JOINTS)}
            values.update({'finger': 0.5})
            q = [values.get(name, 0.0) for name in names]
            if nan_at == k:
                q[0] = float('nan')
            stamp = 1_000_000_000 + 2_000_000 * k if stamps else 0
            writer.write('/joint_states', 5_000_000_000 + 3_000_000 * k, writer.joint_state(
                stamp, names, q, [-x for x in q], [2 * x for x in q] if effort else []))
            if other:
                writer.write('/tf_like', 5_000_000_000 + 3_000_000 * k, writer.string('x'),
                             'std_msgs/msg/String')
                writer.write('/gripper/joint_states', 5_000_000_000 + 3_000_000 * k,
                             writer.joint_state(stamp, ['finger'], [0.1], [0.0], [0.0]))
    return path


def read(path, joints=JOINTS, topic='/joint_states'):
    bag = JointStateBag(str(path), topic, joints)
    blocks = list(bag.blocks(block=16))
    return bag, (np.concatenate([b.t for b in blocks]), np.vstack([b.q for b in blocks]),
                 np.vstack([b.qd for b in blocks]), np.vstack([b.tau for b in blocks]))


def test_every_form_reads_the_same(tmp_path):
    """mcap and sqlite3 directories and their single storage files give one stream."""
    forms = []
    for storage, suffix in (('mcap', '.mcap'), ('sqlite3', '.db3')):
        directory = write(tmp_path / storage, storage=storage)
        single = tmp_path / f'single{suffix}'
        shutil.copy(next(directory.glob(f'*{suffix}')), single)
        orphan = tmp_path / f'orphan_{storage}'
        orphan.mkdir()
        shutil.copy(single, orphan / f'x{suffix}')  # no metadata.yaml: the one file is read
        forms += [directory, single, orphan]
    first, expected = read(forms[0])
    assert first.storage == 'mcap' and first.messages == 50
    assert_allclose(expected[0], 0.002 * np.arange(50), 1e-12, 'header stamps')
    assert_allclose(expected[1][:, 2], np.arange(50) + 0.2, 0.0, 'q of c')
    for form in forms[1:]:
        bag, arrays = read(form)
        for a, b in zip(arrays, expected):
            assert_allclose(a, b, 0.0, str(form))
    assert read(forms[3])[0].storage == 'sqlite3'


def test_other_order_extra_joints_and_other_topics(tmp_path):
    """Joints are matched by name; fingers and other topics are skipped."""
    path = write(tmp_path / 'bag', names=('finger', 'c', 'a', 'b'), other=True)
    bag, (t, q, qd, tau) = read(path)
    assert_allclose(q[3], [3.0, 3.1, 3.2], 1e-12, 'model order')
    assert_allclose(tau, 2 * q, 1e-12, 'efforts follow')
    assert bag.names == ('finger', 'c', 'a', 'b') and not bag.skipped


def test_zero_stamps_use_record_time_and_nan_is_skipped(tmp_path):
    """Zero header stamps: the record time is the time base; a NaN sample is dropped."""
    bag, (t, q, _, _) = read(write(tmp_path / 'bag', stamps=False, nan_at=7))
    assert bag.time_base == 'record time'
    assert_allclose(t[:3], [0.0, 0.003, 0.006], 1e-12, 'record time')
    assert q.shape[0] == 49 and bag.skipped == {'NaN or Inf': 1}


@pytest.mark.parametrize('make, topic, joints, match', [
    (lambda p: p / 'missing', '/joint_states', JOINTS, 'no such file or directory'),
    (lambda p: (p / 'x.txt').write_text('hello') and p / 'x.txt', '/joint_states', JOINTS,
     'not a rosbag2'),
    (lambda p: (p / 'empty').mkdir() or p / 'empty', '/joint_states', JOINTS, 'not a rosbag2'),
    (lambda p: (p / 'bad.mcap').write_bytes(b'\x89MCAP0\r\nnot really') and p / 'bad.mcap',
     '/joint_states', JOINTS, 'cannot be read as a rosbag2'),
    (lambda p: write(p / 'bag', other=True), '/robot/joint_states', JOINTS,
     'no topic /robot/joint_states; its JointState topics: /gripper/joint_states, '
     '/joint_states; choose one with --topic'),
    (lambda p: write(p / 'bag', other=True), '/tf_like', JOINTS,
     'is std_msgs/msg/String, not sensor_msgs/msg/JointState'),
])
def test_refusals_when_opening(tmp_path, make, topic, joints, match):
    """Not a bag, no such topic (the JointState topics listed), another type."""
    with pytest.raises(IdentificationError, match=match):
        read(make(tmp_path), joints, topic)


def test_no_efforts_and_missing_joints(tmp_path):
    """Messages without efforts, or without the model's joints, are one clear error."""
    with pytest.raises(IdentificationError, match='no efforts'):
        read(write(tmp_path / 'a', effort=False))
    with pytest.raises(IdentificationError,
                       match=r"joints missing: the messages lack \['d'\].*name \['a', 'b', 'c'\]"):
        read(write(tmp_path / 'b'), joints=('a', 'b', 'c', 'd'))


def test_shape_fast_path_equals_rosbags(tmp_path, monkeypatch):
    """Messages read at a learnt layout equal rosbags' deserialization, shapes mixed."""
    from manip_dynamics.identification import bag as module

    path = tmp_path / 'mixed'
    with BagWriter(str(path)) as writer:
        shapes = (('a', 'b', 'c'), ('c', 'finger', 'a', 'b'), ('b', 'a', 'c'))
        for k in range(300):
            names = shapes[k % 3] if k % 7 else shapes[0]
            values = {'a': k + 0.0, 'b': k + 0.1, 'c': k + 0.2, 'finger': 0.5}
            q = [values[j] for j in names]
            if k == 100:
                q[0] = float('nan')  # joint c
            effort = [] if k % 11 == 0 else [2 * x for x in q]
            writer.write('/joint_states', k, writer.joint_state(
                1_000_000 * (k + 1), names, q, [-x for x in q], effort))
    bag, fast = read(path)
    assert bag.skipped == {'no effort': 28, 'NaN or Inf': 1}
    monkeypatch.setattr(module, '_match', lambda layouts, raw: None)
    slow_bag, slow = read(path)
    assert slow_bag.skipped == bag.skipped
    for a, b in zip(fast, slow):
        assert_allclose(a, b, 0.0, 'fast path vs rosbags')
    assert_allclose(fast[1][:, 0], fast[3][:, 0] / 2, 0.0, 'q of a')
