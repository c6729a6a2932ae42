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


"""Running a real dynamics_node over real DDS, for the tests where the process matters.

A test starts the node as a subprocess (the console script the user runs)
and talks to it from an in-process rclpy node on its own Context. Every run
uses a ROS_DOMAIN_ID of its own and loopback-only discovery; every wait is
on a condition (matched endpoints, a received message) with a deadline and a
clear message, never a fixed sleep.

Matching is seen from one side only: the probe's publisher counts the node's
subscription as soon as the probe has discovered it, but the node's reader may not have
matched the probe's writer yet, and drops what arrives before it has (likewise for the
node's publishers and its services). So a :class:`Session` proves each link by an
answer before it relies on it: the first joint_states sample is preceded by copies
sent until every output the session listens to has answered (:meth:`Session.link`),
idempotent inputs (a wrench, a reference) are re-sent until their effect shows
(:meth:`Session.publish_until`), and the first request of a parameter-service client
is an empty one, repeated until answered (:meth:`Session.service`).
"""

import itertools
import math
import os
import signal
import subprocess
import sys
import tempfile
import time

from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
import numpy as np
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.msg import ParameterValue
from rcl_interfaces.srv import DescribeParameters
from rcl_interfaces.srv import GetParameters
from rcl_interfaces.srv import GetParameterTypes
from rcl_interfaces.srv import ListParameters
from rcl_interfaces.srv import SetParameters
from rcl_interfaces.srv import SetParametersAtomically
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from manip_dynamics.node.interface import OUTPUTS

PROBE_COUNT = itertools.count()
#: Outputs that a sample may legitimately skip: ~/payload_capacity is only published
#: where a joint with an effort limit is loaded (a URDF may give no limits).
CONDITIONAL_TOPICS = ('~/payload_capacity',)
#: The seed's outputs (every sample, no parameter switches them off), with their types.
OUTPUT_TOPICS = tuple((o.name, o.type) for o in OUTPUTS
                      if not o.output.needs_efforts and o.output.enabled_by is None
                      and o.name not in CONDITIONAL_TOPICS)
NODE = '/dynamics_node'
#: Services whose empty request changes nothing: a first call proves the link.
HARMLESS_WHEN_EMPTY = (DescribeParameters, GetParameters, GetParameterTypes, ListParameters,
                       SetParameters, SetParametersAtomically)
#: Stamps of the copies Session.link sends: second 0, so before any a test uses.
LINK_SEC = 0
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def node_command():
    """Return the argv prefix that starts dynamics_node (the installed console script)."""
    script = os.path.join(os.path.dirname(sys.executable), 'dynamics_node')
    if os.path.exists(script):
        return [script]
    return [sys.executable, '-m', 'manip_dynamics.node.dynamics_node']


#: Where write_params puts its files unless told otherwise; removed when the test process ends.
PARAMS_FILES = tempfile.TemporaryDirectory(prefix='manip_dynamics_test_')


def write_params(parameters, node_name='dynamics_node', directory=None):
    """Write a --params-file YAML for ``parameters`` (a dict) and return its path."""
    import yaml

    handle, path = tempfile.mkstemp(suffix='.yaml', dir=directory or PARAMS_FILES.name)
    with os.fdopen(handle, 'w') as stream:
        yaml.safe_dump({node_name: {'ros__parameters': parameters}}, stream)
    return path


