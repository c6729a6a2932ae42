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


"""Running a real dynamics_node over real DDS, for the node tests.

A test starts the node as a subprocess (the console script the user runs)
and talks to it from an in-process rclpy node on its own Context. Every run
uses a ROS_DOMAIN_ID of its own and loopback-only discovery; every wait is
on a condition (matched endpoints, a received message) with a deadline and a
clear message, never a fixed sleep.
"""

import itertools
import os
import signal
import subprocess
import sys
import tempfile
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

PROBE_COUNT = itertools.count()
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def node_command():
    """Return the argv prefix that starts dynamics_node (the installed console script)."""
    script = os.path.join(os.path.dirname(sys.executable), 'dynamics_node')
    if os.path.exists(script):
        return [script]
    return [sys.executable, '-m', 'manip_dynamics.dynamics_node']


def write_params(parameters, node_name='dynamics_node', directory=None):
    """Write a --params-file YAML for ``parameters`` (a dict) and return its path."""
    import yaml

    handle, path = tempfile.mkstemp(suffix='.yaml', dir=directory)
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
        self.executor = SingleThreadedExecutor(context=self.context)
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
        """Wait until every publisher and subscription has a matched peer."""
        def matched():
            subs_ok = all(s.get_publisher_count() > 0 for s in self.node.subscriptions)
            pubs_ok = all(p.get_subscription_count() > 0 for p in self.publishers.values())
            return subs_ok and pubs_ok
        self.spin_until(matched, timeout, 'matched DDS endpoints', process)

    def clear(self):
        """Forget everything received."""
        for messages in self.received.values():
            messages.clear()
