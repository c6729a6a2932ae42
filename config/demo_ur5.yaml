# The demo's overrides for the UR5 (`make run ROBOT=ur5`, demo.launch.py robot:=ur5),
# applied on top of config/ur5.yaml (the node gets --params-file ur5.yaml
# --params-file demo_ur5.yaml): friction set and the demo source's exact accelerations
# (acceleration_source: topic), so every term of tau is non-zero, and contact thresholds,
# so the demo's push shows.
/**/dynamics_node:
  ros__parameters:
    friction:
      # Of the order of UR-sized harmonic-drive joints (larger base, shoulder and elbow
      # joints, smaller wrists): plausible values for a demo, not an identification.
      viscous: [0.5, 0.5, 0.4, 0.2, 0.2, 0.2]   # [N·m·s/rad]
      coulomb: [2.0, 2.0, 1.5, 0.8, 0.8, 0.8]   # [N·m]
      sign_epsilon: 0.2                         # [rad/s]
    acceleration_source: topic
    contact:
      torque_thresholds: [3.0, 3.0, 3.0, 3.0, 3.0, 3.0]  # [N·m]
