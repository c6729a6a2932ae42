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

"""The parameter schema of dynamics_node, read from dynamics_node_parameters.yaml.

Free of ROS: :class:`Schema` turns the YAML table (generate_parameter_library's format
plus a ``unit`` key) into one :class:`ParameterSpec` per parameter, runs the validators
(the library's built-in ones here, ``manip_dynamics::*`` ones from
:mod:`manip_dynamics.node.validators`), and builds the typed, frozen snapshot the node
reads (:meth:`Schema.snapshot`). :mod:`manip_dynamics.node.parameter_docs` renders it
for doc/parameters.md and in the library's own syntax.
"""

import dataclasses
from importlib import resources
import math
import types
from typing import Any
from typing import Callable
from typing import Iterator
from typing import Mapping
from typing import Optional
from typing import Sequence

import yaml

from manip_dynamics.core.errors import ConfigurationError
from manip_dynamics.node import validators as custom

SCHEMA_FILE = 'dynamics_node_parameters.yaml'

NODE_KEY = 'dynamics_node'
CUSTOM_PREFIX = 'manip_dynamics::'
#: generate_parameter_library's types, with the Python type of a value.
TYPES = {'string': str, 'bool': bool, 'double': float, 'int': int,
         'string_array': tuple, 'double_array': tuple, 'bool_array': tuple, 'int_array': tuple}
#: Keys a parameter may have: the library's, plus our ``unit``.
KEYS = {'type', 'default_value', 'description', 'read_only', 'validation', 'unit'}

#: A parameter value as a params file, ``-p`` or rclpy gives it, or as
#: :meth:`ParameterSpec.typed` stores it: str, bool, int, float, or a list or tuple of
#: them for an array. Which one is the parameter's spec ``type``, known at run time only.
Value = Any
#: A parameter snapshot (:meth:`Schema.snapshot`): frozen dataclasses built from the
#: schema at run time, one attribute per parameter (groups nested: ``params.contact.
#: release_ratio``), so the checker cannot know its fields.
Snapshot = Any


@dataclasses.dataclass(frozen=True)
class ParameterSpec:
    """One parameter of the schema.

    Attributes:
        name: Dotted name, e.g. ``friction.viscous``; a ``<joint>`` segment matches any
            joint name.
        type: generate_parameter_library type (``double``, ``string_array``, ...).
        default: Default value (tuples for arrays), or None when it has none.
        description: What ``ros2 param describe`` shows (without the unit).
        read_only: Fixed at start-up.
        unit: Physical unit ('' for none).
        validation: ((validator name, args), ...) in the file's order.
    """

    name: str
    type: str
    default: Value
    description: str
    read_only: bool
    unit: str
    validation: tuple

    @property
    def is_pattern(self) -> bool:
        """True for a name with a ``<...>`` wildcard segment."""
        return '<' in self.name

    @property
    def prefix(self) -> str:
        """The part of a pattern name before its wildcard segment."""
        return self.name.split('<', 1)[0]

    @property
    def is_double(self) -> bool:
        """True for double and double_array: YAML integers are coerced to doubles."""
        return self.type in ('double', 'double_array')

    @property
    def is_array(self) -> bool:
        """True for the *_array types."""
        return self.type.endswith('_array')

    def validator(self, name: str) -> Optional[tuple[Any, ...]]:
        """Return the arguments of validator ``name``, or None when it is not used."""
        for key, args in self.validation:
            if key == name:
                return args
        return None

    def typed(self, value: Value) -> Value:
        """Return ``value`` as the snapshot stores it (tuples for arrays, floats)."""
        if value is None:
            return None
        if self.is_array:
            item = float if self.type == 'double_array' else None
            return tuple(item(v) if item else v for v in value)
        return float(value) if self.type == 'double' else value


def _parse(tree: Mapping[str, Any], prefix: str = '') -> Iterator[ParameterSpec]:
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if not isinstance(value, dict):
            raise ConfigurationError(f'schema: {name}: expected a mapping')
        if 'type' in value and not isinstance(value['type'], dict):
            unknown = set(value) - KEYS
            if unknown:
                raise ConfigurationError(f'schema: {name}: unknown keys {sorted(unknown)}')
            if value['type'] not in TYPES:
                raise ConfigurationError(f"schema: {name}: unknown type {value['type']!r}")
            validation = tuple((str(k), tuple(v or ())) for k, v in
                               (value.get('validation') or {}).items())
            spec = ParameterSpec(
                name=name, type=value['type'], default=None,
                description=' '.join(str(value.get('description', '')).split()),
                read_only=bool(value.get('read_only', False)),
                unit=str(value.get('unit', '')), validation=validation)
            yield dataclasses.replace(spec, default=spec.typed(value.get('default_value')))
        else:
            yield from _parse(value, f'{name}.')


