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


"""Per-sample compute: dynamics_node's whole per-message work against bare Pinocchio.

The node is built in-process on a private rclpy Context and its joint_states
callback is called directly, so DDS is excluded. Three publish modes:

``stub``
    ``Publisher.publish`` is a no-op and every output counts as subscribed:
    JointState in -> every output message built, nothing serialized. This
    is the figure compared with the bare Pinocchio calls.
``rcl_all``
    Real ``rcl_publish`` of every output (serialization + a DDS write to no
    reader), every output counted as subscribed.
``rcl``
    Real publishers that nobody subscribes to, as deployed: the node decides
    itself what to publish (``~/torques`` always).

The bare baseline is the Pinocchio calls that give the same terms (B, C, g,
U; plus the Jacobian when a wrench is applied) on the same reduced model and
states, timed in interleaved blocks with the node so both see the same
machine load.

Run: ``python -m bench.compute [--quick] [--json FILE]``.
"""

import argparse
import contextlib
import cProfile
import gc
import io
import json
import pstats
import sys
import time

from bench.common import isolate
from bench.common import machine
from bench.common import MODELS
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
import numpy as np
import pinocchio as pin
import rclpy
from rclpy.parameter import Parameter
import rclpy.publisher
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

import manip_dynamics
from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.node.dynamics_node import DynamicsNode

STATES = 64


@contextlib.contextmanager
def publish_mode(mode):
    """Patch rclpy's Publisher for ``mode`` (see the module docstring) while active."""
    cls = rclpy.publisher.Publisher
    saved = cls.publish, cls.get_subscription_count
    if mode == 'stub':
        cls.publish = lambda self, msg: None
    if mode in ('stub', 'rcl_all'):
        cls.get_subscription_count = lambda self: 1
    try:
        yield
    finally:
        cls.publish, cls.get_subscription_count = saved


def make_node(context, robot, joints, wrench=False, extras=False):
    """Build a dynamics_node for ``robot`` with friction on (and a wrench and qdd).

    With ``extras`` False the outputs beyond the seed's equation (~/jacobian,
    ~/task_space_inertia) are switched off, and :func:`states` sends no efforts, so
    the forward dynamics and external-torque estimates are not computed either:
    the figure is the seed's terms, the same work as the bare Pinocchio calls.
    """
    n = DynamicsModel.from_robot_name(robot, joints=joints).n
    params = [Parameter('robot_model', value=robot),
              Parameter('friction.viscous', value=[0.3] * n),
              Parameter('friction.coulomb', value=[0.5] * n),
              Parameter('publish_jacobian', value=extras),
              Parameter('publish_task_space_inertia', value=extras)]
    if joints:
        params.append(Parameter('joints', value=list(joints)))
    if wrench:
        params += [Parameter('acceleration_source', value='topic'),
                   Parameter('wrench_timeout', value=0.0)]
    node = DynamicsNode(context=context, parameter_overrides=params,
                        namespace=f'/bench_compute_{time.monotonic_ns()}')
    model = node._served.model
    if wrench:
        h = WrenchStamped()
        h.header.frame_id = model.end_effector_frame
        h.wrench.force.x, h.wrench.force.y, h.wrench.force.z = 3.0, -2.0, 10.0
        h.wrench.torque.x, h.wrench.torque.y, h.wrench.torque.z = 0.4, -0.3, 0.2
        node._on_wrench(h)
        ref = JointTrajectory(joint_names=list(model.joint_names), points=[
            JointTrajectoryPoint(accelerations=list(np.linspace(-1.0, 1.0, n)))])
        node._on_reference(ref)
    return node


def states(model, count=STATES, seed=0, effort=False):
    """Return ``count`` JointState messages and their (q, v); efforts only if asked."""
    rng = np.random.default_rng(seed)
    lower, upper = model.position_limits
    lower = np.where(np.isfinite(lower), lower, -np.pi)
    upper = np.where(np.isfinite(upper), upper, np.pi)
    msgs, pin_states = [], []
    for k in range(count):
        q = rng.uniform(lower, upper)
        qd = rng.uniform(-1.0, 1.0, model.n)
        msg = JointState()
        msg.header.stamp = Time(sec=k, nanosec=1000 * k)
        msg.name = list(model.joint_names)
        msg.position = q.tolist()
        msg.velocity = qd.tolist()
        if effort:
            msg.effort = rng.uniform(-5.0, 5.0, model.n).tolist()
        msgs.append(msg)
        pin_states.append((model.configuration(q), np.asarray(qd)[_perm(model)].copy()))
    return msgs, pin_states


