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


"""Identification: the arm's own inertial parameters and joint friction from a bag.

ROS-free (numpy, scipy, Pinocchio, cvxpy with Clarabel, rosbags). The pipeline of
``dynamics_identify`` (:mod:`~manip_dynamics.identification.pipeline`) is:

* :mod:`~manip_dynamics.identification.bag`: JointState of one topic from a rosbag2;
* :mod:`~manip_dynamics.identification.signals`: streamed zero-phase filtering,
  differentiation and decimation;
* :mod:`~manip_dynamics.identification.regressor`: Y(q, qd, qdd) with friction columns;
* :mod:`~manip_dynamics.identification.base`: the base parameters and their names;
* :mod:`~manip_dynamics.identification.fit`: weighted least squares, condition number;
* :mod:`~manip_dynamics.identification.consistent`: physically consistent links (SDP);
* :mod:`~manip_dynamics.identification.urdf_writer`,
  :mod:`~manip_dynamics.identification.output`, :mod:`~manip_dynamics.identification.report`:
  identified.urdf, identified.yaml, report.md and identification.png.

:mod:`~manip_dynamics.identification.excitation` makes the motion to record
(``dynamics_excitation``). The user guide is doc/identification.md.
"""
