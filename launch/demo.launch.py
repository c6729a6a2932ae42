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


"""Launch the demo: dynamics_node on a demo config, a joint-state source and the live view.

What ``make run`` shows, as a ROS 2 launch file::

    ros2 launch manip_dynamics demo.launch.py
    ros2 launch manip_dynamics demo.launch.py robot:=ur5 namespace:=right

Three nodes in ``namespace``: ``dynamics_node`` on ``config/<robot>.yaml`` with the
demo's overrides ``config/demo_<robot>.yaml`` (friction set, ``acceleration_source:
topic``, contact thresholds), ``demo_joint_states`` (a smooth
trajectory of that robot on ``joint_states`` at ``rate`` Hz, its analytic
accelerations on ``dynamics_node/reference_acceleration`` and a switched wrench
on ``dynamics_node/external_wrench``), so that every term of tau is non-zero,
and ``dynamics_live_view``, the table of the terms. The live view gets a
pseudo-terminal (``emulate_tty``), so it redraws in place in the terminal of
``ros2 launch``, each line after launch's ``[dynamics_live_view-3]`` prefix.
For a view of its own, launch with ``live_view:=false`` and run
``ros2 run manip_dynamics dynamics_live_view`` (with ``--ros-args -r
__ns:=/<namespace>`` under a namespace) in a second terminal.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch.substitutions import PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'manip_dynamics'


def generate_launch_description():
    """Return the launch arguments and the three nodes of the demo."""
    namespace = LaunchConfiguration('namespace')
    # share/manip_dynamics/config/<robot>.yaml and demo_<robot>.yaml, by concatenation
    # (see dynamics.launch.py).
    config = PathJoinSubstitution([FindPackageShare(PACKAGE), 'config'])
    robot_config = [config, '/', LaunchConfiguration('robot'), '.yaml']
    demo_config = [config, '/demo_', LaunchConfiguration('robot'), '.yaml']
    arguments = [
        DeclareLaunchArgument(
            'robot', default_value='panda', choices=['panda', 'ur5'],
            description='robot of the demo: panda or ur5 (serves config/<robot>.yaml with '
            'config/demo_<robot>.yaml)'),
        DeclareLaunchArgument(
            'namespace', default_value='', description='namespace of the three nodes'),
        DeclareLaunchArgument(
            'rate', default_value='500', description='joint states per second [Hz]'),
        DeclareLaunchArgument(
            'refresh', default_value='4', description='live view tables per second [Hz]'),
        DeclareLaunchArgument(
            'live_view', default_value='true',
            description='false: no live view (run dynamics_live_view in a terminal of its own)'),
    ]
    node = Node(
        package=PACKAGE,
        executable='dynamics_node',
        name='dynamics_node',
        namespace=namespace,
        # Handed to the node itself, so that a robot without a demo config stops it with a
        # configuration error instead of serving the defaults (see dynamics.launch.py).
        ros_arguments=['--params-file', robot_config, '--params-file', demo_config],
        output='screen',
    )
    source = Node(
        package=PACKAGE,
        executable='demo_joint_states',
        name='demo_joint_states',
        namespace=namespace,
        arguments=['--robot', LaunchConfiguration('robot'), '--rate', LaunchConfiguration('rate'),
                   '--node', 'dynamics_node', '--reference-acceleration',
                   '--config', robot_config, '--config', demo_config],
        output='screen',
    )
    view = Node(
        package=PACKAGE,
        executable='dynamics_live_view',
        name='dynamics_live_view',
        namespace=namespace,
        arguments=['--node', 'dynamics_node', '--refresh', LaunchConfiguration('refresh')],
        output='screen',
        emulate_tty=True,
        condition=IfCondition(LaunchConfiguration('live_view')),
    )
    return LaunchDescription(arguments + [node, source, view])
