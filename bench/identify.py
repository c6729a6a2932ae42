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


"""Identification speed and memory: dynamics_identify on 60 s and 10 min bags at 1 kHz.

Each bag is the simulated Panda's (:mod:`manip_dynamics.demo.simulated_arm`, seed 1:
perturbed inertials, unknown friction, sensor noise) moving along an excitation of
``dynamics_excitation`` (its best random start, 10 s periods repeated), 1000 JointState
messages per second in an mcap rosbag2, with the fingers in the messages. The tool runs
as the user runs it, a subprocess of the console script; its wall time and peak
resident set size (``ru_maxrss`` of that child, from ``os.wait4``) are the figures,
imports included. The anchor (FIGAROH on the same kind of data: 7.7 s, 1.7 GB for the
60 s bag) is the issue's measurement, quoted, not repeated here.

Run: ``python -m bench.identify [--quick]`` (``--quick``: the 60 s bag only).
"""

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time

from bench.common import machine
from bench.common import REPO
import numpy as np

PANDA = os.path.join(REPO, 'config', 'panda.yaml')
RATE = 1000.0
BAGS = (('60 s at 1 kHz', 60.0), ('10 min at 1 kHz', 600.0))
#: The issue's figures for FIGAROH on a 60 s bag (not measured here).
ANCHOR = {'tool': 'FIGAROH', 'seconds': 7.7, 'peak_rss_mb': 1700.0}
TARGET = {'seconds': 10.0, 'peak_rss_mb': 500.0}
FINGERS = {'panda_finger_joint1': 0.04, 'panda_finger_joint2': 0.04}


def excitation():
    """Return the excitation the bags follow (dynamics_excitation's best random start)."""
    from manip_dynamics.identification import excitation as fourier
    from manip_dynamics.identification.base import base_parameters
    from manip_dynamics.identification.pipeline import regressor_of
    from manip_dynamics.node.config import load_config

    config = load_config([PANDA])
    regressor = regressor_of(config)
    limits = fourier.limits_of(config.model)
    found = fourier.optimise(config.model, config.friction, regressor,
                             base_parameters(regressor), 0.5 * (limits.lower + limits.upper),
                             limits, 10.0, iterations=0)
    return found.trajectory


def write(path, seconds, trajectory):
    """Write the simulated arm's bag; return the seconds it took."""
    from manip_dynamics.demo.simulated_arm import SimulatedArm
    from manip_dynamics.demo.simulated_arm import write_bag
    from manip_dynamics.identification.excitation import FourierTrajectory

    repeated = FourierTrajectory(trajectory.q0, trajectory.a, trajectory.b, trajectory.period,
                                 int(round(seconds / trajectory.period)))
    start = time.monotonic()
    write_bag(SimulatedArm([PANDA], seed=1), repeated, path, RATE, seconds, extra=FINGERS)
    return time.monotonic() - start


def identify(bag, out):
    """Run the dynamics_identify console script; return its figures."""
    script = os.path.join(os.path.dirname(sys.executable), 'dynamics_identify')
    start = time.monotonic()
    process = subprocess.Popen([script, '--params-file', PANDA, '--bag', bag, '--output-dir',
                                out], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    # os.wait4 gives this child's own resource usage (its peak RSS), not the max of all.
    _, status, usage = os.wait4(process.pid, 0)
    seconds = time.monotonic() - start
    stdout, stderr = process.stdout.read(), process.stderr.read()
    process.stdout.close()
    process.stderr.close()
    if os.waitstatus_to_exitcode(status) != 0:
        raise RuntimeError(f'dynamics_identify failed: {stderr}')
    report = open(os.path.join(out, 'report.md'), encoding='utf-8').read()
    found = re.search(r'nominal \*\*([\d.]+) %\*\*, identified \*\*([\d.]+) %\*\*', report)
    inside = re.search(r'in ([\d.]+) s\n', stdout)
    return {'seconds': seconds, 'peak_rss_mb': usage.ru_maxrss / 1024.0,
            'user_s': usage.ru_utime, 'system_s': usage.ru_stime,
            'after_imports_s': float(inside.group(1)) if inside else float('nan'),
            'error_nominal_pct': float(found.group(1)),
            'error_identified_pct': float(found.group(2))}


def run(quick: bool = False) -> dict:
    """Measure dynamics_identify on the bags (the 60 s one only when quick)."""
    trajectory = excitation()
    rows = []
    with tempfile.TemporaryDirectory(prefix='bench_identify_') as root:
        for label, seconds in BAGS[:1] if quick else BAGS:
            bag = os.path.join(root, f'bag_{int(seconds)}')
            written = write(bag, seconds, trajectory)
            size = sum(os.path.getsize(os.path.join(bag, f)) for f in os.listdir(bag))
            row = {'bag': label, 'messages': int(seconds * RATE), 'bag_mb': size / 2 ** 20,
                   'write_s': written, 'load_start': os.getloadavg()[0]}
            row.update(identify(bag, os.path.join(root, f'out_{int(seconds)}')))
            row['load_end'] = os.getloadavg()[0]
            rows.append(row)
    return {'rows': rows, 'anchor': ANCHOR, 'target': TARGET,
            'command': 'dynamics_identify --params-file config/panda.yaml --bag BAG '
                       '--output-dir OUT'}


def rows(results: dict) -> list:
    """Return one printable line per bag, then the anchor's."""
    out = []
    for row in results['rows']:
        out.append(f"{row['bag']:16s} {row['messages']:7d} msgs  {row['seconds']:6.2f} s "
                   f"(after imports {row['after_imports_s']:.1f} s, user {row['user_s']:.1f} s)"
                   f"  peak RSS {row['peak_rss_mb']:6.0f} MB  held-out error nominal "
                   f"{row['error_nominal_pct']:.2f} % -> identified "
                   f"{row['error_identified_pct']:.3f} %  (load {row['load_start']:.1f})")
    anchor = results['anchor']
    out.append(f"{'anchor ' + anchor['tool']:16s} 60 s at 1 kHz    {anchor['seconds']:6.2f} s  "
               f"peak RSS {anchor['peak_rss_mb']:6.0f} MB  (issue #18's figures, not "
               'measured here)')
    return out


def main():
    """Command line: print the rows, optionally write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='the 60 s bag only')
    parser.add_argument('--json', help='write the results to this file')
    args = parser.parse_args()
    np.seterr(all='ignore')
    results = run(args.quick)
    results['machine'] = machine()
    for line in rows(results):
        print(line)
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump(results, stream, indent=1)


if __name__ == '__main__':
    main()
