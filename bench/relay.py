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


"""The latency floor: a trivial rclpy relay, JointState in -> the same JointState out.

Subscribes to ``joint_states`` and republishes each message unchanged on
``~/torques``, with dynamics_node's QoS, so its end-to-end latency is what
rclpy and DDS alone cost on this machine. Also runs dynamics_node itself
with a chosen executor (``--node``), for the executor comparison, and
dynamics_node with its per-sample work replaced by the relay's (``--shell``:
the same process, parameters, publishers, subscriptions and timers, but each
JointState republished as is on ``~/torques``), which splits the node's cost
into what its process costs and what serving a sample costs.

Run: ``python -m bench.relay [--node | --shell] [--executor single|multi|events]
--ros-args ...``.
"""

import argparse
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.executors import MultiThreadedExecutor
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState


def qos(reliability):
    """Return keep-last-5 QoS with ``reliability`` ('reliable' or 'best_effort')."""
    policy = (ReliabilityPolicy.BEST_EFFORT if reliability == 'best_effort'
              else ReliabilityPolicy.RELIABLE)
    return QoSProfile(depth=5, reliability=policy)


class Relay(Node):
    """JointState in -> the same JointState out."""

    def __init__(self, reliability='reliable'):
        super().__init__('relay')
        self._pub = self.create_publisher(JointState, '~/torques', qos(reliability))
        self.create_subscription(JointState, 'joint_states', self._pub.publish,
                                 qos(reliability))


def node_shell():
    """Return a dynamics_node whose joint_states callback only republishes the message."""
    from manip_dynamics.node.dynamics_node import DynamicsNode

    class Shell(DynamicsNode):
        """dynamics_node, each JointState republished on ~/torques instead of served."""

        def _on_joint_state(self, msg):
            self.outputs.publishers['~/torques'].publish(msg)
    return Shell()


def make_executor(name, context=None):
    """Return an executor by name: single, multi or events (rclpy.experimental)."""
    if name == 'multi':
        return MultiThreadedExecutor(context=context)
    if name == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def spin(executor, name, context=None):
    """Spin ``executor`` until shutdown.

    The EventsExecutor of rclpy 7.1.6 (Jazzy wheels) busy-loops at 100 % of a
    core and runs no callback in ``spin()``, while ``spin_once`` works: it is
    spun with ``spin_once`` here.
    """
    if name != 'events':
        executor.spin()
        return
    context = context or rclpy.get_default_context()
    while context.ok():
        executor.spin_once(timeout_sec=0.5)


def main(argv=None):
    """Spin the relay (or dynamics_node with --node) until SIGINT."""
    argv = sys.argv if argv is None else argv
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--node', action='store_true', help='run dynamics_node instead')
    parser.add_argument('--shell', action='store_true',
                        help="run dynamics_node with the relay's callback instead")
    parser.add_argument('--executor', default='single', choices=('single', 'multi', 'events'))
    parser.add_argument('--reliability', default='reliable',
                        choices=('reliable', 'best_effort'))
    args = parser.parse_args(rclpy.utilities.remove_ros_args(argv)[1:])
    rclpy.init(args=argv)
    node = None
    try:
        if args.node:
            from manip_dynamics.node.dynamics_node import DynamicsNode
            node = DynamicsNode()
        elif args.shell:
            node = node_shell()
        else:
            node = Relay(args.reliability)
        executor = make_executor(args.executor)
        executor.add_node(node)
        spin(executor, args.executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
