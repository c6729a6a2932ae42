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

"""A dynamics_node configuration read from params files, without ROS.

The node gets its parameters from rcl. Everything else that must serve the same model
as a node started with ``--params-file F`` (the demo source and its plant, the
launcher, dynamics_identify, dynamics_excitation, dynamics_trajectory) reads F with
:func:`load_config`: every section of the files that applies to the node's name, merged
in file order as rcl merges them, nested and dotted keys alike, YAML integers of double
parameters read as doubles, validated against the schema as the node validates them;
then the model the node would serve, with its gravity, payload and friction
(:func:`apply_parameters`, which the node's :class:`ServedModel` calls too).
"""

import dataclasses
from typing import Mapping
from typing import Optional
from typing import Sequence

import numpy as np

from manip_dynamics.core.errors import ConfigurationError
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.node import params_files
from manip_dynamics.node import validators
from manip_dynamics.node.model_source import load_from_parameters
from manip_dynamics.node.model_source import LOCKED_PREFIX
from manip_dynamics.node.model_source import model_options
from manip_dynamics.node.model_source import SOURCE_PARAMETERS
from manip_dynamics.node.params_files import ParamsFile
from manip_dynamics.node.schema import Schema
from manip_dynamics.node.schema import Snapshot
from manip_dynamics.node.schema import Value

#: The node's name when it runs without a namespace.
DEFAULT_FQN = '/dynamics_node'
#: Parameters rclpy declares itself (accepted in a file, not the schema's).
ROS_PARAMETERS = ('use_sim_time', 'start_type_description_service')


def apply_parameters(model: DynamicsModel, params: Snapshot) -> Friction:
    """Set a parameter snapshot's gravity and payload on ``model``; return its Friction.

    Args:
        model: The model (changed in place).
        params: A snapshot of :meth:`~manip_dynamics.node.schema.Schema.snapshot`.

    Raises:
        DynamicsError: a value the model refuses.
    """
    n = model.n
    model.gravity = params.gravity
    payload = params.payload
    model.set_payload(payload.mass, payload.com, payload.inertia)
    friction = params.friction
    return Friction(friction.viscous or np.zeros(n), friction.coulomb or np.zeros(n),
                    friction.sign_epsilon, names=model.joint_names)


@dataclasses.dataclass
class Config:
    """What a dynamics_node started with some params files would serve.

    Attributes:
        files: The :class:`~manip_dynamics.node.params_files.ParamsFile` objects read.
        fqn: The node name the sections were matched against.
        values: The given parameter values, merged ({dotted name: value}).
        unknown: Given names that are not dynamics_node parameters.
        params: The typed snapshot (defaults for what was not given).
        model: The model, with the snapshot's gravity and payload set.
        friction: The snapshot's friction.
    """

    files: list[ParamsFile]
    fqn: str
    values: dict[str, Value]
    unknown: list[str]
    params: Snapshot
    model: DynamicsModel
    friction: Friction


def _normalised(schema: Schema,
                values: Mapping[str, Value]) -> tuple[dict[str, Value], list[str]]:
    """Return (values as the node takes them, unknown names)."""
    given: dict[str, Value] = {}
    unknown: list[str] = []
    for name, value in values.items():
        spec = schema.spec(name)
        if spec is None:
            if name not in ROS_PARAMETERS and not name.startswith('qos_overrides.'):
                unknown.append(name)
            continue
        if spec.is_array and value is None:
            value = []
        if spec.is_array and not isinstance(value, (list, tuple)):
            raise ConfigurationError(f"parameter '{name}': expected a {spec.type}, got "
                                     f'{value!r}')
        if spec.is_array and len(value) == 0 and validators.is_model_derived(spec):
            continue  # an empty list means the model's default, as in the node
        try:
            given[name] = spec.typed(value)
        except (TypeError, ValueError) as err:
            raise ConfigurationError(f"parameter '{name}': expected a {spec.type}, got "
                                     f'{value!r}') from err
    return given, unknown


def load_config(paths: Sequence[str], fqn: str = DEFAULT_FQN,
                overrides: Optional[Mapping[str, Value]] = None,
                schema: Optional[Schema] = None) -> Config:
    """Read params files as dynamics_node ``fqn`` would and load the model they name.

    Args:
        paths: The --params-file paths, in command-line order.
        fqn: The node's fully qualified name (its namespace decides which sections apply).
        overrides: Values that win over the files' ({dotted name: value}, like ``-p``).
        schema: The parameter schema (default: the package's).

    Raises:
        ConfigurationError: a file that cannot be read or applies to nothing here, a
            value the node would refuse, a model that cannot be loaded, or a
            configuration that waits for the robot_description topic (an offline tool
            needs the URDF itself).
    """
    schema = schema or Schema()
    files = [params_files.read(path)[0] for path in paths]
    for info in params_files.unmatched_files(files, fqn):
        raise ConfigurationError(
            f'params file {info.path}: none of its sections {info.keys} applies to {fqn}; '
            'key it /**/dynamics_node: (any namespace)')
    merged = params_files.node_values(files, fqn)
    merged.update(overrides or {})
    given, unknown = _normalised(schema, merged)
    sources = {name: given.get(name, schema.require(name).default)
               for name in SOURCE_PARAMETERS}
    locked = {name: value for name, value in given.items() if name.startswith(LOCKED_PREFIX)}
    model = load_from_parameters(sources, model_options(given.get, locked))
    if model is None:
        raise ConfigurationError('the configuration waits for the robot_description topic '
                                 '(use_robot_description_topic); give robot_model, urdf_path '
                                 'or robot_description')
    candidate = {spec.name: validators.resolve_default(spec, model) for spec in schema.specs
                 if not spec.is_pattern}
    candidate.update(given)
    context = validators.Context(tuple(model.joint_names), candidate)
    for name, value in given.items():
        schema.check(name, value, context)
    params = schema.snapshot(candidate)
    friction = apply_parameters(model, params)
    return Config(files, fqn, dict(merged), unknown, params, model, friction)
