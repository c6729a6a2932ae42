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
callback is called directly, so DDS is excluded. What is measured is the
:class:`~bench.cases.Case` list of :data:`bench.cases.GROUPS` (a node
configuration and the bare baseline it is compared with); the cases of one
group and their baselines are timed in interleaved blocks in the same loop, so
they see the same machine. Three publish modes:

``stub``
    ``Publisher.publish`` is a no-op and each output has the subscriber count
    its case says (1 for a subscribed output, 0 otherwise): JointState in ->
    the subscribed outputs built, nothing serialized. The figure of the targets.
``rcl_all``
    Real ``rcl_publish`` (serialization + a DDS write to no reader), every
    output counted as subscribed.
``rcl``
    Real publishers that nobody subscribes to, as deployed: the node decides
    itself what to build (``~/torques`` only).

The bare baselines (:data:`bench.cases.BARE`) are the Pinocchio calls that give
the same terms on the same reduced model and states: ``terms`` (B, C, g, U; plus
the Jacobian with a wrench) for the every-output figure, ``tau`` (one ``rnea``
plus the friction arithmetic in numpy) for ``~/torques`` alone: the floor of
what a sample can cost in Python.

Run: ``python -m bench.compute [--quick] [--json FILE]``.
"""

import argparse
import cProfile
import gc
import io
import json
import pstats
import sys
import time

from bench.cases import BARE
from bench.cases import every_output
from bench.cases import GROUPS
from bench.cases import make_node
from bench.cases import pair
from bench.cases import PANDA_EFFORTS
from bench.cases import PERIOD_NS
from bench.cases import states
from bench.common import isolate
from bench.common import machine
from bench.common import MODELS
from bench.common import QUIET
import numpy as np
import rclpy

import manip_dynamics
from manip_dynamics.node.interface import OUTPUTS

#: Whether each output needs the measured efforts.
NEEDS_EFFORTS = {e.name: e.output.needs_efforts for e in OUTPUTS}
#: Stripped from file names in profiles.
REPO_PREFIX = manip_dynamics.__file__.rsplit('manip_dynamics/', 1)[0]


class Stamps:
    """Gives the JointState of each call a stamp 1 ms after the one before, untimed.

    The messages are reused in a cycle; a stamp that stepped back at each new cycle would
    restart (or be skipped by) what integrates over time, the momentum observer above all.
    """

    def __init__(self):
        self._next = {}

    def __call__(self, key, args):
        """Stamp ``args[0]`` if it is a JointState (the next stamp of the stream ``key``)."""
        header = getattr(args[0], 'header', None) if args else None
        if header is not None:
            k = self._next.get(key, 0)
            self._next[key] = k + 1
            header.stamp.sec, header.stamp.nanosec = divmod(2_000_000_000 + k * PERIOD_NS,
                                                            1_000_000_000)


def time_interleaved(calls, samples, block=500):
    """Time each f(*args) of ``calls`` ((f, [args, ...]), ...) [us], in alternating blocks."""
    clock = time.perf_counter_ns
    stamp = Stamps()
    times = [np.empty(samples) for _ in calls]
    for j, (f, args) in enumerate(calls):  # warm-up: caches, lazily built indices
        for i in range(2 * block):
            stamp(j, args[i % len(args)])
            f(*args[i % len(args)])
    done = 0
    while done < samples:
        stop = min(samples, done + block)
        for j, ((f, args), t) in enumerate(zip(calls, times)):
            count = len(args)
            for i in range(done, stop):
                a = args[i % count]
                stamp(j, a)
                t0 = clock()
                f(*a)
                t[i] = clock() - t0
        done = stop
    return [t / 1e3 for t in times]


def time_paced(calls, samples, gap=0.001):
    """Like time_interleaved, one call at a time, each after ``gap`` seconds of idle."""
    clock = time.perf_counter_ns
    stamp = Stamps()
    times = [np.empty(samples) for _ in calls]
    for i in range(samples):
        for j, ((f, args), t) in enumerate(zip(calls, times)):
            a = args[i % len(args)]
            stamp(j, a)
            time.sleep(gap)
            t0 = clock()
            f(*a)
            t[i] = clock() - t0
    return [t / 1e3 for t in times]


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


def built_topics(node, msg):
    """Run one sample of ``node``; return the outputs it builds.

    Outputs that need efforts count only when the message carries them.
    """
    node._on_joint_state(msg)
    served = node.server.served
    efforts = len(msg.effort) == len(msg.name)
    return [topic for topic in node.outputs.active(served, time.monotonic()).topics
            if efforts or not NEEDS_EFFORTS[topic]]


def summarize(node_t, bare_t):
    """Return median/p99 of both and their ratios."""
    out = {}
    for name, t in (('node', node_t), ('bare', bare_t)):
        out[name] = {'median': float(np.median(t)), 'p99': float(np.percentile(t, 99.0))}
    out['ratio_median'] = out['node']['median'] / out['bare']['median']
    out['ratio_p99'] = out['node']['p99'] / out['bare']['p99']
    return out


def measure_group(context, cases, mode, samples, paced=False):
    """Time the cases of one group and their baselines interleaved; return one row each."""
    nodes, calls, info = [], [], []
    try:
        for case in cases:
            node = make_node(context, case, mode)
            nodes.append(node)
            model = node.server.served.model
            msgs, pin_states = states(model, effort=case.efforts)
            outputs = built_topics(node, msgs[0])
            calls += [(node._on_joint_state, [(m,) for m in msgs]),
                      (BARE[case.bare][0](model, case.wrench), pin_states)]
            info.append((node, model, msgs, outputs))
        timed = (time_paced if paced else time_interleaved)(calls, samples)
        rows = []
        for k, (case, (node, model, msgs, outputs)) in enumerate(zip(cases, info)):
            row = summarize(timed[2 * k], timed[2 * k + 1])
            if not paced:
                node.outputs.refresh()
                # Stamps after every timed one: the traced sample is served as in the loop.
                msgs[1].header.stamp.sec, msgs[1].header.stamp.nanosec = 10 ** 6, 0
                msgs[0].header.stamp.sec, msgs[0].header.stamp.nanosec = 10 ** 6, PERIOD_NS
                node._on_joint_state(msgs[1])  # the refresh re-reads counts: not traced
                row['trace'] = trace_counts(lambda: node._on_joint_state(msgs[0]))
            row.update(label=case.label, model=case.model, n=model.n, samples=samples,
                       mode=f'{mode}, 1 ms idle' if paced else mode, bare_kind=case.bare,
                       subscribed=case.subscribed_label, outputs=outputs,
                       rejected=node.stats.rejected_total)
            rows.append(row)
        return rows
    finally:
        for node in nodes:
            node.destroy_node()


def profile(context, case, samples=20000):
    """Profile the callback of ``case`` (stub mode); return the top functions per sample."""
    node = make_node(context, case)
    try:
        msgs, _ = states(node.server.served.model, effort=case.efforts)
        stamp = Stamps()
        for i in range(1000):
            stamp(0, (msgs[i % len(msgs)],))
            node._on_joint_state(msgs[i % len(msgs)])
        prof = cProfile.Profile()
        prof.enable()
        for i in range(samples):
            stamp(0, (msgs[i % len(msgs)],))
            node._on_joint_state(msgs[i % len(msgs)])
        prof.disable()
    finally:
        node.destroy_node()
    stats = pstats.Stats(prof, stream=io.StringIO())
    rows = []
    for (path, line, func), (cc, nc, tt, ct, _) in stats.stats.items():
        where = path.split('site-packages/')[-1].split(REPO_PREFIX)[-1]
        rows.append({'function': f'{where}:{line}({func})' if line else func,
                     'calls': nc / samples, 'tottime_us': 1e6 * tt / samples,
                     'cumtime_us': 1e6 * ct / samples})
    rows.sort(key=lambda r: -r['tottime_us'])
    total = sum(r['tottime_us'] for r in rows)
    return {'label': case.label, 'subscribed': case.subscribed_label,
            'robot': case.model, 'samples': samples, 'total_us': total, 'top': rows[:14]}


def run(quick=False):
    """Run every compute benchmark; return a JSON-able dict."""
    samples = 4000 if quick else 20000
    context = rclpy.Context()
    rclpy.init(args=QUIET, context=context)
    gc.collect()
    try:
        results = {'package': manip_dynamics.__file__, 'samples': samples, 'compute': [],
                   'scaling': [], 'bare': {k: v[1] for k, v in BARE.items()}}
        for group in GROUPS:
            results['compute'] += measure_group(context, group, 'stub', samples)
        for model in ('panda', 'ur5'):  # rcl: nobody subscribes, ~/torques alone is built
            alone = pair(model)[1]
            results['compute'] += measure_group(context, (every_output(model),), 'rcl_all',
                                                samples)
            results['compute'] += measure_group(context, (alone,), 'rcl', samples)
        for model in ('panda', 'ur5'):
            results['compute'] += measure_group(context, pair(model), 'stub', samples // 10,
                                                paced=True)
        for model in MODELS:
            results['scaling'] += measure_group(context, pair(model), 'stub', samples)
        results['profile'] = profile(context, pair('panda')[0], samples)
        results['profile_torques'] = profile(context, pair('panda')[1], samples)
        results['profile_efforts'] = profile(context, PANDA_EFFORTS[1], samples)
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
        print(f"{row['label'][:28]:28s} n={row['n']:2d} {row['mode']:16s} "
              f"{row['subscribed']:8s} node {row['node']['median']:7.1f}/"
              f"{row['node']['p99']:7.1f} us  bare({row['bare_kind']}) "
              f"{row['bare']['median']:6.2f}/{row['bare']['p99']:6.2f} us  "
              f"x{row['ratio_median']:.2f}")
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump(results, stream, indent=1)


if __name__ == '__main__':
    main()
