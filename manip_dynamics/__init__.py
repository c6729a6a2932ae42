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

The package has five parts (the README's "Code map" says where to add things):

* :mod:`manip_dynamics.core`: the maths, free of ROS (numpy and Pinocchio only):
  the terms of tau = B(q) qdd + C(q, qd) qd + F_v qd + F_s sign(qd) + g(q) + J(q)^T h_e,
  model loading, friction, the wrench convention, the payload, estimates, errors.
* :mod:`manip_dynamics.node`: ``dynamics_node``, the ROS 2 node serving the core,
  split by responsibility (parameters, model, inputs, outputs, serving, diagnostics).
* :mod:`manip_dynamics.tools`: offline tools (plots, a terms report, the demo trajectory,
  dynamics_identify and dynamics_excitation).
* :mod:`manip_dynamics.identification`: the arm's own dynamic parameters from a bag, free
  of ROS.
* :mod:`manip_dynamics.demo`: ROS demo tools (a joint-state source, a live view, a
  recorder, a launcher).
"""

import importlib

#: The core's main classes, importable from the package (loaded on first use, so that
#: ``import manip_dynamics.<anything>`` stays cheap: the node's entry point installs its
#: signal handlers before Pinocchio and rclpy are imported).
_EXPORTS = {'DynamicsError': 'manip_dynamics.core.errors',
            'DynamicsModel': 'manip_dynamics.core.model',
            'DynamicsTerms': 'manip_dynamics.core.terms',
            'Friction': 'manip_dynamics.core.friction'}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'manip_dynamics' has no attribute {name!r}")
