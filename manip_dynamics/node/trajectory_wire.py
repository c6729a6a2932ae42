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

"""trajectory_msgs/JointTrajectory as serialized (CDR) bytes and as YAML-ready dicts.

rclpy converts a JointTrajectory to or from Python objects in one C call that holds the
GIL, which for a planned trajectory of thousands of points lasts many periods of the
node's 1 kHz joint_states stream: every other thread of the process would stall for that
long. The node
therefore takes and publishes these messages serialized, and this module reads and
writes the bytes with numpy views, in any thread, without rclpy.

The encoding is the one the ROS 2 middlewares use: a 4-byte encapsulation header
(``00 01``: CDR little endian; ``00 00``: big endian) and then the fields in order, each
primitive aligned to its size relative to the byte after the header; a string is a
uint32 length (terminating NUL included) and the bytes; a sequence a uint32 count and
the elements (an empty float64 sequence adds no alignment). The points of a message
whose points all carry the same array lengths are read and written as strided views; any
other message point by point.

:class:`WireTrajectory` is the message as plain data; :func:`from_yaml_dict` and
:meth:`WireTrajectory.to_yaml_dict` convert the YAML form ``ros2 topic pub`` takes.
"""

import dataclasses
import struct
from typing import Any
from typing import Dict
from typing import List
from typing import Optional
from typing import Sequence
from typing import Set
from typing import Tuple
from typing import Union

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray

from manip_dynamics.core.trajectory.assessment import Assessment
from manip_dynamics.core.trajectory.points import from_points
from manip_dynamics.core.trajectory.points import Trajectory

#: The point arrays, in message order.
POINT_ARRAYS = ('positions', 'velocities', 'accelerations', 'effort')
#: Nanoseconds per second.
NS = 1_000_000_000

#: One point array of a message: (N, m) when every point has m values, else N 1-D arrays.
PointArrays = Union[NDArray[np.float64], List[NDArray[np.float64]]]
#: A count or a time per point.
Integers = NDArray[np.int64]


class WireError(ValueError):
    """Bytes or a dict that are not a JointTrajectory."""


@dataclasses.dataclass
class WireTrajectory:
    """A JointTrajectory as plain data.

    Attributes:
        stamp: header.stamp as (sec, nanosec).
        frame_id: header.frame_id.
        joint_names: The names.
        positions, velocities, accelerations, effort: Per point, an (N, m) array when
            every point has the same length, else a list of N 1-D arrays.
        sec, nanosec: time_from_start of each point (int64 arrays of N).
    """

    stamp: Tuple[int, int]
    frame_id: str
    joint_names: List[str]
    positions: PointArrays
    velocities: PointArrays
    accelerations: PointArrays
    effort: PointArrays
    sec: Integers
    nanosec: Integers

    @property
    def points(self) -> int:
        """Number of points."""
        return int(self.sec.size)

    @property
    def times(self) -> NDArray[np.float64]:
        """time_from_start of each point [s]."""
        return self.sec.astype(float) + self.nanosec.astype(float) * 1e-9

    def to_yaml_dict(self) -> Dict[str, Any]:
        """Return the message as the nested dict ``ros2 topic pub`` reads as YAML."""
        points = []
        for i in range(self.points):
            point: Dict[str, Any] = {name: [float(x) for x in getattr(self, name)[i]]
                                     for name in POINT_ARRAYS}
            point['time_from_start'] = {'sec': int(self.sec[i]),
                                        'nanosec': int(self.nanosec[i])}
            points.append(point)
        return {'header': {'stamp': {'sec': int(self.stamp[0]), 'nanosec': int(self.stamp[1])},
                           'frame_id': self.frame_id},
                'joint_names': list(self.joint_names), 'points': points}


def durations(t: ArrayLike) -> Tuple[Integers, Integers]:
    """Return (sec, nanosec) of times t [s], rounded to the nanosecond."""
    ns = np.round(np.asarray(t, dtype=float) * NS).astype(np.int64)
    return ns // NS, ns % NS


def build(stamp: Tuple[int, int], frame_id: str, joint_names: Sequence[str],
          positions: ArrayLike, velocities: ArrayLike, accelerations: ArrayLike,
          effort: ArrayLike, sec: ArrayLike, nanosec: ArrayLike) -> WireTrajectory:
    """Return a WireTrajectory of (N, n) arrays (copies in C order)."""
    def array(x: ArrayLike) -> NDArray[np.float64]:
        return np.ascontiguousarray(x, dtype=float)

    return WireTrajectory((int(stamp[0]), int(stamp[1])), frame_id, list(joint_names),
                          array(positions), array(velocities), array(accelerations),
                          array(effort), np.asarray(sec, dtype=np.int64),
                          np.asarray(nanosec, dtype=np.int64))