class NodeProcess:
    """A dynamics_node subprocess; its output is collected in a file."""

    def __init__(self, parameters=None, namespace=None, params_file=None, extra_args=(),
                 command=None, env=None):
        args = list(command or node_command())
        ros_args = []
        if params_file is None and parameters is not None:
            name = f'/{namespace.strip("/")}/dynamics_node' if namespace else 'dynamics_node'
            params_file = write_params(parameters, node_name=name)
        if params_file is not None:
            ros_args += ['--params-file', params_file]
        if namespace:
            ros_args += ['-r', f'__ns:=/{namespace.strip("/")}']
        ros_args += list(extra_args)
        if ros_args:
            args += ['--ros-args'] + ros_args
        self.log = tempfile.TemporaryFile(mode='w+')
        self.proc = subprocess.Popen(args, stdout=self.log, stderr=subprocess.STDOUT,
                                     env=env or os.environ.copy())

    def output(self):
        """Return everything the node printed so far."""
        self.log.flush()
        self.log.seek(0)
        return self.log.read()

    def alive(self):
        """Say whether the process is still running."""
        return self.proc.poll() is None

    def stop(self, sig=signal.SIGINT, timeout=10.0):
        """Send ``sig`` and wait; return the exit code."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                raise AssertionError(f'dynamics_node did not exit within {timeout} s of '
                                     f'{sig!r}:\n{self.output()}')
        return self.proc.returncode


def run_to_exit(parameters, timeout=20.0):
    """Run dynamics_node with ``parameters``; return (exit code, output, seconds)."""
    params_file = write_params(parameters)
    start = time.monotonic()
    done = subprocess.run(node_command() + ['--ros-args', '--params-file', params_file],
                          capture_output=True, text=True, timeout=timeout)
    return done.returncode, done.stdout + done.stderr, time.monotonic() - start


class Probe:
    """An in-process rclpy node that publishes inputs and records outputs."""

    def __init__(self, name=None):
        name = name or f'probe_{os.getpid()}_{next(PROBE_COUNT)}'
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.received = {}
        self.publishers = {}

    def close(self):
        """Destroy the node and shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def subscribe(self, topic, msg_type, qos=None):
        """Record every message of ``topic`` in ``self.received[topic]``."""
        self.received[topic] = []
        qos = qos or QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        return self.node.create_subscription(
            msg_type, topic, self.received[topic].append, qos)

    def publisher(self, topic, msg_type, qos=None):
        """Create (once) and return a publisher."""
        if topic not in self.publishers:
            qos = qos or QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
            self.publishers[topic] = self.node.create_publisher(msg_type, topic, qos)
        return self.publishers[topic]

    def spin_until(self, condition, timeout, what, process=None):
        """Spin until ``condition()`` is true; fail with ``what`` after ``timeout`` s."""
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                extra = f'\nnode output:\n{process.output()}' if process else ''
                raise AssertionError(f'timed out after {timeout} s waiting for {what}{extra}')
            if process is not None and not process.alive():
                raise AssertionError(f'dynamics_node exited ({process.proc.returncode}) '
                                     f'while waiting for {what}:\n{process.output()}')
            self.executor.spin_once(timeout_sec=0.01)

    def wait_matched(self, process=None, timeout=20.0):
        """Wait until every publisher and subscription has a matched peer.

        This is the probe's side of each match only (see the module docstring).
        """
        def matched():
            subs_ok = all(s.get_publisher_count() > 0 for s in self.node.subscriptions)
            pubs_ok = all(p.get_subscription_count() > 0 for p in self.publishers.values())
            return subs_ok and pubs_ok
        self.spin_until(matched, timeout, 'matched DDS endpoints', process)

    def clear(self):
        """Forget everything received."""
        for messages in self.received.values():
            messages.clear()


def topic(name, ns=NODE):
    """Return the absolute name of a private output topic."""
    return f'{ns}/{name}'


def joint_state(names, q, qd=None, effort=None, stamp=(12, 345)):
    """Build a JointState."""
    msg = JointState()
    msg.header.stamp = Time(sec=stamp[0], nanosec=stamp[1])
    msg.header.frame_id = 'test'
    msg.name = list(names)
    msg.position = [float(x) for x in q]
    if qd is not None:
        msg.velocity = [float(x) for x in qd]
    if effort is not None:
        msg.effort = [float(x) for x in effort]
    return msg


def wrench(frame, values):
    """Build a WrenchStamped in ``frame``."""
    msg = WrenchStamped()
    msg.header.frame_id = frame
    f, m = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in values)
    return msg


def matrix(msg, n):
    """Check a Float64MultiArray's n x n row-major layout and return the matrix."""
    dims = msg.layout.dim
    assert [d.label for d in dims] == ['rows', 'cols']
    assert [d.size for d in dims] == [n, n]
    assert [d.stride for d in dims] == [n * n, n]
    assert msg.layout.data_offset == 0
    assert len(msg.data) == n * n
    return np.asarray(msg.data).reshape(n, n)


