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


"""dynamics_terms: print every term of the equation of motion at one state.

A ROS-free check of the model a node would serve, e.g.::

    dynamics_terms --robot panda --q 0 -0.5 0 -2 0 1.5 0.8 --qd 0.1 0 0 0 0 0 0
"""

import argparse
import sys

import numpy as np

from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.model import DynamicsModel


def parse_args(argv):
    """Parse the command line."""
    parser = argparse.ArgumentParser(prog='dynamics_terms', description=__doc__.split('\n')[1])
    source = parser.add_mutually_exclusive_group()
    source.add_argument('--robot', default='panda', help='example-robot-data name (panda)')
    source.add_argument('--urdf', help='URDF file path')
    parser.add_argument('--joints', nargs='+', help='joint names (default: the arm chain)')
    parser.add_argument('--q', nargs='+', type=float, help='positions [rad] (default: mid-range)')
    parser.add_argument('--qd', nargs='+', type=float, help='velocities [rad/s] (default 0)')
    parser.add_argument('--qdd', nargs='+', type=float, help='accelerations [rad/s^2]')
    parser.add_argument('--wrench', nargs=6, type=float, metavar='H',
                        help='h_e = fx fy fz mx my mz exerted by the end effector [N, N·m]')
    parser.add_argument('--wrench-frame', help='frame of the wrench axes (default: base)')
    parser.add_argument('--viscous', nargs='+', type=float, help='F_v per joint')
    parser.add_argument('--coulomb', nargs='+', type=float, help='F_s per joint')
    return parser.parse_args(argv)


def sample_state(model):
    """Return a representative q: the middle of each joint's range, else 0."""
    lower, upper = model.position_limits
    finite = np.isfinite(lower) & np.isfinite(upper)
    return np.where(finite, 0.5 * (np.where(finite, lower, 0) + np.where(finite, upper, 0)), 0)


def report(model, terms):
    """Return the terms as a readable text table."""
    lines = [f'model: {model.source}; base frame {model.base_frame}; end effector '
             f'{model.end_effector_frame}; gravity {model.gravity.tolist()} m/s^2',
             f'{"joint":<22}{"q":>9}{"qd":>9}{"g":>10}{"C qd":>10}{"friction":>10}'
             f'{"J^T h_e":>10}{"tau":>10}']
    for i, name in enumerate(model.joint_names):
        lines.append(f'{name:<22}{terms.q[i]:9.3f}{terms.qd[i]:9.3f}{terms.g[i]:10.3f}'
                     f'{terms.coriolis[i]:10.3f}{terms.friction[i]:10.3f}'
                     f'{terms.external[i]:10.3f}{terms.tau[i]:10.3f}')
    with np.printoptions(precision=3, suppress=True, linewidth=120):
        lines.append(f'B(q) [kg·m^2] =\n{terms.B}')
        lines.append(f'C(q, qd) =\n{terms.C}')
    lines.append(f'kinetic energy T = {terms.kinetic:.6f} J; potential energy U = '
                 f'{terms.potential:.6f} J')
    return '\n'.join(lines)


def main(argv=None):
    """Print the terms; exit 2 with one line on bad input."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        options = {'joints': args.joints}
        if args.urdf:
            model = DynamicsModel.from_urdf_file(args.urdf, **options)
        else:
            model = DynamicsModel.from_robot_name(args.robot, **options)
        n = model.n
        friction = None
        if args.viscous or args.coulomb:
            friction = Friction(args.viscous or np.zeros(n), args.coulomb or np.zeros(n),
                                names=model.joint_names)
        q = args.q if args.q is not None else sample_state(model)
        terms = model.compute(q, args.qd, args.qdd, args.wrench, args.wrench_frame, friction)
    except DynamicsError as err:
        print(f'dynamics_terms: {err}', file=sys.stderr)
        return 2
    print(report(model, terms))
    return 0


if __name__ == '__main__':
    sys.exit(main())
