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


"""dynamics_live_view: a terminal table of a running dynamics_node's outputs.

Subscribes to ``<node>/torques`` and the term topics (``gravity_torques``,
``coriolis_torques``, ``friction_torques``, ``external_torques``, ``energy``)
and, ``--refresh`` times a second, prints per joint q, qd, g, C qd, friction,
J^T h_e, the inertial remainder B qdd = tau - (the others), and tau, all
taken from one sample (the newest whose every term has arrived). Above the
table: the node's measured rate (``~/torques`` messages per second over the
last ``--window`` seconds, i.e. the input rate it keeps up with) and its
latency, now - header.stamp of ``~/torques`` (meaningful when the source
stamps joint states with the current time, as demo_joint_states does).

When the node publishes them (only for joint states that carry efforts),
``<node>/estimated_external_torques`` (sensor_msgs/JointState) adds a last
column ``est. ext``, the estimate tau_ext of the same sample, and
``<node>/contact`` (std_msgs/Bool) adds ``contact yes|no`` to the head line,
with its age once that is more than the window.

When the watched node stops, the last table stays, marked ``STALE`` with the age of
its sample, once no new sample has arrived for :data:`STALE_AFTER` seconds (or
``--window`` if longer); after :data:`FORGET_AFTER` seconds the view forgets it and
says again that it is waiting for the node.

On a terminal the table is redrawn in place (see
:class:`~manip_dynamics.demo.screen.InPlaceScreen`: cursor home and erase,
never taller than the terminal), and SIGINT/SIGTERM leave the terminal with
the cursor shown and attributes reset; otherwise, e.g. piped to a file, each
refresh prints a plain block followed by a blank line. Example::

    dynamics_live_view --node /right/dynamics_node --refresh 2
"""

import argparse
from collections import deque
from collections import OrderedDict
import sys
import time

import numpy as np
from rclpy.node import Node
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_msgs.msg import Float64MultiArray

from manip_dynamics.demo.screen import open_screen
from manip_dynamics.node.runtime import run_node
from manip_dynamics.node.runtime import tool_main
from manip_dynamics.tools.arguments import in_range
from manip_dynamics.tools.arguments import ros_name

NODE_NAME = 'dynamics_live_view'
#: JointState topics of the node, with the column each one fills.
TERM_TOPICS = (('gravity_torques', 'g'), ('coriolis_torques', 'C qd'),
               ('friction_torques', 'friction'), ('external_torques', 'J^T h_e'))
#: Columns of the table: (title, unit).
COLUMNS = (('q', '[rad]'), ('qd', '[rad/s]'), ('g', '[N·m]'), ('C qd', '[N·m]'),
           ('friction', '[N·m]'), ('J^T h_e', '[N·m]'), ('B qdd', '[N·m]'), ('tau', '[N·m]'))
#: The column of ~/estimated_external_torques, shown while the node publishes it.
ESTIMATE_COLUMN = ('est. ext', '[N·m]')
ESTIMATE = 'estimate'
#: Samples kept while waiting for all of their terms to arrive.
PENDING = 32
#: A latency beyond this says the stamps are not the current time [s].
PLAUSIBLE_LATENCY = 60.0
#: The table is marked stale when its sample arrived longer ago than this (or the window) [s].
STALE_AFTER = 1.0
#: ... and forgotten (back to "waiting for") when it arrived longer ago than this [s].
FORGET_AFTER = 10.0
#: Refresh rates accepted [Hz]: a timer of a period rclpy can hold, faster than a
#: terminal shows.
REFRESH_RANGE = (0.01, 100.0)
#: Statistics windows accepted [s] (the window keeps one entry per ~/torques message).
WINDOW_RANGE = (0.01, 60.0)
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                 reliability=ReliabilityPolicy.RELIABLE)