class Session:
    """A running node plus a probe subscribed to all of its outputs.

    Attributes:
        per_sample: Short names of the outputs answered for every sample, whose first
            answers prove the joint_states link (see :meth:`link`).
        linked: Whether that link is proven.
    """

    def __init__(self, parameters, namespace=None, outputs=None, depth=100, params_file=None,
                 extra_args=()):
        self.ns = f'/{namespace}/dynamics_node' if namespace else NODE
        self.node = NodeProcess(parameters, namespace=namespace, params_file=params_file,
                                extra_args=extra_args)
        self.probe = Probe()
        self.depth = depth
        self.per_sample = []
        self.linked = False
        self._clients = {}
        for name, msg_type in OUTPUT_TOPICS:
            if outputs is None or name[2:] in outputs:
                self.subscribe(name[2:], msg_type, per_sample=True, wait=False)
        prefix = f'/{namespace}' if namespace else ''
        self.states = self.probe.publisher(f'{prefix}/joint_states', JointState)
        self.wrenches = self.probe.publisher(topic('external_wrench', self.ns), WrenchStamped)
        self.references = self.probe.publisher(topic('reference_acceleration', self.ns),
                                               JointTrajectory)
        self.probe.wait_matched(self.node)

    def close(self):
        """Stop the node (SIGINT) and the probe; return the node's exit code."""
        try:
            return self.node.stop()
        finally:
            self.probe.close()

    def subscribe(self, name, msg_type, qos=None, per_sample=False, wait=True):
        """Listen to output ``name`` (short, or absolute like '/diagnostics').

        Args:
            name: The output's name without '~/' (e.g. 'jacobian'), or an absolute topic.
            msg_type: Its message type.
            qos: Its QoS (default: reliable, the session's depth).
            per_sample: The node answers every sample of the test on it: its first
                answer is awaited by :meth:`link` (do not use for outputs the first
                sample may not produce).
            wait: Wait until the probe has matched it.

        A topic already listened to is left as it is.
        """
        full = name if name.startswith('/') else topic(name, self.ns)
        if full in self.probe.received:
            return
        qos = qos or QoSProfile(depth=self.depth, reliability=ReliabilityPolicy.RELIABLE)
        self.probe.subscribe(full, msg_type, qos)
        if per_sample:
            self.per_sample.append(name)
            self.linked = False
        if wait:
            self.probe.wait_matched(self.node)

    def outputs(self, name):
        """Messages received on output ``name``."""
        return self.probe.received[name if name.startswith('/') else topic(name, self.ns)]

    def link(self, msg, timeout=20.0):
        """Prove the joint_states link and every per-sample output's with copies of ``msg``.

        Copies stamped (0, n) go out, one each 0.1 s, until every output in
        :attr:`per_sample` has answered one: then the node's joint_states reader has
        matched the probe's writer and each of those publishers the probe's reader.
        The answers are then drained and forgotten. ``msg`` is not changed.
        """
        copy = JointState(name=list(msg.name), position=list(msg.position),
                          velocity=list(msg.velocity), effort=list(msg.effort))
        copy.header.frame_id = msg.header.frame_id
        self.probe.clear()
        sent = [0]
        last = [-math.inf]

        def answered():
            if all(self.outputs(name) for name in self.per_sample):
                return True
            now = time.monotonic()
            if now - last[0] >= 0.1:
                sent[0] += 1
                copy.header.stamp = Time(sec=LINK_SEC, nanosec=sent[0])
                self.states.publish(copy)
                last[0] = now
            return False
        self.probe.spin_until(answered, timeout, 'a first answer on every output '
                              f'{self.per_sample}', self.node)
        self.drain()
        self.probe.clear()
        self.linked = True

    def exchange(self, msg, timeout=10.0):
        """Publish a JointState and return that sample's outputs, keyed by short name.

        The first exchange of a session is preceded by :meth:`link` with copies of
        ``msg``.
        """
        if not self.linked:
            self.link(msg)
        self.probe.clear()
        self.states.publish(msg)
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)

        def stamped(name):
            return [m for m in self.outputs(name)
                    if (m.header.stamp.sec, m.header.stamp.nanosec) == stamp]
        self.probe.spin_until(lambda: stamped('torques'), timeout, '~/torques', self.node)
        # ~/torques is published last: every other topic of the sample is out.
        self.probe.spin_until(
            lambda: all(stamped(n[2:]) if t is JointState else self.outputs(n[2:])
                        for n, t in OUTPUT_TOPICS if n[2:] in self.per_sample),
            timeout, 'every output topic', self.node)
        out = {n[2:]: self.outputs(n[2:])[-1] for n, _ in OUTPUT_TOPICS
               if n[2:] in self.per_sample}
        for name, msg_type in OUTPUT_TOPICS:
            if msg_type is JointState and name[2:] in self.per_sample:
                out[name[2:]] = stamped(name[2:])[-1]
        return out

    def publish_until_output(self, msg, timeout=20.0):
        """Publish copies of ``msg`` until the node answers on every per-sample output.

        For the start of a session, or after a change (a new model) that stops the
        answers for a while: :meth:`link`, which also drains the answers.
        """
        self.link(msg, timeout)

    def publish_until(self, publisher, msg, condition, what, timeout=10.0):
        """Publish ``msg`` again each 0.1 s until ``condition()``; for idempotent inputs.

        A wrench, a reference or a rejected message changes nothing when repeated, so
        re-sending it covers a reader that had not matched the probe yet.
        """
        last = [-math.inf]

        def done():
            now = time.monotonic()
            if now - last[0] >= 0.1:
                publisher.publish(msg)
                last[0] = now
            return condition()
        self.probe.spin_until(done, timeout, what, self.node)

    def drain(self, quiet=0.3, timeout=10.0):
        """Spin until no output of the node has arrived for ``quiet`` seconds."""
        last = {'count': -1, 'since': time.monotonic()}

        def quiet_enough():
            count = sum(len(m) for t, m in self.probe.received.items() if t != '/diagnostics')
            now = time.monotonic()
            if count != last['count']:
                last.update(count=count, since=now)
            return now - last['since'] > quiet
        self.probe.spin_until(quiet_enough, timeout, 'the probe to drain', self.node)

    def service(self, srv_type, name, timeout=20.0):
        """Return a ready client of one of the node's services (one client per service).

        A parameter service's client is proven by an empty request, repeated until it
        is answered; other services have no request without an effect, so their first
        request can be lost while the node's side of the match is incomplete.
        """
        key = (srv_type, name)
        if key in self._clients:
            return self._clients[key]
        client = self.probe.node.create_client(srv_type, f'{self.ns}/{name}')
        self.probe.spin_until(client.service_is_ready, timeout, f'service {name}', self.node)
        if srv_type in HARMLESS_WHEN_EMPTY:
            sent = []

            def answered():
                if any(future.done() for future, _ in sent):
                    return True
                if not sent or time.monotonic() - sent[-1][1] > 0.5:
                    sent.append((client.call_async(srv_type.Request()), time.monotonic()))
                return False
            self.probe.spin_until(answered, timeout, f'an answer from {name}', self.node)
        self._clients[key] = client
        return client

    def call(self, client, request, timeout=10.0):
        """Call a service and return its response."""
        future = client.call_async(request)
        self.probe.spin_until(future.done, timeout, 'service response', self.node)
        return future.result()

    def set_parameters(self, **values):
        """set_parameters on the node; return the list of SetParametersResult."""
        client = self.service(SetParameters, 'set_parameters')
        request = SetParameters.Request()
        for name, value in values.items():
            request.parameters.append(ParameterMsg(name=name.replace('__', '.'),
                                                   value=parameter_value(value)))
        return self.call(client, request).results

    def get_parameters(self, *names):
        """Return the values of ``names`` as Python objects."""
        client = self.service(GetParameters, 'get_parameters')
        request = GetParameters.Request(names=list(names))
        return [python_value(v) for v in self.call(client, request).values]


