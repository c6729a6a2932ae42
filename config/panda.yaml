# dynamics_node parameters for the Franka Emika Panda (example-robot-data 'panda').
# Start with: ros2 run manip_dynamics dynamics_node --ros-args --params-file <this file>
# Keyed /**/dynamics_node so it applies in any namespace (-r __ns:=/left, a launch namespace).
# Every parameter is listed with its unit in brackets (README "Parameters" is the reference).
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
      viscous: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # F_v per joint, >= 0 [N·m·s/rad (N·s/m)]
      coulomb: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # F_s per joint, >= 0 [N·m (N)]
      sign_epsilon: 0.0                # sign(qd) -> tanh(qd/eps); 0 = exact sign [rad/s]
    wrench_timeout: 0.5                # a wrench older than this is dropped; 0 = never [s]
    acceleration_source: zero          # zero | topic (~/reference_acceleration) | differentiate
    acceleration_filter_cutoff: 50.0   # low-pass cutoff for `differentiate` [Hz]
    external_torque_estimator: momentum_observer  # momentum_observer (no qdd) | inverse_dynamics
    observer_gain: 50.0                # K_O: time constant 1/K_O = 20 ms, 8 Hz bandwidth [1/s]
    contact:                           # contact detection on the estimated external torques
      torque_thresholds: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]  # per joint; 0 = off [N·m (N)]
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