def stamp_ns(msg):
    """Return a message's header stamp in nanoseconds."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def format_table(names, rows, width=11, columns=COLUMNS):
    """Return the joint table: names and one row of ``columns`` values per joint."""
    name_width = max([len('joint')] + [len(n) for n in names]) + 2
    lines = ['joint'.ljust(name_width) + ''.join(t.rjust(width) for t, _ in columns),
             ''.ljust(name_width) + ''.join(u.rjust(width) for _, u in columns)]
    for name, row in zip(names, rows):
        lines.append(name.ljust(name_width) + ''.join(f'{v:{width}.3f}' for v in row))
    return lines


class LiveView(Node):
    """Collects the node's outputs and prints the table on a timer.

    Args:
        node: Name of the dynamics_node (relative names resolve in this node's namespace).
        refresh: Tables per second [Hz].
        window: Span of the rate and latency statistics [s].
        count: Stop (rclpy shutdown) after this many tables with fresh data; 0: never.
        stream: Where to print (default sys.stdout): a terminal gets the table
            redrawn in place, anything else plain blocks.
        clock: Monotonic time [s] of arrivals, ages and statistics (default
            time.monotonic).
    """

    def __init__(self, node='dynamics_node', refresh=4.0, window=1.0, count=0, stream=None,
                 clock=time.monotonic, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self._monotonic = clock
        #: Where the frames go; :meth:`screen.close` restores a terminal.
        self.screen = open_screen(stream or sys.stdout)
        self._window = window
        self._count = count
        self._printed = 0
        self._samples = OrderedDict()
        self._arrivals = deque()
        self._energy = None
        self._contact = None
        self._last_estimate = None
        prefix = node.rstrip('/')
        self._torques = self.create_subscription(JointState, f'{prefix}/torques',
                                                 self._on_torques, QOS)
        self.watched = self._torques.topic_name.rsplit('/', 1)[0]
        for topic, column in TERM_TOPICS:
            self.create_subscription(JointState, f'{prefix}/{topic}',
                                     lambda msg, column=column: self._store(column, msg), QOS)
        self.create_subscription(Float64MultiArray, f'{prefix}/energy', self._on_energy, QOS)
        self.create_subscription(JointState, f'{prefix}/estimated_external_torques',
                                 self._on_estimate, QOS)
        self.create_subscription(Bool, f'{prefix}/contact', self._on_contact, QOS)
        self.create_timer(1.0 / refresh, self._render)

    def _store(self, column, msg):
        key = stamp_ns(msg)
        entry = self._samples.get(key)
        if entry is None:
            entry = self._samples[key] = {}
            if len(self._samples) > PENDING:
                self._samples.popitem(last=False)
        entry[column] = msg

    def _on_torques(self, msg):
        now = self.get_clock().now().nanoseconds
        arrival = self._monotonic()
        self._arrivals.append((arrival, (now - stamp_ns(msg)) * 1e-9))
        self._store('tau', msg)
        self._samples[stamp_ns(msg)]['arrived'] = arrival

    def _on_energy(self, msg):
        self._energy = msg

    def _on_estimate(self, msg):
        self._last_estimate = self._monotonic()
        self._store(ESTIMATE, msg)

    def _on_contact(self, msg):
        self._contact = (bool(msg.data), self._monotonic())

    def statistics(self):
        """Return (rate [Hz], mean latency [s], max latency [s]) over the window."""
        now = self._monotonic()
        arrivals = self._arrivals
        while arrivals and arrivals[0][0] < now - self._window:
            arrivals.popleft()
        if not arrivals:
            return 0.0, None, None
        latency = np.array([a[1] for a in arrivals])
        return len(arrivals) / self._window, float(latency.mean()), float(latency.max())

    def newest_complete(self):
        """Return the newest sample whose tau and every term arrived, or None.

        While the node publishes estimates (one arrived within the window), a
        complete sample that has its estimate too is preferred, so that the
        column does not flicker while the newest sample's estimate is on its way.
        """
        needed = ['tau'] + [column for _, column in TERM_TOPICS]
        complete = [entry for entry in reversed(self._samples.values())
                    if all(column in entry for column in needed)]
        if self._last_estimate is not None and \
                self._monotonic() - self._last_estimate < self._window:
            for entry in complete:
                if ESTIMATE in entry:
                    return entry
        return complete[0] if complete else None

    def head(self):
        """Return the head line: node, input rate, latency, energy and contact."""
        rate, mean, worst = self.statistics()
        head = f'{NODE_NAME}: {self.watched}  input {rate:.1f} Hz'
        if mean is None:
            head += '  latency -'
        elif abs(mean) > PLAUSIBLE_LATENCY:
            head += '  latency n/a (stamps are not the current time)'
        else:
            head += f'  latency {mean * 1e3:.2f} ms (max {worst * 1e3:.2f} ms)'
        if self._energy is not None and len(self._energy.data) >= 2:
            energy = self._energy.data
            head += f'  T {energy[0]:.3f} J  U {energy[1]:.3f} J'
        if self._contact is not None:
            flag, since = self._contact
            head += '  contact ' + ('yes' if flag else 'no')
            age = self._monotonic() - since
            if age > self._window:
                head += f' ({age:.1f} s ago)'
        return head

    def forget(self):
        """Forget every sample and message received: the node is waited for again."""
        self._samples.clear()
        self._arrivals.clear()
        self._energy = self._contact = self._last_estimate = None

    def lines(self):
        """Return (the lines of one refresh, whether they hold a table of fresh data)."""
        sample = self.newest_complete()
        age = 0.0
        if sample is not None:
            age = self._monotonic() - sample.get('arrived', self._monotonic())
            if age > FORGET_AFTER:
                self.forget()
                sample = None
        head = self.head()
        if sample is None:
            return [head, f'waiting for {self._torques.topic_name} and its terms (is '
                    'dynamics_node running and joint_states published?)'], False
        tau = sample['tau']
        terms = {column: np.asarray(sample[column].effort) for _, column in TERM_TOPICS}
        effort = np.asarray(tau.effort)
        inertial = effort - sum(terms.values())
        columns = [np.asarray(tau.position), np.asarray(tau.velocity), terms['g'],
                   terms['C qd'], terms['friction'], terms['J^T h_e'], inertial, effort]
        titles = COLUMNS
        estimate = sample.get(ESTIMATE)
        if estimate is not None and list(estimate.name) == list(tau.name):
            columns.append(np.asarray(estimate.effort))
            titles = COLUMNS + (ESTIMATE_COLUMN,)
        rows = np.column_stack(columns)
        fresh = age <= max(STALE_AFTER, self._window)
        if not fresh:
            head += (f'  STALE: last sample {age:.1f} s ago (is {self.watched} still '
                     'running?)')
        return [head] + format_table(list(tau.name), rows, columns=titles), fresh

    def block(self):
        """Return the text of one refresh (no trailing newline)."""
        return '\n'.join(self.lines()[0])

    def _render(self):
        lines, has_data = self.lines()
        try:
            self.screen.draw(lines)
        except BrokenPipeError:
            self.context.try_shutdown()
            return
        if has_data:
            self._printed += 1
            if self._count and self._printed >= self._count:
                self.context.try_shutdown()


def parse_args(argv):
    """Parse the command line (without the ROS arguments)."""
    parser = argparse.ArgumentParser(
        prog='dynamics_live_view', description=__doc__.split('\n')[0].split(': ', 1)[1],
        epilog='ROS arguments (remapping, namespace) go after --ros-args.')
    parser.add_argument('--node', type=ros_name, default='dynamics_node', help='the '
                        'dynamics_node to watch, e.g. /right/dynamics_node (default '
                        'dynamics_node, relative to the namespace)')
    parser.add_argument('--refresh', type=in_range(*REFRESH_RANGE, ' Hz'), default=4.0,
                        help=f'tables per second [Hz] (default 4; {REFRESH_RANGE[0]:g} to '
                        f'{REFRESH_RANGE[1]:g})')
    parser.add_argument('--window', type=in_range(*WINDOW_RANGE, ' s'), default=1.0,
                        help='span of the rate and latency statistics [s] (default 1; '
                        f'{WINDOW_RANGE[0]:g} to {WINDOW_RANGE[1]:g})')
    parser.add_argument('--count', type=int, default=0,
                        help='exit after this many tables with fresh data (default 0: '
                        'never)')
    args = parser.parse_args(argv)
    if args.count < 0:
        parser.error(f'argument --count: {args.count} must be >= 0')
    return args


def main(args=None):
    """Print tables until SIGINT/SIGTERM or --count (exit 0)."""
    return tool_main(args, parse_args, _run)


def _run(argv, options):
    made = []

    def make():
        made.append(LiveView(options.node, options.refresh, options.window, options.count))
        return made[-1]
    try:
        return run_node(argv, make, name='dynamics_live_view')
    finally:
        for view in made:
            view.screen.close()


if __name__ == '__main__':
    sys.exit(main())
