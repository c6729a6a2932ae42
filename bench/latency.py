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


"""End-to-end latency, drops, CPU and RSS: dynamics_node against a trivial relay.

Each phase runs three processes on this machine: the target (dynamics_node,
the console script users run, or :mod:`bench.relay`), a ``sink`` subscribed
to the target's ``~/torques`` and a ``load`` publishing JointState at a
fixed rate (:mod:`bench.traffic`). Latency is the sink's wall-clock receive
time minus the header stamp the load wrote just before publishing, matched
by stamp; a drop is a stamp sent in the measured window that never came back.
The target's CPU time and RSS are read from /proc over the same window.

Run: ``python -m bench.latency [--quick] [--json FILE]``.
"""

import argparse
import itertools
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

from bench.common import isolate
from bench.common import load_average
from bench.common import machine
from bench.common import percentiles
from bench.common import REPO
import numpy as np

PHASES = itertools.count()
TICKS = os.sysconf('SC_CLK_TCK')
PAGE_KB = os.sysconf('SC_PAGE_SIZE') // 1024


def console_script(name):
    """Return the path of a console script next to this interpreter."""
    return os.path.join(os.path.dirname(sys.executable), name)


def cpu_seconds(pid):
    """Return user + system CPU seconds of a process (and its threads)."""
    with open(f'/proc/{pid}/stat', encoding='ascii') as stream:
        fields = stream.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def rss_kb(pid):
    """Return the resident set size of a process [KiB]."""
    with open(f'/proc/{pid}/statm', encoding='ascii') as stream:
        return int(stream.read().split()[1]) * PAGE_KB


def write_params(path, node_name, parameters):
    """Write a --params-file for ``node_name`` (fully qualified)."""
    import yaml

    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump({node_name: {'ros__parameters': parameters}}, stream)


class RssSampler(threading.Thread):
    """Sample a process's RSS every ``period`` seconds until stopped."""

    def __init__(self, pid, period=0.5):
        super().__init__(daemon=True)
        self.pid, self.period = pid, period
        self.samples = []
        self._stop_event = threading.Event()

    def run(self):
        """Sample until stopped."""
        start = time.monotonic()
        while not self._stop_event.wait(self.period):
            try:
                self.samples.append((time.monotonic() - start, rss_kb(self.pid)))
            except OSError:
                return

    def stop(self):
        """Stop sampling."""
        self._stop_event.set()
        self.join()


def busy_seconds():
    """Return the CPU seconds all CPUs of the machine spent busy (from /proc/stat)."""
    with open('/proc/stat', encoding='ascii') as stream:
        fields = [int(x) for x in stream.readline().split()[1:]]
    idle = fields[3] + fields[4]  # idle + iowait
    return (sum(fields[:8]) - idle) / TICKS


def target_command(target, executor, params_file, ns, reliability='reliable',
                   profile_out=None):
    """Return (argv, extra environment, output topic) of the process under test.

    ``executor`` 'default' runs the node exactly as users do (the console
    script and its own executor choice) and the relay with ``rclpy.spin``.
    """
    python = [sys.executable]
    if profile_out:
        python += ['-m', 'cProfile', '-o', profile_out]
    if target == 'shell':
        argv = python + ['-m', 'bench.relay', '--shell', '--executor', 'events', '--ros-args',
                         '--params-file', params_file, '-r', f'__ns:={ns}']
        return argv, {}, f'{ns}/dynamics_node/torques'
    if target == 'relay':
        argv = python + ['-m', 'bench.relay', '--executor',
                         'single' if executor == 'default' else executor,
                         '--reliability', reliability]
        argv += ['--ros-args', '-r', f'__ns:={ns}']
        return argv, {}, f'{ns}/relay/torques'
    env = {}
    if executor in ('default', 'single', 'events') and not profile_out:
        argv = [console_script('dynamics_node')]  # exactly what users run
        if executor != 'default':
            env['MANIP_DYNAMICS_EXECUTOR'] = executor
    else:
        argv = python + ['-m', 'bench.relay', '--node', '--executor',
                         'events' if executor == 'default' else executor]
    argv += ['--ros-args', '--params-file', params_file, '-r', f'__ns:={ns}']
    return argv, env, f'{ns}/dynamics_node/torques'


def _stop(proc, timeout=10.0):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            return 'killed'
    return proc.returncode


def _read_until(proc, word, timeout):
    """Read ``proc``'s stdout lines until ``word``; return False on timeout or exit."""
    result = []

    def reader():
        for line in proc.stdout:
            if line.strip() == word:
                result.append(True)
                return
    thread = threading.Thread(target=reader, daemon=True)
    thread.start()
    thread.join(timeout)
    return bool(result)


