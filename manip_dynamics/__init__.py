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

"""Full rigid-body dynamic model of a serial manipulator, served to controllers.

The package has four parts (the README's "Code map" says where to add things):

* :mod:`manip_dynamics.core`: the maths, free of ROS (numpy and Pinocchio only):
  the terms of tau = B(q) qdd + C(q, qd) qd + F_v qd + F_s sign(qd) + g(q) + J(q)^T h_e,
  model loading, friction, the wrench convention, the payload, estimates, errors.
* :mod:`manip_dynamics.node`: ``dynamics_node``, the ROS 2 node serving the core,
  split by responsibility (parameters, model, inputs, outputs, serving, diagnostics).
* :mod:`manip_dynamics.tools`: offline tools (plots, a terms report, the demo trajectory).
* :mod:`manip_dynamics.demo`: ROS demo tools (a joint-state source, a live view, a
  recorder, a launcher).
"""

from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.core.model import DynamicsTerms

__all__ = ['DynamicsError', 'DynamicsModel', 'DynamicsTerms', 'Friction']
