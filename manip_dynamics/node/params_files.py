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

"""The --params-file arguments of a command line, read before rcl reads them.

Free of ROS. rcl's own YAML parser refuses an array that mixes integers and doubles
(``gravity: [0, 0, -9.81]``, the natural way to write it) and, like any YAML error,
ends the process with a traceback. :func:`prepare` reads each params file first: a
YAML error becomes one :class:`~manip_dynamics.core.errors.ConfigurationError` line,
and a file with mixed arrays is handed to rcl as a copy with doubles only. It also
keeps each file's node-name keys, so that :func:`unmatched_files` can tell the user
when none of a file's entries applies to this node (a file keyed ``dynamics_node:``
does not reach ``/left/dynamics_node``).
"""

import os
import tempfile
from typing import Any
from typing import Iterable
from typing import Mapping
from typing import Optional
from typing import Sequence

import yaml

from manip_dynamics.core.errors import ConfigurationError

PARAMS_FILE = '--params-file'
PARAMETERS_KEY = 'ros__parameters'
#: A YAML document or one of its nodes as yaml.safe_load gives it: a dict, list, str,
#: number, bool or None.
Yaml = Any
#: One node section of a params file: (node key, its ros__parameters mapping).
Section = tuple[str, dict[str, Yaml]]


class ParamsFile:
    """One --params-file of the command line.

    Attributes:
        path: The path the user gave.
        keys: Its top-level node-name keys (e.g. '/**/dynamics_node').
        coerced: Names of the arrays whose integers were read as doubles.
        sections: [(node key, ros__parameters)] in the file's order (see :func:`sections`).
    """

    def __init__(self, path: str, keys: list[str], coerced: list[str],
                 sections: Iterable[Section] = ()) -> None:
        self.path = path
        self.keys = keys
        self.coerced = coerced
        self.sections = list(sections)


def _kind(value: Yaml) -> str:
    """Return the parameter kind of one array entry: number, bool, string or other."""
    if isinstance(value, bool):
        return 'bool'
    if isinstance(value, (int, float)):
        return 'number'
    if isinstance(value, str):
        return 'string'
    return type(value).__name__


def _doubles(tree: Yaml, prefix: str, coerced: list[str]) -> Yaml:
    """Return ``tree`` with mixed integer/double arrays made all doubles.

    Raises:
        ConfigurationError: an array mixes kinds (numbers and strings, say), which no
            parameter type holds (rcl would refuse it with a message about doubles).
    """
    if isinstance(tree, dict):
        return {k: _doubles(v, f'{prefix}{k}.', coerced) for k, v in tree.items()}
    if isinstance(tree, list):
        kinds = sorted({_kind(v) for v in tree})
        if len(kinds) > 1:
            name = prefix.rstrip('.').split('ros__parameters.', 1)[-1]
            raise ConfigurationError(
                f"parameter '{name}': the array {tree!r} mixes {' and '.join(kinds)} entries; "
                'a parameter array holds one type (all numbers, all booleans or all strings)')
        numbers = [v for v in tree if isinstance(v, (int, float)) and not isinstance(v, bool)]
        if len(numbers) == len(tree) and any(isinstance(v, float) for v in tree) and \
                any(isinstance(v, int) for v in tree):
            coerced.append(prefix.rstrip('.'))
            return [float(v) for v in tree]
    return tree


def read(path: str) -> tuple[ParamsFile, Optional[dict[str, Yaml]]]:
    """Read one params file.

    Returns:
        (ParamsFile, the document with doubles only, or None if nothing changed).

    Raises:
        ConfigurationError: unreadable, not YAML, or not a mapping of node names.
    """
    try:
        with open(path, encoding='utf-8') as stream:
            document = yaml.safe_load(stream)
    except OSError as err:
        raise ConfigurationError(f'params file {path}: {err.strerror}') from err
    except yaml.YAMLError as err:
        mark = getattr(err, 'problem_mark', None)
        where = f' (line {mark.line + 1}, column {mark.column + 1})' if mark else ''
        problem = getattr(err, 'problem', None) or str(err).splitlines()[0]
        raise ConfigurationError(f'params file {path} is not valid YAML{where}: {problem}') \
            from err
    if not isinstance(document, dict):
        raise ConfigurationError(f'params file {path}: expected a mapping of node names '
                                 'to ros__parameters (e.g. /**/dynamics_node:)')
    coerced: list[str] = []
    try:
        fixed = _doubles(document, '', coerced)
        found = sections(fixed)
    except ConfigurationError as err:
        raise ConfigurationError(f'params file {path}: {err}') from None
    return ParamsFile(path, [key for key, _ in found], coerced, found), \
        (fixed if coerced else None)


def sections(document: Mapping[str, Yaml]) -> list[Section]:
    """Return the node sections of a params-file document: [(node key, ros__parameters)].

    A node key is the path of mappings down to ``ros__parameters`` joined by '/' (rcl
    accepts ``left: {dynamics_node: {ros__parameters: ...}}`` as ``left/dynamics_node``).

    Raises:
        ConfigurationError: a section without a ``ros__parameters:`` mapping.
    """
    found: list[Section] = []

    def walk(tree: Mapping[str, Yaml], path: str) -> None:
        for key, value in tree.items():
            name = f'{path}/{key}' if path else str(key)
            if key == PARAMETERS_KEY:
                if not path:
                    raise ConfigurationError(f'{PARAMETERS_KEY}: at the top level; put it under '
                                             'a node name (e.g. /**/dynamics_node:)')
                if value is not None and not isinstance(value, dict):
                    raise ConfigurationError(f"section '{path}': {PARAMETERS_KEY} must be a "
                                             'mapping of parameter names to values')
                found.append((path, value or {}))
            elif isinstance(value, dict) and value:
                walk(value, name)
            else:
                section = path or name
                found_here = f" ('{key}' is directly under it)" if path else ''
                raise ConfigurationError(
                    f"section '{section}' has no {PARAMETERS_KEY}: mapping{found_here}; put "
                    f'the parameters under {section}: {PARAMETERS_KEY}:')
    walk(document, '')
    return found


