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


r"""dynamics_excitation: a motion that excites every base parameter, within the limits.

::

    dynamics_excitation --params-file BASE.yaml --duration 60 --output excitation.yaml
    dynamics_excitation --params-file BASE.yaml --duration 60 \\
        --publish /joint_trajectory_controller/joint_trajectory

An optimised finite Fourier series per joint
(:mod:`manip_dynamics.identification.excitation`) that starts and ends at rest at the
start pose, stays inside the position limits (less a margin), the velocity and
acceleration limits (the URDF's velocity limits times 0.5 and 3 rad/s^2 unless given)
and the URDF effort limits times ``--effort-fraction`` along the path (checked with
BASE's model, payload included), and has a small condition number of the base
regressor. The start pose is ``--pose``, the arm's current pose (``--current-pose``:
the first message on a JointState topic; implied by ``--publish``), or else the middle
of the position limits. It is written as a trajectory_msgs/JointTrajectory in YAML
(``--output``) and/or published once to a joint_trajectory_controller (``--publish``,
after its subscription is matched). The condition number is printed.
"""

import argparse
import sys
import time
from typing import List
from typing import Optional

import numpy as np

from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.identification import excitation
from manip_dynamics.identification.base import base_parameters
from manip_dynamics.identification.errors import IdentificationError
from manip_dynamics.identification.pipeline import regressor_of
from manip_dynamics.node.config import DEFAULT_FQN
from manip_dynamics.node.config import load_config

PROG = 'dynamics_excitation'


