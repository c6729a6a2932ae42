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


"""dynamics_record: record a running dynamics_node's outputs into an .npz for dynamics_plot.

Records ``<node>/torques``, ``gravity_torques``, ``coriolis_torques``,
``friction_torques``, ``external_torques``, ``energy`` and ``inertia_matrix``
for ``--duration`` seconds (once every topic has delivered a message) and writes
one row per sample, in stamp order:

* ``t`` [s] (stamp minus the first stamp), ``stamp`` [s], ``joint_names``,
  ``node``;
* N x n: ``q``, ``qd``, ``tau``, ``gravity``, ``coriolis``, ``friction``,
  ``external``, the inertial part ``inertial`` = tau - (the four terms) =
  B qdd, and ``qdd`` = B^-1 inertial (zero with acceleration_source zero);
* N: ``kinetic``, ``potential`` [J], and ``energy_residual``; N x n x n: ``B``.

The JointState topics of one sample share its header stamp and are joined
on it. ``~/energy`` and ``~/inertia_matrix`` carry no header: each sample
takes, among the messages that arrived within :data:`MATCH_WINDOW` of its
``~/torques``, the (B, energy) pair that satisfies T = 1/2 qd^T B qd, which
only the pair of the same sample does to rounding; ``energy_residual`` is
that relative mismatch (about 1e-16; when qd = 0 the nearest arrivals are
taken). Samples lacking a topic, or whose pair is not found within
:data:`MATCH_TOLERANCE` (lost before discovery or under load), are dropped
and counted. Example::

    dynamics_record --duration 5 --output panda.npz && dynamics_plot --from-recording panda.npz

The output path is checked before anything is recorded (its directory must exist and
take a new file; ``.npz`` is added when missing). If writing it fails all the same
(the directory removed meanwhile, a full disk), the recording goes to a file in the
temporary directory instead, which the error line names (exit code 1).
SIGINT/SIGTERM end the recording early and keep what was received.

With ``--bag DIR`` it records the raw JointState stream of ``--topic`` into a rosbag2
instead, for dynamics_identify (:mod:`manip_dynamics.demo.bag_record`).
"""

import argparse
import os
import signal
import sys
import tempfile
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from manip_dynamics.node.runtime import ignore_signals
from manip_dynamics.node.runtime import tool_main
from manip_dynamics.tools.arguments import file_to_write
from manip_dynamics.tools.arguments import positive
from manip_dynamics.tools.arguments import ros_name

NODE_NAME = 'dynamics_record'
#: Topics of the node that are recorded, with their type.
TOPICS = (('torques', JointState), ('gravity_torques', JointState),
          ('coriolis_torques', JointState), ('friction_torques', JointState),
          ('external_torques', JointState), ('energy', Float64MultiArray),
          ('inertia_matrix', Float64MultiArray))
#: JointState topics whose effort is a term of tau, with the recording's array name.
TERM_ARRAYS = (('gravity_torques', 'gravity'), ('coriolis_torques', 'coriolis'),
               ('friction_torques', 'friction'), ('external_torques', 'external'))
#: Headerless messages are matched among those arriving this close to ~/torques [s].
MATCH_WINDOW = 0.05
#: Largest relative mismatch of T = 1/2 qd^T B qd for a matched (B, energy) pair.
MATCH_TOLERANCE = 1e-9
QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=500,
                 reliability=ReliabilityPolicy.RELIABLE)


class RecordError(RuntimeError):
    """Nothing usable was recorded."""


