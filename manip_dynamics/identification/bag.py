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


"""Joint states from a rosbag2, read without ROS (``rosbags``), block by block.

A bag is what ``ros2 bag record`` (or ``dynamics_record --bag``) writes: a directory
with ``metadata.yaml`` and its mcap (the Jazzy default) or sqlite3 storage files, or a
single ``.mcap`` / ``.db3`` file. A directory without ``metadata.yaml`` (a recording
that was killed) is read when it holds exactly one storage file. Messages are
deserialized by ``rosbags`` with the definitions the bag carries, or Jazzy's when it
carries none.

:class:`JointStateBag` reads sensor_msgs/msg/JointState of one topic only (a gripper's
joint states or tf on other topics are skipped) and gives the model's joints, matched
by name in any order, as arrays in the model's joint order (:meth:`JointStateBag.blocks`):
names the model does not serve (fingers) are ignored. The time base is the header stamp;
when stamps are zero the record time is used instead (:attr:`JointStateBag.time_base`).
Samples whose message lacks a joint, an effort or a velocity the others have, or holds
a NaN, are skipped and counted (:attr:`JointStateBag.skipped`).

Deserializing every message in Python is most of the time a long bag takes to read.
Messages of one shape (the same frame_id, names and array sizes: one driver's stream)
hold their numbers at the same byte offsets; once rosbags has deserialized one and
reading it at those offsets gave exactly rosbags' values, the following messages of
that shape are read at them, many at a time (:class:`_Layout`).
"""

import contextlib
import dataclasses
import hashlib
import pathlib
from typing import Any
from typing import Dict
from typing import Iterator
from typing import List
from typing import Optional
from typing import Sequence
from typing import Tuple
from typing import Union

import numpy as np
from numpy.typing import NDArray
from rosbags.highlevel import AnyReader
from rosbags.highlevel import AnyReaderError
from rosbags.rosbag2 import ReaderError
from rosbags.typesys import get_typestore
from rosbags.typesys import Stores

from manip_dynamics.identification.errors import IdentificationError

JOINT_STATE = 'sensor_msgs/msg/JointState'
STRING = 'std_msgs/msg/String'
STORAGE_SUFFIXES = ('.mcap', '.db3')
BLOCK = 4096

#: The rows being filled: record or stamp time (int64 [ns], (k,)), then q, qd, tau (k x n).
Buffers = List[NDArray[Any]]


@dataclasses.dataclass
class Block:
    """Samples of the model's joints: t (k,) [s] from the first message, arrays k x n.

    ``qd`` is None when the messages carry no velocities.
    """

    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: Optional[NDArray[np.float64]]
    tau: NDArray[np.float64]


def storage_files(path: pathlib.Path) -> Tuple[pathlib.Path, List[pathlib.Path]]:
    """Return (what to open, the files that hold the bag) for a bag path.

    Raises:
        IdentificationError: no such path, or not a rosbag2.
    """
    if not path.exists():
        raise IdentificationError(f'bag {path}: no such file or directory')
    if path.is_file():
        if path.suffix not in STORAGE_SUFFIXES:
            raise IdentificationError(
                f'bag {path}: not a rosbag2 (give the directory ros2 bag record wrote, or '
                'one .mcap or .db3 file)')
        return path, [path]
    files = sorted(p for p in path.iterdir() if p.suffix in STORAGE_SUFFIXES)
    if (path / 'metadata.yaml').is_file():
        return path, [path / 'metadata.yaml'] + files
    if len(files) == 1:
        return files[0], files
    raise IdentificationError(
        f'bag {path}: not a rosbag2 (no metadata.yaml, and {len(files)} .mcap / .db3 '
        'files); give the directory ros2 bag record wrote, or one .mcap or .db3 file')


def sha256(paths: Sequence[Union[str, pathlib.Path]]) -> str:
    """Return the sha256 of the files' contents, in order, as one hex digest."""
    digest = hashlib.sha256()
    for path in paths:
        with open(path, 'rb') as stream:
            for chunk in iter(lambda: stream.read(1 << 20), b''):
                digest.update(chunk)
    return digest.hexdigest()


