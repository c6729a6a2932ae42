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

"""What dynamics_record records, published in-process: the recorder and plot tests' node.

:class:`FakeDynamicsNode` publishes, for sample k, a dynamics_node's seven recorded
topics: the JointState terms with one header stamp, ``~/energy`` with T = 1/2 qd^T B qd
for the ``~/inertia_matrix`` it also publishes, so that dynamics_record joins them as
it joins a real node's. :func:`publish_while` drives it at about 100 Hz while a tool
runs, until a condition holds.
"""

import time

from builtin_interfaces.msg import Time
import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import Header

JOINTS = [f'joint_{i}' for i in range(1, 4)]
TERMS = ('gravity_torques', 'coriolis_torques', 'friction_torques', 'external_torques')


class FakeDynamicsNode:
    """Publishes the recorded outputs of a dynamics_node named ``node`` from ``probe``."""

    def __init__(self, probe, node):
        self.probe = probe
        self.name = node
        self.joint_states = {name: probe.publisher(f'{node}/{name}', JointState)
                             for name in ('torques',) + TERMS}
        self.energy = probe.publisher(f'{node}/energy', Float64MultiArray)
        self.inertia = probe.publisher(f'{node}/inertia_matrix', Float64MultiArray)
        self.B = np.array([[2.0, 0.3, 0.1], [0.3, 1.5, 0.2], [0.1, 0.2, 0.8]])
        self.k = 0

    def matched(self):
        """Say whether a recorder subscribes to every topic."""
        return all(p.get_subscription_count() > 0 for p in self.probe.publishers.values())

    def publish(self):
        """Publish the next sample (stamp 100 + k / 100 s): terms, energy, B, then tau."""
        k = self.k
        self.k += 1
        stamp = Time(sec=100 + k // 100, nanosec=(k % 100) * 10_000_000)
        q = 0.1 * np.sin(0.05 * k + np.arange(3))
        qd = np.cos(0.05 * k + np.arange(3))
        terms = [np.array([1.0, 2.0, 3.0]) + 0.01 * k * i for i in range(1, 5)]

        def state(effort):
            return JointState(header=Header(stamp=stamp), name=JOINTS, position=list(q),
                              velocity=list(qd), effort=[float(x) for x in effort])
        for topic, effort in zip(TERMS, terms):
            self.joint_states[topic].publish(state(effort))
        self.energy.publish(Float64MultiArray(data=[0.5 * qd @ self.B @ qd, 10.0 + q[0]]))
        self.inertia.publish(Float64MultiArray(data=[float(x) for x in self.B.ravel()]))
        self.joint_states['torques'].publish(state(sum(terms) + 0.5))


def publish_while(fake, tool, condition, what, timeout=30.0):
    """Publish samples at about 100 Hz until ``condition()``; fail if the tool exits first."""
    deadline = time.monotonic() + timeout
    while not condition():
        if not tool.alive():
            raise AssertionError(f'the tool exited ({tool.proc.returncode}) while waiting '
                                 f'for {what}:\n{tool.output()}')
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout} s waiting for {what}:\n'
                                 f'{tool.output()}')
        fake.publish()
        fake.probe.executor.spin_once(timeout_sec=0.01)


def publish_until_exit(fake, tool, timeout=60.0):
    """Publish samples until the tool exits; return its exit code."""
    deadline = time.monotonic() + timeout
    while tool.alive():
        if time.monotonic() > deadline:
            tool.close()
            raise AssertionError(f'still running after {timeout} s:\n{tool.output()}')
        fake.publish()
        fake.probe.executor.spin_once(timeout_sec=0.01)
    return tool.proc.returncode
