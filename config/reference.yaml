# dynamics_node: every parameter at its default value, with its unit, allowed values and
# access. Generated from manip_dynamics/node/dynamics_node_parameters.yaml by `make docs`;
# do not edit by hand. A params file of yours holds only what it changes (see
# config/panda.yaml): copy the lines you need from here.
#   read-only: fixed at start-up; runtime: `ros2 param set` while the node serves.
#   []: the default the model gives (e.g. joints: the URDF's arm chain).
/**/dynamics_node:
  ros__parameters:
    # URDF text of the robot (the first model source; empty: use urdf_path). string,
    # read-only.
    robot_description: ''
    # Path of a URDF file (the second model source; empty: the topic or robot_model).
    # string, read-only.
    urdf_path: ''
    # Wait for the robot_description topic (std_msgs/String, transient local) when
    # robot_description and urdf_path are empty. bool, read-only.
    use_robot_description_topic: false
    # example-robot-data robot name (last model source), e.g. panda, ur5. string, read-only.
    robot_model: panda
    # Joints used as generalized coordinates, in the order of every output (empty: the arm
    # chain of the URDF). string[], read-only; allowed: unique; revolute, continuous or
    # prismatic joints of the URDF; the others are locked. Default: the URDF's arm chain.
    joints: []
    # Position at which a joint that is not in joints is locked (default: its neutral
    # position) [rad or m]. double, read-only; allowed: finite; a joint of the URDF not in
    # joints. Default: the joint's neutral position.
    # locked_joint_positions.<joint>: 0.0   (one line per joint to lock)
    # Frame at whose origin h_e acts (empty: the tip link of the arm chain). string,
    # read-only; allowed: a frame of the model. Default: the arm chain's tip link.
    end_effector_frame: ''
    # Reflected motor/rotor inertia per joint, added to the diagonal of B [kg·m²].
    # double[n], read-only; allowed: one per joint, in joints order; each ≥ 0.0. Default:
    # zeros.
    armature: []
    # Joint order of ~/effort_command (empty: joints). string[], read-only; allowed: unique;
    # a subset or reordering of joints. Default: joints.
    command_joints: []
    # Gravity acceleration g0 in the base frame [m/s²]. double[3], runtime; allowed: each in
    # [-1000.0, 1000.0].
    gravity: [0.0, 0.0, -9.81]
    # Viscous friction F_v per joint [N·m·s/rad (N·s/m)]. double[n], runtime; allowed: one
    # per joint, in joints order; each ≥ 0.0. Default: zeros.
    friction.viscous: []
    # Coulomb friction F_s per joint [N·m (N)]. double[n], runtime; allowed: one per joint,
    # in joints order; each ≥ 0.0. Default: zeros.
    friction.coulomb: []
    # Coulomb sign smoothing velocity: sign(qd) becomes tanh(qd/eps); 0 = the exact sign
    # [rad/s]. double, runtime; allowed: [0.0, 1000.0].
    friction.sign_epsilon: 0.0
    # A wrench received longer ago than this is no longer applied; 0 = it never expires [s].
    # double, runtime; allowed: [0.0, 3600.0].
    wrench_timeout: 0.5
    # Where qdd comes from: zero, topic (~/reference_acceleration) or differentiate
    # (low-pass filtered d(qd)/dt). string, runtime; allowed: one of zero, topic,
    # differentiate.
    acceleration_source: zero
    # With acceleration_source topic, a reference acceleration received longer ago than this
    # is no longer applied (qdd = 0, with a warning); 0 = it never expires [s]. double,
    # runtime; allowed: [0.0, 3600.0].
    reference_timeout: 0.1
    # Low-pass cutoff of the differentiated acceleration [Hz]. double, runtime; allowed:
    # [0.001, 100000.0].
    acceleration_filter_cutoff: 50.0
    # How ~/estimated_external_torques is estimated: momentum_observer (the
    # generalized-momentum observer, no qdd needed) or inverse_dynamics (tau_meas - tau,
    # with qdd from acceleration_source). string, runtime; allowed: one of
    # momentum_observer, inverse_dynamics.
    external_torque_estimator: momentum_observer
    # Momentum-observer gain K_O: the estimate follows the external torques with time
    # constant 1/K_O (bandwidth K_O/2pi); a higher gain reacts faster and passes more
    # velocity noise [1/s]. double, runtime; allowed: > 0.0.
    observer_gain: 50.0
    # Contact starts when the estimated external torque of any joint exceeds its threshold
    # in magnitude; 0 switches a joint off (all 0: no torque thresholds) [N·m (N)].
    # double[n], runtime; allowed: one per joint, in joints order; each ≥ 0.0. Default:
    # zeros.
    contact.torque_thresholds: []
    # Hysteresis: contact ends when the external torque of every joint is below
    # release_ratio x its threshold in magnitude (and the force below release_ratio x
    # force_threshold). double, runtime; allowed: > 0.0; [0.0, 1.0].
    contact.release_ratio: 0.5
    # Contact also starts when the norm of the estimated end-effector force exceeds this
    # (needs a trustworthy wrench estimate); 0 = off [N]. double, runtime; allowed: ≥ 0.0.
    contact.force_threshold: 0.0
    # Damping lambda of the least squares that turns tau_ext into ~/estimated_wrench: bounds
    # the force error per N·m of torque error by 1/(2 lambda) [m or 1]. double, runtime;
    # allowed: ≥ 0.0.
    wrench_estimate_damping: 0.01
    # Wrench components ~/estimated_wrench estimates (base axes); the others are taken as 0.
    # string[], runtime; allowed: not empty; unique; each one of force.x, force.y, force.z,
    # torque.x, torque.y, torque.z.
    wrench_estimate_directions: [force.x, force.y, force.z, torque.x, torque.y, torque.z]
    # Axes of ~/estimated_wrench: base (the URDF root link) or end_effector
    # (end_effector_frame); header.frame_id names the frame. string, runtime; allowed: one
    # of base, end_effector.
    estimated_wrench_frame: base
    # Leave g out of ~/effort_command, for robots that compensate gravity themselves
    # (Franka, UR). bool, runtime.
    command_excludes_gravity: false
    # Clamp ~/effort_command to the URDF's effort limits (clamped samples are counted on
    # /diagnostics). bool, runtime.
    command_clamp_to_limits: false
    # joint_states older than this are stale: a warning and a diagnostic, nothing published
    # from old data [s]. double, runtime; allowed: [0.001, 3600.0].
    joint_state_timeout: 0.5
    # Period of the /diagnostics report [s]. double, read-only; allowed: [0.01, 3600.0].
    diagnostics_period: 1.0
    # Mass of a payload held by the end effector; 0 = none [kg]. double, runtime; allowed:
    # [0.0, 10000.0]; with the other payload.*, a physical body (see Payload).
    payload.mass: 0.0
    # Payload centre of mass in the end-effector frame [m]. double[3], runtime; allowed:
    # each in [-100.0, 100.0]; with the other payload.*, a physical body (see Payload).
    payload.com: [0.0, 0.0, 0.0]
    # Payload inertia about its CoM in end-effector axes: ixx, ixy, ixz, iyy, iyz, izz
    # [kg·m²]. double[6], runtime; allowed: finite; with the other payload.*, a physical
    # body (see Payload).
    payload.inertia: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    # ~/estimate_payload fits the quasi-static samples stamped at most this long before the
    # newest one [s]. double, runtime; allowed: [1.0, 3600.0].
    payload_estimation.window: 120.0
    # ~/trajectory_check is WARN when a trajectory's largest ratio of effort magnitude to
    # effort limit is above this (ERROR above 1). double, runtime; allowed: > 0.0; [0.0,
    # 1.0].
    trajectory.warn_ratio: 0.9
    # How ~/trajectory_retimed slows a trajectory down to fit: uniform (every time x
    # time_scale) or time_optimal (TOPP-RA under the effort and URDF velocity limits).
    # string, runtime; allowed: one of uniform, time_optimal.
    trajectory.retiming: uniform
    # time_optimal: no part of the path runs faster than planned (false: a retimed
    # trajectory is published for every trajectory, as fast as the limits allow). bool,
    # runtime.
    trajectory.no_faster_than_planned: true
    # Publish ~/jacobian (6 x n, base axes). bool, read-only.
    publish_jacobian: true
    # Publish ~/task_space_inertia (J B^-1 J^T)^-1 when J has full row rank. bool,
    # read-only.
    publish_task_space_inertia: true