def _perm(model):
    perm = np.empty(model.n, dtype=np.intp)
    perm[model._perm] = np.arange(model.n)
    return perm


def bare_calls(model, wrench):
    """Return f(q, v) running the bare Pinocchio calls for the node's terms."""
    pm = model.pinocchio_model
    data = pm.createData()
    ee = model.frame_id(model.end_effector_frame)
    crba = pin.crba
    coriolis = pin.computeCoriolisMatrix
    gravity = pin.computeGeneralizedGravity
    potential = pin.computePotentialEnergy
    jacobians = pin.computeJointJacobians
    frame_jacobian = pin.getFrameJacobian
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def terms(q, v):
        crba(pm, data, q)
        coriolis(pm, data, q, v)
        gravity(pm, data, q)
        potential(pm, data, q)

    def terms_with_jacobian(q, v):
        terms(q, v)
        jacobians(pm, data, q)
        frame_jacobian(pm, data, ee, lwa)
    return terms_with_jacobian if wrench else terms


def time_interleaved(node_call, msgs, bare, pin_states, samples, block=500):
    """Time node_call(msg) and bare(q, v) per sample [us], in alternating blocks."""
    clock = time.perf_counter_ns
    node_t = np.empty(samples)
    bare_t = np.empty(samples)
    count = len(msgs)
    for _ in range(2 * block):  # warm-up: caches, lazily built indices
        node_call(msgs[_ % count])
        bare(*pin_states[_ % count])
    done = 0
    while done < samples:
        stop = min(samples, done + block)
        for i in range(done, stop):
            msg = msgs[i % count]
            t0 = clock()
            node_call(msg)
            node_t[i] = clock() - t0
        for i in range(done, stop):
            q, v = pin_states[i % count]
            t0 = clock()
            bare(q, v)
            bare_t[i] = clock() - t0
        done = stop
    return node_t / 1e3, bare_t / 1e3


def trace_counts(call):
    """Return Python line events, Python calls and C calls while running ``call()``."""
    counts = {'lines': 0, 'python_calls': 0, 'c_calls': 0}

    def local(frame, event, arg):
        if event == 'line':
            counts['lines'] += 1
        return local

    def profiler(frame, event, arg):
        if event == 'call':
            counts['python_calls'] += 1
        elif event == 'c_call':
            counts['c_calls'] += 1
    sys.settrace(lambda frame, event, arg: local)
    sys.setprofile(profiler)
    try:
        call()
    finally:
        sys.setprofile(None)
        sys.settrace(None)
    return counts


def summarize(node_t, bare_t):
    """Return median/p99 of both and their ratios."""
    out = {}
    for name, t in (('node', node_t), ('bare', bare_t)):
        out[name] = {'median': float(np.median(t)), 'p99': float(np.percentile(t, 99.0))}
    out['ratio_median'] = out['node']['median'] / out['bare']['median']
    out['ratio_p99'] = out['node']['p99'] / out['bare']['p99']
    return out


def measure(context, label, robot, joints, mode, samples, wrench=False, extras=False):
    """Measure one model in one publish mode; return the summary."""
    with publish_mode(mode):
        node = make_node(context, robot, joints, wrench, extras)
        try:
            model = node._served.model
            msgs, pin_states = states(model, effort=extras)
            node_t, bare_t = time_interleaved(node._on_joint_state, msgs,
                                              bare_calls(model, wrench), pin_states, samples)
            result = summarize(node_t, bare_t)
            result['trace'] = trace_counts(lambda: node._on_joint_state(msgs[0]))
            stats = getattr(node, '_stats', None)
            rejected = stats.rejected_total if stats else getattr(node, '_rejected', 0)
            result.update(label=label, n=model.n, mode=mode, samples=samples,
                          rejected=rejected)
            return result
        finally:
            node.destroy_node()


