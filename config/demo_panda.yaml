# The demo's overrides for the Panda (`make run`, demo.launch.py), applied on top of
# config/panda.yaml (the node gets --params-file panda.yaml --params-file demo_panda.yaml):
# friction set and the demo source's exact accelerations (acceleration_source: topic), so
# every term of tau is non-zero, and contact thresholds, so the demo's push shows.
/**/dynamics_node:
  ros__parameters:
    friction:
      # F_s = half the span of the sigmoid friction identified by Gaz et al., "Dynamic
      # Identification of the Franka Emika Panda Robot With Retrieval of Feasible Parameters
      # Using Penalty-Based Optimization", IEEE RA-L 2019 (phi_1 / 2), and eps about 2 / phi_2,
      # its steepness; F_v is a small damping of the order of a harmonic drive's (that model
      # has none): plausible values for a demo, not an identification of your robot.
      viscous: [0.2, 0.2, 0.2, 0.2, 0.1, 0.1, 0.1]      # [N·m·s/rad]
      coulomb: [0.27, 0.44, 0.32, 0.64, 0.42, 0.15, 0.28]  # [N·m]
      sign_epsilon: 0.2                                 # [rad/s]
    acceleration_source: topic
    contact:
      torque_thresholds: [2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]  # [N·m]
