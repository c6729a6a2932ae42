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

"""Trajectories: efforts + check throughput, retiming time, and the hot path meanwhile.

``throughput``
    The efforts and the check (PathDynamics.split, efforts, fit.check) of a 5000-point
    Panda trajectory with a payload and friction, as points per second, against a Python
    loop of bare ``pinocchio.rnea`` per point (and the batched ``rneaInParallel``) on the
    same model and points, interleaved in the same loop so both see the same machine.
``retiming``
    The time-optimal retiming (TOPP-RA) of doc/examples/fast_move.yaml (29 points) and of
    a 5000-point trajectory, and the ratio of its duration to the uniform stretch's.
``ratios``
    That ratio on random rest-to-rest Panda moves (5 kg payload, the demo friction),
    planned at 95 % of the velocity limits, that exceed an effort limit.
``pause``
    dynamics_node in this process, spun as ``dynamics_node`` spins it (runtime.spin's
    executor), fed joint_states at 1 kHz by a ``bench.traffic load`` process while a
    second process publishes 5000-point trajectories on ``~/trajectory``; the node's own
    ``~/torques`` publish times are recorded (its publisher wrapped), and the worst gap
    between two of them while a trajectory is processed is the pause, beside the worst gap
    with no trajectory in the same run and the joint_states sent meanwhile (the load's own
    stamps: it skips a period it woke too late for); the outputs' delay is from the
    trajectory's arrival (the raw subscription's callback) to its ``~/trajectory_check``.

Run: ``python -m bench.trajectory [--quick] [--json FILE]``; the helper role
``python -m bench.trajectory publish ...`` is the trajectory publisher.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time

from bench.common import isolate
from bench.common import load_average
from bench.common import machine
from bench.common import QUIET
from bench.common import REPO
import numpy as np

PANDA = [f'panda_joint{i}' for i in range(1, 8)]
POSE_A = np.array([0.0, -0.6, 0.0, -2.4, 0.0, 1.9, 0.8])
POSE_B = np.array([1.2, 0.9, -0.6, -0.9, 0.7, 1.2, -0.4])
VISCOUS = [0.2, 0.2, 0.2, 0.2, 0.1, 0.1, 0.1]
COULOMB = [0.27, 0.44, 0.32, 0.64, 0.42, 0.15, 0.28]
PAYLOAD = (5.0, (0.0, 0.0, 0.1))


def rest_to_rest(duration, count):
    """Return (t, q, qd, qdd) of a quintic rest-to-rest Panda move between two poses."""
    t = np.linspace(0.0, duration, count)
    s = t / duration
    d = POSE_B - POSE_A
    h = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    hd = (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / duration
    hdd = (60 * s - 180 * s ** 2 + 120 * s ** 3) / duration ** 2
    return t, POSE_A + h[:, None] * d, hd[:, None] * d, hdd[:, None] * d


def panda(eps):
    """Return (model, PathDynamics) of the Panda with the payload and friction."""
    from manip_dynamics import DynamicsModel
    from manip_dynamics.core.friction import Friction
    from manip_dynamics.core.trajectory.efforts import PathDynamics

    model = DynamicsModel.from_robot_name('panda')
    model.set_payload(*PAYLOAD)
    return model, PathDynamics(model, Friction(VISCOUS, COULOMB, eps))


def throughput(quick):
    """Points per second of efforts + check against bare rnea per point."""
    import pinocchio as pin

    from manip_dynamics.core.trajectory import fit
    from manip_dynamics.core.trajectory.points import Trajectory

    count = 5000
    repeats = 3 if quick else 9
    rows = []
    for eps in (0.0, 0.2):
        model, dynamics = panda(eps)
        traj = Trajectory(model.joint_names, *rest_to_rest(0.8, count))
        pm, data = model.pinocchio_model, model.pinocchio_data
        q, qd, qdd = traj.q, traj.qd, traj.qdd
        pool = pin.ModelPool(pm, 1)
        tau = np.zeros((pm.nv, count))
        ours, bare, batched, scales = [], [], [], []
        for _ in range(repeats):
            start = time.perf_counter()
            split = dynamics.split(traj)
            efforts = split.efforts()
            check = fit.check(traj, split, dynamics.effort_limits, 0.9, efforts)
            ours.append(time.perf_counter() - start)
            scales.append(check.time_scale.k)
            start = time.perf_counter()
            for i in range(count):
                pin.rnea(pm, data, q[i], qd[i], qdd[i])
            bare.append(time.perf_counter() - start)
            start = time.perf_counter()
            pin.rneaInParallel(1, pool, q.T, qd.T, qdd.T, tau)
            batched.append(time.perf_counter() - start)
        ours_pps = count / float(np.median(ours))
        bare_pps = count / float(np.median(bare))
        rows.append({'points': count, 'sign_epsilon': eps, 'time_scale': scales[-1],
                     'points_per_s': ours_pps, 'rnea_loop_points_per_s': bare_pps,
                     'rnea_batched_points_per_s': count / float(np.median(batched)),
                     'ratio_to_rnea_loop': ours_pps / bare_pps,
                     'us_per_point': 1e6 / ours_pps, 'rnea_us_per_point': 1e6 / bare_pps})
    return rows


def retiming(quick):
    """Time of the time-optimal retiming, and its duration against the uniform stretch."""
    import yaml

    from manip_dynamics.core.trajectory import fit
    from manip_dynamics.core.trajectory.points import Trajectory
    from manip_dynamics.core.trajectory.retiming import time_optimal
    from manip_dynamics.node import trajectory_wire

    with open(os.path.join(REPO, 'doc', 'examples', 'fast_move.yaml'), encoding='utf-8') as f:
        example = trajectory_wire.from_yaml_dict(yaml.safe_load(f))
    model, dynamics = panda(0.2)
    cases = [('fast_move.yaml', trajectory_wire.to_trajectory(example, model.joint_names)),
             ('5000 points', Trajectory(model.joint_names, *rest_to_rest(1.4, 5000)))]
    repeats = 2 if quick else 5
    rows = []
    for label, traj in cases:
        k = fit.time_scale(dynamics.split(traj), dynamics.effort_limits).k
        for no_faster in (True, False):
            times = []
            for _ in range(repeats):
                start = time.perf_counter()
                result = time_optimal(dynamics, traj, no_faster)
                times.append(time.perf_counter() - start)
            rows.append({'trajectory': label, 'points': traj.points,
                         'no_faster_than_planned': no_faster,
                         'ms': 1e3 * float(np.median(times)), 'duration_s': result.duration,
                         'uniform_duration_s': k * traj.duration,
                         'ratio_to_uniform': result.duration / (k * traj.duration),
                         'residual_stretch': result.stretch, 'solves': result.solves})
    return rows


def ratios(quick):
    """Time-optimal over uniform-stretch durations on random loaded Panda moves."""
    from manip_dynamics.core.trajectory import fit
    from manip_dynamics.core.trajectory.points import Trajectory
    from manip_dynamics.core.trajectory.retiming import time_optimal

    rng = np.random.default_rng(4)
    model, dynamics = panda(0.2)
    lower, upper = model.position_limits
    vmax = dynamics.velocity_limits
    found = {'effort limits': [], 'effort and velocity limits': [],
             'no faster than planned': []}
    moves = 4 if quick else 12
    while len(found['effort limits']) < moves:
        qa = rng.uniform(0.7 * lower, 0.7 * upper)
        qb = rng.uniform(0.7 * lower, 0.7 * upper)
        # Planned at 95 % of the velocity limits (a quintic peaks at 1.875 x the mean).
        duration = 1.875 * float(np.max(np.abs(qb - qa) / (0.95 * vmax)))
        t = np.linspace(0.0, duration, 50)
        s = t / duration
        d = qb - qa
        traj = Trajectory(model.joint_names, t,
                          qa + (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5)[:, None] * d,
                          ((30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / duration)[:, None] * d,
                          ((60 * s - 180 * s ** 2 + 120 * s ** 3) / duration ** 2)[:, None]
                          * d)
        split = dynamics.split(traj)
        k = fit.time_scale(split, dynamics.effort_limits).k
        if not 1.0 < k < np.inf:
            continue
        uniform = k * traj.duration
        for key, no_faster, velocity in (('effort limits', False, False),
                                         ('effort and velocity limits', False, True),
                                         ('no faster than planned', True, True)):
            found[key].append(time_optimal(dynamics, traj, no_faster, velocity,
                                           split=split).duration / uniform)
    return {key: {'min': float(np.min(v)), 'median': float(np.median(v)),
                  'max': float(np.max(v)), 'moves': len(v)} for key, v in found.items()}


def publish(args):
    """Publish ``args.count`` trajectories of ``args.points`` points, ``args.every`` apart."""
    import rclpy
    from trajectory_msgs.msg import JointTrajectory

    from manip_dynamics.node import trajectory_wire
    from manip_dynamics.node.interface import TRAJECTORY_QOS

    t, q, qd, qdd = rest_to_rest(1.4, args.points)
    raw = trajectory_wire.encode(trajectory_wire.build(
        (0, 0), '', PANDA, q, qd, qdd, np.zeros((args.points, 0)),
        *trajectory_wire.durations(t)))
    context = rclpy.Context()
    rclpy.init(args=QUIET, context=context)
    node = rclpy.create_node(f'bench_trajectory_{os.getpid()}', context=context)
    publisher = node.create_publisher(JointTrajectory, args.topic, TRAJECTORY_QOS)
    deadline = time.monotonic() + 30.0
    while publisher.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            print('no subscriber of the trajectory topic', file=sys.stderr)
            return 2
        time.sleep(0.01)
    print('ready', flush=True)
    sys.stdin.readline()  # 'go': the load's measured window has opened
    time.sleep(args.delay)
    for _ in range(args.count):
        publisher.publish(raw)
        print('sent', flush=True)
        time.sleep(args.every)
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    return 0


def pause(quick):
    """Measure the worst ~/torques pause of a node while it processes trajectories."""
    import rclpy
    from rclpy.parameter import Parameter

    from manip_dynamics.node import runtime
    from manip_dynamics.node.dynamics_node import DynamicsNode

    results = []
    count = 2 if quick else 4
    for retiming_mode in ('uniform', 'time_optimal'):
        namespace = f'/bench_trajectory_{os.getpid()}_{retiming_mode}'
        context = rclpy.Context()
        rclpy.init(args=QUIET, context=context)
        overrides = [Parameter('payload.mass', value=PAYLOAD[0]),
                     Parameter('payload.com', value=list(PAYLOAD[1])),
                     Parameter('friction.viscous', value=VISCOUS),
                     Parameter('friction.coulomb', value=COULOMB),
                     Parameter('friction.sign_epsilon', value=0.2),
                     Parameter('trajectory.retiming', value=retiming_mode)]
        node = DynamicsNode(context=context, namespace=namespace,
                            parameter_overrides=overrides)
        torques, stamps, arrivals, checks = [], [], [], []
        real = node.topics['~/torques'].publish

        def record(msg, real=real):
            torques.append(time.time_ns())
            stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
            real(msg)
        node.topics['~/torques'].publish = record
        feature = node.trajectory
        on_trajectory = feature.on_trajectory

        def arrive(raw, on_trajectory=on_trajectory):
            arrivals.append(time.time_ns())
            on_trajectory(raw)
        feature.on_trajectory = arrive
        # The subscription holds the bound method resolved at creation: route it here.
        for sub in node.subscriptions:
            if sub.topic_name.endswith('/trajectory'):
                sub.callback = node._guarded('trajectory', arrive)
        real_check = node.topics['~/trajectory_check'].publish

        def checked(msg, real_check=real_check):
            checks.append(time.time_ns())
            real_check(msg)
        node.topics['~/trajectory_check'].publish = checked
        tmp = tempfile.mkdtemp()
        # The publisher first (its start-up takes CPU), then the 1 kHz load; the publisher
        # starts its clock when the load's measured window opens.
        sender = subprocess.Popen(
            [sys.executable, '-m', 'bench.trajectory', 'publish', '--topic',
             f'{namespace}/dynamics_node/trajectory', '--points', '5000', '--count',
             str(count), '--delay', '1.0', '--every', '2.0'],
            cwd=REPO, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        if sender.stdout is None or sender.stdout.readline().strip() != 'ready':
            raise RuntimeError('the trajectory publisher did not start')
        duration = 2.0 * count + 1.5
        load = subprocess.Popen(
            [sys.executable, '-m', 'bench.traffic', 'load', '--topic',
             f'{namespace}/joint_states', '--rate', '1000', '--duration', str(duration),
             '--warmup', '1.0', '--out', os.path.join(tmp, 'load.npz')],
            cwd=REPO, stdout=subprocess.PIPE, text=True)

        def start_sender():
            for line in load.stdout:
                if line.strip() == 'measuring':
                    sender.stdin.write('go\n')
                    sender.stdin.flush()
        threading.Thread(target=start_sender, daemon=True).start()
        try:
            runtime_stop = time.monotonic() + duration + 30.0
            runtime.spin(node, lambda: load.poll() is not None and sender.poll() is not None
                         or time.monotonic() > runtime_stop)
        finally:
            load.wait(10)
            sender.wait(10)
            node.destroy_node()
            rclpy.try_shutdown(context=context)
        t = np.array(torques, dtype=np.int64)
        sent = np.load(os.path.join(tmp, 'load.npz'))['stamps']
        shutil.rmtree(tmp, ignore_errors=True)
        gaps = np.diff(t) / 1e6
        busy = np.zeros(gaps.size, dtype=bool)
        sent_busy = 0
        for arrival, done in zip(arrivals, checks):
            busy |= (t[1:] > arrival) & (t[:-1] < done)
            sent_busy += int(np.count_nonzero((sent > arrival) & (sent < done)))
        served = np.array(stamps, dtype=np.int64)
        served_busy = int(sum(np.count_nonzero((served > a) & (served < d))
                              for a, d in zip(arrivals, checks)))
        start = int(sent[0]) if sent.size else int(t[0])
        quiet = (t[1:] > start) & ~busy & (t[1:] < t[-1] - 5e8)
        results.append({
            'retiming': retiming_mode, 'trajectories': len(checks), 'points': 5000,
            'worst_pause_ms': float(gaps[busy].max()) if busy.any() else float('nan'),
            'worst_quiet_gap_ms': float(gaps[quiet].max()) if quiet.any() else float('nan'),
            'outputs_after_ms': [(d - a) / 1e6 for a, d in zip(arrivals, checks)],
            'sent_while_busy': sent_busy, 'torques_while_busy': served_busy,
            'busy_ms': sum((d - a) / 1e6 for a, d in zip(arrivals, checks)),
            'load_1min': load_average()})
    return results


def run(quick=False):
    """Run every trajectory benchmark; return a JSON-able dict."""
    return {'throughput': throughput(quick), 'retiming': retiming(quick),
            'ratios': ratios(quick), 'pause': pause(quick)}


def rows(results):
    """Return the report's lines."""
    out = []
    for r in results['throughput']:
        out.append(f"efforts + check, Panda, {r['points']} points, sign_epsilon "
                   f"{r['sign_epsilon']:g}: {r['points_per_s']:,.0f} points/s "
                   f"({r['us_per_point']:.2f} us/point); bare rnea loop "
                   f"{r['rnea_loop_points_per_s']:,.0f} points/s: x{r['ratio_to_rnea_loop']:.2f}"
                   f"; batched rnea {r['rnea_batched_points_per_s']:,.0f} points/s")
    for r in results['retiming']:
        out.append(f"time-optimal retiming, {r['trajectory']} ({r['points']} points), "
                   f"no_faster_than_planned {r['no_faster_than_planned']}: {r['ms']:.0f} ms, "
                   f"{r['duration_s']:.3f} s = {r['ratio_to_uniform']:.2f} x the uniform "
                   f"stretch's {r['uniform_duration_s']:.3f} s (residual stretch "
                   f"{r['residual_stretch']:.4f}, {r['solves']} solves)")
    for key, r in results.get('ratios', {}).items():
        out.append(f"time-optimal / uniform-stretch duration, {r['moves']} random Panda "
                   f"moves (5 kg, planned at 95 % of the velocity limits), {key}: {r['min']:.2f}-"
                   f"{r['max']:.2f}, median {r['median']:.2f}")
    for r in results['pause']:
        delays = ', '.join(f'{d:.0f}' for d in r['outputs_after_ms'])
        out.append(f"~/torques at 1 kHz while {r['trajectories']} x {r['points']}-point "
                   f"trajectories are processed ({r['retiming']}): worst pause "
                   f"{r['worst_pause_ms']:.1f} ms (worst gap without: "
                   f"{r['worst_quiet_gap_ms']:.1f} ms); of the {r['sent_while_busy']} "
                   f"joint_states sent in the {r['busy_ms']:.0f} ms of processing, "
                   f"{r['torques_while_busy']} served; outputs after {delays} ms")
    return out


def main(argv=None):
    """Command line."""
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ['publish']:
        parser = argparse.ArgumentParser(prog='python -m bench.trajectory publish')
        parser.add_argument('--topic', required=True)
        parser.add_argument('--points', type=int, default=5000)
        parser.add_argument('--count', type=int, default=1)
        parser.add_argument('--delay', type=float, default=1.0, help='[s] before the first')
        parser.add_argument('--every', type=float, default=2.0, help='[s] between two')
        return publish(parser.parse_args(argv[1:]))
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer repeats')
    parser.add_argument('--json', help='write the results to this file')
    args = parser.parse_args(argv)
    isolate()
    results = run(args.quick)
    results['machine'] = machine()
    for line in rows(results):
        print(line)
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump(results, stream, indent=1)
    return 0


if __name__ == '__main__':
    sys.exit(main())
