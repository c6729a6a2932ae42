# dynamics_node on the Franka Emika Panda (example-robot-data 'panda'): the starting point
# for a real arm. It sets the robot; everything else is at its default (no friction,
# acceleration_source zero, no contact detection). config/reference.yaml lists every
# parameter with its default, unit and allowed values.
#   ros2 run manip_dynamics dynamics_node --ros-args --params-file <this file>
# Keyed /**/dynamics_node: it applies to a node named dynamics_node in any namespace.
/**/dynamics_node:
  ros__parameters:
    robot_model: panda
    joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5,
             panda_joint6, panda_joint7]
    end_effector_frame: panda_hand     # h_e acts at this frame's origin