class JointStateBag:
    """One JointState topic of a bag, read in blocks of the model's joints (module doc).

    Args:
        path: The bag (directory, .mcap or .db3).
        topic: The JointState topic.
        joints: The model's joints, in its order.

    Attributes:
        path: The bag path.
        opened: What was opened (the directory or the single storage file).
        files: The bag's files (metadata.yaml first when there is one).
        storage: ``'mcap'`` or ``'sqlite3'``.
        messages: Number of messages on the topic (from the bag's index).
        time_base: ``'header stamp'`` or ``'record time'``.
        skipped: {reason: number of messages skipped}.
        names: The joint names of the first message used.
        velocity: Whether the messages carry velocities.

    Raises:
        IdentificationError: not a bag, a bag rosbags cannot read, no such topic (the
            message lists the bag's JointState topics), or a topic of another type.
    """

    def __init__(self, path: str, topic: str, joints: Sequence[str]):
        self.path = pathlib.Path(path)
        self.opened, self.files = storage_files(self.path)
        self.storage = 'sqlite3' if any(f.suffix == '.db3' for f in self.files) else 'mcap'
        self.topic = topic
        self.joints = tuple(joints)
        self.time_base = 'header stamp'
        self.skipped: Dict[str, int] = {}
        self.names: Tuple[str, ...] = ()
        self.velocity = True
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        with self._reader() as reader:
            types = {c.topic: c.msgtype for c in reader.connections}
            if topic not in types:
                states = sorted(t for t, kind in types.items() if kind == JOINT_STATE)
                listed = (f'its JointState topics: {", ".join(states)}' if states else
                          'it has no sensor_msgs/msg/JointState topic (topics: '
                          f'{", ".join(sorted(types)) or "none"})')
                raise IdentificationError(f'bag {self.path}: no topic {topic}; {listed}'
                                          + ('; choose one with --topic' if states else ''))
            if types[topic] != JOINT_STATE:
                raise IdentificationError(f'bag {self.path}: topic {topic} is {types[topic]}, '
                                          f'not {JOINT_STATE}; give the joint states topic '
                                          'with --topic')
            self.messages = sum(c.msgcount for c in reader.connections if c.topic == topic)

    @contextlib.contextmanager
    def _reader(self) -> Iterator[AnyReader]:
        try:
            reader = AnyReader([self.opened], default_typestore=self._typestore)
            reader.open()
        except (AnyReaderError, ReaderError, OSError, ValueError, KeyError) as err:
            raise IdentificationError(f'bag {self.path}: cannot be read as a rosbag2 '
                                      f'({err})') from None
        try:
            yield reader
        finally:
            reader.close()

    def _skip(self, reason: str) -> None:
        self.skipped[reason] = self.skipped.get(reason, 0) + 1

    def blocks(self, block: int = BLOCK) -> Iterator[Block]:
        """Yield the topic's samples in blocks of up to ``block`` messages (module doc).

        Raises:
            IdentificationError: the messages lack joints of the model (naming them and
                the joints the bag has), carry no efforts, or cannot be deserialized.
        """
        n = len(self.joints)
        index: Dict[Tuple[str, ...], Optional[NDArray[np.intp]]] = {}
        first_names: Optional[Tuple[str, ...]] = None
        buffers: Buffers = [np.empty(block, dtype=np.int64)] + [np.empty((block, n))
                                                                for _ in range(3)]
        k = 0
        layouts: Dict[int, List[_Layout]] = {}
        fast: List[bytes] = []
        fast_ns: List[int] = []
        fast_layout: Optional[_Layout] = None
        self._t0: Optional[int] = None
        with self._reader() as reader:
            connections = [c for c in reader.connections if c.topic == self.topic]
            try:
                for connection, record_ns, raw in reader.messages(connections=connections):
                    layout = _match(layouts, raw)
                    if layout is not None and layout is not fast_layout and fast:
                        k = self._unpack(fast_layout, fast, fast_ns, buffers, k)
                        fast, fast_ns = [], []
                    if layout is not None:
                        fast_layout = layout
                        fast.append(raw)
                        fast_ns.append(record_ns)
                        if k + len(fast) == block:
                            k = self._unpack(layout, fast, fast_ns, buffers, k)
                            fast, fast_ns = [], []
                            yield from self._emit(buffers, k)
                            k = 0
                        continue
                    if fast:
                        k = self._unpack(fast_layout, fast, fast_ns, buffers, k)
                        fast, fast_ns = [], []
                        if k == block:
                            yield from self._emit(buffers, k)
                            k = 0
                    msg: Any = reader.deserialize(raw, connection.msgtype)
                    names = tuple(msg.name)
                    if names not in index:
                        index[names] = self._index(names)
                        if first_names is None:
                            first_names = names
                    if self._store(msg, index[names], record_ns, buffers, k):
                        _learn(layouts, raw, msg, index[names], self.velocity)
                        k += 1
                    if k == block:
                        yield from self._emit(buffers, k)
                        k = 0
                if fast:
                    k = self._unpack(fast_layout, fast, fast_ns, buffers, k)
            except (AnyReaderError, ReaderError, ValueError, KeyError, IndexError) as err:
                raise IdentificationError(f'bag {self.path}: cannot read the messages of '
                                          f'{self.topic} ({err})') from None
        if k:
            yield from self._emit(buffers, k)
        if self._t0 is None:
            self._nothing_usable(first_names)

    def _time(self, sec: int, nanosec: int, record_ns: int) -> int:
        now = int(record_ns) if self.time_base == 'record time' else \
            int(sec) * 1_000_000_000 + int(nanosec)
        if self._t0 is None:
            self._t0 = now
        return now - self._t0

    def _store(self, msg: Any, columns: Optional[NDArray[np.intp]], record_ns: int,
               buffers: Buffers, k: int) -> bool:
        """Check one deserialized message and write it at row k; say whether it was used."""
        if columns is None:
            self._skip('joints missing')
            return False
        size = len(msg.name)
        position, velocity, effort = msg.position, msg.velocity, msg.effort
        if len(position) != size or len(effort) not in (0, size) or \
                len(velocity) not in (0, size):
            self._skip('array lengths differ from the names')
            return False
        if len(effort) == 0:
            self._skip('no effort')
            return False
        stamp = msg.header.stamp
        if self._t0 is None:
            self.velocity = len(velocity) == size
            self.names = tuple(msg.name)
            if stamp.sec == 0 and stamp.nanosec == 0:
                self.time_base = 'record time'
        if (len(velocity) == size) != self.velocity:
            self._skip('velocity missing' if self.velocity else 'velocity added')
            return False
        buffers[0][k] = self._time(stamp.sec, stamp.nanosec, record_ns)
        buffers[1][k] = position[columns]
        buffers[3][k] = effort[columns]
        if self.velocity:
            buffers[2][k] = velocity[columns]
        return True

    def _unpack(self, layout: Optional['_Layout'], raws: List[bytes], record_ns: List[int],
                buffers: Buffers, k: int) -> int:
        """Write messages of one layout at rows k, k + 1, ...; return the next row."""
        assert layout is not None
        count = len(raws)
        data = np.frombuffer(b''.join(raws), dtype=np.uint8).reshape(count, layout.length)
        sec = data[:, 4:8].copy().view('<i4')[:, 0].astype(np.int64)
        nanosec = data[:, 8:12].copy().view('<u4')[:, 0].astype(np.int64)
        if self.time_base == 'record time':
            now = np.asarray(record_ns, dtype=np.int64)
        else:
            now = sec * 1_000_000_000 + nanosec
        rows = slice(k, k + count)
        buffers[0][rows] = now - (self._t0 or 0)  # a layout exists once t0 does
        for buffer, offset in zip(buffers[1:], layout.offsets):
            if offset is None:
                continue
            values = data[:, offset:offset + 8 * layout.size].copy().view('<f8')
            buffer[rows] = values[:, layout.columns]
        return k + count

    def _emit(self, buffers: Buffers, k: int) -> Iterator[Block]:
        t = buffers[0][:k] * 1e-9
        q, qd, tau = (b[:k].copy() for b in buffers[1:])
        finite = np.isfinite(q).all(axis=1) & np.isfinite(tau).all(axis=1)
        if self.velocity:
            finite &= np.isfinite(qd).all(axis=1)
        if not finite.all():
            self.skipped['NaN or Inf'] = self.skipped.get('NaN or Inf', 0) + int(
                np.count_nonzero(~finite))
            t, q, qd, tau = t[finite], q[finite], qd[finite], tau[finite]
        yield Block(t, q, qd if self.velocity else None, tau)

    def _index(self, names: Tuple[str, ...]) -> Optional[NDArray[np.intp]]:
        where = {name: i for i, name in enumerate(names)}
        if not all(joint in where for joint in self.joints):
            return None
        return np.array([where[joint] for joint in self.joints], dtype=np.intp)

    def _nothing_usable(self, names: Optional[Tuple[str, ...]]) -> None:
        where = f'bag {self.path}, topic {self.topic}'
        if self.messages == 0 or names is None:
            raise IdentificationError(f'{where}: no messages; record the arm moving')
        if self.skipped.get('joints missing', 0):
            missing = [j for j in self.joints if j not in names]
            raise IdentificationError(
                f"{where}: joints missing: the messages lack {missing} of the model's "
                f'joints (they name {list(names)}); give the params file of this robot, or '
                'set joints to those in the bag')
        if self.skipped.get('no effort', 0):
            raise IdentificationError(
                f'{where}: no efforts: the JointState messages carry no effort (the '
                'measured joint torques identification needs); record the joint states of '
                'a driver that publishes efforts')
        reasons = ', '.join(f'{count} {why}' for why, count in self.skipped.items())
        raise IdentificationError(f'{where}: no usable message ({reasons})')


