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

"""A dynamics_node in this process whose publishers record instead of publishing.

For tests of the node's logic without DDS: the callbacks are called directly and every
publish is recorded with its topic. Subscriber counts are set by the test.
"""

import itertools

from builtin_interfaces.msg import Time
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from manip_dynamics.node.dynamics_node import DynamicsNode

NAMESPACES = itertools.count()


class InProcessNode:
    """A DynamicsNode on ``context`` with recorded publishers.

    Args:
        context: A private rclpy Context.
        subscribed: Topics that count as subscribed (besides ~/torques, always built).
        parameters: Parameter overrides, ``__`` standing for ``.``.
    """

    def __init__(self, context, subscribed=(), **parameters):
        overrides = [Parameter(k.replace('__', '.'), value=v) for k, v in parameters.items()]
        self.node = DynamicsNode(context=context, parameter_overrides=overrides,
                                 namespace=f'/inprocess_{next(NAMESPACES)}')
        self.published = []
        self.subscribed = set(subscribed)
        for topic, publisher in self.node.outputs.publishers.items():
            publisher.publish = lambda msg, t=topic: self.published.append((t, msg))
            publisher.get_subscription_count = lambda t=topic: int(t in self.subscribed)

    def sample(self, msg):
        """Run the joint_states callback; return {topic: message} it published."""
        self.node.outputs.refresh()
        self.published.clear()
        self.node._on_joint_state(msg)
        return dict(self.published)

    def close(self):
        """Destroy the node."""
        self.node.destroy_node()


def state(names, q, qd=None, effort=None, stamp=(1, 0)):
    """Build a JointState."""
    msg = JointState(name=list(names), position=[float(x) for x in q])
    msg.header.stamp = Time(sec=stamp[0], nanosec=stamp[1])
    if qd is not None:
        msg.velocity = [float(x) for x in qd]
    if effort is not None:
        msg.effort = [float(x) for x in effort]
    return msg