def parameter_value(value):
    """Turn a Python value into an rcl_interfaces ParameterValue."""
    pv = ParameterValue()
    if isinstance(value, bool):
        pv.type, pv.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        pv.type, pv.integer_value = ParameterType.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        pv.type, pv.double_value = ParameterType.PARAMETER_DOUBLE, value
    elif isinstance(value, str):
        pv.type, pv.string_value = ParameterType.PARAMETER_STRING, value
    elif all(isinstance(v, str) for v in value):
        pv.type, pv.string_array_value = ParameterType.PARAMETER_STRING_ARRAY, list(value)
    elif all(isinstance(v, int) for v in value):
        pv.type, pv.integer_array_value = ParameterType.PARAMETER_INTEGER_ARRAY, list(value)
    else:
        pv.type, pv.double_array_value = ParameterType.PARAMETER_DOUBLE_ARRAY, list(value)
    return pv


def python_value(pv):
    """Turn a ParameterValue back into a Python value."""
    return {
        ParameterType.PARAMETER_BOOL: lambda: pv.bool_value,
        ParameterType.PARAMETER_INTEGER: lambda: pv.integer_value,
        ParameterType.PARAMETER_DOUBLE: lambda: pv.double_value,
        ParameterType.PARAMETER_STRING: lambda: pv.string_value,
        ParameterType.PARAMETER_STRING_ARRAY: lambda: list(pv.string_array_value),
        ParameterType.PARAMETER_DOUBLE_ARRAY: lambda: list(pv.double_array_value),
        ParameterType.PARAMETER_INTEGER_ARRAY: lambda: list(pv.integer_array_value),
    }.get(pv.type, lambda: None)()