def parse_args(argv: List[str]) -> argparse.Namespace:
    """Parse the command line (ROS arguments removed)."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split('\n')[0].split(
        ': ', 1)[1], epilog='ROS arguments (e.g. a namespace) go after --ros-args.')
    parser.add_argument('--params-file', action='append', required=True, metavar='BASE',
                        help="the arm's dynamics_node params file (repeat: applied in order)")
    parser.add_argument('--duration', type=float, default=60.0,
                        help='seconds of motion (whole periods; default 60)')
    parser.add_argument('--output', '-o', help='JointTrajectory YAML file to write')
    parser.add_argument('--publish', metavar='TOPIC', help='publish the trajectory once to '
                        'this joint_trajectory_controller topic (starts at the current pose)')
    parser.add_argument('--pose', type=float, nargs='+', metavar='Q',
                        help='start and end pose, one value per joint [rad or m]')
    parser.add_argument('--current-pose', nargs='?', const='/joint_states', metavar='TOPIC',
                        help='start at the pose of the first message on TOPIC '
                        '(default /joint_states)')
    parser.add_argument('--period', type=float, default=excitation.PERIOD,
                        help='period of the base frequency [s] (default %(default)g)')
    parser.add_argument('--harmonics', type=int, default=excitation.HARMONICS,
                        help='harmonics per joint (default %(default)d)')
    parser.add_argument('--max-velocity', type=float, nargs='+', metavar='V',
                        help='|qd| limit [rad/s]: one value, or one per joint (default '
                        f"{excitation.VELOCITY_FRACTION:g} x the URDF's)")
    parser.add_argument('--max-acceleration', type=float, nargs='+', metavar='A',
                        help='|qdd| limit [rad/s^2]: one value or one per joint (default '
                        f'{excitation.ACCELERATION:g})')
    parser.add_argument('--effort-fraction', type=float, default=excitation.EFFORT_FRACTION,
                        help='largest torque as a fraction of the URDF effort limit '
                        '(default %(default)g)')
    parser.add_argument('--rate', type=float, default=10.0,
                        help='points per second in the trajectory (default 10)')
    parser.add_argument('--iterations', type=int, default=10,
                        help='optimiser iterations (default 10; 0: best random start)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the random starts')
    parser.add_argument('--node', default=DEFAULT_FQN,
                        help=f'the node name BASE configures (default {DEFAULT_FQN})')
    parser.add_argument('--timeout', type=float, default=10.0,
                        help='seconds to wait for the pose or the controller (default 10)')
    args = parser.parse_args(argv)
    if not (args.output or args.publish):
        parser.error('give --output FILE and/or --publish TOPIC')
    if not (args.duration > 0.0 and args.period > 0.0 and args.rate > 0.0
            and args.harmonics >= 3 and 0.0 < args.effort_fraction <= 1.0):
        parser.error('--duration, --period, --rate must be > 0, --harmonics >= 3 and '
                     '--effort-fraction in (0, 1]')
    if args.pose is not None and args.current_pose is not None:
        parser.error('give --pose or --current-pose, not both')
    return args


def _wait_for(node, done, timeout: float, what: str) -> None:
    import rclpy

    deadline = time.monotonic() + timeout
    while not done():
        if time.monotonic() > deadline:
            raise IdentificationError(f'{what} within {timeout:g} s')
        rclpy.spin_once(node, timeout_sec=0.05)


def current_pose(node, topic: str, joints, timeout: float) -> np.ndarray:
    """Return the positions of ``joints`` in the first JointState on ``topic`` naming them."""
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    found: List[np.ndarray] = []

    def take(msg: JointState) -> None:
        where = {name: i for i, name in enumerate(msg.name)}
        if not found and all(j in where for j in joints) and len(msg.position) == len(msg.name):
            found.append(np.array([msg.position[where[j]] for j in joints]))

    subscription = node.create_subscription(JointState, topic, take, qos_profile_sensor_data)
    _wait_for(node, lambda: bool(found), timeout,
              f'no JointState naming {list(joints)} on {topic}')
    node.destroy_subscription(subscription)
    return found[0]


def publish(node, topic: str, joints, trajectory: excitation.FourierTrajectory, rate: float,
            timeout: float) -> int:
    """Publish the trajectory once as a JointTrajectory; return its number of points."""
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory
    from trajectory_msgs.msg import JointTrajectoryPoint

    steps = max(1, int(round(trajectory.duration * rate)))
    t = np.linspace(0.0, trajectory.duration, steps + 1)
    q, qd, qdd = trajectory.sample(t)
    msg = JointTrajectory(joint_names=list(joints))
    for k in range(t.size):
        ns = int(round(t[k] * 1e9))
        msg.points.append(JointTrajectoryPoint(
            positions=q[k].tolist(), velocities=qd[k].tolist(), accelerations=qdd[k].tolist(),
            time_from_start=Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)))
    publisher = node.create_publisher(JointTrajectory, topic, 1)
    _wait_for(node, lambda: publisher.get_subscription_count() > 0, timeout,
              f'no subscriber (joint_trajectory_controller) on {topic}')
    publisher.publish(msg)
    _wait_for(node, lambda: publisher.wait_for_all_acked(), timeout, 'not acknowledged')
    return t.size


def run(argv: List[str], args: argparse.Namespace) -> int:
    """Optimise, then write and/or publish; return the exit code."""
    start = time.monotonic()
    try:
        config = load_config(args.params_file, args.node)
    except DynamicsError as err:
        raise IdentificationError(f'--params-file: {err}') from None
    model = config.model
    limits = excitation.limits_of(model, args.max_velocity, args.max_acceleration,
                                  args.effort_fraction)
    node = None
    use_ros = args.publish or args.current_pose is not None
    if use_ros:
        import rclpy

        rclpy.init(args=argv)
        node = rclpy.create_node('dynamics_excitation')
    try:
        if args.pose is not None:
            q0 = np.array(args.pose, dtype=float)
            if q0.size != model.n:
                raise IdentificationError(f'--pose: {q0.size} values for {model.n} joints '
                                          f'{list(model.joint_names)}')
            where = 'given'
        elif node is not None:
            topic = args.current_pose or '/joint_states'
            q0 = current_pose(node, topic, model.joint_names, args.timeout)
            where = f'current, from {topic}'
        else:
            q0 = 0.5 * (limits.lower + limits.upper)
            q0 = np.where(np.isfinite(q0), q0, 0.0)
            where = 'the middle of the position limits'
        regressor = regressor_of(config)
        base = base_parameters(regressor)
        found = excitation.optimise(model, config.friction, regressor, base, q0, limits,
                                    args.duration, args.period, args.harmonics,
                                    args.iterations, args.seed)
        trajectory = found.trajectory
        text = (f'{PROG}: condition number {found.condition:.4g} (column-scaled base '
                f'regressor, {base.size} base parameters) over {trajectory.duration:g} s '
                f'({trajectory.periods} x {trajectory.period:g} s), start pose {where}')
        if args.output:
            comment = (f'{" ".join([PROG] + argv[1:])}\ncondition number '
                       f'{found.condition:.4g}; start and end at rest at '
                       f'{np.round(q0, 4).tolist()}; publish with dynamics_excitation '
                       '--publish, or ros2 topic pub --once TOPIC '
                       'trajectory_msgs/msg/JointTrajectory "$(cat FILE)"')
            with open(args.output, 'w', encoding='utf-8') as stream:
                stream.write(excitation.trajectory_yaml(model.joint_names, trajectory,
                                                        args.rate, comment))
            text += f'; wrote {args.output}'
        if args.publish:
            points = publish(node, args.publish, model.joint_names, trajectory, args.rate,
                             args.timeout)
            text += f'; published {points} points on {args.publish}'
    finally:
        if node is not None:
            import rclpy

            node.destroy_node()
            rclpy.try_shutdown()
    print(text + f' ({time.monotonic() - start:.1f} s)')
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    """Run dynamics_excitation; exit 0, or 2 with one line on a problem."""
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv if argv is None else argv)
    args = parse_args(remove_ros_args(argv)[1:])
    try:
        return run(argv, args)
    except (IdentificationError, DynamicsError, OSError) as err:
        print(f'{PROG}: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
