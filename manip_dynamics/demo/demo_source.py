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


"""demo_joint_states: a smooth joint-state stream and a switched wrench, to feed dynamics_node.

Publishes sensor_msgs/JointState on ``joint_states`` at ``--rate`` Hz
(default 500): every joint of the model follows the sum of sinusoids of
:class:`manip_dynamics.tools.demo_motion.SinusoidTrajectory`, strictly inside its
position limits, with ``velocity`` the analytic derivative of ``position``.
Sample k is stamped with the time it describes, start + k / rate, taken
from the node's clock, so a consumer's ``now - header.stamp`` is its latency.

A timer drives the stream. When the executor wakes up late, every sample
that came due meanwhile is published (at most :data:`MAX_BURST` at once), so
the stream keeps its rate on average and its stamps stay evenly spaced; the
rate actually achieved is checked every few seconds and a shortfall logged.

It also publishes geometry_msgs/WrenchStamped on ``<node>/external_wrench``
(``--node``, default ``dynamics_node``, i.e. ``/dynamics_node/external_wrench``
in the root namespace): :data:`~manip_dynamics.tools.demo_motion.SAMPLE_WRENCH` in the
model's base frame for ``--wrench-on`` seconds, then zeros for
``--wrench-off`` seconds, and so on.

With ``--config`` (dynamics_node's parameter file, as ``make run`` and demo.launch.py
give it) it serves the model of that file and fills ``effort`` with the torques an arm
with that model would measure: the equation of motion with the file's friction and
payload, the announced wrench while it is on, and a push it does not announce (``--push``
newtons down at the end effector in the middle of each off phase; see
:mod:`manip_dynamics.demo.plant`), so that the node's external-torque estimate and
``~/contact`` show the push. The wrench message is then published with every joint
state, just before it, stamped the same, so that the node applies to each state the
wrench its effort includes.

With ``--trajectory FILE`` (a trajectory_msgs/JointTrajectory in YAML, as
``dynamics_excitation`` writes it) the joints play that trajectory instead, from the
moment a subscriber to ``joint_states`` is matched, and hold its last point after it.
With ``--simulated-arm SEED`` and ``--config`` the efforts are those of an arm that
differs from the config's (:mod:`manip_dynamics.demo.simulated_arm`: other inertials,
unknown friction) and q, qd and the efforts carry sensor noise: what ``make identify``
records and identifies.

With ``--reference-acceleration`` it also publishes the trajectory's analytic
qdd on ``<node>/reference_acceleration`` (trajectory_msgs/JointTrajectory,
one point whose ``accelerations`` are qdd, ``joint_names`` the joints), each
just before the joint state of the same sample, so that a dynamics_node with
``acceleration_source: topic`` computes B qdd with the exact acceleration.
Example::

    demo_joint_states --robot ur5 --rate 1000 --ros-args -r __ns:=/right
"""

import argparse
from array import array
import sys
import time

from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
import numpy as np
from rclpy.node import Node
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.demo.plant import DEFAULT_PUSH
from manip_dynamics.demo.plant import DemoEfforts
from manip_dynamics.identification.excitation import read_trajectory
from manip_dynamics.node.params_files import namespace_of
from manip_dynamics.node.params_files import node_fqn
from manip_dynamics.node.runtime import run_node
from manip_dynamics.node.runtime import spin
from manip_dynamics.node.runtime import tool_main
from manip_dynamics.tools.demo_motion import SAMPLE_WRENCH
from manip_dynamics.tools.demo_motion import SinusoidTrajectory
from manip_dynamics.tools.demo_motion import wrench_is_on

NODE_NAME = 'demo_joint_states'
#: Most samples published in one timer callback when catching up.
MAX_BURST = 50
#: Period of the wrench messages [s]; well inside dynamics_node's default wrench_timeout.
WRENCH_PERIOD = 0.05
#: Period of the achieved-rate check [s].
RATE_CHECK_PERIOD = 5.0
THROTTLE_S = 10.0
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                 reliability=ReliabilityPolicy.RELIABLE)