class Schema:
    """Every parameter of dynamics_node, in the file's order.

    Args:
        path: The schema YAML (default: the package's dynamics_node_parameters.yaml).
    """

    def __init__(self, path: Optional[str] = None) -> None:
        if path is None:
            text = resources.files(__package__).joinpath(SCHEMA_FILE).read_text('utf-8')
        else:
            with open(path, encoding='utf-8') as stream:
                text = stream.read()
        document = yaml.safe_load(text)
        self.specs = tuple(_parse(document[NODE_KEY]))
        self._by_name = {s.name: s for s in self.specs if not s.is_pattern}
        self._patterns = tuple(s for s in self.specs if s.is_pattern)
        for spec in self.specs:
            for key, _ in spec.validation:
                if key.startswith(CUSTOM_PREFIX) and \
                        key[len(CUSTOM_PREFIX):] not in custom.VALIDATORS:
                    raise ConfigurationError(f'schema: {spec.name}: unknown validator {key}')
                if not key.startswith(CUSTOM_PREFIX) and key not in BUILT_IN:
                    raise ConfigurationError(f'schema: {spec.name}: unknown validator {key}')
        self.snapshot_type = _snapshot_type(self.specs)

    def spec(self, name: str) -> Optional[ParameterSpec]:
        """Return the spec of a parameter name (patterns included), or None."""
        spec = self._by_name.get(name)
        if spec is None:
            for pattern in self._patterns:
                if name.startswith(pattern.prefix) and len(name) > len(pattern.prefix):
                    return pattern
        return spec

    def require(self, name: str) -> ParameterSpec:
        """Return the spec of a parameter name that must be in the schema.

        Raises:
            ConfigurationError: no parameter (or pattern) of the schema has that name.
        """
        spec = self.spec(name)
        if spec is None:
            raise ConfigurationError(f"unknown parameter '{name}'")
        return spec

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the parameters that are not patterns, in the file's order."""
        return tuple(self._by_name)

    @property
    def runtime_names(self) -> tuple[str, ...]:
        """Names of the parameters that may change at runtime."""
        return tuple(n for n, s in self._by_name.items() if not s.read_only)

    def check(self, name: str, value: Value, context: custom.Context) -> None:
        """Raise ConfigurationError if ``value`` is not valid for parameter ``name``.

        Args:
            name: The parameter name.
            value: Its candidate value (the snapshot's type or a list).
            context: A :class:`~manip_dynamics.node.validators.Context`; group
                validators (payload) read the other candidate values from it.
        """
        spec = self.spec(name)
        if spec is None:
            raise ConfigurationError(f"unknown parameter '{name}'")
        if value is None:
            return
        try:
            value = spec.typed(value)
        except (TypeError, ValueError) as err:
            raise ConfigurationError(f'{name}: expected a {spec.type}; got {value!r}') from err
        for key, args in spec.validation:
            if key.startswith(CUSTOM_PREFIX):
                error = custom.VALIDATORS[key[len(CUSTOM_PREFIX):]].check(
                    name, value, context, *args)
            else:
                error = BUILT_IN[key](spec, name, value, context, *args)
            if error:
                got = '' if 'got' in error else f'; got {_show(value)}'
                sep = '' if error.startswith('[') else ': '
                raise ConfigurationError(f'{name}{sep}{error}{got}')

    def snapshot(self, values: Mapping[str, Value]) -> Snapshot:
        """Return the frozen, typed snapshot of a complete set of parameter values.

        Args:
            values: Mapping parameter name -> value (missing or None: not set).
        """
        return _build(self.snapshot_type, self.specs, values)


def _show(value: Value) -> str:
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(repr(v) for v in value) + ']'
    return repr(value)


# -- generate_parameter_library's built-in validators -------------------------------------

def _finite_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and \
        math.isfinite(value)


def _unit(spec: ParameterSpec) -> str:
    return f' [{spec.unit}]' if spec.unit else ''


def _bounds(spec: ParameterSpec, name: str, value: Value, context: custom.Context,
            lower: float, upper: float) -> Optional[str]:
    if not (_finite_number(value) and lower <= value <= upper):
        return f'must be in [{lower}, {upper}]{_unit(spec)}'
    return None


def _gt_eq(spec: ParameterSpec, name: str, value: Value, context: custom.Context,
           lower: float) -> Optional[str]:
    if not (_finite_number(value) and value >= lower):
        return f'must be finite and >= {lower}{_unit(spec)}'
    return None


def _gt(spec: ParameterSpec, name: str, value: Value, context: custom.Context,
        lower: float) -> Optional[str]:
    if not (_finite_number(value) and value > lower):
        return f'must be finite and > {lower}{_unit(spec)}'
    return None