def stamp_ns(msg):
    """Return a message's header stamp in nanoseconds."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


class Recorder(Node):
    """Keeps every message of the node's outputs with its arrival time.

    Args:
        node: Name of the dynamics_node (relative names resolve in this node's namespace).
    """

    def __init__(self, node='dynamics_node', **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        prefix = node.rstrip('/')
        #: topic short name -> list of (arrival [s, monotonic], message).
        self.received = {}
        self._watching = []
        for topic, msg_type in TOPICS:
            store = self.received[topic] = []
            self._watching.append(self.create_subscription(
                msg_type, f'{prefix}/{topic}',
                lambda msg, store=store: store.append((time.monotonic(), msg)), QOS))
        self.watched = self._watching[0].topic_name.rsplit('/', 1)[0]

    def matched(self):
        """Say whether every subscription has found the node's publisher."""
        return all(s.get_publisher_count() > 0 for s in self._watching)

    def clear(self):
        """Forget everything received."""
        for store in self.received.values():
            store.clear()


def assemble(received, node=''):
    """Join the recorded messages into the arrays of a recording (see the module doc).

    Args:
        received: topic short name -> list of (arrival [s], message), as
            :attr:`Recorder.received`.
        node: The node's name, stored in the recording.

    Returns:
        (dict of arrays for :func:`numpy.savez`, number of samples dropped).

    Raises:
        RecordError: fewer than two complete samples.
    """
    terms = {topic: {stamp_ns(m): m for _, m in received[topic]} for topic, _ in TERM_ARRAYS}
    rows = {}
    for arrival, msg in received['torques']:
        key = stamp_ns(msg)
        if key not in rows and all(key in terms[topic] for topic, _ in TERM_ARRAYS):
            rows[key] = (arrival, msg)
    keys = sorted(rows)
    if len(keys) < 2:
        raise RecordError(f'{len(keys)} complete samples recorded; need at least 2')
    names = list(rows[keys[0]][1].name)
    n = len(names)
    keys = [k for k in keys if list(rows[k][1].name) == names]
    arrival = np.array([rows[k][0] for k in keys])
    out = {'q': np.array([rows[k][1].position for k in keys]).reshape(-1, n),
           'qd': np.array([rows[k][1].velocity for k in keys]).reshape(-1, n),
           'tau': np.array([rows[k][1].effort for k in keys]).reshape(-1, n)}
    for topic, name in TERM_ARRAYS:
        out[name] = np.array([terms[topic][k].effort for k in keys]).reshape(-1, n)

    energy = [(a, m.data) for a, m in received['energy'] if len(m.data) == 2]
    inertia = [(a, m.data) for a, m in received['inertia_matrix'] if len(m.data) == n * n]
    e_arrival = np.array([a for a, _ in energy])
    e_data = np.array([d for _, d in energy]).reshape(-1, 2)
    b_arrival = np.array([a for a, _ in inertia])
    b_data = np.array([d for _, d in inertia]).reshape(-1, n, n)
    keep, B, kinetic, potential, residual = [], [], [], [], []
    for j in range(len(keys)):
        bi = np.flatnonzero(np.abs(b_arrival - arrival[j]) <= MATCH_WINDOW)
        ei = np.flatnonzero(np.abs(e_arrival - arrival[j]) <= MATCH_WINDOW)
        if bi.size == 0 or ei.size == 0:
            continue
        qd = out['qd'][j]
        t_b = 0.5 * np.einsum('i,kij,j->k', qd, b_data[bi], qd)
        t_e = e_data[ei, 0]
        mismatch = np.abs(t_b[:, None] - t_e[None, :]) / max(float(np.abs(t_e).max()), 1e-9)
        # Ties (qd = 0) go to the nearest arrivals.
        cost = mismatch + 1e-9 * (np.abs(b_arrival[bi] - arrival[j])[:, None]
                                  + np.abs(e_arrival[ei] - arrival[j])[None, :])
        b, e = np.unravel_index(np.argmin(cost), cost.shape)
        if mismatch[b, e] > MATCH_TOLERANCE:
            continue  # this sample's own B or energy was lost (e.g. before discovery)
        keep.append(j)
        B.append(b_data[bi[b]])
        kinetic.append(e_data[ei[e], 0])
        potential.append(e_data[ei[e], 1])
        residual.append(mismatch[b, e])
    if len(keep) < 2:
        raise RecordError(f'{len(keep)} samples with ~/energy and ~/inertia_matrix; need 2')
    dropped = len(rows) - len(keep)
    for name in list(out):
        out[name] = out[name][keep]
    stamps = np.array([keys[j] for j in keep], dtype=np.int64)
    out['inertial'] = out['tau'] - (out['gravity'] + out['coriolis'] + out['friction']
                                    + out['external'])
    out['B'] = np.array(B)
    out['qdd'] = np.linalg.solve(out['B'], out['inertial'][..., None])[..., 0]
    out.update(t=(stamps - stamps[0]) * 1e-9, stamp=stamps * 1e-9,
               kinetic=np.array(kinetic), potential=np.array(potential),
               energy_residual=np.array(residual), joint_names=np.array(names),
               node=np.array(node))
    return out, dropped


def record(node, duration, timeout, stopped=lambda: False):
    """Record ``duration`` seconds of the node's outputs; return :func:`assemble`'s result.

    Waits up to ``timeout`` seconds for a first message on every topic (the node builds
    an output only once it has matched its subscriber, which it may see later than the
    recorder sees its publisher), then records from there. ``stopped()`` turning true (a
    SIGINT/SIGTERM, see :func:`main`) ends the recording early and keeps what was
    received.
    """
    deadline = time.monotonic() + timeout
    while not (node.matched() and all(node.received.values())):
        if stopped():
            raise RecordError('stopped before the recording started: nothing recorded')
        if time.monotonic() > deadline:
            silent = [f'~/{name}' for name, store in node.received.items() if not store]
            state = f'no message on {", ".join(silent)}' if node.matched() else \
                'no publisher of its topics'
            raise RecordError(f'{state} of {node.watched} within {timeout:g} s: is '
                              'dynamics_node running and joint_states published?')
        rclpy.spin_once(node, timeout_sec=0.05)
    # Samples from before every topic was matched would lack some of their terms.
    node.clear()
    end = time.monotonic() + duration
    try:
        while time.monotonic() < end and not stopped():
            rclpy.spin_once(node, timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # A signal shuts the context down between two steps of the executor: a stop too.
        if rclpy.ok():
            raise
    return assemble(node.received, node.watched)


def save(data, path):
    """Write the recording to ``path``; if that fails, to a new file elsewhere.

    Returns:
        (the path written, None) or (the other path written, the error writing ``path``).

    Raises:
        OSError: nowhere could take it (the temporary directory, the working directory,
            the home directory), with the first error.
    """
    try:
        np.savez(path, **data)
        return path, None
    except OSError as err:
        first = err
    for directory in (tempfile.gettempdir(), os.getcwd(), os.path.expanduser('~')):
        try:
            fd, other = tempfile.mkstemp(prefix='dynamics_record_', suffix='.npz',
                                         dir=directory)
            with os.fdopen(fd, 'wb') as stream:
                np.savez(stream, **data)
            return other, first
        except OSError:
            continue
    raise first


def parse_args(argv):
    """Parse the command line (without the ROS arguments)."""
    parser = argparse.ArgumentParser(
        prog='dynamics_record', description=__doc__.split('\n')[0].split(': ', 1)[1],
        epilog='ROS arguments (remapping, namespace) go after --ros-args.')
    parser.add_argument('--node', type=ros_name, default='dynamics_node', help='the '
                        'dynamics_node to record, e.g. /right/dynamics_node (default '
                        'dynamics_node)')
    parser.add_argument('--duration', type=positive, default=5.0,
                        help='seconds to record (default 5)')
    parser.add_argument('--timeout', type=positive, default=30.0,
                        help='seconds to wait for the first ~/torques (default 30)')
    parser.add_argument('--output', '-o', type=file_to_write('.npz'), default='recording.npz',
                        help='.npz file to write, .npz added if missing (default '
                        'recording.npz)')
    parser.add_argument('--bag', metavar='DIR', help='record the raw JointState stream of '
                        '--topic into this new rosbag2 directory (mcap) instead')
    parser.add_argument('--topic', default='/joint_states',
                        help='with --bag: the JointState topic (default /joint_states)')
    return parser.parse_args(argv)


def main(args=None):
    """Record and write the .npz (exit 0); exit 1 if nothing usable arrived or it went elsewhere.

    The process handles SIGINT/SIGTERM itself (rclpy installs no handler): a signal only
    ends the recording at the next step, so that it cannot land inside the assembly or
    the writing of what was recorded; further signals are ignored from then on.
    """
    return tool_main(args, parse_args, _run, interrupted=1)


def _run(argv, options):
    if options.bag:
        from manip_dynamics.demo import bag_record
        return bag_record.run(argv, options)
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.append(signum))
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = Recorder(options.node)
        data, dropped = record(node, options.duration, options.timeout, lambda: bool(stop))
    except RecordError as err:
        print(f'dynamics_record: {err}', file=sys.stderr)
        return 1
    finally:
        ignore_signals()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    try:
        written, error = save(data, options.output)
    except OSError as err:
        print(f'dynamics_record: cannot write the recording to {options.output} nor to a '
              f'temporary file ({err}): nothing saved', file=sys.stderr)
        return 1
    t = data['t']
    print(f'dynamics_record: {t.size} samples of {len(data["joint_names"])} joints over '
          f'{t[-1]:.2f} s ({(t.size - 1) / t[-1]:.1f} Hz) from {data["node"]} -> '
          f'{written}; {dropped} incomplete samples dropped; energy match residual '
          f'max {data["energy_residual"].max():.1e}')
    if error is not None:
        print(f'dynamics_record: cannot write {options.output} ({error.strerror or error}); '
              f'the recording is saved in {written} instead', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