def measure_paced(context, label, robot, joints, samples, gap=0.001):
    """Like measure (stub mode) but idle ``gap`` seconds before each timed call.

    At 1 kHz the CPU idles between two samples, and whatever ran meanwhile has
    evicted the caches: this is closer to what one sample costs in the running
    node than the back-to-back loop of :func:`measure`.
    """
    clock = time.perf_counter_ns
    with publish_mode('stub'):
        node = make_node(context, robot, joints)
        try:
            model = node._served.model
            msgs, pin_states = states(model)
            bare = bare_calls(model, False)
            count = len(msgs)
            node_t = np.empty(samples)
            bare_t = np.empty(samples)
            for i in range(samples):
                time.sleep(gap)
                t0 = clock()
                node._on_joint_state(msgs[i % count])
                node_t[i] = clock() - t0
                time.sleep(gap)
                q, v = pin_states[i % count]
                t0 = clock()
                bare(q, v)
                bare_t[i] = clock() - t0
            result = summarize(node_t / 1e3, bare_t / 1e3)
            result.update(label=label, n=model.n, mode=f'stub, {1e3 * gap:.0f} ms idle',
                          samples=samples)
            return result
        finally:
            node.destroy_node()


def profile(context, robot='panda', samples=20000):
    """Profile the node's callback (stub mode) and return the top functions per sample."""
    with publish_mode('stub'):
        node = make_node(context, robot, None)
        try:
            msgs, _ = states(node._served.model)
            for i in range(1000):
                node._on_joint_state(msgs[i % len(msgs)])
            prof = cProfile.Profile()
            prof.enable()
            for i in range(samples):
                node._on_joint_state(msgs[i % len(msgs)])
            prof.disable()
        finally:
            node.destroy_node()
    stats = pstats.Stats(prof, stream=io.StringIO())
    rows = []
    for (path, line, func), (cc, nc, tt, ct, _) in stats.stats.items():
        where = path.split('site-packages/')[-1].split('/work/main/')[-1]
        rows.append({'function': f'{where}:{line}({func})' if line else func,
                     'calls': nc / samples, 'tottime_us': 1e6 * tt / samples,
                     'cumtime_us': 1e6 * ct / samples})
    rows.sort(key=lambda r: -r['tottime_us'])
    total = sum(r['tottime_us'] for r in rows)
    return {'robot': robot, 'samples': samples, 'total_us': total, 'top': rows[:14]}


def run(quick=False):
    """Run every compute benchmark; return a JSON-able dict."""
    samples = 4000 if quick else 20000
    context = rclpy.Context()
    rclpy.init(context=context)
    gc.collect()
    try:
        results = {'package': manip_dynamics.__file__, 'samples': samples, 'compute': [],
                   'scaling': []}
        for label in ('panda', 'ur5'):
            robot, joints = MODELS[label]
            for mode in ('stub', 'rcl_all', 'rcl'):
                results['compute'].append(
                    measure(context, label, robot, joints, mode, samples))
        results['compute'].append(measure(context, 'panda + h_e + qdd (topic)', 'panda',
                                          None, 'stub', samples, wrench=True))
        results['compute'].append(measure(
            context, 'panda + J, Lambda, ABA, tau_ext, h_e estimate (efforts)', 'panda', None,
            'stub', samples, extras=True))
        for label in ('panda', 'ur5'):
            robot, joints = MODELS[label]
            results['compute'].append(measure_paced(context, label, robot, joints,
                                                    samples // 10))
        for label, (robot, joints) in MODELS.items():
            results['scaling'].append(measure(context, label, robot, joints, 'stub', samples))
        results['profile'] = profile(context, samples=samples)
    finally:
        rclpy.try_shutdown(context=context)
    return results


def main():
    """Command line: print a summary, optionally write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer samples')
    parser.add_argument('--json', help='write the results to this file')
    args = parser.parse_args()
    isolate()
    results = run(args.quick)
    results['machine'] = machine()
    for row in results['compute'] + results['scaling']:
        print(f"{row['label']:28s} n={row['n']:2d} {row['mode']:8s} "
              f"node {row['node']['median']:7.1f}/{row['node']['p99']:7.1f} us  "
              f"bare {row['bare']['median']:6.1f}/{row['bare']['p99']:6.1f} us  "
              f"x{row['ratio_median']:.2f}")
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump(results, stream, indent=1)


if __name__ == '__main__':
    main()
