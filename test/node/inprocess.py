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

For tests of the node's logic without a process or DDS traffic: the node's own
subscription, service and timer callbacks are called directly (found by their topic or
service names, as the executor would find them), and every publish is recorded with its
topic. Subscriber counts of the outputs are set by the test. A node built
:meth:`~InProcessNode.from_command_line` goes through the console script's own reading of
``--ros-args`` (params files, ``-p``, remaps) on a private Context.
"""

import contextlib
import itertools
import time

from builtin_interfaces.msg import Time
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import GetParameters
from rcl_interfaces.srv import ListParameters
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from manip_dynamics.node import params_files
from manip_dynamics.node.dynamics_node import DynamicsNode
from ros_harness import parameter_value
from ros_harness import python_value

NAMESPACES = itertools.count()


class InProcessNode:
    """A DynamicsNode on ``context`` with recorded publishers.

    Args:
        context: A private rclpy Context.
        subscribed: Topics that count as subscribed (besides ~/torques, always built).
        parameters: Parameter overrides, ``__`` standing for ``.``.

    Attributes:
        node: The DynamicsNode.
        published: (topic, message) of the outputs since the last :meth:`sample`.
        subscribed: The outputs that count as subscribed (a set; tests may change it).
        recorded: {absolute topic: [message, ...]} of every other publisher (~/payload,
            /diagnostics, ...) from the node's construction on; see :meth:`messages`.
    """

    def __init__(self, context, subscribed=(), **parameters):
        overrides = [Parameter(k.replace('__', '.'), value=v) for k, v in parameters.items()]
        self._context = None
        self._build(subscribed, lambda: DynamicsNode(
            context=context, parameter_overrides=overrides,
            namespace=f'/inprocess_{next(NAMESPACES)}'))

    @classmethod
    def from_command_line(cls, args, subscribed=()):
        """Build the node as ``dynamics_node --ros-args <args>`` does, on its own Context.

        The params files are read first as the console script reads them (YAML errors,
        integers in double arrays), then rcl parses the arguments. Without a
        ``-r __ns:=`` remap the node gets a namespace of its own, so that it cannot
        meet a node of another test on the graph.

        Raises:
            ConfigurationError, ParameterException: as the console script's start-up.
            RuntimeError: rcl refused the arguments.
        """
        args = list(args)
        if not any(a.startswith('__ns:=') for a in args):
            args += ['-r', f'__ns:=/inprocess_{next(NAMESPACES)}']
        argv, files = params_files.prepare(['dynamics_node', '--ros-args'] + args)
        context = rclpy.Context()
        rclpy.init(args=argv, context=context)
        self = cls.__new__(cls)
        self._context = context
        try:
            self._build(subscribed, lambda: DynamicsNode(params_files=files, context=context))
        except BaseException:
            rclpy.try_shutdown(context=context)
            raise
        return self

    def _build(self, subscribed, make):
        """Build the node with every publisher recording, from its first publish on."""
        self.published = []
        self.subscribed = set(subscribed)
        self.recorded = {}
        real = Publisher.publish

        def record(publisher, msg):
            self.recorded.setdefault(publisher.topic_name, []).append(msg)
        Publisher.publish = record
        try:
            self.node = make()
        finally:
            Publisher.publish = real
        outputs = self.node.outputs.publishers
        for publisher in self.node.publishers:
            if publisher not in outputs.values():
                publisher.publish = lambda msg, p=publisher: record(p, msg)
        for topic, publisher in outputs.items():
            publisher.publish = lambda msg, t=topic: self.published.append((t, msg))
            publisher.get_subscription_count = lambda t=topic: int(t in self.subscribed)

    def messages(self, topic):
        """Return the messages published on ``topic`` (e.g. '~/payload', '/diagnostics').

        Not for the outputs, which :meth:`sample` returns.
        """
        return self.recorded.setdefault(self.node.resolve_topic_name(topic), [])

    def sample(self, msg):
        """Run the joint_states callback; return {topic: message} it published."""
        self.node.outputs.refresh()
        self.published.clear()
        self.node._on_joint_state(msg)
        return dict(self.published)

    def feed(self, msgs):
        """Run the joint_states callback on each of ``msgs``; return how many there were."""
        count = 0
        for msg in msgs:
            self.sample(msg)
            count += 1
        return count

    def deliver(self, topic, msg):
        """Run the callback of the node's subscription to ``topic`` (as the node names it)."""
        name = self.node.resolve_topic_name(topic)
        for subscription in self.node.subscriptions:
            if subscription.topic_name == name:
                subscription.callback(msg)
                return
        raise AssertionError(f'the node has no subscription to {name}')

    def call(self, service, request):
        """Run the callback of the node's ``service`` (e.g. '~/reset_estimator')."""
        name = self.node.resolve_service_name(service)
        for server in self.node.services:
            if server.service_name == name:
                return server.callback(request, server.srv_type.Response())
        raise AssertionError(f'the node has no service {name}')

    def run_timers(self):
        """Run each timer callback of the node once, as its executor would in time."""
        for timer in list(self.node.timers):
            timer.callback()

    def diagnostics(self):
        """Run every timer once, the diagnostics one last; return its /diagnostics message.

        The report then sees what the other timers found (a stale input, a swapped
        model). The node creates its diagnostics timer first, so the timers run in the
        reverse order of their creation; that it published last is checked.
        """
        reports = self.messages('/diagnostics')
        last = None
        for timer in reversed(list(self.node.timers)):
            before = len(reports)
            timer.callback()
            last = len(reports) > before
        assert last, 'the last timer run (the first created) did not publish /diagnostics'
        return reports[-1]

    def description(self, urdf, timeout=20.0):
        """Deliver a robot_description; wait for its loader and let the node swap it in."""
        self.deliver('robot_description', String(data=urdf))
        deadline = time.monotonic() + timeout
        while self.node.loader.busy:
            assert time.monotonic() < deadline, 'the description is still loading'
            time.sleep(0.005)
        self.run_timers()

    def set_parameters(self, **values):
        """One ~/set_parameters request (as ros2 param set); return its results."""
        request = SetParameters.Request(parameters=[
            ParameterMsg(name=name.replace('__', '.'), value=parameter_value(value))
            for name, value in values.items()])
        return self.call('~/set_parameters', request).results

    def get_parameters(self, *names):
        """Return the values of ``names`` from ~/get_parameters, as Python objects."""
        response = self.call('~/get_parameters', GetParameters.Request(names=list(names)))
        return [python_value(v) for v in response.values]

    def list_parameters(self):
        """Return the names ~/list_parameters answers (as ros2 param list)."""
        return list(self.call('~/list_parameters', ListParameters.Request()).result.names)

    def record_log(self):
        """Send the node's log lines to a :class:`LogRecorder` from now on; return it."""
        log = LogRecorder()
        self.node.log.logger = log
        self.node.get_logger = lambda: log
        return log

    def close(self):
        """Destroy the node (and shut down its own Context, if it has one)."""
        self.node.destroy_node()
        if self._context is not None:
            rclpy.try_shutdown(context=self._context)


