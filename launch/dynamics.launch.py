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


"""Launch dynamics_node with a robot's parameter file, in any namespace.

Examples::

    ros2 launch manip_dynamics dynamics.launch.py
    ros2 launch manip_dynamics dynamics.launch.py robot:=ur5 namespace:=left
    ros2 launch manip_dynamics dynamics.launch.py params_file:=/path/my_robot.yaml
    ros2 launch manip_dynamics dynamics.launch.py use_robot_description_topic:=true

Arguments (``ros2 launch manip_dynamics dynamics.launch.py --show-args``):

* ``robot`` (panda): serves ``config/<robot>.yaml`` of this package's share
  directory (panda or ur5);
* ``params_file`` (that robot config): a parameter file to serve instead;
  key it ``/**/dynamics_node:`` (or by the full node name) so that it applies
  in any namespace;
* ``namespace`` (empty): the node's namespace; its topics become
  ``/<namespace>/joint_states``, ``/<namespace>/dynamics_node/torques``, ...;
* ``use_sim_time`` (false): take time from ``/clock``;
* ``use_robot_description_topic`` (false): true beside robot_state_publisher,
  to take the URDF from its ``robot_description`` topic (the file's
  robot_description and urdf_path must then be empty);
* ``log_level`` (info): debug, info, warn, error or fatal.

``use_sim_time`` and ``use_robot_description_topic`` are given after the
parameter file, so these arguments win over the file's values. A ``robot`` or
``params_file`` that names no file stops the node with a one-line
``configuration error`` (it never falls back to the default robot).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch.substitutions import PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'manip_dynamics'


def generate_launch_description():
    """Return the launch arguments and the dynamics_node they configure."""
    # share/manip_dynamics/config/<robot> + '.yaml': a list of substitutions is
    # concatenated, which every Jazzy release of launch does (a list inside
    # PathJoinSubstitution only some).
    robot_config = [PathJoinSubstitution([FindPackageShare(PACKAGE), 'config',
                                          LaunchConfiguration('robot')]), '.yaml']
    arguments = [
        DeclareLaunchArgument(
            'robot', default_value='panda',
            description='robot whose config/<robot>.yaml to serve: panda or ur5'),
        DeclareLaunchArgument(
            'params_file', default_value=robot_config,
            description='parameter file to serve (default: config/<robot>.yaml of this '
            'package); key it /**/dynamics_node: to apply in any namespace'),
        DeclareLaunchArgument(
            'namespace', default_value='',
            description='namespace of the node, e.g. left: /left/joint_states in, '
            '/left/dynamics_node/torques out'),
        DeclareLaunchArgument(
            'use_sim_time', default_value='false',
            description='true: take time from /clock (simulation)'),
        DeclareLaunchArgument(
            'use_robot_description_topic', default_value='false',
            description='true: take the URDF from the robot_description topic of '
            'robot_state_publisher'),
        DeclareLaunchArgument(
            'log_level', default_value='info',
            description='log level of the node: debug, info, warn, error or fatal'),
    ]
    node = Node(
        package=PACKAGE,
        executable='dynamics_node',
        name='dynamics_node',
        namespace=LaunchConfiguration('namespace'),
        # The parameter file goes to the node itself, not through parameters=[...]:
        # launch_ros only warns about a path that is not a file (and can drop it), and the
        # node would then serve its defaults (the Panda) for a mistyped robot:= or params_file:=.
        # Given --params-file, the node exits with "configuration error: params file
        # <path>: No such file or directory" instead. It still comes before the dict
        # below, whose values therefore win.
        ros_arguments=['--params-file', LaunchConfiguration('params_file'),
                       '--log-level', LaunchConfiguration('log_level')],
        parameters=[{
            'use_sim_time': ParameterValue(LaunchConfiguration('use_sim_time'), value_type=bool),
            'use_robot_description_topic': ParameterValue(
                LaunchConfiguration('use_robot_description_topic'), value_type=bool),
        }],
        output='screen',
    )
    return LaunchDescription(arguments + [node])
