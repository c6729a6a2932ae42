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


"""Run every benchmark and write BENCHMARKS.md (what ``make bench`` does).

Run: ``python -m bench.run [--quick] [--out BENCHMARKS.md] [--json FILE]``.
``--quick`` shortens every phase (5 s latency phases instead of 20 s, fewer
compute samples) for a smoke test; the committed report is a full run. The
raw results are saved as JSON (``--json``, else a temp file), and
``--render FILE`` rewrites the report from them without measuring
(:mod:`bench.report`; the targets are in :mod:`bench.targets`).
"""

import argparse
import json
import os
import sys
import tempfile
import time

from bench import compute
from bench import identify
from bench import latency
from bench import trajectory
from bench.common import isolate
from bench.common import machine
from bench.common import REPO
from bench.report import render


def main():
    """Command line."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='short phases (smoke test)')
    parser.add_argument('--out', default=os.path.join(REPO, 'BENCHMARKS.md'))
    parser.add_argument('--json', help='write the raw results here (default: a temp file)')
    parser.add_argument('--render', metavar='JSON',
                        help='measure nothing: rewrite the report from saved raw results')
    args = parser.parse_args()
    if args.render:
        with open(args.render, encoding='utf-8') as stream:
            results = json.load(stream)
    else:
        domain = isolate()
        start = time.monotonic()
        results = {'machine': machine(), 'domain': domain}
        print('compute benchmarks ...', flush=True)
        results['compute'] = compute.run(args.quick)
        print('latency benchmarks ...', flush=True)
        results['latency'] = latency.run(args.quick)
        print('trajectory benchmarks ...', flush=True)
        results['trajectory'] = trajectory.run(args.quick)
        print('identification benchmarks ...', flush=True)
        results['identify'] = identify.run(args.quick)
        results['load_end'] = os.getloadavg()
        results['seconds'] = time.monotonic() - start
        results['command'] = (os.environ.get('BENCH_COMMAND')
                              or 'python -m bench.run ' + ' '.join(sys.argv[1:])).strip()
        raw = args.json or os.path.join(tempfile.gettempdir(), 'manip_dynamics_bench.json')
        with open(raw, 'w', encoding='utf-8') as stream:
            json.dump(results, stream, indent=1)
        print(f'raw results: {raw}')
    command = results.get('command') or os.environ.get('BENCH_COMMAND', 'make bench')
    with open(args.out, 'w', encoding='utf-8') as stream:
        stream.write(render(results, command))
    print(f'wrote {args.out}')


if __name__ == '__main__':
    main()