class BagWriter:
    """Writes a rosbag2 (mcap, Jazzy's default, or sqlite3) with ``rosbags``.

    Args:
        path: The bag directory to create (must not exist).
        storage: ``'mcap'`` or ``'sqlite3'``.

    Raises:
        IdentificationError: the directory exists or cannot be created.
    """

    def __init__(self, path: str, storage: str = 'mcap'):
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2 import Writer
        from rosbags.rosbag2 import WriterError

        plugin = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}[storage]
        self.path = pathlib.Path(path)
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._connections: Dict[str, Any] = {}
        try:
            self._writer = Writer(self.path, version=9, storage_plugin=plugin)
            self._writer.open()
        except (WriterError, OSError) as err:
            raise IdentificationError(f'bag {path}: cannot be written ({err})') from None
        self.count = 0

    def add_topic(self, topic: str, msgtype: str = JOINT_STATE) -> None:
        """Declare a topic and its message type."""
        self._connections[topic] = self._writer.add_connection(topic, msgtype,
                                                               typestore=self._typestore)

    def write(self, topic: str, record_ns: int, data: bytes, msgtype: str = JOINT_STATE) -> None:
        """Write one serialized (CDR) message received at ``record_ns`` [ns].

        A topic not declared yet is declared with ``msgtype``.
        """
        if topic not in self._connections:
            self.add_topic(topic, msgtype)
        self._writer.write(self._connections[topic], int(record_ns), data)
        self.count += 1

    def string(self, text: str) -> bytes:
        """Return a std_msgs/msg/String serialized as CDR."""
        return self.serialize(self._typestore.types[STRING](data=text), STRING)

    def serialize(self, msg: object, msgtype: str) -> bytes:
        """Return a rosbags message object serialized as CDR."""
        return bytes(self._typestore.serialize_cdr(msg, msgtype))

    def joint_state(self, stamp_ns: int, names: Sequence[str], position: Sequence[float],
                    velocity: Sequence[float], effort: Sequence[float]) -> bytes:
        """Return a sensor_msgs/msg/JointState serialized as CDR."""
        types = self._typestore.types
        stamp = types['builtin_interfaces/msg/Time'](sec=int(stamp_ns // 1_000_000_000),
                                                     nanosec=int(stamp_ns % 1_000_000_000))
        msg = types[JOINT_STATE](
            header=types['std_msgs/msg/Header'](stamp=stamp, frame_id=''),
            name=list(names), position=np.asarray(position, dtype=float),
            velocity=np.asarray(velocity, dtype=float), effort=np.asarray(effort, dtype=float))
        return self.serialize(msg, JOINT_STATE)

    def close(self) -> None:
        """Finish the bag (writes metadata.yaml)."""
        self._writer.close()

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Layout:
    """Where the JointState messages of one shape hold their numbers.

    Messages that have the same length, frame_id, names and array sizes hold their
    stamps and arrays at the same byte offsets of the CDR data. A layout is learnt from
    one message rosbags has deserialized, and used only if reading that message at
    those offsets gives exactly what rosbags gave; the messages of a topic then need not
    be deserialized one by one. Anything else is deserialized by rosbags.

    Attributes:
        length: The messages' length [bytes].
        key: (start, end, bytes) ranges the messages must match (names, array sizes).
        offsets: Byte offsets of position, velocity (None when empty) and effort.
        size: Number of names (entries per array).
        columns: The model's joints among them.
    """

    def __init__(self, length: int, key: Tuple[Tuple[int, int, bytes], ...],
                 offsets: Tuple[Optional[int], ...], size: int, columns: NDArray[np.intp]) -> None:
        self.length = length
        self.key = key
        self.offsets = offsets
        self.size = size
        self.columns = columns

    def matches(self, raw: bytes) -> bool:
        """Say whether a message has this layout."""
        for start, end, expected in self.key:
            if raw[start:end] != expected:
                return False
        return True


def _align(position: int, size: int) -> int:
    """Return ``position`` (counted from the CDR data's start) aligned to ``size``."""
    return position + (-position) % size


def _cdr_layout(raw: bytes, msg: Any, columns: NDArray[np.intp]) -> Optional[_Layout]:
    """Return the layout of a little-endian JointState's CDR data, if ``msg`` confirms it."""
    if len(raw) < 16 or bytes(raw[:2]) != b'\x00\x01':
        return None
    base = 4  # the CDR data follow a 4-byte encapsulation header

    def uint32(at: int) -> int:
        return int(np.frombuffer(raw, '<u4', 1, base + at)[0])

    position = 8  # the stamp: sec, nanosec
    position = _align(position, 4)
    position += 4 + uint32(position)  # frame_id
    position = _align(position, 4)
    names = uint32(position)
    position += 4
    for _ in range(names):
        position = _align(position, 4)
        position += 4 + uint32(position)
    key = [(12, bytes(raw[12:base + position]))]
    offsets: List[Optional[int]] = []
    for values in (msg.position, msg.velocity, msg.effort):
        position = _align(position, 4)
        count = uint32(position)
        key.append((base + position, bytes(raw[base + position:base + position + 4])))
        position = _align(position + 4, 8) if count else position + 4
        offsets.append(base + position if count else None)
        if count != len(values):
            return None
        position += 8 * count
    if base + position != len(raw) or names != len(msg.name):
        return None
    ranges = tuple((start, start + len(expected), expected) for start, expected in key)
    layout = _Layout(len(raw), ranges, tuple(offsets), names, columns)
    stamp = np.frombuffer(raw, '<i4', 1, 4)[0], np.frombuffer(raw, '<u4', 1, 8)[0]
    if (int(stamp[0]), int(stamp[1])) != (msg.header.stamp.sec, msg.header.stamp.nanosec):
        return None
    for values, offset in zip((msg.position, msg.velocity, msg.effort), offsets):
        if offset is not None and not np.array_equal(
                np.frombuffer(raw, '<f8', names, offset), np.asarray(values), equal_nan=True):
            return None
    return layout


def _learn(layouts: Dict[int, List[_Layout]], raw: bytes, msg: Any,
           columns: Optional[NDArray[np.intp]], velocity: bool) -> None:
    """Remember the layout of a message that was used (see :class:`_Layout`)."""
    if columns is None or (len(msg.velocity) > 0) != velocity:
        return
    layout = _cdr_layout(raw, msg, columns)
    if layout is not None and len(layouts.get(len(raw), ())) < 4:
        layouts.setdefault(len(raw), []).append(layout)


def _match(layouts: Dict[int, List[_Layout]], raw: bytes) -> Optional[_Layout]:
    """Return the known layout of a message, or None."""
    for layout in layouts.get(len(raw), ()):
        if layout.matches(raw):
            return layout
    return None
