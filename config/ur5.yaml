# dynamics_node on the Universal Robots UR5 (example-robot-data 'ur5'): the starting point
# for a real arm. It sets the robot; everything else is at its default (no friction,
# acceleration_source zero, no contact detection). config/reference.yaml lists every
# parameter with its default, unit and allowed values.
#   ros2 run manip_dynamics dynamics_node --ros-args --params-file <this file>
# Keyed /**/dynamics_node: it applies to a node named dynamics_node in any namespace.
/**/dynamics_node:
  ros__parameters:
    robot_model: ur5
    joints: [shoulder_pan_joint, shoulder_lift_joint, elbow_joint, wrist_1_joint,
             wrist_2_joint, wrist_3_joint]
    end_effector_frame: tool0          # h_e acts at this frame's origin
