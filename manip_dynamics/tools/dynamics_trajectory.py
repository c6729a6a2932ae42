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

"""dynamics_trajectory: a planned trajectory's efforts, its check and a retiming that fits.

Offline, without a node: reads a dynamics_node params file (the model, gravity, payload,
friction and trajectory.* parameters exactly as the node would) and a
trajectory_msgs/JointTrajectory as YAML (the form ``ros2 topic pub`` takes), prints what
``~/trajectory_check`` would say, writes the efforts (``~/trajectory_efforts``) and, when
the node would publish one, the retimed trajectory (``~/trajectory_retimed``) as YAML;
``--plot`` draws each joint's |effort| / limit along time before and after.

Exit status: 0 within the effort limits (OK or WARN), 1 over them (ERROR), 2 for a
command-line, file or trajectory that cannot be served (one line on stderr).
"""

import argparse
import os
import sys
from typing import List
from typing import Optional

import numpy as np
import yaml

from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.trajectory import fit
from manip_dynamics.core.trajectory.assessment import assess
from manip_dynamics.core.trajectory.assessment import Assessment
from manip_dynamics.core.trajectory.assessment import RETIMINGS
from manip_dynamics.core.trajectory.efforts import PathDynamics
from manip_dynamics.node import trajectory_wire
from manip_dynamics.node.config import DEFAULT_FQN
from manip_dynamics.node.config import load_config

PROG = 'dynamics_trajectory'


class ToolError(Exception):
    """A problem to report in one line (exit 2)."""


