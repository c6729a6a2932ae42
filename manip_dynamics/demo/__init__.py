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

"""Demo tools around dynamics_node: a joint-state source, a live view, a recorder, a launcher.

These are ROS tools: they may import rclpy, which the maths core in
:mod:`manip_dynamics` never does. Each module is one console script:

* :mod:`~manip_dynamics.demo.demo_source` (``demo_joint_states``): a smooth,
  limit-respecting trajectory on ``joint_states``, optionally its accelerations
  on ``<node>/reference_acceleration``, and a switched sample wrench.
* :mod:`~manip_dynamics.demo.live_view` (``dynamics_live_view``): a terminal
  table of the node's outputs with its measured input rate and latency, drawn
  by :mod:`~manip_dynamics.demo.screen` (in place on a terminal, plain blocks
  otherwise).
* :mod:`~manip_dynamics.demo.recorder` (``dynamics_record``): the node's
  outputs over some seconds, into an .npz for ``dynamics_plot``.
* :mod:`~manip_dynamics.demo.launcher` (``dynamics_demo``): the node and the
  first two tools together, stopped as one by Ctrl-C (``make run``).
* :mod:`~manip_dynamics.demo.bag_record` (``dynamics_record --bag``): a topic's raw
  JointState stream into a rosbag2, for dynamics_identify.
* :mod:`~manip_dynamics.demo.identify_loop` (``make identify``): excite, record and
  identify a simulated arm (:mod:`~manip_dynamics.demo.simulated_arm`, ROS-free: the
  configuration's arm with other inertials and friction, the identification tests'
  plant too).
"""