def phase(target, rate, duration, warmup=2.0, executor='default', reliability='reliable',
          profile_out=None, workdir=None):
    """Run one measured phase; return its figures (or an 'error')."""
    workdir = workdir or tempfile.mkdtemp(prefix='bench_')
    tag = f'{os.getpid()}_{next(PHASES)}'
    ns = f'/bench_{tag}'
    params_file = os.path.join(workdir, f'params_{tag}.yaml')
    write_params(params_file, f'{ns}/dynamics_node', {
        'robot_model': 'panda',
        'friction': {'viscous': [0.3] * 7, 'coulomb': [0.5] * 7}})
    argv, extra_env, out_topic = target_command(target, executor, params_file, ns,
                                                reliability, profile_out)
    sink_out = os.path.join(workdir, f'sink_{tag}.npz')
    load_out = os.path.join(workdir, f'load_{tag}.npz')
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    log = tempfile.TemporaryFile(mode='w+')
    result = {'target': target, 'rate': rate, 'duration': duration, 'executor': executor,
              'reliability': reliability, 'load_before': load_average()}
    proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT,
                            env=dict(env, **extra_env), cwd=REPO)
    diagnostics = f'{ns}/dynamics_node: joint_states' if target == 'node' else ''
    sink = subprocess.Popen(
        [sys.executable, '-m', 'bench.traffic', 'sink', '--topic', out_topic, '--out', sink_out,
         '--reliability', reliability, '--max-seconds', str(duration + warmup + 60.0),
         '--diagnostics', diagnostics],
        stdout=subprocess.PIPE, text=True, env=env, cwd=REPO)
    loader = None
    try:
        if not _read_until(sink, 'ready', 40.0):
            result['error'] = 'the sink never matched the ~/torques publisher of the target'
            return result
        loader = subprocess.Popen(
            [sys.executable, '-m', 'bench.traffic', 'load', '--topic', f'{ns}/joint_states',
             '--rate', str(rate), '--duration', str(duration), '--warmup', str(warmup),
             '--reliability', reliability, '--out', load_out],
            stdout=subprocess.PIPE, text=True, env=env, cwd=REPO)
        if not _read_until(loader, 'measuring', 40.0 + warmup):
            result['error'] = 'the load never started'
            return result
        ours = (proc.pid, sink.pid, loader.pid)
        cpu0, wall0, rss0 = cpu_seconds(proc.pid), time.monotonic(), rss_kb(proc.pid)
        ours0, busy0 = [cpu_seconds(p) for p in ours], busy_seconds()
        sampler = RssSampler(proc.pid)
        sampler.start()
        finished = _read_until(loader, 'done', duration + 30.0)
        cpu1, wall1, rss1 = cpu_seconds(proc.pid), time.monotonic(), rss_kb(proc.pid)
        ours1, busy1 = [cpu_seconds(p) for p in ours], busy_seconds()
        sampler.stop()
        span = wall1 - wall0
        result['sink_cpu_percent'] = 100.0 * (ours1[1] - ours0[1]) / span
        result['load_cpu_percent'] = 100.0 * (ours1[2] - ours0[2]) / span
        # CPU the rest of the machine used meanwhile, in cores (other work, DDS daemons).
        result['foreign_cores'] = max(
            0.0, (busy1 - busy0 - sum(ours1) + sum(ours0)) / span)
        if not finished:
            result['error'] = 'the load did not finish'
            return result
        loader.wait(30.0)
        try:
            sink.wait(duration + 30.0)
        except subprocess.TimeoutExpired:
            result['error'] = 'the sink did not finish'
            return result
        result['load_after'] = load_average()
        result['cpu_percent'] = 100.0 * (cpu1 - cpu0) / (wall1 - wall0)
        result['cpu_s'], result['span_s'] = cpu1 - cpu0, wall1 - wall0
        rss = [kb for _, kb in sampler.samples] or [rss0]
        result['rss_kb'] = {'start': rss0, 'end': rss1, 'max': max(rss + [rss0, rss1]),
                            'growth': rss1 - rss0}
        if len(sampler.samples) > 4:
            t, kb = np.array(sampler.samples, dtype=float).T
            result['rss_kb']['slope_per_min'] = float(np.polyfit(t, kb, 1)[0] * 60.0)
        got = np.load(sink_out)
        result.update(match(np.load(load_out), got))
        if 'compute_us' in got.files and got['compute_us'].size:
            # The node's own figure (callback entry to end of publish, wall clock), per
            # /diagnostics window; the first window straddles the warm-up.
            windows = got['compute_us'][1:] if len(got['compute_us']) > 2 else got['compute_us']
            result['callback_us'] = {'mean': float(windows[:, 0].mean()),
                                     'max': float(windows[:, 1].max())}
        return result
    finally:
        for p in (loader, sink):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
        result['target_exit'] = _stop(proc)
        log.seek(0)
        output = log.read()
        if 'error' in result:
            result['target_output'] = output[-2000:]


def match(sent, got):
    """Match received stamps to sent ones; return latency percentiles [us] and drops."""
    stamps = sent['stamps']
    order = np.argsort(got['stamps'], kind='stable')
    rx_stamps, rx_times = got['stamps'][order], got['received'][order]
    pos = np.searchsorted(rx_stamps, stamps)
    pos = np.minimum(pos, max(rx_stamps.size - 1, 0))
    found = rx_stamps.size > 0
    hit = (rx_stamps[pos] == stamps) if found else np.zeros(stamps.size, dtype=bool)
    latency = (rx_times[pos[hit]] - stamps[hit]) / 1e3
    unique = np.unique(rx_stamps[np.isin(rx_stamps, stamps)]).size if found else 0
    return {'sent': int(stamps.size), 'received': int(unique),
            'skipped': int(sent['skipped']) if 'skipped' in sent.files else 0,
            'drops': int(stamps.size - hit.sum()),
            'duplicates': int(np.isin(rx_stamps, stamps).sum() - unique) if found else 0,
            'latency_us': percentiles(latency),
            'load_late_us': percentiles(sent['late_us'])}


