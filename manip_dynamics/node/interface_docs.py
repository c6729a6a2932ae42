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

"""The interface table for people: the README's compact tables and doc/interface.md.

Both are generated from :data:`manip_dynamics.node.interface.INTERFACE` between marker
comments (``make docs``), so that no topic, type, QoS or meaning can drift from what the
node creates; tests check they are current.
"""

import argparse
import re
import sys
from typing import Iterable
from typing import List
from typing import Optional

from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy

from manip_dynamics.core.errors import ConfigurationError
from manip_dynamics.node.interface import Endpoint
from manip_dynamics.node.interface import INTERFACE

MARKERS = {
    'summary': ('<!-- interface tables: generated from manip_dynamics/node/interface.py by '
                '`make docs`; do not edit by hand -->',
                '<!-- end of the generated interface tables -->'),
    'details': ('<!-- interface details: generated from manip_dynamics/node/interface.py by '
                '`make docs`; do not edit by hand -->',
                '<!-- end of the generated interface details -->'),
}
DIRECTIONS = {'in': 'in', 'out': 'out', 'service': 'service'}


def qos_text(qos: QoSProfile) -> str:
    """Return a QoS profile in words, e.g. 'reliable, keep-last 5, transient local'."""
    parts = ['reliable' if qos.reliability == ReliabilityPolicy.RELIABLE else 'best effort',
             f'keep-last {qos.depth}']
    if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL:
        parts.append('transient local')
    return ', '.join(parts)


def summary_tables(endpoints: Iterable[Endpoint] = INTERFACE) -> str:
    """Return the README's tables: topics (in, out) and services, one line per row."""
    endpoints = tuple(endpoints)
    lines = [MARKERS['summary'][0], '| topic | type | direction | what |', '|---|---|---|---|']
    for e in endpoints:
        if e.kind != 'service':
            lines.append(f'| `{e.name}` | {e.type_name} | {DIRECTIONS[e.kind]} | {e.summary} |')
    lines += ['', '| service | type | what |', '|---|---|---|']
    for e in endpoints:
        if e.kind == 'service':
            lines.append(f'| `{e.name}` | {e.type_name} | {e.summary} |')
    lines.append(MARKERS['summary'][1])
    return '\n'.join(lines)


def details(endpoints: Iterable[Endpoint] = INTERFACE) -> str:
    """Return doc/interface.md's generated part: one section per topic and service."""
    lines = [MARKERS['details'][0]]
    for e in endpoints:
        lines += ['', f'### `{e.name}`', '',
                  f'- **type**: {e.type_name}; **direction**: {DIRECTIONS[e.kind]}'
                  + (f'; **QoS**: {qos_text(e.qos)}' if e.qos is not None else '')]
        for label, text in e.details:
            lines.append(f'- **{label}**: {text}')
    lines += ['', MARKERS['details'][1]]
    return '\n'.join(lines)


def rewrite(path: str, part: str) -> bool:
    """Replace the generated ``part`` ('summary' or 'details') of a Markdown file.

    Returns:
        True if the file changed.

    Raises:
        ConfigurationError: the file has no markers for that part.
    """
    begin, end = MARKERS[part]
    with open(path, encoding='utf-8') as stream:
        text = stream.read()
    pattern = re.compile(re.escape(begin) + '.*?' + re.escape(end), re.S)
    if not pattern.search(text):
        raise ConfigurationError(f'{path}: no generated interface {part} markers')
    generated = summary_tables() if part == 'summary' else details()
    new = pattern.sub(lambda m: generated, text)
    if new != text:
        with open(path, 'w', encoding='utf-8') as stream:
            stream.write(new)
    return new != text


def main(argv: Optional[List[str]] = None) -> int:
    """Rewrite the generated interface tables and details (``make docs``)."""
    parser = argparse.ArgumentParser(prog='python -m manip_dynamics.node.interface_docs',
                                     description=__doc__.split('\n')[0])
    parser.add_argument('--summary', help='rewrite the compact tables of this file (README.md)')
    parser.add_argument('--details', help='rewrite the details of this file (doc/interface.md)')
    args = parser.parse_args(argv)
    for part, path in (('summary', args.summary), ('details', args.details)):
        if path:
            changed = rewrite(path, part)
            print(f'{path}: interface {part} {"rewritten" if changed else "up to date"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
