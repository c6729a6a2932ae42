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

"""The schema's custom validators, ``manip_dynamics::<name>``, free of ROS.

Checks that generate_parameter_library's built-in validators cannot express, because
they depend on the loaded model (the number of joints, their names, its frames) or on
several parameters at once (a payload's mass, CoM and inertia). Each one is a
:class:`Validator`: the check, the text the parameter table's "allowed" column shows, and what an
empty default stands for (resolved from the model when the parameter is declared).
Where the core already checks a value (the model loader checks joint and frame names),
the validator documents it and leaves the check to the core: one home for each check.
"""

import math
from typing import Callable
from typing import NamedTuple
from typing import Optional
from typing import TYPE_CHECKING

from manip_dynamics.core.errors import ConfigurationError
from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.core.payload import payload_inertia

if TYPE_CHECKING:
    from manip_dynamics.node.schema import ParameterSpec
    from manip_dynamics.node.schema import Value


class Context(NamedTuple):
    """What a validator may look at besides the value.

    Attributes:
        joints: The loaded model's joint names (None while no model is loaded).
        values: Every candidate parameter value of the request, by name.
    """

    joints: Optional[tuple[str, ...]]
    values: dict[str, 'Value']


class Validator(NamedTuple):
    """A custom validator.

    Attributes:
        check: f(name, value, context) -> an error text, or None when valid.
        doc: What the parameter table's "allowed" column says.
        default: What an empty default value stands for ('' if nothing).
        resolve: f(model) -> the value an empty default resolves to once the model is
            loaded, or None to keep the empty default.
    """

    check: Callable[[str, 'Value', Context], Optional[str]]
    doc: str
    default: str = ''
    resolve: Optional[Callable[[DynamicsModel], 'Value']] = None


def _per_joint(name: str, value: 'Value', context: Context) -> Optional[str]:
    joints = context.joints
    if joints is not None and len(value) != len(joints):
        return f'expected length {len(joints)} (one per joint: {list(joints)}), ' \
            f'got {len(value)}'
    return None


def _finite(name: str, value: 'Value', context: Context) -> Optional[str]:
    values = value if isinstance(value, (list, tuple)) else [value]
    for i, v in enumerate(values):
        if not (isinstance(v, (int, float)) and math.isfinite(v)):
            where = f'[{i}]: ' if isinstance(value, (list, tuple)) else ''
            return f'{where}must be a finite number'
    return None


def _checked_by_the_model(name: str, value: 'Value', context: Context) -> Optional[str]:
    return None  # the model loader raises the error, naming this parameter


def _subset_of_joints(name: str, value: 'Value', context: Context) -> Optional[str]:
    joints = context.joints
    if joints is None:
        return None
    for joint in value:
        if joint not in joints:
            return f"unknown joint '{joint}'; known: {list(joints)}"
    return None


def _physical_payload(name: str, value: 'Value', context: Context) -> Optional[str]:
    values = context.values
    try:
        payload_inertia(values.get('payload.mass', 0.0), values.get('payload.com', (0.0,) * 3),
                        values.get('payload.inertia', (0.0,) * 6))
    except DynamicsError as err:
        raise ConfigurationError(str(err)) from err
    return None


#: Every custom validator, by the name the schema gives after ``manip_dynamics::``.
VALIDATORS = {
    'per_joint': Validator(_per_joint, 'one per joint, in `joints` order', 'zeros',
                           lambda model: [0.0] * model.n),
    'finite': Validator(_finite, 'finite'),
    'urdf_joints': Validator(
        _checked_by_the_model, 'revolute, continuous or prismatic joints of the URDF; the '
        'others are locked', "the URDF's arm chain", lambda model: list(model.joint_names)),
    'locked_joint': Validator(_checked_by_the_model, 'a joint of the URDF not in `joints`',
                              "the joint's neutral position"),
    'model_frame': Validator(_checked_by_the_model, 'a frame of the model',
                             "the arm chain's tip link",
                             lambda model: model.end_effector_frame),
    'subset_of_joints': Validator(_subset_of_joints, 'a subset or reordering of `joints`',
                                  '`joints`', lambda model: list(model.joint_names)),
    'physical_payload': Validator(
        _physical_payload, 'with the other `payload.*`, a physical body (see Payload)'),
}


def custom_names(spec: 'ParameterSpec') -> list[str]:
    """Return the custom validator names of a spec, in the schema's order."""
    return [key.split('::', 1)[1] for key, _ in spec.validation if '::' in key]


def describe_default(spec: 'ParameterSpec') -> str:
    """Return what a spec's empty default stands for ('' when nothing)."""
    for name in custom_names(spec):
        if VALIDATORS[name].default:
            return VALIDATORS[name].default
    return ''


def is_model_derived(spec: 'ParameterSpec') -> bool:
    """Say whether a spec's default is resolved from the loaded model (an empty default)."""
    return spec.default in ('', ()) and any(
        VALIDATORS[name].resolve is not None for name in custom_names(spec))


def resolve_default(spec: 'ParameterSpec', model: DynamicsModel) -> 'Value':
    """Return the value of a spec's empty default for ``model`` (or the default itself)."""
    for name in custom_names(spec):
        resolve = VALIDATORS[name].resolve
        if resolve is not None and spec.default in ('', ()):
            return resolve(model)
    return spec.default