def profile_summary(path, callback='_on_joint_state', top=12):
    """Summarize a cProfile file: the callback's (a function name) share, the top functions."""
    import pstats

    stats = pstats.Stats(path).stats
    rows = []
    by_name = {}
    for (file, line, func), (cc, nc, tt, ct, _) in stats.items():
        where = file.split('site-packages/')[-1].split(REPO + '/')[-1]
        name = f'{where}:{line}({func})' if line else func
        rows.append({'function': name, 'calls': nc, 'tottime_s': tt, 'cumtime_s': ct})
        if func == callback and where.startswith(CALLBACK_FILES[callback]):
            by_name.setdefault(func, (nc, ct))
    rows.sort(key=lambda r: -r['tottime_s'])
    calls, seconds = by_name.get(callback, (0, 0.0))
    publish = max((r['cumtime_s'] for r in rows
                   if r['function'].endswith('rclpy_pybind11.publish>')), default=0.0)
    return {'total_s': sum(r['tottime_s'] for r in rows), 'callback': callback,
            'callback_s': seconds, 'callback_calls': calls, 'publish_s': publish,
            'top': rows[:top]}


#: Where each profiled callback is defined: the node's, and the relay's (its callback is
#: the publisher's publish).
CALLBACK_FILES = {'_on_joint_state': 'manip_dynamics/node/', 'publish': 'rclpy/publisher.py'}
#: Rate of the profiled phases [Hz]: that of the CPU target.
PROFILE_RATE = 2000.0
#: The main phases at each rate: (target, executor). The relay runs on the executor
#: the node uses (the floor it can reach) and on rclpy.spin (rclpy's default).
MAIN = (('relay', 'events'), ('relay', 'default'), ('node', 'default'))
#: At 2 kHz also dynamics_node's process with the relay's callback (bench.relay --shell).
SHELL_RATE = 2000.0


def run(quick=False, executors=True):
    """Run every latency phase; return a JSON-able dict."""
    duration = 5.0 if quick else 20.0
    side = 3.0 if quick else 8.0
    workdir = tempfile.mkdtemp(prefix='bench_latency_')
    results = {'duration': duration, 'side_duration': side, 'phases': [], 'executors': [],
               'qos': []}
    for rate in (1000.0, 2000.0):
        main = MAIN + ((('shell', 'events'),) if rate == SHELL_RATE else ())
        for target, executor in main:
            results['phases'].append(phase(target, rate, duration, executor=executor,
                                           workdir=workdir))
    if executors:
        for target in ('relay', 'node'):
            for executor in ('single', 'multi', 'events'):
                results['executors'].append(phase(target, 2000.0, side, executor=executor,
                                                  workdir=workdir))
        for reliability in ('reliable', 'best_effort'):
            results['qos'].append(phase('relay', 2000.0, side, executor='events',
                                        reliability=reliability, workdir=workdir))
    for target, key, callback in (('node', 'profile', '_on_joint_state'),
                                  ('relay', 'relay_profile', 'publish')):
        prof = os.path.join(workdir, f'{target}.prof')
        results[key + '_phase'] = phase(target, PROFILE_RATE, side, executor='events',
                                        profile_out=prof, workdir=workdir)
        if os.path.exists(prof):
            results[key] = profile_summary(prof, callback)
    shutil.rmtree(workdir, ignore_errors=True)
    return results


def main():
    """Command line: print a summary, optionally write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='5 s phases instead of 20 s')
    parser.add_argument('--no-executors', action='store_true',
                        help='skip the executor and QoS comparison')
    parser.add_argument('--json', help='write the results to this file')
    args = parser.parse_args()
    isolate()
    results = run(args.quick, not args.no_executors)
    results['machine'] = machine()
    for row in results['phases'] + results['executors'] + results['qos']:
        if 'error' in row:
            print(f"{row['target']:6s} {row['rate']:6.0f} Hz {row['executor']:7s}: "
                  f"{row['error']}")
            continue
        lat = row['latency_us']
        print(f"{row['target']:6s} {row['rate']:6.0f} Hz {row['executor']:7s} "
              f"{row['reliability']:11s} p50 {lat['p50']:7.0f} p99 {lat['p99']:7.0f} "
              f"p99.9 {lat['p999']:7.0f} max {lat['max']:7.0f} us  drops {row['drops']:4d}"
              f"/{row['sent']}  cpu {row['cpu_percent']:5.1f}%  "
              f"rss {row['rss_kb']['start']}->{row['rss_kb']['end']} KiB  "
              f"load {row['load_before']:.2f}")
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump(results, stream, indent=1)


if __name__ == '__main__':
    main()