def parse_args(argv: List[str]) -> argparse.Namespace:
    """Parse the command line."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split('\n')[0].split(
        ': ', 1)[1])
    parser.add_argument('--params-file', action='append', required=True, metavar='FILE',
                        help='dynamics_node params file (repeat to merge, as the node does)')
    parser.add_argument('--input', required=True, metavar='YAML',
                        help='the trajectory: a trajectory_msgs/JointTrajectory as YAML')
    parser.add_argument('--retiming', choices=RETIMINGS,
                        help="uniform or time_optimal (default: the params file's "
                        'trajectory.retiming)')
    parser.add_argument('--faster-than-planned', action='store_true',
                        help='time_optimal: let parts of the path run faster than planned '
                        '(trajectory.no_faster_than_planned: false)')
    parser.add_argument('--efforts', metavar='YAML',
                        help='where to write the efforts (default: <input>.efforts.yaml)')
    parser.add_argument('--retimed', metavar='YAML',
                        help='where to write the retimed trajectory (default: '
                        '<input>.retimed.yaml)')
    parser.add_argument('--plot', metavar='PNG', help='draw |effort| / limit per joint')
    parser.add_argument('--node-name', default=DEFAULT_FQN,
                        help="the node's full name, for the params file's sections and the "
                        f'status name (default {DEFAULT_FQN})')
    return parser.parse_args(argv)


def read_input(path: str) -> trajectory_wire.WireTrajectory:
    """Read a JointTrajectory from a YAML file (the first document of a stream)."""
    try:
        with open(path, encoding='utf-8') as stream:
            documents = [d for d in yaml.safe_load_all(stream) if d is not None]
    except OSError as err:
        raise ToolError(f'cannot read {path}: {err.strerror}') from None
    except yaml.YAMLError as err:
        raise ToolError(f'{path} is not YAML: {str(err).splitlines()[0]}') from None
    if not documents:
        raise ToolError(f'{path} is empty: give a JointTrajectory (joint_names, points)')
    try:
        return trajectory_wire.from_yaml_dict(documents[0])
    except trajectory_wire.WireError as err:
        raise ToolError(f'{path}: {err}') from None


def write_yaml(path: str, msg: trajectory_wire.WireTrajectory):
    """Write a JointTrajectory as YAML (lists of numbers in flow style)."""
    try:
        with open(path, 'w', encoding='utf-8') as stream:
            yaml.safe_dump(msg.to_yaml_dict(), stream, sort_keys=False,
                           default_flow_style=None, width=99)
    except OSError as err:
        raise ToolError(f'cannot write {path}: {err.strerror}') from None


def default_path(input_path: str, kind: str) -> str:
    """Return <input without .yaml>.<kind>.yaml."""
    stem, ext = os.path.splitext(input_path)
    return f'{stem}.{kind}{ext if ext in (".yaml", ".yml") else ".yaml"}'


def report(name: str, assessment: Assessment) -> str:
    """Return the check as the tool prints it: level and message, then the values."""
    lines = [f'{name}: {fit.LEVEL_NAMES[assessment.level]}: {assessment.message}']
    lines += [f'  {key}: {value}' for key, value in assessment.values()]
    return '\n'.join(lines)


def plot(path: str, assessment: Assessment, limits: np.ndarray):
    """Draw |effort| / limit per joint along time, for the input and the retimed trajectory."""
    from manip_dynamics.tools.figures import finish_grid
    from manip_dynamics.tools.figures import joint_grid

    traj = assessment.trajectory
    n = len(traj.joints)
    fig, axes, columns = joint_grid(n, 1.6, 1.0)
    ratios = fit.limit_ratios(assessment.efforts, limits)
    retimed = assessment.retimed
    after = None
    if retimed is not None and assessment.retimed_efforts is not None:
        after = fit.limit_ratios(assessment.retimed_efforts, limits)
    for j, name in enumerate(traj.joints):
        ax = axes[j]
        ax.plot(traj.t, ratios[:, j], color='tab:red', label='planned')
        if retimed is not None and after is not None:
            ax.plot(retimed.t, after[:, j], color='tab:blue', label='retimed')
        ax.axhline(1.0, color='black', linewidth=0.8)
        ax.set_ylabel(f'{name}\n|tau| / limit')
        if not np.isfinite(limits[j]):
            ax.text(0.5, 0.5, 'no effort limit', transform=ax.transAxes, ha='center')
    summary = axes[n]
    summary.plot(traj.t, ratios.max(axis=1), color='tab:red', label='planned')
    if retimed is not None and after is not None:
        summary.plot(retimed.t, after.max(axis=1), color='tab:blue', label='retimed')
    summary.axhline(1.0, color='black', linewidth=0.8)
    summary.set_ylabel('worst joint')
    summary.legend(loc='upper right')
    finish_grid(axes, n, columns)
    fig.suptitle(f'|effort| / limit along the trajectory (time_scale '
                 f'{assessment.check.time_scale.k:.4g})')
    fig.savefig(path)


def run(args: argparse.Namespace) -> int:
    """Do the work; return the exit status."""
    try:
        config = load_config(args.params_file, args.node_name)
    except DynamicsError as err:
        raise ToolError(str(err)) from None
    params = config.params.trajectory
    retiming = args.retiming or params.retiming
    no_faster = params.no_faster_than_planned and not args.faster_than_planned
    msg = read_input(args.input)
    dynamics = PathDynamics(config.model, config.friction)
    try:
        traj = trajectory_wire.to_trajectory(msg, dynamics.joints)
    except DynamicsError as err:
        raise ToolError(f'{args.input}: cannot be served: {err}') from None
    assessment = assess(dynamics, traj, params.warn_ratio, retiming, no_faster)
    print(report(f'{args.node_name}: trajectory', assessment))
    efforts_path = args.efforts or default_path(args.input, 'efforts')
    write_yaml(efforts_path, trajectory_wire.efforts_message(msg, assessment))
    print(f'wrote {efforts_path}: {traj.points} points with efforts, joints '
          f'{list(traj.joints)}')
    retimed = trajectory_wire.retimed_message(msg, assessment)
    if retimed is not None and assessment.retimed is not None:
        retimed_path = args.retimed or default_path(args.input, 'retimed')
        write_yaml(retimed_path, retimed)
        print(f'wrote {retimed_path}: {retimed.points} points, '
              f'{assessment.retimed.duration:.3f} s ({retiming})')
    if args.plot:
        plot(args.plot, assessment, dynamics.effort_limits)
        print(f'wrote {args.plot}')
    return 1 if assessment.level == fit.ERROR else 0


def main(argv: Optional[List[str]] = None) -> int:
    """Run dynamics_trajectory; exit 0 within limits, 1 over them, 2 on bad input."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        return run(args)
    except ToolError as err:
        print(f'{PROG}: {err}', file=sys.stderr)
        return 2
    except BrokenPipeError:  # the output piped into e.g. head, which has stopped reading
        sys.stderr.close()
        return 0


if __name__ == '__main__':
    sys.exit(main())
