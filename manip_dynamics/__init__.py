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

The ROS-free core lives in :mod:`manip_dynamics.dynamics` (the terms of
tau = B(q) qdd + C(q, qd) qd + F_v qd + F_s sign(qd) + g(q) + J(q)^T h_e),
:mod:`manip_dynamics.robot_model` (URDF / example-robot-data loading, joint
selection), :mod:`manip_dynamics.friction`, :mod:`manip_dynamics.wrench`,
:mod:`manip_dynamics.trajectory` (the demo excitation) and
:mod:`manip_dynamics.plot`. rclpy is imported only by the node,
:mod:`manip_dynamics.dynamics_node`, and by the demo tools in
:mod:`manip_dynamics.demo`.
"""

from manip_dynamics.dynamics import DynamicsModel
from manip_dynamics.dynamics import DynamicsTerms
from manip_dynamics.errors import DynamicsError
from manip_dynamics.friction import Friction

__all__ = ['DynamicsError', 'DynamicsModel', 'DynamicsTerms', 'Friction']