# -- CDR -----------------------------------------------------------------------------------


class _Reader:
    def __init__(self, data: bytes):
        if len(data) < 4:
            raise WireError('fewer than 4 bytes: not a serialized message')
        kind = data[1]
        if data[0] != 0 or kind not in (0, 1):
            raise WireError(f'encapsulation {data[:2].hex()} is not CDR')
        self.order = '<' if kind == 1 else '>'
        self.data = data
        self.buffer = memoryview(data)[4:]
        self.pos = 0

    def align(self, size: int) -> None:
        self.pos += (-self.pos) % size

    def u32(self) -> int:
        self.align(4)
        if self.pos + 4 > len(self.buffer):
            raise WireError('message ends early')
        value = struct.unpack_from(self.order + 'I', self.buffer, self.pos)[0]
        self.pos += 4
        return value

    def i32(self) -> int:
        value = self.u32()
        return value - (1 << 32) if value >= 1 << 31 else value

    def string(self) -> str:
        length = self.u32()
        if length == 0 or self.pos + length > len(self.buffer):
            raise WireError('malformed string')
        text = bytes(self.buffer[self.pos:self.pos + length - 1]).decode('utf-8', 'replace')
        self.pos += length
        return text

    def doubles(self) -> NDArray[np.float64]:
        count = self.u32()
        if count == 0:
            return np.zeros(0)
        self.align(8)
        end = self.pos + 8 * count
        if end > len(self.buffer):
            raise WireError('message ends early')
        values = np.frombuffer(self.buffer, self.order + 'f8', count, self.pos)
        self.pos = end
        return values.astype(float)


def _point_layout(offset: int, counts: Sequence[int]) -> Tuple[List[int], List[int], int]:
    """Return (count offsets, data offsets, end) of one point starting at ``offset``."""
    count_at, data_at = [], []
    pos = offset
    for count in counts:
        pos += (-pos) % 4
        count_at.append(pos)
        pos += 4
        if count:
            pos += (-pos) % 8
        data_at.append(pos)
        pos += 8 * count
    pos += (-pos) % 4
    count_at.append(pos)  # time_from_start
    return count_at, data_at, pos + 8


def decode(data: bytes) -> WireTrajectory:
    """Read a serialized JointTrajectory.

    Raises:
        WireError: the bytes are not a JointTrajectory.
    """
    r = _Reader(data)
    sec = r.i32()
    nanosec = r.u32()
    frame_id = r.string()
    names = [r.string() for _ in range(_count(r, 5))]
    count = _count(r, 12)
    start = r.pos
    uniform = _uniform_points(r, count) if count else None
    arrays: Sequence[PointArrays]
    if uniform is not None:
        arrays, secs, nsecs = uniform
    else:
        r.pos = start
        rows: List[List[NDArray[np.float64]]] = [[] for _ in POINT_ARRAYS]
        secs, nsecs = np.zeros(count, np.int64), np.zeros(count, np.int64)
        for i in range(count):
            for rows_of in rows:
                rows_of.append(r.doubles())
            secs[i] = r.i32()
            nsecs[i] = r.u32()
        arrays = [_stacked(rows_of) for rows_of in rows]
    return _assembled((sec, nanosec), frame_id, names, arrays, secs, nsecs)


def _assembled(stamp: Tuple[int, int], frame_id: str, names: List[str],
               arrays: Sequence[PointArrays], secs: Integers,
               nsecs: Integers) -> WireTrajectory:
    positions, velocities, accelerations, effort = arrays
    return WireTrajectory(stamp, frame_id, names, positions, velocities, accelerations,
                          effort, secs, nsecs)


def _count(r: _Reader, least_bytes: int) -> int:
    """Read a sequence count that the remaining bytes can hold (least_bytes per element)."""
    count = r.u32()
    if count * least_bytes > len(r.buffer) - r.pos + least_bytes:
        raise WireError(f'a sequence of {count} elements in {len(r.buffer)} bytes')
    return count


def _stacked(rows: List[NDArray[np.float64]]) -> PointArrays:
    if rows and all(row.size == rows[0].size for row in rows):
        return np.array(rows, dtype=float).reshape(len(rows), rows[0].size)
    return rows


def _record_starts(first: int, count: int, counts: Sequence[int]) -> Integers:
    """Return each point's start offset (a point's layout depends on its start mod 8)."""
    length = {residue: _point_layout(residue, counts)[2] - residue for residue in (0, 4)}
    starts = np.empty(count, np.int64)
    pos = first
    for i in range(count):
        starts[i] = pos
        pos += length[pos % 8]
    return starts