def _one_of(spec: ParameterSpec, name: str, value: Value, context: custom.Context,
            choices: Sequence[Value]) -> Optional[str]:
    if value not in choices:
        return 'must be one of ' + ', '.join(str(c) for c in choices)
    return None


def _fixed_size(spec: ParameterSpec, name: str, value: Value, context: custom.Context,
                size: int) -> Optional[str]:
    if len(value) != size:
        return f'expected length {size}, got {len(value)}'
    return None


def _unique(spec: ParameterSpec, name: str, value: Value,
            context: custom.Context) -> Optional[str]:
    repeated = sorted({v for v in value if list(value).count(v) > 1})
    if repeated:
        return f'names must be unique ({repeated} repeat)'
    return None


def _subset_of(spec: ParameterSpec, name: str, value: Value, context: custom.Context,
               choices: Sequence[Value]) -> Optional[str]:
    unknown = [v for v in value if v not in choices]
    if unknown:
        return f'unknown entries {unknown}; each must be one of ' + \
            ', '.join(str(c) for c in choices)
    return None


def _not_empty(spec: ParameterSpec, name: str, value: Value,
               context: custom.Context) -> Optional[str]:
    return 'must not be empty' if len(value) == 0 else None


def _element_bounds(spec: ParameterSpec, name: str, value: Value, context: custom.Context,
                    lower: float = -math.inf, upper: float = math.inf) -> Optional[str]:
    joints = context.joints if spec.validator(CUSTOM_PREFIX + 'per_joint') is not None \
        else None
    for i, v in enumerate(value):
        if not (_finite_number(v) and lower <= v <= upper):
            which = f' ({joints[i]})' if joints and i < len(joints) else ''
            if upper == math.inf:
                return f'[{i}]{which}: must be finite and >= {lower}{_unit(spec)}'
            return f'[{i}]{which}: must be in [{lower}, {upper}]{_unit(spec)}'
    return None


def _lower_element_bounds(spec: ParameterSpec, name: str, value: Value,
                          context: custom.Context, lower: float) -> Optional[str]:
    return _element_bounds(spec, name, value, context, lower, math.inf)


#: The built-in validators the schema uses: name -> f(spec, name, value, context, *args).
BUILT_IN: dict[str, Callable[..., Optional[str]]] = {
    'bounds<>': _bounds, 'gt_eq<>': _gt_eq, 'gt<>': _gt, 'one_of<>': _one_of,
    'fixed_size<>': _fixed_size, 'unique<>': _unique, 'subset_of<>': _subset_of,
    'not_empty<>': _not_empty,
    'element_bounds<>': _element_bounds,
    'lower_element_bounds<>': _lower_element_bounds}


# -- the snapshot -------------------------------------------------------------------------

def _snapshot_type(specs: Sequence[ParameterSpec]) -> type:
    """Build the frozen dataclasses of the snapshot: one per group, typed from the schema."""
    tree: dict[str, Any] = {}
    for spec in specs:
        parts = spec.prefix.rstrip('.').split('.') if spec.is_pattern else spec.name.split('.')
        node = tree
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = spec

    def make(name: str, node: Mapping[str, Any]) -> type:
        fields: list[tuple[str, type]] = []
        for key, value in node.items():
            if isinstance(value, dict):
                fields.append((key, make(key, value)))
            elif value.is_pattern:
                fields.append((key, types.MappingProxyType))  # joint name -> value
            else:
                fields.append((key, TYPES[value.type]))
        title = ''.join(p.capitalize() for p in name.split('_'))
        return dataclasses.make_dataclass(title, fields, frozen=True, slots=True)
    return make('params', tree)


def _build(cls: type, specs: Sequence[ParameterSpec], values: Mapping[str, Value]) -> Snapshot:
    kwargs: dict[str, Any] = {}
    for spec in specs:
        if spec.is_pattern:
            path = spec.prefix.rstrip('.').split('.')
            mapping = {n[len(spec.prefix):]: spec.typed(v) for n, v in values.items()
                       if n.startswith(spec.prefix) and v is not None}
            _assign(kwargs, path, types.MappingProxyType(mapping))
        else:
            _assign(kwargs, spec.name.split('.'), spec.typed(values.get(spec.name)))
    return _instantiate(cls, kwargs)


def _assign(kwargs: dict[str, Any], path: Sequence[str], value: Value) -> None:
    node = kwargs
    for part in path[:-1]:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    node[path[-1]] = value


def _instantiate(cls: type, kwargs: Mapping[str, Any]) -> Snapshot:
    args: dict[str, Any] = {}
    for field in dataclasses.fields(cls):
        value = kwargs.get(field.name)
        if isinstance(field.type, type) and dataclasses.is_dataclass(field.type):
            value = _instantiate(field.type, value if isinstance(value, dict) else {})
        args[field.name] = value
    return cls(**args)