def stamp(ns):
    """Return a builtin_interfaces/Time for a time in nanoseconds."""
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class DemoJointStates(Node):
    """Publishes the trajectory on joint_states and the switched wrench.

    Args:
        model: The :class:`DynamicsModel` whose joints and limits to use.
        rate: Joint-state rate [Hz].
        node: Name of the dynamics_node to send the wrench to.
        wrench: h_e in the model's base frame while on [N, N·m], or None for
            no wrench messages at all.
        wrench_on: Seconds on per cycle [s].
        wrench_off: Seconds off per cycle [s].
        reference: Also publish qdd on ``<node>/reference_acceleration``.
    """

    def __init__(self, model, rate=500.0, node='dynamics_node', wrench=SAMPLE_WRENCH,
                 wrench_on=2.0, wrench_off=2.0, reference=False, efforts=None,
                 trajectory=None, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        #: The :class:`~manip_dynamics.demo.plant.DemoEfforts` filling ``effort``, or None.
        self.efforts = efforts
        # A given trajectory (an excitation) starts once someone listens, so that a
        # recorder gets all of it.
        self._wait_for_listener = trajectory is not None
        self._trajectory = trajectory or SinusoidTrajectory.from_model(model)
        self._msg = JointState()
        self._msg.name = list(model.joint_names)
        self._states = self.create_publisher(JointState, 'joint_states', QOS)
        self._references = None
        if reference:
            self._reference_msg = JointTrajectory(joint_names=list(model.joint_names),
                                                  points=[JointTrajectoryPoint()])
            self._references = self.create_publisher(
                JointTrajectory, f'{node.rstrip("/")}/reference_acceleration', QOS)
        self._period_ns = max(1, int(round(1e9 / rate)))
        self._rate = 1e9 / self._period_ns
        self._start_ns = self.get_clock().now().nanoseconds
        self._next = 0
        self._skipped = 0
        self._check = (time.monotonic(), 0)
        #: Joint states per second over the last check period [Hz] (None before the first).
        self.achieved_rate = None
        self.create_timer(self._period_ns * 1e-9, self._on_timer)
        self.create_timer(RATE_CHECK_PERIOD, self._check_rate)
        self._wrenches = None
        text = 'no wrench'
        if wrench is not None:
            self._h = np.array(wrench, dtype=float)
            self._wrench_msg = WrenchStamped()
            self._wrench_msg.header.frame_id = model.base_frame
            self._cycle = (wrench_on, wrench_off)
            self._wrenches = self.create_publisher(
                WrenchStamped, f'{node.rstrip("/")}/external_wrench', QOS)
            if efforts is None:
                self.create_timer(WRENCH_PERIOD, self._on_wrench_timer)
            values = ', '.join(f'{v:g}' for v in self._h)
            text = (f'wrench [{values}] in {model.base_frame} on '
                    f'{self._wrenches.topic_name}, {wrench_on:g} s on / {wrench_off:g} s off')
        if self._references is not None:
            text += f'; qdd on {self._references.topic_name}'
        if efforts is not None:
            arm = efforts.arm
            text += ('; efforts of the model with friction' if arm is None else
                     f'; efforts of simulated arm {arm.seed} (inertials and friction unlike '
                     'the config, sensor noise on q, qd and efforts)')
            if efforts.push > 0.0:
                text += (f', and an unannounced push of {efforts.push:g} N down at '
                         f'{model.end_effector_frame} mid-off-phase')
        if trajectory is not None:
            text += f'; playing {trajectory.duration:g} s of trajectory once a subscriber listens'
        self.get_logger().info(
            f'publishing {model.n} joints of {model.source} on {self._states.topic_name} at '
            f'{self._rate:g} Hz; {text}')

    @property
    def published(self):
        """Number of joint states published so far."""
        return self._next - self._skipped

    def _on_timer(self):
        now = self.get_clock().now().nanoseconds
        if self._wait_for_listener:
            if self._states.get_subscription_count() == 0:
                self._start_ns = now
                return
            self._wait_for_listener = False
        if self.efforts is not None and self._wrenches is not None and \
                self._wrenches.get_subscription_count() == 0:
            # Efforts include the announced wrench: a node that has not subscribed to it
            # yet would see it as an external torque (a contact). Start once it listens.
            self._start_ns = now
            return
        due = (now - self._start_ns) // self._period_ns
        if due - self._next >= MAX_BURST:
            # Far behind (a stalled process): drop the oldest, keep the stream current.
            skip = due - self._next - MAX_BURST + 1
            self._skipped += skip
            self._next += skip
        while self._next <= due:
            self._publish_sample(self._next)
            self._next += 1

    def _publish_sample(self, k):
        offset = k * self._period_ns
        q, qd, qdd = self._trajectory.sample(offset * 1e-9)
        sample_stamp = stamp(self._start_ns + offset)
        if self._references is not None:
            # Before the state: the node uses the latest reference for each state.
            reference = self._reference_msg
            reference.header.stamp = sample_stamp
            reference.points[0].accelerations = array('d', qdd.tobytes())
            self._references.publish(reference)
        msg = self._msg
        msg.header.stamp = sample_stamp
        if self.efforts is not None:
            t = offset * 1e-9
            h = None
            if self._wrenches is not None:
                on = bool(wrench_is_on(t, *self._cycle))
                h = self._h if on else None
                # With every state, just before it (as the reference): the node applies
                # the latest wrench, so each state meets the wrench its effort includes.
                self._publish_wrench(self._h if on else np.zeros(6), sample_stamp)
            q, qd, tau = self.efforts.measure(q, qd, self.efforts.effort(t, q, qd, qdd, h))
            msg.effort = array('d', np.asarray(tau, dtype=float).tobytes())
        msg.position = array('d', np.asarray(q, dtype=float).tobytes())
        msg.velocity = array('d', np.asarray(qd, dtype=float).tobytes())
        self._states.publish(msg)

    def _check_rate(self):
        now = time.monotonic()
        since, count = self._check
        self._check = (now, self.published)
        self.achieved_rate = (self.published - count) / (now - since)
        if self.achieved_rate < 0.9 * self._rate:
            self.get_logger().warning(
                f'achieved {self.achieved_rate:.0f} Hz of {self._rate:g} Hz over the last '
                f'{now - since:.1f} s ({self._skipped} samples skipped so far): the machine '
                'is too busy for this rate', throttle_duration_sec=THROTTLE_S)

    def _on_wrench_timer(self):
        now = self.get_clock().now().nanoseconds
        on = wrench_is_on((now - self._start_ns) * 1e-9, *self._cycle)
        self._publish_wrench(self._h if on else np.zeros(6), stamp(now))

    def _publish_wrench(self, h, wrench_stamp):
        msg = self._wrench_msg
        msg.header.stamp = wrench_stamp
        f, m = msg.wrench.force, msg.wrench.torque
        f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in h)
        self._wrenches.publish(msg)


