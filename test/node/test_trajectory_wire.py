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

"""The JointTrajectory codec against rclpy's own serialization, and the YAML form.

Messages of every shape (no points, one, odd and even counts, ragged and empty arrays,
names and frame ids of every length mod 4, negative seconds) are serialized by rclpy and
read here, and written here and read back by rclpy.
"""

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rclpy.serialization import serialize_message
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from manip_dynamics.node import trajectory_wire as wire

FIELDS = wire.POINT_ARRAYS


def message(count, ragged, names, seed):
    """Return a random JointTrajectory."""
    rng = np.random.default_rng(seed)
    msg = JointTrajectory()
    msg.header.frame_id = 'f' * int(rng.integers(0, 6))
    msg.header.stamp.sec = int(rng.integers(-5, 5))
    msg.header.stamp.nanosec = int(rng.integers(0, 10 ** 9))
    msg.joint_names = list(names)
    points = []
    for _ in range(count):
        point = JointTrajectoryPoint()
        for field in FIELDS:
            size = int(rng.integers(0, 4)) if ragged else (0 if field == 'effort' else 3)
            setattr(point, field, list(rng.normal(size=size)))
        point.time_from_start.sec = int(rng.integers(-3, 100))
        point.time_from_start.nanosec = int(rng.integers(0, 10 ** 9))
        points.append(point)
    msg.points = points
    return msg


def assert_same(msg, data):
    """Assert a rclpy JointTrajectory and a WireTrajectory hold the same message."""
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == data.stamp
    assert msg.header.frame_id == data.frame_id
    assert list(msg.joint_names) == data.joint_names
    assert len(msg.points) == data.points
    for i, point in enumerate(msg.points):
        for field in FIELDS:
            assert np.array_equal(np.array(getattr(point, field)),
                                  np.asarray(getattr(data, field)[i])), (i, field)
        assert (point.time_from_start.sec, point.time_from_start.nanosec) == \
            (data.sec[i], data.nanosec[i])


CASES = [(count, ragged, names) for count in (0, 1, 2, 3, 8) for ragged in (False, True)
         for names in ((), ('a',), ('a', 'bb'), ('a', 'bb', 'ccc', 'dddd'))]


@pytest.mark.parametrize('count, ragged, names', CASES)
def test_reads_what_rclpy_writes(count, ragged, names):
    """decode(serialize_message(m)) holds m."""
    msg = message(count, ragged, names, count * 10 + len(names))
    assert_same(msg, wire.decode(serialize_message(msg)))


@pytest.mark.parametrize('count, names', [(c, n) for c, _, n in CASES if not _ and c])
def test_rclpy_reads_what_it_writes(count, names):
    """deserialize_message(encode(d)) holds d, uniform arrays (efforts included)."""
    msg = message(count, False, names, count + 100 * len(names))
    data = wire.decode(serialize_message(msg))
    data = wire.build(data.stamp, data.frame_id, data.joint_names, data.positions,
                      data.velocities, data.accelerations, data.positions * 2.0, data.sec,
                      data.nanosec)
    back = deserialize_message(wire.encode(data), JointTrajectory)
    assert_same(back, data)


def test_a_large_message_takes_the_fast_path():
    """5000 points of 7 joints read back exactly, both ways."""
    msg = message(5000, False, [f'joint{i}' for i in range(7)], 5)
    raw = serialize_message(msg)
    data = wire.decode(raw)
    assert isinstance(data.positions, np.ndarray) and data.positions.shape == (5000, 3)
    assert_same(msg, data)
    again = wire.decode(wire.encode(wire.build(data.stamp, data.frame_id, data.joint_names,
                                               data.positions, data.velocities,
                                               data.accelerations, data.velocities,
                                               data.sec, data.nanosec)))
    assert np.array_equal(again.effort, data.velocities)


@pytest.mark.parametrize('raw', [b'', b'\x00\x01\x00', b'\x07\x07\x00\x00' + b'\x00' * 20,
                                 b'\x00\x01\x00\x00' + b'\x00' * 8 + b'\xff' * 8])
def test_malformed_bytes(raw):
    """Truncated or foreign bytes are a WireError, not a crash."""
    with pytest.raises(wire.WireError):
        wire.decode(raw)


def test_truncated_points():
    """Bytes cut in the middle of the points are refused."""
    raw = serialize_message(message(4, False, ('a', 'b'), 1))
    with pytest.raises(wire.WireError):
        wire.decode(raw[:-40])


def test_yaml_defaults_and_round_trip():
    """Missing fields are defaults; to_yaml_dict reads back to the same message."""
    data = wire.from_yaml_dict({'joint_names': ['a'], 'points': [
        {'positions': [1.0], 'time_from_start': {'sec': 2}}, {'positions': [2]}]})
    assert data.stamp == (0, 0) and data.frame_id == ''
    assert data.positions.shape == (2, 1) and data.velocities.shape == (2, 0)
    assert list(data.sec) == [2, 0]
    again = wire.from_yaml_dict(data.to_yaml_dict())
    assert np.array_equal(again.positions, data.positions)


@pytest.mark.parametrize('bad, where', [
    ([], 'expected a mapping'),
    ({'joint_name': []}, "unknown field(s) ['joint_name']"),
    ({'points': [{'positions': ['x']}]}, 'points[0].positions'),
    ({'points': [{'time_from_start': {'sec': 1.5}}]}, 'points[0].time_from_start'),
    ({'header': {'stamp': {'secs': 1}}}, 'header.stamp'),
    ({'joint_names': 'a'}, 'joint_names'),
])
def test_yaml_refusals(bad, where):
    """A dict that is not a JointTrajectory names the field."""
    with pytest.raises(wire.WireError) as info:
        wire.from_yaml_dict(bad)
    assert where in str(info.value)
