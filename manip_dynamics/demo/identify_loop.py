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


"""make identify: excite, record, identify, on a simulated arm, with no robot.

Runs the three user commands of identification one after the other, as a user would on
a real arm, with ``demo_joint_states`` standing in for the robot:

1. ``dynamics_excitation`` writes an excitation for the configuration's arm;
2. ``demo_joint_states --simulated-arm SEED --trajectory`` plays it on a simulated arm
   whose inertials and friction differ from the configuration's
   (:mod:`manip_dynamics.demo.simulated_arm`), publishing what its sensors measure,
   while ``dynamics_record --bag`` records the joint states;
3. ``dynamics_identify`` identifies the bag and prints its before/after table.

The source and the recorder use a namespace of their own, so a robot's
``/joint_states`` on the same network is not recorded. Finally the identified model is
compared with the simulated arm's truth on a motion the bag does not contain, a check
only a simulation allows. Ctrl-C stops every child.
"""

import argparse
import os
import shutil
import subprocess
import sys
import time
from typing import List
from typing import Optional

import numpy as np

NAMESPACE = '/identify_demo'


def _script(name: str) -> str:
    path = os.path.join(os.path.dirname(sys.executable), name)
    return path if os.path.exists(path) else name


def _run(argv: List[str]) -> None:
    print('$ ' + ' '.join(argv), flush=True)
    done = subprocess.run(argv)
    if done.returncode != 0:
        raise SystemExit(done.returncode)


def truth_check(config: List[str], identified: str, seed: int) -> str:
    """Return the line comparing nominal and identified torques with the simulated arm's."""
    from manip_dynamics.demo.simulated_arm import NO_NOISE
    from manip_dynamics.demo.simulated_arm import SimulatedArm
    from manip_dynamics.node.config import load_config
    from manip_dynamics.tools.demo_motion import SinusoidTrajectory

    arm = SimulatedArm(config, seed=seed, noise=NO_NOISE)
    nominal = load_config(config)
    served = load_config([identified])
    trajectory = SinusoidTrajectory.from_model(nominal.model, fill=0.5, max_amplitude=0.8,
                                               frequency=0.15)
    q, qd, qdd = trajectory.sample(np.arange(0.0, 10.0, 0.01))
    truth = arm.torques(q, qd, qdd)

    def error(loaded) -> float:
        tau = np.array([loaded.model.compute(q[k], qd[k], qdd[k], friction=loaded.friction).tau
                        for k in range(q.shape[0])])
        return float(np.linalg.norm(tau - truth) / np.linalg.norm(truth))

    return (f'against the simulated arm itself, on a motion the bag does not hold (sinusoids, '
            f'10 s): nominal {100 * error(nominal):.2f} %, identified '
            f'{100 * error(served):.3f} % torque error')


def main(argv: Optional[List[str]] = None) -> int:
    """Run the loop (module doc)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--config', action='append', required=True,
                        help="the arm's dynamics_node params file (BASE)")
    parser.add_argument('--output-dir', default='identify', help='where everything goes')
    parser.add_argument('--duration', type=float, default=60.0, help='seconds of excitation')
    parser.add_argument('--rate', type=float, default=1000.0, help='joint-state rate [Hz]')
    parser.add_argument('--seed', type=int, default=1, help='which simulated arm')
    args = parser.parse_args(argv)
    start = time.monotonic()
    out = os.path.abspath(args.output_dir)
    os.makedirs(out, exist_ok=True)
    excitation = os.path.join(out, 'excitation.yaml')
    bag = os.path.join(out, 'bag')
    shutil.rmtree(bag, ignore_errors=True)
    files = [a for path in args.config for a in ('--params-file', path)]
    _run([_script('dynamics_excitation')] + files + ['--duration', f'{args.duration:g}',
                                                     '--output', excitation])
    source_argv = [_script('demo_joint_states')] + [a for path in args.config
                                                    for a in ('--config', path)] + [
        '--simulated-arm', str(args.seed), '--trajectory', excitation, '--rate',
        f'{args.rate:g}', '--no-wrench', '--push', '0', '--ros-args', '-r',
        f'__ns:={NAMESPACE}']
    print('$ ' + ' '.join(source_argv) + ' &', flush=True)
    source = subprocess.Popen(source_argv)
    try:
        _run([_script('dynamics_record'), '--bag', bag, '--topic', f'{NAMESPACE}/joint_states',
              '--duration', f'{args.duration + 1.0:g}'])
    finally:
        source.terminate()
        try:
            source.wait(10)
        except subprocess.TimeoutExpired:
            source.kill()
    identified = os.path.join(out, 'identified')
    _run([_script('dynamics_identify')] + files + ['--bag', bag, '--output-dir', identified,
                                                   '--topic', f'{NAMESPACE}/joint_states'])
    check = truth_check(args.config, os.path.join(identified, 'identified.yaml'), args.seed)
    print(f'make identify: {check}')
    print(f'make identify: done in {time.monotonic() - start:.0f} s; report: '
          f'{os.path.join(identified, "report.md")}')
    return 0


if __name__ == '__main__':
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit(130)