def flatten(tree: Mapping[str, Yaml], prefix: str = '') -> dict[str, Yaml]:
    """Return ros__parameters as {dotted name: value}: nested and dotted keys alike."""
    flat: dict[str, Yaml] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            flat.update(flatten(value, f'{name}.'))
        else:
            flat[name] = value
    return flat


def node_values(files: Iterable[ParamsFile], fqn: str) -> dict[str, Yaml]:
    """Return the parameters that apply to the node ``fqn``, merged as rcl merges them.

    Every section whose key matches ``fqn`` applies, in the order of the files and of
    the sections in each file; a later value of a parameter replaces an earlier one.

    Args:
        files: :class:`ParamsFile` objects (from :func:`read`), in command-line order.
        fqn: The node's fully qualified name, e.g. ``/left/dynamics_node``.

    Returns:
        {dotted parameter name: value}.
    """
    values: dict[str, Yaml] = {}
    for info in files:
        for key, parameters in info.sections:
            if key_matches(key, fqn):
                values.update(flatten(parameters))
    return values


def _override(rule: str) -> str:
    """Check one ``-p name:=value`` rule as rcl will parse it; return it for rcl.

    Raises:
        ConfigurationError: the value is not valid YAML (a URDF given with -p is not).
    """
    name, sep, text = rule.partition(':=')
    if not sep:
        return rule
    hint = (' Give robot_description in a params file (a YAML block scalar) or use '
            'urdf_path.' if name == 'robot_description' else '')
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as err:
        problem = getattr(err, 'problem', None) or 'not valid YAML'
        raise ConfigurationError(f'-p {name}: the value is not valid YAML ({problem}), as '
                                 f'a -p value must be.{hint}') from err
    if isinstance(value, dict):
        raise ConfigurationError(f'-p {name}: the value is not valid YAML for a parameter '
                                 f"(it reads as a mapping: ': ' in the text), as a -p value "
                                 f'must be.{hint}')
    coerced: list[str] = []
    fixed = _doubles(value, name, coerced)
    return f'{name}:={yaml.safe_dump(fixed, default_flow_style=True).strip()}' \
        if coerced else rule


def prepare(argv: Sequence[str],
            directory: Optional[str] = None) -> tuple[list[str], list[ParamsFile]]:
    """Read every --params-file and -p of ``argv``; return (argv for rcl, [ParamsFile]).

    A file whose arrays mix integers and doubles is replaced, in the returned argv, by
    a copy in ``directory`` (default: a new temporary directory) with doubles only; a
    ``-p`` value likewise. A ``-p`` value that is not YAML is refused here.

    Raises:
        ConfigurationError: a file or a -p value rcl would refuse with a traceback.
    """
    argv = list(argv)
    files: list[ParamsFile] = []
    for i, arg in enumerate(argv[:-1]):
        if arg in ('-p', '--param'):
            argv[i + 1] = _override(argv[i + 1])
            continue
        if arg != PARAMS_FILE:
            continue
        info, fixed = read(argv[i + 1])
        files.append(info)
        if fixed is not None:
            directory = directory or tempfile.mkdtemp(prefix='dynamics_node_')
            copy = os.path.join(directory, f'{len(files)}_{os.path.basename(info.path)}')
            with open(copy, 'w', encoding='utf-8') as stream:
                yaml.safe_dump(fixed, stream)
            argv[i + 1] = copy
    return argv, files


def key_matches(key: str, fqn: str) -> bool:
    """Say whether a params-file key applies to the node ``fqn`` (rcl's rules).

    A key is a fully qualified node name (a leading '/' is implied) whose tokens may be
    ``*`` (one token) or ``**`` (any number of tokens).
    """
    pattern = [t for t in key.strip('/').split('/') if t]
    name = [t for t in fqn.strip('/').split('/') if t]

    def match(p: list[str], n: list[str]) -> bool:
        if not p:
            return not n
        if p[0] == '**':
            return any(match(p[1:], n[i:]) for i in range(len(n) + 1))
        return bool(n) and (p[0] == '*' or p[0] == n[0]) and match(p[1:], n[1:])
    return match(pattern, name)


def unmatched_files(files: Iterable[ParamsFile], fqn: str) -> list[ParamsFile]:
    """Return the files none of whose keys applies to the node ``fqn``."""
    return [f for f in files if not any(key_matches(k, fqn) for k in f.keys)]


def namespace_of(argv: Sequence[str]) -> str:
    """Return the namespace a command line's ``-r __ns:=NS`` gives its node ('/' if none)."""
    argv = list(argv)
    namespace = '/'
    for i, arg in enumerate(argv[:-1]):
        if arg in ('-r', '--remap') and argv[i + 1].startswith('__ns:='):
            namespace = '/' + argv[i + 1][len('__ns:='):].strip('/')
    return namespace


def node_fqn(namespace: str, name: str) -> str:
    """Return the fully qualified name of node ``name`` (relative or absolute) in ``namespace``."""
    if name.startswith('/'):
        return '/' + name.strip('/')
    return f"{namespace.rstrip('/')}/{name.strip('/')}"
