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

"""Which model dynamics_node serves, from its parameters; free of ROS.

:func:`load_from_parameters` chooses the model source (the first non-empty of
robot_description, urdf_path, the robot_description topic, robot_model) and loads it
with the model parameters (:func:`model_options`). The node, the demo and the offline
tools (through :mod:`manip_dynamics.node.config`) share it, so they serve one model.
"""

from typing import Callable
from typing import Mapping
from typing import Optional

import numpy as np

from manip_dynamics.core.errors import ConfigurationError
from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.core.model import ModelOptions
from manip_dynamics.node.schema import Value

#: The parameters that choose the model source, in priority order.
SOURCE_PARAMETERS = ('robot_description', 'urdf_path', 'use_robot_description_topic',
                     'robot_model')
#: The parameters that shape the model, by the DynamicsModel argument they feed.
MODEL_PARAMETERS = {'joints': 'joints', 'locked_joint_positions': 'locked_joint_positions.',
                    'end_effector_frame': 'end_effector_frame', 'armature': 'armature'}
LOCKED_PREFIX = MODEL_PARAMETERS['locked_joint_positions']


def model_options(value: Callable[[str], Value],
                  locked: Mapping[str, float]) -> ModelOptions:
    """Return the DynamicsModel keyword arguments from the model parameters' values.

    Args:
        value: f(name) -> the start-up value of a parameter, or None when not given.
        locked: {``locked_joint_positions.<joint>``: position} as given.
    """
    return {'joints': value('joints') or None,
            'locked_joint_positions': {name[len(LOCKED_PREFIX):]: float(position)
                                       for name, position in locked.items()},
            'end_effector_frame': value('end_effector_frame') or None,
            'armature': value('armature') or None}


def load_description(urdf: str,
                     options: ModelOptions) -> tuple[DynamicsModel, list[str]]:
    """Load a robot_description received on the topic, with the model parameters.

    A start-up ``armature`` sized for another robot does not refuse the new one: the
    model is loaded without it.

    Returns:
        (model, notes): the DynamicsModel and what was dropped, for the log.

    Raises:
        DynamicsError: the description cannot be served.
    """
    try:
        return DynamicsModel.from_urdf(urdf, **options), []
    except DimensionError as err:
        armature = options.get('armature')
        if armature is None or not str(err).startswith('armature'):
            raise
        without = options.copy()
        without['armature'] = None
        model = DynamicsModel.from_urdf(urdf, **without)
        given = np.asarray(armature).tolist()
        return model, [f'armature (start-up value {given} has {len(given)} entries for '
                       f'{model.n} joints) is zeros']


def load(parameter: str, factory: Callable[..., DynamicsModel], source: str,
         options: ModelOptions) -> DynamicsModel:
    """Build a model; an error names ``parameter`` unless it names a model parameter."""
    try:
        return factory(source, **options)
    except DynamicsError as err:
        text = str(err)
        if not text.startswith(tuple(MODEL_PARAMETERS)):
            text = f'{parameter}: {text}'
        raise ConfigurationError(text) from err


def load_from_parameters(values: Mapping[str, Value],
                         options: ModelOptions) -> Optional[DynamicsModel]:
    """Load the model the source parameters name, or return None to wait for the topic.

    Args:
        values: {name: value} of :data:`SOURCE_PARAMETERS`.
        options: :func:`model_options`.

    Raises:
        ConfigurationError: the source cannot be loaded or the options do not fit it.
    """
    if values['robot_description']:
        return load('robot_description', DynamicsModel.from_urdf,
                    values['robot_description'], options)
    if values['urdf_path']:
        return load('urdf_path', DynamicsModel.from_urdf_file, values['urdf_path'], options)
    if values['use_robot_description_topic']:
        return None
    if not values['robot_model']:
        raise ConfigurationError(
            'robot_model: empty; set robot_description, urdf_path, '
            'use_robot_description_topic or an example-robot-data name')
    return load('robot_model', DynamicsModel.from_robot_name, values['robot_model'], options)