def parse_args(argv):
    """Parse the command line (without the ROS arguments)."""
    parser = argparse.ArgumentParser(
        prog='demo_joint_states', description=__doc__.split('\n')[0].split(': ', 1)[1],
        epilog='ROS arguments (remapping, namespace) go after --ros-args.')
    source = parser.add_mutually_exclusive_group()
    source.add_argument('--robot', default='panda', help='example-robot-data name (panda)')
    source.add_argument('--urdf', help='URDF file path')
    parser.add_argument('--joints', nargs='+', help='joint names (default: the arm chain)')
    parser.add_argument('--rate', type=float, default=500.0, help='joint states per second '
                        '[Hz] (default 500)')
    parser.add_argument('--node', default='dynamics_node', help='dynamics_node to send the '
                        'wrench to (default dynamics_node, relative to the namespace)')
    parser.add_argument('--wrench', nargs=6, type=float, metavar='H', default=SAMPLE_WRENCH,
                        help='h_e = fx fy fz mx my mz in the base frame [N, N·m] '
                        f'(default {" ".join(f"{v:g}" for v in SAMPLE_WRENCH)})')
    parser.add_argument('--no-wrench', action='store_true', help='publish no wrench')
    parser.add_argument('--wrench-on', type=float, default=2.0, help='seconds on (2)')
    parser.add_argument('--wrench-off', type=float, default=2.0, help='seconds off (2)')
    parser.add_argument('--reference-acceleration', action='store_true',
                        help='also publish the analytic qdd on <node>/reference_acceleration '
                        '(for acceleration_source: topic)')
    parser.add_argument('--config', action='append',
                        help="dynamics_node's parameter file: serve its model and publish "
                        'the efforts such an arm would measure (see above); repeat it for '
                        'several files, applied in order as the node applies them')
    parser.add_argument('--trajectory', metavar='FILE', help='play this '
                        'trajectory_msgs/JointTrajectory YAML (as dynamics_excitation writes) '
                        'once a subscriber listens, then hold its last point')
    parser.add_argument('--simulated-arm', type=int, metavar='SEED', help='with --config: '
                        'the efforts (and noisy q, qd) of a simulated arm whose inertials '
                        'and friction differ from the config (make identify)')
    parser.add_argument('--push', type=float, default=DEFAULT_PUSH,
                        help='with --config: force of the unannounced push [N] (default '
                        f'{DEFAULT_PUSH:g}; 0: none)')
    parser.add_argument('--duration', type=float, help='stop after this many seconds')
    args = parser.parse_args(argv)
    if not args.rate > 0.0:
        parser.error('--rate must be > 0')
    if args.wrench_on < 0.0 or args.wrench_off < 0.0:
        parser.error('--wrench-on and --wrench-off must be >= 0')
    if args.push < 0.0:
        parser.error('--push must be >= 0')
    if args.simulated_arm is not None and not args.config:
        parser.error('--simulated-arm needs --config')
    return args


