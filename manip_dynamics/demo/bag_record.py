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


"""``dynamics_record --bag DIR``: the raw JointState stream of a topic into a rosbag2.

On the pip path there is no ``ros2 bag record``. This records one topic's messages as
they arrive, still serialized, into an mcap rosbag2 (rosbags' writer) that
``ros2 bag info``, ``ros2 bag play`` and ``dynamics_identify`` read: each message
with its receive time, as ``ros2 bag record`` does. The subscription is reliable when
every publisher of the topic is, best effort otherwise (so that it matches them all).
Recording starts with the first message and lasts ``--duration`` seconds, or until
SIGINT/SIGTERM; the bag is closed properly either way.
"""

import shutil
import signal
import sys
import time
from typing import List

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState

from manip_dynamics.identification.bag import BagWriter
from manip_dynamics.identification.errors import IdentificationError

NODE_NAME = 'dynamics_record'
DEPTH = 1000


class BagRecordError(RuntimeError):
    """Nothing was recorded."""


def _qos(node, topic: str) -> QoSProfile:
    infos = node.get_publishers_info_by_topic(topic)
    reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT)


def record(node, writer: BagWriter, topic: str, duration: float, timeout: float) -> int:
    """Record ``topic`` into ``writer`` (module doc); return the number of messages."""
    deadline = time.monotonic() + timeout
    resolved = node.resolve_topic_name(topic)
    while not node.get_publishers_info_by_topic(resolved):
        if time.monotonic() > deadline:
            raise BagRecordError(f'no publisher of {resolved} within {timeout:g} s: is the '
                                 'joint state source running?')
        rclpy.spin_once(node, timeout_sec=0.05)
    clock = node.get_clock()
    first: List[float] = []

    def store(data: bytes) -> None:
        now = clock.now().nanoseconds
        if not first:
            first.append(time.monotonic())
        writer.write(resolved, now, data)

    writer.add_topic(resolved)
    node.create_subscription(JointState, resolved, store, _qos(node, resolved), raw=True)
    try:
        while not first:
            if time.monotonic() > deadline:
                raise BagRecordError(f'no message on {resolved} within {timeout:g} s')
            rclpy.spin_once(node, timeout_sec=0.05)
        while time.monotonic() < first[0] + duration:
            rclpy.spin_once(node, timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # A signal shuts the context down between two steps of the executor: a stop too.
        if rclpy.ok():
            raise
    return writer.count


def run(argv, options) -> int:
    """Record the bag of ``options`` (bag, topic, duration, timeout); return the exit code."""
    try:
        writer = BagWriter(options.bag)
    except IdentificationError as err:
        print(f'dynamics_record: {err}; choose a new directory', file=sys.stderr)
        return 2
    rclpy.init(args=argv)
    node = None
    start = time.monotonic()
    try:
        node = rclpy.create_node(NODE_NAME)
        count = record(node, writer, options.topic, options.duration, options.timeout)
    except BagRecordError as err:
        print(f'dynamics_record: {err}', file=sys.stderr)
        return 1
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        writer.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        if writer.count == 0:
            shutil.rmtree(options.bag, ignore_errors=True)  # nothing recorded: no bag
    print(f'dynamics_record: {count} messages of {options.topic} in '
          f'{time.monotonic() - start:.1f} s -> {options.bag} (rosbag2, mcap)')
    return 0
