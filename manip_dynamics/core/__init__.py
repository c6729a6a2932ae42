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

"""The maths of manip_dynamics, free of ROS: it imports only numpy and Pinocchio.

* :mod:`~manip_dynamics.core.robot_model`: URDF / example-robot-data loading, joint
  selection (the reduced model), the default arm chain, the size limits.
* :mod:`~manip_dynamics.core.urdf_tree`: the URDF's link/joint tree, checked before
  Pinocchio sees it; :mod:`~manip_dynamics.core.structure`: the structural checks at load
  (mimic joints, a singular B, the end effector).
* :mod:`~manip_dynamics.core.model`: :class:`DynamicsModel`, one loaded robot with its
  chosen joints, gravity, armature and payload.
* :mod:`~manip_dynamics.core.terms`: the terms of the seed's equation of motion for one
  state, only those asked for.
* :mod:`~manip_dynamics.core.friction`, :mod:`~manip_dynamics.core.wrench`,
  :mod:`~manip_dynamics.core.payload`: friction, the external-wrench convention, a payload.
* :mod:`~manip_dynamics.core.estimation`: forward dynamics, task-space inertia and the
  external-torque / wrench estimates.
* :mod:`~manip_dynamics.core.observer`: the generalized-momentum observer of the external
  torques (no qdd needed) and the inverse-dynamics tare;
  :mod:`~manip_dynamics.core.contact`: contact detection with hysteresis;
  :mod:`~manip_dynamics.core.wrench_estimate`: the end-effector wrench from external
  torques by damped least squares, or the directions it cannot see.
* :mod:`~manip_dynamics.core.payload_estimation`: the payload's mass and CoM fitted to
  the torque residual of quasi-static samples.
* :mod:`~manip_dynamics.core.limits`: URDF effort limits, |tau| / limit, payload capacity.
* :mod:`~manip_dynamics.core.acceleration`: joint accelerations from stamped velocities.
* :mod:`~manip_dynamics.core.trajectory`: planned trajectories: their efforts, the check
  against the effort limits, the uniform stretch and the time-optimal retiming that fit.
* :mod:`~manip_dynamics.core.checks`: the identities checked on /diagnostics.
* :mod:`~manip_dynamics.core.errors`: the one exception family.
"""