def load_efforts(args, argv=()):
    """Return the DemoEfforts of --config, or None without it.

    The config's sections are those that apply to ``--node`` in this command line's
    namespace (``-r __ns:=NS``), the node the source feeds.
    """
    if not args.config:
        return None
    fqn = node_fqn(namespace_of(argv), args.node)
    return DemoEfforts(args.config, args.push, args.wrench_on, args.wrench_off, fqn,
                       args.simulated_arm)


def load_model(args):
    """Build the model named by --robot/--urdf and --joints."""
    options = {'joints': args.joints}
    if args.urdf:
        return DynamicsModel.from_urdf_file(args.urdf, **options)
    return DynamicsModel.from_robot_name(args.robot, **options)


def main(args=None):
    """Publish until SIGINT/SIGTERM or --duration (exit 0); exit 2 on a bad model."""
    return tool_main(args, parse_args, _start)


def _start(argv, options):
    try:
        efforts = load_efforts(options, argv)
        model = efforts.model if efforts is not None else load_model(options)
        trajectory = None
        if options.trajectory:
            trajectory = read_trajectory(options.trajectory, model.joint_names)
    except (DynamicsError, OSError) as err:
        print(f'demo_joint_states: {err}', file=sys.stderr)
        return 2
    return _run(argv, model, options, efforts, trajectory)


def _run(argv, model, options, efforts=None, trajectory=None):
    def make():
        return DemoJointStates(model, options.rate, options.node,
                               None if options.no_wrench else options.wrench,
                               options.wrench_on, options.wrench_off,
                               options.reference_acceleration, efforts, trajectory)

    def run(node, stopped):
        if options.duration is None:
            spin(node, stopped)
            return
        deadline = time.monotonic() + options.duration
        spin(node, lambda: stopped() or time.monotonic() >= deadline)
    return run_node(argv, make, run, 'demo_joint_states')


if __name__ == '__main__':
    sys.exit(main())