class LogRecorder:
    """Stands for the node's logger: keeps (level, text) lines."""

    def __init__(self):
        self.lines = []

    def debug(self, text, **_):
        """Record a debug line."""
        self.lines.append(('DEBUG', text))

    def info(self, text, **_):
        """Record an info line."""
        self.lines.append(('INFO', text))

    def warning(self, text, **_):
        """Record a warning."""
        self.lines.append(('WARN', text))

    def error(self, text, **_):
        """Record an error."""
        self.lines.append(('ERROR', text))

    def texts(self, level=None):
        """Return what was recorded (at ``level`` only, if given), as a list of texts."""
        return [text for lvl, text in self.lines if level in (None, lvl)]

    def has(self, needle):
        """Say whether a recorded line contains ``needle``."""
        return any(needle in text for _, text in self.lines)


@contextlib.contextmanager
def command_line_node(args, subscribed=()):
    """Yield :meth:`InProcessNode.from_command_line` of ``args``; close it afterwards."""
    node = InProcessNode.from_command_line(args, subscribed)
    try:
        yield node
    finally:
        node.close()


def state(names, q, qd=None, effort=None, stamp=(1, 0)):
    """Build a JointState."""
    msg = JointState(name=list(names), position=[float(x) for x in q])
    msg.header.stamp = Time(sec=stamp[0], nanosec=stamp[1])
    if qd is not None:
        msg.velocity = [float(x) for x in qd]
    if effort is not None:
        msg.effort = [float(x) for x in effort]
    return msg
