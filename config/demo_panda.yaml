# dynamics_node parameters for the demo on the Franka Emika Panda (`make run`, demo.launch.py):
# config/panda.yaml with friction set and the exact reference accelerations of the demo source
# (acceleration_source: topic), so every term of tau is non-zero. For a real robot start from
# config/panda.yaml and identify your own friction.
# Keyed /**/dynamics_node: it applies to a node named dynamics_node in any namespace.
/**/dynamics_node:
  ros__parameters:
    # --- model source (read-only; first non-empty wins) ---
    robot_description: ''              # URDF text
    urdf_path: ''                      # URDF file path
    use_robot_description_topic: false # wait for the robot_description topic (transient local)
    robot_model: panda                 # example-robot-data robot name
    # --- coordinates and frames (read-only) ---
    joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
    locked_joint_positions:            # joints not in `joints` are locked here; default: neutral
      panda_finger_joint1: 0.0         # [rad or m]
      panda_finger_joint2: 0.0         # [rad or m]
    end_effector_frame: panda_hand     # h_e acts at this frame's origin
    armature: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # reflected rotor inertia per joint [kg·m²]
    command_joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
    # --- runtime-changeable (ros2 param set) ---
    gravity: [0.0, 0.0, -9.81]         # g0 in the base frame panda_link0 [m/s²]
    friction:
      # F_s = half the span of the sigmoid friction identified by Gaz et al., "Dynamic
      # Identification of the Franka Emika Panda Robot With Retrieval of Feasible Parameters
      # Using Penalty-Based Optimization", IEEE RA-L 2019 (phi_1 / 2), and eps about 2 / phi_2,
      # its steepness; F_v is a small damping of the order of a harmonic drive's (that model
      # has none): plausible values for a demo, not an identification of your robot.
      viscous: [0.2, 0.2, 0.2, 0.2, 0.1, 0.1, 0.1]  # F_v per joint, >= 0 [N·m·s/rad (N·s/m)]
      coulomb: [0.27, 0.44, 0.32, 0.64, 0.42, 0.15, 0.28]  # F_s per joint, >= 0 [N·m (N)]
      sign_epsilon: 0.2                # sign(qd) -> tanh(qd/eps); 0 = exact sign [rad/s]
    wrench_timeout: 0.5                # a wrench older than this is dropped; 0 = never [s]
    acceleration_source: topic         # zero | topic (~/reference_acceleration) | differentiate
    acceleration_filter_cutoff: 50.0   # low-pass cutoff for `differentiate` [Hz]
    external_torque_estimator: momentum_observer  # momentum_observer (no qdd) | inverse_dynamics
    observer_gain: 50.0                # K_O: time constant 1/K_O = 20 ms, 8 Hz bandwidth [1/s]
    contact:                           # contact detection on the estimated external torques
      torque_thresholds: [2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]  # per joint; 0 = off (the demo push shows) [N·m (N)]
      release_ratio: 0.5               # contact ends below ratio x threshold (hysteresis)
      force_threshold: 0.0             # on the estimated force norm; 0 = off [N]
    wrench_estimate_damping: 0.01      # damped least squares of ~/estimated_wrench [m or 1]
    wrench_estimate_directions: [force.x, force.y, force.z, torque.x, torque.y, torque.z]  # estimated
    estimated_wrench_frame: base       # base | end_effector: axes of ~/estimated_wrench
    command_excludes_gravity: false    # true: ~/effort_command = tau - g (Franka compensates g)
    command_clamp_to_limits: false     # true: clamp ~/effort_command to the URDF effort limits
    joint_state_timeout: 0.5           # no joint_states for longer: warning + stale diagnostic [s]
    diagnostics_period: 1.0            # period of /diagnostics (read-only) [s]
    payload:                           # a body held by the end effector (runtime)
      mass: 0.0                        # 0 = none [kg]
      com: [0.0, 0.0, 0.0]             # CoM in the end-effector frame [m]
      inertia: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # ixx ixy ixz iyy iyz izz about the CoM [kg·m²]
    payload_estimation:
      window: 120.0                    # ~/estimate_payload fits the still samples of this last span [s]
    publish_jacobian: true             # ~/jacobian, 6 x n in base axes (read-only)
    publish_task_space_inertia: true   # ~/task_space_inertia when J has full row rank (read-only)
