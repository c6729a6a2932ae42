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

"""dynamics_node's parameters in rclpy, all from the schema (manip_dynamics.node.schema).

:class:`ParameterManager` declares every parameter with its descriptor (description
with the unit, read-only flag, floating-point range from ``bounds<>``, the allowed
values as additional constraints), reads YAML integers of double parameters as doubles at
start-up, validates the start-up values together once the model is known, and validates
each runtime request as a whole. Two parameter callbacks, one job each: on-set validates
a request, post-set builds the new frozen, typed snapshot and hands it to the node.
What rclpy offers no public API for is in :mod:`manip_dynamics.node.rclpy_adapter`.
"""

from typing import Callable
from typing import Iterable
from typing import Optional

from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from manip_dynamics.core.errors import ConfigurationError
from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.node import validators
from manip_dynamics.node.parameter_docs import allowed_text
from manip_dynamics.node.rclpy_adapter import parameter_overrides
from manip_dynamics.node.rclpy_adapter import same_value
from manip_dynamics.node.rclpy_adapter import set_read_only
from manip_dynamics.node.schema import ParameterSpec
from manip_dynamics.node.schema import Schema
from manip_dynamics.node.schema import Snapshot
from manip_dynamics.node.schema import Value

#: rclpy's parameter type of each schema type.
PARAMETER_TYPES = {
    'string': Parameter.Type.STRING, 'bool': Parameter.Type.BOOL,
    'double': Parameter.Type.DOUBLE, 'int': Parameter.Type.INTEGER,
    'string_array': Parameter.Type.STRING_ARRAY, 'double_array': Parameter.Type.DOUBLE_ARRAY,
    'bool_array': Parameter.Type.BOOL_ARRAY, 'int_array': Parameter.Type.INTEGER_ARRAY}


def coerced(spec: Optional[ParameterSpec], param: Parameter) -> Parameter:
    """Return ``param`` with a YAML integer (array) turned into the double (array) it means."""
    if spec is None or not spec.is_double:
        return param
    if spec.type == 'double' and param.type_ == Parameter.Type.INTEGER:
        return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
    if spec.type == 'double_array' and param.type_ == Parameter.Type.INTEGER_ARRAY:
        return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY,
                         [float(v) for v in param.value])
    return param


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """Return the ParameterDescriptor of a schema spec."""
    unit = f' [{spec.unit}]' if spec.unit else ''
    result = ParameterDescriptor(description=spec.description + unit,
                                 read_only=spec.read_only,
                                 additional_constraints=allowed_text(spec))
    bounds = spec.validator('bounds<>')
    if bounds and spec.type == 'double':
        result.floating_point_range = [FloatingPointRange(
            from_value=float(bounds[0]), to_value=float(bounds[1]), step=0.0)]
    return result