def _fields(starts: Integers, counts: Sequence[int]) -> Tuple[Integers, Integers]:
    """Return per point the offsets of its 4 counts and time (N, 5) and its data (N, 4)."""
    count_at = np.empty((starts.size, 5), np.int64)
    data_at = np.empty((starts.size, 4), np.int64)
    for residue in (0, 4):
        rows = starts % 8 == residue
        counts_rel, data_rel, _ = _point_layout(residue, counts)
        count_at[rows] = starts[rows, None] + (np.array(counts_rel) - residue)
        data_at[rows] = starts[rows, None] + (np.array(data_rel) - residue)
    return count_at, data_at


def _bytes_at(offsets: Integers, width: int) -> Integers:
    """Return the byte indices (..., width) of ``width`` bytes at each offset."""
    return offsets[..., None] + np.arange(width)


def _uniform_points(r: _Reader, count: int) \
        -> Optional[Tuple[List[NDArray[np.float64]], Integers, Integers]]:
    """Read the points by array indexing if they all have the first one's lengths."""
    first = r.pos
    counts = []
    for _ in POINT_ARRAYS:
        counts.append(r.u32())
        if counts[-1]:
            r.align(8)
            r.pos += 8 * counts[-1]
    starts = _record_starts(first, count, counts)
    count_at, data_at = _fields(starts, counts)
    end = int(count_at[-1, 4]) + 8
    if end > len(r.buffer):
        return None
    raw = np.frombuffer(r.buffer, np.uint8, end)
    order = r.order
    seen = raw[_bytes_at(count_at[:, :4], 4)].view(order + 'u4')[..., 0]
    if (seen != np.array(counts)).any():
        return None
    arrays = []
    for j, width in enumerate(counts):
        index = _bytes_at(data_at[:, j, None] + 8 * np.arange(width), 8)
        arrays.append(raw[index].view(order + 'f8')[..., 0].astype(float))
    times = raw[_bytes_at(count_at[:, 4], 8)].view(order + 'u4').astype(np.int64)
    secs = np.where(times[:, 0] >= 1 << 31, times[:, 0] - (1 << 32), times[:, 0])
    r.pos = end
    return arrays, secs, times[:, 1]


class _Writer:
    def __init__(self) -> None:
        self.parts: List[bytes] = [b'\x00\x01\x00\x00']
        self.pos = 0

    def pad(self, size: int) -> None:
        gap = (-self.pos) % size
        if gap:
            self.parts.append(b'\x00' * gap)
            self.pos += gap

    def raw(self, data: bytes) -> None:
        self.parts.append(data)
        self.pos += len(data)

    def u32(self, value: int) -> None:
        self.pad(4)
        self.raw(struct.pack('<I', value & 0xFFFFFFFF))

    def string(self, text: str) -> None:
        data = text.encode('utf-8') + b'\x00'
        self.u32(len(data))
        self.raw(data)


def encode(msg: WireTrajectory) -> bytes:
    """Serialize a WireTrajectory whose point arrays are (N, m) arrays (CDR, little endian).

    Raises:
        WireError: ragged point arrays.
    """
    w = _Writer()
    w.u32(int(msg.stamp[0]))
    w.u32(int(msg.stamp[1]))
    w.string(msg.frame_id)
    w.u32(len(msg.joint_names))
    for name in msg.joint_names:
        w.string(name)
    count = msg.points
    w.u32(count)
    arrays = [getattr(msg, name) for name in POINT_ARRAYS]
    if any(not isinstance(a, np.ndarray) or a.ndim != 2 or a.shape[0] != count
           for a in arrays):
        raise WireError('encode needs (N, m) arrays for every point array')
    if count == 0:
        return b''.join(w.parts)
    counts = [a.shape[1] for a in arrays]
    first = w.pos
    starts = _record_starts(first, count, counts)
    count_at, data_at = _fields(starts, counts)
    count_at -= first
    data_at -= first
    body = np.zeros(int(count_at[-1, 4]) + 8, np.uint8)
    body[_bytes_at(count_at[:, :4], 4)] = \
        np.array(counts, '<u4').view(np.uint8).reshape(4, 4)[None]
    for j, a in enumerate(arrays):
        if counts[j]:
            index = _bytes_at(data_at[:, j, None] + 8 * np.arange(counts[j]), 8)
            body[index] = np.ascontiguousarray(a, '<f8').view(np.uint8).reshape(count,
                                                                                counts[j], 8)
    times = np.stack([np.asarray(msg.sec, np.int64) & 0xFFFFFFFF,
                      np.asarray(msg.nanosec, np.int64)], axis=1).astype('<u4')
    body[_bytes_at(count_at[:, 4], 8)] = times.view(np.uint8).reshape(count, 8)
    w.parts.append(body.tobytes())
    return b''.join(w.parts)


