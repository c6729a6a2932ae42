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

"""The model dynamics_node serves, with everything sized for it.

:class:`ServedModel` holds one loaded
:class:`~manip_dynamics.core.model.DynamicsModel` with everything that depends on it:
the joint-name indices of the inputs, the command order, the acceleration filter, the
wrench frame ids, the external-torque estimate (estimator, contact detector), the
output messages and the terms bound to their buffers, and the runtime settings derived
from the current parameter snapshot. A model swap (a new
robot_description) builds a new ServedModel and replaces the old one between two samples.
"""

import threading
from typing import Any
from typing import Optional
from typing import Sequence
from typing import TYPE_CHECKING

import numpy as np

from manip_dynamics.core.acceleration import VelocityDifferentiator
from manip_dynamics.core.errors import ConfigurationError
from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.errors import UnknownJointError
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.core.model import ModelOptions
from manip_dynamics.core.terms import DynamicsTerms
from manip_dynamics.node import outputs
from manip_dynamics.node.config import apply_parameters
from manip_dynamics.node.external_estimate import ExternalTorques
from manip_dynamics.node.joint_index import NameIndex
from manip_dynamics.node.model_source import load_description
from manip_dynamics.node.model_source import LOCKED_PREFIX
from manip_dynamics.node.model_source import model_options as options_of
from manip_dynamics.node.payload_feature import PayloadFeed
from manip_dynamics.node.schema import Snapshot
from manip_dynamics.node.torque_limits import TorqueLimits

if TYPE_CHECKING:
    from manip_dynamics.node.parameters import ParameterManager

#: What the loader thread hands back: (ServedModel or None, notes, the error or None).
LoadResult = tuple[Optional['ServedModel'], list[str], Optional[DynamicsError]]
#: A robot_description to load: (URDF text, model options, command_joints).
_Job = tuple[str, ModelOptions, Optional[Sequence[str]]]


def model_options(parameters: 'ParameterManager') -> ModelOptions:
    """Return the DynamicsModel keyword arguments from the model parameters' start-up values.

    Args:
        parameters: The :class:`~manip_dynamics.node.parameters.ParameterManager`.
    """
    return options_of(parameters.override, parameters.overrides_matching(LOCKED_PREFIX))


class ServedModel:
    """One loaded model with everything sized for it.

    Args:
        model: The :class:`~manip_dynamics.core.model.DynamicsModel`.
        command_joints: Joint order of ~/effort_command (None: the model's joints).

    Attributes:
        model: The model.
        joint_index: Gathers the model's joints from joint_states messages.
        reference_index: The same for ~/reference_acceleration.
        command_joints, command_index, command_identity: The ~/effort_command order.
        differentiator: The filter of ``acceleration_source: differentiate``.
        frame_ids: Cache of wrench frame names -> Pinocchio frame ids.
        terms: DynamicsTerms whose arrays are the output messages' buffers.
        messages: {topic: (message, fill)} (see :mod:`manip_dynamics.node.outputs`).
        limits: The :class:`~manip_dynamics.node.torque_limits.TorqueLimits` of the URDF.
        payload_feed: The payload estimator's
            :class:`~manip_dynamics.node.payload_feature.PayloadFeed`.
        feeds: The per-sample consumers that are not topics (the payload feed).
        params: The parameter snapshot in use; friction: its Friction.
        external_torques: The external-torque estimate, contact detector and wrench
            estimate of this model
            (:class:`~manip_dynamics.node.external_estimate.ExternalTorques`).

    Raises:
        ConfigurationError: a command joint is not one of the model's joints.
    """

    terms: DynamicsTerms

    def __init__(self, model: DynamicsModel,
                 command_joints: Optional[Sequence[str]] = None) -> None:
        self.model = model
        joints = list(model.joint_names)
        self.joint_index = NameIndex(joints, 'joint_states')
        self.reference_index = NameIndex(joints, 'reference_acceleration', strict=True)
        command_joints = list(command_joints or joints)
        for joint in command_joints:
            if joint not in joints:
                raise ConfigurationError(str(UnknownJointError(joint, joints,
                                                               'command_joints')))
        self.command_joints = command_joints
        order = [joints.index(j) for j in command_joints]
        self.command_index = np.asarray(order, dtype=np.intp)
        self.command_identity = order == list(range(model.n))
        self.differentiator: Optional[VelocityDifferentiator] = None
        self.frame_ids: dict[str, int] = {}
        self.params: Snapshot = None
        self.friction: Optional[Friction] = None
        self.external_torques = ExternalTorques(model)
        self.limits = TorqueLimits(model, self.command_index)
        self.payload_feed = PayloadFeed(model)
        self.feeds: tuple[outputs.Feed, ...] = (self.payload_feed,)
        self.messages = outputs.allocate(self)

    def parameter_values(self) -> dict[str, Any]:
        """Return the values of the read-only model parameters that this model uses."""
        model = self.model
        return {'joints': list(model.joint_names),
                'end_effector_frame': model.end_effector_frame,
                'armature': [float(a) for a in model.armature],
                'command_joints': list(self.command_joints)}

    def configure(self, params: Snapshot) -> None:
        """Apply a parameter snapshot (gravity, payload, friction, filter, estimate).

        Called between two samples.

        Raises:
            DynamicsError: a value the model refuses (the snapshot was validated, so this
                means a bug, or a snapshot made for another model).
        """
        n = self.model.n
        self.friction = apply_parameters(self.model, params)
        cutoff = params.acceleration_filter_cutoff
        if self.differentiator is None:
            self.differentiator = VelocityDifferentiator(n, cutoff)
        else:
            self.differentiator.set_cutoff(cutoff)
            if params.acceleration_source != self.params.acceleration_source:
                self.differentiator.reset()
        self.external_torques.configure(params)
        self.payload_feed.configure(params, self.params)
        self.params = params


class DescriptionLoader:
    """Builds the ServedModel of each robot_description message in a background thread.

    Parsing and building a large description would otherwise stall serving; the thread
    lets the executor run between the loader's steps, which are short because the XML
    is parsed in chunks and Pinocchio builds from the text without geometry. The node
    takes the results with :meth:`results` from one of its own callbacks and swaps
    the model there, between two samples. Only the newest waiting
    description is kept: one that arrives while another loads replaces an older waiting
    one.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._thread: Optional[threading.Thread] = None
        self._waiting: Optional[_Job] = None
        self._done: list[LoadResult] = []

    @property
    def busy(self) -> bool:
        """True while a description is being loaded or waits to be."""
        with self._lock:
            return self._thread is not None

    def submit(self, urdf: str, options: ModelOptions,
               command_joints: Optional[Sequence[str]]) -> None:
        """Load ``urdf`` with the model ``options`` (see :func:`model_options`)."""
        with self._lock:
            job: _Job = (urdf, options, command_joints)
            if self._thread is not None:
                self._waiting = job
                return
            self._thread = threading.Thread(target=self._work, args=(job,), daemon=True,
                                            name='robot_description loader')
            self._thread.start()

    def results(self) -> list[LoadResult]:
        """Return and forget the finished loads: [(ServedModel or None, notes, error)]."""
        with self._lock:
            done, self._done = self._done, []
        return done

    def _work(self, job: Optional[_Job]) -> None:
        while job is not None:
            urdf, options, command_joints = job
            try:
                model, notes = load_description(urdf, options)
                result: LoadResult = (ServedModel(model, command_joints), notes, None)
            except DynamicsError as err:
                result = (None, [], err)
            with self._lock:
                self._done.append(result)
                job, self._waiting = self._waiting, None
                if job is None:
                    self._thread = None