class ParameterManager:
    """Declares dynamics_node's parameters and hands the node a snapshot per change.

    Args:
        node: The rclpy node.
        on_change: Called as ``on_change(snapshot, names)`` after every accepted runtime
            change, between two callbacks of the node.
        schema: The :class:`~manip_dynamics.node.schema.Schema` (default: the package's).
    """

    def __init__(self, node: Node, on_change: Callable[[Snapshot, list[str]], None],
                 schema: Optional[Schema] = None) -> None:
        self.schema = schema or Schema()
        self._node = node
        self._on_change = on_change
        self._values: dict[str, Value] = {}
        self._joints: Optional[tuple[str, ...]] = None
        self._model: Optional[DynamicsModel] = None
        self._declaring = True
        self._adopting = False
        self.snapshot: Snapshot = None
        overrides = parameter_overrides(node)  # rclpy's start-up values, before declaration
        for name, param in list(overrides.items()):
            spec = self.schema.spec(name)
            if spec is not None and spec.is_array and param.type_ == Parameter.Type.NOT_SET:
                # rcl gives an empty YAML list (`joints: []`) no type
                if validators.is_model_derived(spec):
                    del overrides[name]  # empty means the model's default
                else:
                    overrides[name] = Parameter(name, PARAMETER_TYPES[spec.type], [])
            else:
                overrides[name] = coerced(spec, param)
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._publish)

    # -- start-up -------------------------------------------------------------------------

    def override(self, name: str) -> Value:
        """Return the start-up value of a parameter (params file or -p), or None.

        Raises:
            ConfigurationError: the value has the wrong type.
        """
        param = parameter_overrides(self._node).get(name)
        if param is None:
            return None
        spec = self.schema.require(name)
        expected = PARAMETER_TYPES[spec.type]
        if param.type_ != expected:
            raise ConfigurationError(
                f"parameter '{name}': expected type {expected.name}, got {param.type_.name} "
                f'({param.value!r})')
        return param.value

    def overrides_matching(self, prefix: str) -> dict[str, Value]:
        """Return {name: value} of the start-up values whose name starts with ``prefix``."""
        return {name: self.override(name) for name in parameter_overrides(self._node)
                if name.startswith(prefix)}

    def check_start_up(self, model: Optional[DynamicsModel]) -> None:
        """Validate every start-up value of the schema's parameters together.

        Args:
            model: The loaded model (None while waiting for the robot_description topic).

        Raises:
            ConfigurationError: naming the first invalid parameter.
        """
        self._joints = tuple(model.joint_names) if model is not None else None
        self._model = model
        given: dict[str, Value] = {}
        for name in parameter_overrides(self._node):
            if self.schema.spec(name) is not None:
                given[name] = self.override(name)
        candidate = {spec.name: self._default(spec, model) for spec in self.schema.specs
                     if not spec.is_pattern}
        candidate.update(given)
        context = validators.Context(self._joints, candidate)
        for name, value in given.items():
            self.schema.check(name, value, context)

    def declare(self, names: Iterable[str], model: Optional[DynamicsModel]) -> None:
        """Declare parameters (schema names; a pattern declares its start-up names).

        Model-derived defaults (an empty default the schema resolves from the model)
        take the model's value; without a model they are declared without a value.
        """
        for name in names:
            spec = self.schema.require(name)
            if spec.is_pattern:
                for given in self.overrides_matching(spec.prefix):
                    self._declare(given, PARAMETER_TYPES[spec.type], spec)
                continue
            default = self._default(spec, model)
            if default is None:
                default = PARAMETER_TYPES[spec.type]
            elif spec.is_array:
                default = list(default)
            self._declare(name, default, spec)

    def finish(self) -> Snapshot:
        """End the start-up: build the first snapshot; runtime requests are validated."""
        self._declaring = False
        self.snapshot = self.schema.snapshot(self._values)
        return self.snapshot

    def adopt(self, model: DynamicsModel, values: dict[str, Value]) -> list[str]:
        """Make a model loaded from the robot_description topic current for the parameters.

        The read-only model parameters take the values the model uses (in topic mode they
        had none before the first model); a runtime per-joint parameter sized for another
        robot is reset to zeros. The snapshot is rebuilt without calling ``on_change``
        (the caller configures the new model with it).

        Args:
            model: The new DynamicsModel.
            values: {name: value} of the read-only model parameters
                (:meth:`ServedModel.parameter_values`).

        Returns:
            The names of the per-joint parameters reset to zeros because they did not fit.

        Raises:
            ConfigurationError: the parameters could not be updated.
        """
        self._joints = tuple(model.joint_names)
        self._model = model
        n = model.n
        updates = dict(values)
        reset: list[str] = []
        for spec in self.schema.specs:
            if spec.read_only or 'per_joint' not in validators.custom_names(spec):
                continue
            current = self._values.get(spec.name)
            if current is None or len(current) != n:
                updates[spec.name] = [0.0] * n
                if current is not None and any(current):
                    reset.append(spec.name)
        params = [Parameter(name, PARAMETER_TYPES[self.schema.require(name).type], value)
                  for name, value in updates.items()
                  if not same_value(value, self._values.get(name))]
        if params:
            self._adopting = True
            try:
                result = set_read_only(self._node, params)
            finally:
                self._adopting = False
            if not result.successful:
                raise ConfigurationError(f'parameters of the new model: {result.reason}')
        self.snapshot = self.schema.snapshot(self._values)
        return reset

    def is_model_value(self, name: str, value: Value) -> bool:
        """Say whether an undeclared locked joint position is what the model already has.

        ``ros2 param load`` of a config into a node started without it sends such values.
        """
        spec = self.schema.spec(name)
        model = self._model
        if spec is None or not spec.is_pattern or not spec.read_only or model is None:
            return False
        locked = model.locked_joint_positions.get(name[len(spec.prefix):])
        return locked is not None and isinstance(value, float) and locked == value

    def _default(self, spec: ParameterSpec, model: Optional[DynamicsModel]) -> Value:
        if model is not None:
            return validators.resolve_default(spec, model)
        if validators.is_model_derived(spec):
            return None  # the model decides; no value until it is loaded
        return spec.default

    def _declare(self, name: str, default: Value, spec: ParameterSpec) -> None:
        value = self._node.declare_parameter(name, default, descriptor(spec)).value
        self._values[name] = value

    # -- runtime --------------------------------------------------------------------------

    def _validate(self, parameters: list[Parameter]) -> SetParametersResult:
        result = SetParametersResult(successful=True)
        if self._declaring:
            return result  # start-up values were validated together by check_start_up
        mine = [p for p in parameters if self.schema.spec(p.name) is not None]
        if not mine:
            return result
        candidate = dict(self._values)
        candidate.update((p.name, p.value) for p in mine)
        context = validators.Context(self._joints, candidate)
        try:
            for p in mine:
                self.schema.check(p.name, p.value, context)
        except ConfigurationError as err:
            result.successful = False
            result.reason = str(err)
        return result

    def _publish(self, parameters: list[Parameter]) -> None:
        changed = [p.name for p in parameters if self.schema.spec(p.name) is not None]
        for p in parameters:
            if p.name in changed:
                self._values[p.name] = p.value
        if self._declaring or self._adopting or not changed:
            return
        self.snapshot = self.schema.snapshot(self._values)
        self._on_change(self.snapshot, changed)
