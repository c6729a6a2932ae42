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

"""What the node says about the ROS graph around it: a twin, and a /clock that never comes.

Two nodes of the same fully qualified name both serve every output: the one started
last warns (within its first seconds). With use_sim_time and no /clock the ROS clock
stays at 0: /diagnostics still comes (its timer runs on the steady clock) and a warning
says why. The nodes run in this process, each on a Context of its own (a DDS
participant of its own, so the graph is real), spun by an executor of their own.
"""

import time

import numpy as np
from rclpy.executors import SingleThreadedExecutor

from inprocess import command_line_node
from inprocess import state

PANDA = [f'panda_joint{i}' for i in range(1, 8)]


def spin_until(node, condition, timeout, what, feed=None):
    """Spin ``node`` on its own executor until ``condition()``; ``feed()`` between steps."""
    executor = SingleThreadedExecutor(context=node.node.context)
    executor.add_node(node.node)
    try:
        deadline = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < deadline, f'timed out after {timeout} s waiting for {what}'
            if feed is not None:
                feed()
            executor.spin_once(timeout_sec=0.01)
    finally:
        executor.shutdown()


def test_a_second_node_of_the_same_name_is_warned_about():
    """Two nodes with the same fully qualified name: the one started last warns."""
    with command_line_node(['-r', '__ns:=/twin']):
        with command_line_node(['-r', '__ns:=/twin']) as second:
            log = second.record_log()
            spin_until(second, lambda: log.has('another node named /twin/dynamics_node'),
                       15.0, 'the twin warning')


def test_use_sim_time_without_a_clock_is_reported():
    """use_sim_time and no /clock: /diagnostics still comes, and a warning says why."""
    with command_line_node(['-r', '__ns:=/simtime', '-p', 'use_sim_time:=true',
                            '-p', 'diagnostics_period:=0.2']) as node:
        log = node.record_log()
        k = [0]

        def feed():
            k[0] += 1
            node.sample(state(PANDA, np.zeros(7), stamp=(1, k[0])))
        diagnostics = node.messages('/diagnostics')
        spin_until(node, lambda: log.has('no /clock has arrived'), 15.0, 'the /clock warning',
                   feed)
        spin_until(node, lambda: any(s.name == '/simtime/dynamics_node: joint_states'
                                     for m in diagnostics for s in m.status),
                   10.0, '/diagnostics without /clock', feed)
