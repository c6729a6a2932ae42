# The dynamics_node parameters of doc/trajectories.md's worked example: the Panda holding a
# 5 kg tool 10 cm beyond the hand (its rated payload is 3 kg), with the demo friction
# (config/demo_panda.yaml).
/**/dynamics_node:
  ros__parameters:
    robot_model: panda
    friction:
      viscous: [0.2, 0.2, 0.2, 0.2, 0.1, 0.1, 0.1]         # [N·m·s/rad]
      coulomb: [0.27, 0.44, 0.32, 0.64, 0.42, 0.15, 0.28]  # [N·m]
      sign_epsilon: 0.2                                    # [rad/s]
    payload:
      mass: 5.0                 # [kg]
      com: [0.0, 0.0, 0.1]      # [m], end-effector frame
