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

# The parameters of dynamics_node: the single source of truth.
#
# Format: ros2_control's generate_parameter_library (type, default_value, description,
# read_only, validation with its built-in validators and "manip_dynamics::<name>" custom
# ones), plus one key of ours, `unit`. manip_dynamics/node/schema.py reads this file to
# declare every parameter, coerce YAML integers of double parameters, split read-only
# from runtime parameters, run the validators and build the typed snapshot the node
# reads; the README's parameter table is generated from it and config/*.yaml are checked
# against it. `python -m manip_dynamics.node.parameter_docs --generate-parameter-library`
# prints the file in the library's own syntax (unit folded into the description), so a
# switch to the generator is mechanical.
#
# Custom validators (manip_dynamics/node/validators.py): per_joint (one value per joint
# in `joints` order), finite, urdf_joints / subset_of_joints / model_frame (checked
# against the loaded model), physical_payload (mass, CoM and inertia judged together).
# A segment written <joint> is any joint name (generate_parameter_library has no such
# wildcard: these parameters are declared from the names the user gives).
#
# To add a parameter: add it here (and to the README table with `make docs`, and to
# config/*.yaml); the node reads it as params.<name>.

dynamics_node:
  # --- model source (read-only; the first non-empty one wins) ---
  robot_description:
    type: string
    default_value: ''
    read_only: true
    description: 'URDF text of the robot (the first model source; empty: use urdf_path)'
  urdf_path:
    type: string
    default_value: ''
    read_only: true
    description: 'Path of a URDF file (the second model source; empty: the topic or
      robot_model)'
  use_robot_description_topic:
    type: bool
    default_value: false
    read_only: true
    description: Wait for the robot_description topic (std_msgs/String, transient local)
      when robot_description and urdf_path are empty
  robot_model:
    type: string
    default_value: panda
    read_only: true
    description: example-robot-data robot name (last model source), e.g. panda, ur5

  # --- coordinates and frames (read-only) ---
  joints:
    type: string_array
    default_value: []
    read_only: true
    description: 'Joints used as generalized coordinates, in the order of every output
      (empty: the arm chain of the URDF)'
    validation:
      unique<>: []
      "manip_dynamics::urdf_joints": []
  locked_joint_positions:
    <joint>:
      type: double
      read_only: true
      unit: rad or m
      description: 'Position at which a joint that is not in joints is locked (default:
        its neutral position)'
      validation:
        "manip_dynamics::finite": []
        "manip_dynamics::locked_joint": []
  end_effector_frame:
    type: string
    default_value: ''
    read_only: true
    description: 'Frame at whose origin h_e acts (empty: the tip link of the arm chain)'
    validation:
      "manip_dynamics::model_frame": []
  armature:
    type: double_array
    default_value: []
    read_only: true
    unit: kg·m²
    description: Reflected motor/rotor inertia per joint, added to the diagonal of B
    validation:
      "manip_dynamics::per_joint": []
      lower_element_bounds<>: [0.0]
  command_joints:
    type: string_array
    default_value: []
    read_only: true
    description: 'Joint order of ~/effort_command (empty: joints)'
    validation:
      unique<>: []
      "manip_dynamics::subset_of_joints": []

  # --- runtime (ros2 param set) ---
  gravity:
    type: double_array
    default_value: [0.0, 0.0, -9.81]
    unit: m/s²
    description: Gravity acceleration g0 in the base frame
    validation:
      fixed_size<>: [3]
      element_bounds<>: [-1000.0, 1000.0]
  friction:
    viscous:
      type: double_array
      default_value: []
      unit: N·m·s/rad (N·s/m)
      description: Viscous friction F_v per joint
      validation:
        "manip_dynamics::per_joint": []
        lower_element_bounds<>: [0.0]
    coulomb:
      type: double_array
      default_value: []
      unit: N·m (N)
      description: Coulomb friction F_s per joint
      validation:
        "manip_dynamics::per_joint": []
        lower_element_bounds<>: [0.0]
    sign_epsilon:
      type: double
      default_value: 0.0
      unit: rad/s
      description: 'Coulomb sign smoothing velocity: sign(qd) becomes tanh(qd/eps); 0 = the
        exact sign'
      validation:
        bounds<>: [0.0, 1000.0]
  wrench_timeout:
    type: double
    default_value: 0.5
    unit: s
    description: A wrench received longer ago than this is no longer applied; 0 = it never
      expires
    validation:
      bounds<>: [0.0, 3600.0]
  acceleration_source:
    type: string
    default_value: zero
    description: 'Where qdd comes from: zero, topic (~/reference_acceleration) or
      differentiate (low-pass filtered d(qd)/dt)'
    validation:
      one_of<>: [[zero, topic, differentiate]]
  reference_timeout:
    type: double
    default_value: 0.1
    unit: s
    description: With acceleration_source topic, a reference acceleration received longer
      ago than this is no longer applied (qdd = 0, with a warning); 0 = it never expires
    validation:
      bounds<>: [0.0, 3600.0]
  acceleration_filter_cutoff:
    type: double
    default_value: 50.0
    unit: Hz
    description: Low-pass cutoff of the differentiated acceleration
    validation:
      bounds<>: [0.001, 100000.0]
  external_torque_estimator:
    type: string
    default_value: momentum_observer
    description: 'How ~/estimated_external_torques is estimated: momentum_observer (the
      generalized-momentum observer, no qdd needed) or inverse_dynamics (tau_meas - tau,
      with qdd from acceleration_source)'
    validation:
      one_of<>: [[momentum_observer, inverse_dynamics]]
  observer_gain:
    type: double
    default_value: 50.0
    unit: 1/s
    description: 'Momentum-observer gain K_O: the estimate follows the external torques
      with time constant 1/K_O (bandwidth K_O/2pi); a higher gain reacts faster and passes
      more velocity noise'
    validation:
      gt<>: [0.0]
  contact:
    torque_thresholds:
      type: double_array
      default_value: []
      unit: N·m (N)
      description: 'Contact starts when the estimated external torque of any joint exceeds
        its threshold in magnitude; 0 switches a joint off (all 0: no torque thresholds)'
      validation:
        "manip_dynamics::per_joint": []
        lower_element_bounds<>: [0.0]
    release_ratio:
      type: double
      default_value: 0.5
      description: 'Hysteresis: contact ends when the external torque of every joint is
        below release_ratio x its threshold in magnitude (and the force below release_ratio x
        force_threshold)'
      validation:
        gt<>: [0.0]
        bounds<>: [0.0, 1.0]
    force_threshold:
      type: double
      default_value: 0.0
      unit: N
      description: 'Contact also starts when the norm of the estimated end-effector force
        exceeds this (needs a trustworthy wrench estimate); 0 = off'
      validation:
        gt_eq<>: [0.0]
  wrench_estimate_damping:
    type: double
    default_value: 0.01
    unit: m or 1
    description: 'Damping lambda of the least squares that turns tau_ext into
      ~/estimated_wrench: bounds the force error per N·m of torque error by 1/(2 lambda)'
    validation:
      gt_eq<>: [0.0]
  wrench_estimate_directions:
    type: string_array
    default_value: [force.x, force.y, force.z, torque.x, torque.y, torque.z]
    description: Wrench components ~/estimated_wrench estimates (base axes); the others are
      taken as 0
    validation:
      not_empty<>: []
      unique<>: []
      subset_of<>: [[force.x, force.y, force.z, torque.x, torque.y, torque.z]]
  estimated_wrench_frame:
    type: string
    default_value: base
    description: 'Axes of ~/estimated_wrench: base (the URDF root link) or end_effector
      (end_effector_frame); header.frame_id names the frame'
    validation:
      one_of<>: [[base, end_effector]]
  command_excludes_gravity:
    type: bool
    default_value: false
    description: Leave g out of ~/effort_command, for robots that compensate gravity
      themselves (Franka, UR)
  command_clamp_to_limits:
    type: bool
    default_value: false
    description: Clamp ~/effort_command to the URDF's effort limits (clamped samples are
      counted on /diagnostics)
  joint_state_timeout:
    type: double
    default_value: 0.5
    unit: s
    description: 'joint_states older than this are stale: a warning and a diagnostic,
      nothing published from old data'
    validation:
      bounds<>: [0.001, 3600.0]
  diagnostics_period:
    type: double
    default_value: 1.0
    read_only: true
    unit: s
    description: Period of the /diagnostics report
    validation:
      bounds<>: [0.01, 3600.0]
  payload:
    mass:
      type: double
      default_value: 0.0
      unit: kg
      description: Mass of a payload held by the end effector; 0 = none
      validation:
        bounds<>: [0.0, 10000.0]
        "manip_dynamics::physical_payload": []
    com:
      type: double_array
      default_value: [0.0, 0.0, 0.0]
      unit: m
      description: Payload centre of mass in the end-effector frame
      validation:
        fixed_size<>: [3]
        element_bounds<>: [-100.0, 100.0]
        "manip_dynamics::physical_payload": []
    inertia:
      type: double_array
      default_value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      unit: kg·m²
      description: 'Payload inertia about its CoM in end-effector axes: ixx, ixy, ixz, iyy,
        iyz, izz'
      validation:
        fixed_size<>: [6]
        "manip_dynamics::finite": []
        "manip_dynamics::physical_payload": []
  payload_estimation:
    window:
      type: double
      default_value: 120.0
      unit: s
      description: ~/estimate_payload fits the quasi-static samples stamped at most this
        long before the newest one
      validation:
        bounds<>: [1.0, 3600.0]

  trajectory:
    warn_ratio:
      type: double
      default_value: 0.9
      description: ~/trajectory_check is WARN when a trajectory's largest ratio of effort
        magnitude to effort limit is above this (ERROR above 1)
      validation:
        gt<>: [0.0]
        bounds<>: [0.0, 1.0]
    retiming:
      type: string
      default_value: uniform
      description: 'How ~/trajectory_retimed slows a trajectory down to fit: uniform (every
        time x time_scale) or time_optimal (TOPP-RA under the effort and URDF velocity
        limits)'
      validation:
        one_of<>: [[uniform, time_optimal]]
    no_faster_than_planned:
      type: bool
      default_value: true
      description: 'time_optimal: no part of the path runs faster than planned (false: a
        retimed trajectory is published for every trajectory, as fast as the limits allow)'

  # --- optional outputs (read-only) ---
  publish_jacobian:
    type: bool
    default_value: true
    read_only: true
    description: Publish ~/jacobian (6 x n, base axes)
  publish_task_space_inertia:
    type: bool
    default_value: true
    read_only: true
    description: Publish ~/task_space_inertia (J B^-1 J^T)^-1 when J has full row rank