# -- YAML ----------------------------------------------------------------------------------

_POINT_KEYS = set(POINT_ARRAYS) | {'time_from_start'}


def from_yaml_dict(data: Any) -> WireTrajectory:
    """Read a JointTrajectory from the dict of its YAML form (missing fields: defaults).

    Raises:
        WireError: not a mapping, an unknown field, a value of the wrong kind (the field
            and the point index are named).
    """
    if not isinstance(data, dict):
        raise WireError('expected a mapping with joint_names and points')
    _known(data, {'header', 'joint_names', 'points'}, 'the message')
    header = data.get('header') or {}
    _known(header, {'stamp', 'frame_id'}, 'header')
    stamp = _duration(header.get('stamp') or {}, 'header.stamp')
    names = data.get('joint_names') or []
    if not isinstance(names, list) or not all(isinstance(x, str) for x in names):
        raise WireError('joint_names: expected a list of strings')
    points = data.get('points') or []
    if not isinstance(points, list):
        raise WireError('points: expected a list')
    rows: List[List[NDArray[np.float64]]] = [[] for _ in POINT_ARRAYS]
    secs, nsecs = np.zeros(len(points), np.int64), np.zeros(len(points), np.int64)
    for i, point in enumerate(points):
        where = f'points[{i}]'
        if not isinstance(point, dict):
            raise WireError(f'{where}: expected a mapping')
        _known(point, _POINT_KEYS, where)
        for rows_of, name in zip(rows, POINT_ARRAYS):
            values = point.get(name) or []
            if not isinstance(values, list) or \
                    not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                            for x in values):
                raise WireError(f'{where}.{name}: expected a list of numbers')
            rows_of.append(np.array(values, dtype=float))
        secs[i], nsecs[i] = _duration(point.get('time_from_start') or {},
                                      f'{where}.time_from_start')
    return _assembled(stamp, str(header.get('frame_id', '') or ''), list(names),
                      [_stacked(r) if r else np.zeros((0, 0)) for r in rows], secs, nsecs)


def _known(mapping: Any, keys: Set[str], where: str) -> None:
    if not isinstance(mapping, dict):
        raise WireError(f'{where}: expected a mapping')
    unknown = sorted(set(mapping) - keys)
    if unknown:
        raise WireError(f'{where}: unknown field(s) {unknown}; known: {sorted(keys)}')


def _duration(value: Any, where: str) -> Tuple[int, int]:
    _known(value, {'sec', 'nanosec'}, where)
    sec, nanosec = value.get('sec', 0), value.get('nanosec', 0)
    if not all(isinstance(x, int) and not isinstance(x, bool) for x in (sec, nanosec)) or \
            not 0 <= nanosec < 2 ** 32 or not -2 ** 31 <= sec < 2 ** 31:
        raise WireError(f'{where}: expected integers sec (int32) and nanosec (uint32)')
    return sec, nanosec


# -- trajectories in and out ---------------------------------------------------------------


def to_trajectory(msg: WireTrajectory, joints: Sequence[str]) -> Trajectory:
    """Return the message's trajectory in ``joints`` order (an effort array is ignored).

    Raises:
        TrajectoryError: a trajectory that cannot be served (see
            :func:`~manip_dynamics.core.trajectory.points.from_points`).
    """
    return from_points(joints, msg.joint_names, msg.positions, msg.velocities,
                       msg.accelerations, msg.times)


def efforts_message(msg: WireTrajectory, assessment: Assessment) -> WireTrajectory:
    """Return ~/trajectory_efforts: the input's points in joints order with their efforts.

    The header and every time_from_start are the input's, to the nanosecond.
    """
    traj = assessment.trajectory
    return build(msg.stamp, msg.frame_id, traj.joints, traj.q, traj.qd, traj.qdd,
                 assessment.efforts, msg.sec, msg.nanosec)


def retimed_message(msg: WireTrajectory, assessment: Assessment) -> Optional[WireTrajectory]:
    """Return ~/trajectory_retimed (None when the assessment offers no retiming)."""
    traj = assessment.retimed
    if traj is None or assessment.retimed_efforts is None:
        return None
    sec, nanosec = durations(traj.t)
    return build(msg.stamp, msg.frame_id, traj.joints, traj.q, traj.qd, traj.qdd,
                 assessment.retimed_efforts, sec, nanosec)
