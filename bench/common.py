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


"""What every benchmark shares: an isolated DDS domain, the machine, the statistics.

Benchmark traffic stays on loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)
in a random ROS_DOMAIN_ID, and every run uses a namespace of its own, so a
concurrent test run on the same machine and domain cannot feed it messages.
"""

import datetime
import importlib.metadata
import os
import platform
import random

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: Benchmark models: name -> (example-robot-data name, joints or None for the default).
MODELS = {
    'double_pendulum': ('double_pendulum', None),
    'ur5': ('ur5', None),
    'panda': ('panda', None),
    'baxter (both arms)': ('baxter', [f'{side}_{j}' for side in ('left', 'right')
                                      for j in ('s0', 's1', 'e0', 'e1', 'w0', 'w1', 'w2')]),
    'talos (torso + arms)': ('talos', ['torso_1_joint', 'torso_2_joint']
                             + [f'arm_{side}_{i}_joint' for side in ('left', 'right')
                                for i in range(1, 8)]),
}


def isolate():
    """Put this process (and its children) on loopback in a random domain; return it."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    if 'BENCH_DOMAIN_ID' in os.environ:
        os.environ['ROS_DOMAIN_ID'] = os.environ['BENCH_DOMAIN_ID']
    else:
        os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 100))
    return int(os.environ['ROS_DOMAIN_ID'])


def version(dist):
    """Return an installed distribution's version, or '?'."""
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return '?'


def cpu_model():
    """Return the CPU model name from /proc/cpuinfo."""
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as stream:
            for line in stream:
                if line.startswith('model name'):
                    return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or '?'


def machine():
    """Return the facts about this machine and software that a figure depends on."""
    import pinocchio

    return {
        'date': datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC'),
        'nproc': len(os.sched_getaffinity(0)),
        'cpu': cpu_model(),
        'kernel': platform.release(),
        'python': platform.python_version(),
        'pinocchio': pinocchio.__version__,
        'rclpy': version('ros-rclpy'),
        'rmw': os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp (default)'),
        'numpy': np.__version__,
        'load': os.getloadavg(),
    }


def percentiles(samples):
    """Return median, p99, p99.9 and max of ``samples`` (a sequence of numbers)."""
    x = np.asarray(samples, dtype=float)
    if x.size == 0:
        return {'p50': float('nan'), 'p99': float('nan'), 'p999': float('nan'),
                'max': float('nan'), 'n': 0}
    p50, p99, p999 = np.percentile(x, [50.0, 99.0, 99.9])
    return {'p50': float(p50), 'p99': float(p99), 'p999': float(p999),
            'max': float(x.max()), 'n': int(x.size)}


def load_average():
    """Return the 1-minute load average."""
    return os.getloadavg()[0]


#: rclpy arguments of the benchmarks' in-process nodes: errors only, so that ``make bench``
#: prints its progress, not every node's start-up lines or the warnings its random states
#: provoke (a singular configuration for the wrench estimate, a stale reference).
QUIET = ['bench', '--ros-args', '--log-level', 'error']
