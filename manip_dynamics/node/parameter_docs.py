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

"""The parameter schema for people: its table, config/reference.yaml, the library's YAML.

::

    python -m manip_dynamics.node.parameter_docs --table doc/parameters.md \
        --reference config/reference.yaml                               # `make docs`
    python -m manip_dynamics.node.parameter_docs --generate-parameter-library

The parameter table (between two marker comments) and ``config/reference.yaml`` (every
parameter at its default, each with its description, unit, allowed values and access,
a params file the node accepts as it is) are generated so that they cannot drift from
the schema; tests check both are current.
"""

import argparse
import re
import sys
from typing import Any
from typing import Optional
from typing import Sequence

import yaml

from manip_dynamics.core.errors import ConfigurationError
from manip_dynamics.node import validators as custom
from manip_dynamics.node.schema import CUSTOM_PREFIX
from manip_dynamics.node.schema import NODE_KEY
from manip_dynamics.node.schema import ParameterSpec
from manip_dynamics.node.schema import Schema
from manip_dynamics.node.schema import Value

TABLE_BEGIN = '<!-- parameter table: generated from manip_dynamics/node/' \
    'dynamics_node_parameters.yaml by `make docs`; do not edit by hand -->'
TABLE_END = '<!-- end of the generated parameter table -->'


def _type_cell(spec: ParameterSpec) -> str:
    base = spec.type.replace('_array', '')
    if not spec.is_array:
        return base
    size = spec.validator('fixed_size<>')
    if size:
        return f'{base}[{size[0]}]'
    if spec.validator(CUSTOM_PREFIX + 'per_joint') is not None:
        return f'{base}[n]'
    return f'{base}[]'


