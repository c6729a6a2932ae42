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


"""The two ends of the latency benchmark, each a process of its own.

``load`` publishes JointState at a fixed rate, as a driver does, each stamped
with the wall clock (CLOCK_REALTIME) just before ``publish``; it prints
``measuring`` when the measured window opens and ``done`` when it closes,
and saves the stamps it sent in that window. Like a real-time driver it
skips a period it woke up too late for (more than one period late) instead
of sending a catch-up burst, so drops measure the target, not the bursts of
a descheduled load; the skipped periods are counted. ``sink`` subscribes to the
output under test and saves (header stamp, wall-clock receive time) of every
message, so the latency of a message is matched by its stamp. The sink spins
rclpy's EventsExecutor (the cheapest measured) so that it perturbs the
machine as little as possible; it is the same for every target.

Run: ``python -m bench.traffic load|sink ...`` (see ``--help``).
"""

import argparse
from array import array
import math
import os
import sys
import time

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState

PANDA = [f'panda_joint{i}' for i in range(1, 8)]


def _node(name, context):
    rclpy.init(context=context)
    return rclpy.create_node(f'{name}_{os.getpid()}', context=context)


def wait(condition, timeout, what, executor=None):
    """Wait (spinning ``executor`` if given) until ``condition()``; exit 2 on timeout."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            print(f'timed out after {timeout} s waiting for {what}', file=sys.stderr)
            sys.exit(2)
        if executor is not None:
            executor.spin_once(timeout_sec=0.01)
        else:
            time.sleep(0.01)


def load(args):
    """Publish JointState at ``args.rate`` Hz for warm-up + duration; save the stamps."""
    context = rclpy.Context()
    node = _node('bench_load', context)
    qos = QoSProfile(depth=10, reliability=(ReliabilityPolicy.BEST_EFFORT
                                            if args.reliability == 'best_effort'
                                            else ReliabilityPolicy.RELIABLE))
    pub = node.create_publisher(JointState, args.topic, qos)
    wait(lambda: pub.get_subscription_count() > 0, 30.0, f'a subscriber of {args.topic}')
    names = args.names.split(',') if args.names else PANDA
    n = len(names)
    states = 200
    positions = [array('d', [0.5 * math.sin(2 * math.pi * (k / states) + j) for j in range(n)])
                 for k in range(states)]
    velocities = [array('d', [0.3 * math.cos(2 * math.pi * (k / states) + j) for j in range(n)])
                  for k in range(states)]
    msg = JointState()
    msg.name = names
    msg.effort = array('d', bytes(8 * n))
    period = 1e9 / args.rate
    warmup = int(args.warmup * args.rate)
    total = warmup + int(args.duration * args.rate)
    stamps = np.empty(total - warmup, dtype=np.int64)
    late = np.empty(total - warmup)
    sent = 0
    skipped = 0
    stamp = msg.header.stamp
    publish = pub.publish
    now_wall = time.time_ns
    now = time.monotonic_ns
    sleep = time.sleep
    t0 = now() + 1e6
    for k in range(total):
        deadline = t0 + k * period
        wait_ns = deadline - now()
        if wait_ns > 0:
            sleep(wait_ns / 1e9)
        if k == warmup:
            print('measuring', flush=True)
        if wait_ns < -period:
            skipped += k >= warmup  # woke up too late for this period: skip it
            continue
        i = k % states
        msg.position = positions[i]
        msg.velocity = velocities[i]
        t = now_wall()
        stamp.sec, stamp.nanosec = divmod(t, 1_000_000_000)
        publish(msg)
        if k >= warmup:
            stamps[sent] = t
            late[sent] = (now() - deadline) / 1e3
            sent += 1
    print('done', flush=True)
    np.savez(args.out, stamps=stamps[:sent], late_us=late[:sent], skipped=skipped)
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def sink(args):
    """Record (stamp, receive time) of every message until quiet; save them."""
    context = rclpy.Context()
    node = _node('bench_sink', context)
    if args.executor == 'events':
        executor = EventsExecutor(context=context)
    else:
        executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    stamps = []
    received = []
    now_wall = time.time_ns

    def on_message(msg):
        t = now_wall()
        s = msg.header.stamp
        stamps.append(s.sec * 1_000_000_000 + s.nanosec)
        received.append(t)

    qos = QoSProfile(depth=1000, reliability=(ReliabilityPolicy.BEST_EFFORT
                                              if args.reliability == 'best_effort'
                                              else ReliabilityPolicy.RELIABLE))
    sub = node.create_subscription(JointState, args.topic, on_message, qos)
    compute = []
    if args.diagnostics:
        from diagnostic_msgs.msg import DiagnosticArray

        def on_diagnostics(msg):
            for status in msg.status:
                if status.name == args.diagnostics:
                    values = {kv.key: kv.value for kv in status.values}
                    if float(values.get('input_rate_hz') or 0.0) > 0.0:
                        compute.append((float(values['compute_mean_us']),
                                        float(values['compute_max_us'])))
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
    wait(lambda: sub.get_publisher_count() > 0, 30.0, f'a publisher of {args.topic}')
    print('ready', flush=True)
    start = time.monotonic()
    last = [0, start]
    while True:
        executor.spin_once(timeout_sec=0.05)
        t = time.monotonic()
        if len(stamps) != last[0]:
            last[0], last[1] = len(stamps), t
        elif stamps and t - last[1] > args.quiet:
            break
        if t - start > args.max_seconds:
            break
    np.savez(args.out, stamps=np.asarray(stamps, dtype=np.int64),
             received=np.asarray(received, dtype=np.int64),
             compute_us=np.asarray(compute, dtype=float).reshape(-1, 2))
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def main():
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='role', required=True)
    lp = sub.add_parser('load', help='publish JointState at a fixed rate')
    lp.add_argument('--topic', required=True)
    lp.add_argument('--rate', type=float, default=1000.0, help='[Hz]')
    lp.add_argument('--duration', type=float, default=20.0, help='measured window [s]')
    lp.add_argument('--warmup', type=float, default=2.0, help='unmeasured lead-in [s]')
    lp.add_argument('--names', default='', help='joint names, comma-separated')
    lp.add_argument('--reliability', default='reliable')
    lp.add_argument('--out', required=True)
    sp = sub.add_parser('sink', help='record stamps and receive times')
    sp.add_argument('--topic', required=True)
    sp.add_argument('--quiet', type=float, default=1.5, help='stop after this long silent [s]')
    sp.add_argument('--max-seconds', type=float, default=120.0)
    sp.add_argument('--reliability', default='reliable')
    sp.add_argument('--executor', default='events', choices=('events', 'single'))
    sp.add_argument('--diagnostics', default='',
                    help='also record compute_mean_us/max_us of this /diagnostics status')
    sp.add_argument('--out', required=True)
    args = parser.parse_args(rclpy.utilities.remove_ros_args(sys.argv)[1:])
    load(args) if args.role == 'load' else sink(args)


if __name__ == '__main__':
    main()