def _value_text(value: Value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return f"'{value}'"
    if isinstance(value, tuple):
        return '[' + ', '.join(_value_text(v) for v in value) + ']'
    return repr(value)


def _default_cell(spec: ParameterSpec) -> str:
    if spec.default is None:
        return custom.describe_default(spec) or '—'
    if spec.default in ('', ()) and custom.describe_default(spec):
        return f'`{_value_text(spec.default)}`: {custom.describe_default(spec)}'
    return f'`{_value_text(spec.default)}`'


def allowed_text(spec: ParameterSpec) -> str:
    """Return what values a parameter allows, in words (the table's "allowed" column)."""
    parts: list[str] = []
    for key, args in spec.validation:
        if key.startswith(CUSTOM_PREFIX):
            parts.append(custom.VALIDATORS[key[len(CUSTOM_PREFIX):]].doc)
        elif key == 'bounds<>':
            parts.append(f'[{args[0]}, {args[1]}]')
        elif key in ('gt_eq<>', 'gt<>'):
            parts.append(('≥ ' if key == 'gt_eq<>' else '> ') + str(args[0]))
        elif key == 'one_of<>':
            parts.append('one of ' + ', '.join(f'`{c}`' for c in args[0]))
        elif key == 'unique<>':
            parts.append('unique')
        elif key == 'subset_of<>':
            parts.append('each one of ' + ', '.join(f'`{c}`' for c in args[0]))
        elif key == 'lower_element_bounds<>':
            parts.append(f'each ≥ {args[0]}')
        elif key == 'element_bounds<>':
            parts.append(f'each in [{args[0]}, {args[1]}]')
        elif key == 'not_empty<>':
            parts.append('not empty')
    return '; '.join(p for p in parts if p) or 'any'


def parameter_rows(schema: Schema) -> list[str]:
    """Return the parameter table rows (without the header), one per parameter."""
    rows: list[str] = []
    for spec in schema.specs:
        rows.append('| ' + ' | '.join([
            f'`{spec.name}`', _type_cell(spec), _default_cell(spec), spec.unit or '—',
            allowed_text(spec), 'read-only' if spec.read_only else 'runtime',
            spec.description]) + ' |')
    return rows


def parameter_table(schema: Schema) -> str:
    """Return the whole generated parameter table, markers included."""
    return '\n'.join([TABLE_BEGIN,
                      '| parameter | type | default | unit | allowed | access | description |',
                      '|---|---|---|---|---|---|---|'] + parameter_rows(schema) + [TABLE_END])


def rewrite_table(path: str, schema: Schema) -> bool:
    """Replace the generated parameter table of the Markdown file ``path``; say if it changed."""
    with open(path, encoding='utf-8') as stream:
        text = stream.read()
    pattern = re.compile(re.escape(TABLE_BEGIN) + '.*?' + re.escape(TABLE_END), re.S)
    if not pattern.search(text):
        raise ConfigurationError(f'{path}: no generated parameter table markers')
    new = pattern.sub(lambda m: parameter_table(schema), text)
    if new != text:
        with open(path, 'w', encoding='utf-8') as stream:
            stream.write(new)
    return new != text


REFERENCE_HEADER = """\
# dynamics_node: every parameter at its default value, with its unit, allowed values and
# access. Generated from manip_dynamics/node/dynamics_node_parameters.yaml by `make docs`;
# do not edit by hand. A params file of yours holds only what it changes (see
# config/panda.yaml): copy the lines you need from here.
#   read-only: fixed at start-up; runtime: `ros2 param set` while the node serves.
#   []: the default the model gives (e.g. joints: the URDF's arm chain).
"""


def _yaml_value(value: Value) -> str:
    text = yaml.safe_dump(list(value) if isinstance(value, tuple) else value,
                          default_flow_style=True, allow_unicode=True, width=10 ** 6)
    return text.strip().removesuffix('...').strip()


def _comment(text: str, indent: str, width: int = 92) -> list[str]:
    words = text.split()
    lines: list[str] = []
    line = ''
    for word in words:
        if line and len(indent) + 2 + len(line) + 1 + len(word) > width:
            lines.append(line)
            line = word
        else:
            line = f'{line} {word}' if line else word
    lines.append(line)
    return [f'{indent}# {line}' for line in lines]


def reference_config(schema: Schema) -> str:
    """Return config/reference.yaml: every parameter at its default, fully commented."""
    indent = '    '
    lines = REFERENCE_HEADER.splitlines() + ['/**/dynamics_node:', '  ros__parameters:']
    for spec in schema.specs:
        unit = f' [{spec.unit}]' if spec.unit else ''
        access = 'read-only' if spec.read_only else 'runtime'
        allowed = allowed_text(spec).replace('`', '')
        derived = custom.describe_default(spec).replace('`', '')
        about = f'{spec.description}{unit}. {_type_cell(spec)}, {access}' + \
            (f'; allowed: {allowed}.' if allowed != 'any' else '.')
        if derived and spec.default in ('', (), None):
            about += f' Default: {derived}.'
        lines += _comment(about, indent)
        if spec.is_pattern:
            example = f'{spec.prefix}<joint>'
            lines.append(f'{indent}# {example}: 0.0   (one line per joint to lock)')
        else:
            lines.append(f'{indent}{spec.name}: {_yaml_value(spec.default)}')
    return '\n'.join(lines) + '\n'


def rewrite_file(path: str, text: str) -> bool:
    """Write ``text`` to ``path`` unless it holds it already; return True if it changed."""
    try:
        with open(path, encoding='utf-8') as stream:
            if stream.read() == text:
                return False
    except FileNotFoundError:
        pass
    with open(path, 'w', encoding='utf-8') as stream:
        stream.write(text)
    return True


def generate_parameter_library(schema: Schema) -> dict[str, Any]:
    """Return the schema in generate_parameter_library's own syntax (a dict for YAML).

    The unit is folded into the description (``[unit]``), ``manip_dynamics::`` custom
    validators keep their names (the library calls them from a validation module), and
    wildcard ``<joint>`` parameters, which the library cannot express, are left out.
    """
    root: dict[str, Any] = {}
    for spec in schema.specs:
        if spec.is_pattern:
            continue
        node = root
        parts = spec.name.split('.')
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        entry: dict[str, Any] = {
            'type': spec.type,
            'description': spec.description + (f' [{spec.unit}]' if spec.unit else ''),
            'read_only': spec.read_only}
        if spec.default is not None:
            entry['default_value'] = list(spec.default) if spec.is_array else spec.default
        if spec.validation:
            entry['validation'] = {k: list(v) for k, v in spec.validation}
        node[parts[-1]] = entry
    return {NODE_KEY: root}


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Rewrite the parameter table and reference config, or print the library YAML."""
    parser = argparse.ArgumentParser(prog='python -m manip_dynamics.node.parameter_docs',
                                     description=__doc__.split('\n')[0])
    parser.add_argument('--table', help='rewrite the generated parameter table of this '
                        'Markdown file (doc/parameters.md)')
    parser.add_argument('--reference', help='rewrite this generated reference params file')
    parser.add_argument('--generate-parameter-library', action='store_true',
                        help="print the schema in generate_parameter_library's syntax")
    args = parser.parse_args(argv)
    schema = Schema()
    if args.table:
        changed = rewrite_table(args.table, schema)
        print(f'{args.table}: parameter table {"rewritten" if changed else "up to date"}')
    if args.reference:
        changed = rewrite_file(args.reference, reference_config(schema))
        print(f'{args.reference}: {"rewritten" if changed else "up to date"}')
    if args.generate_parameter_library:
        yaml.safe_dump(generate_parameter_library(schema), sys.stdout, sort_keys=False,
                       allow_unicode=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
