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


r"""dynamics_identify: the robot's own dynamic parameters from a bag, as a params file.

::

    dynamics_identify --params-file BASE.yaml --bag BAG --output-dir OUT \\
        [--topic /joint_states] [--start S] [--end S] [--validate BAG2]

BASE is the dynamics_node params file of the arm (read as the node reads it); BAG a
rosbag2 of its joint states with measured efforts, recorded while it moves (e.g. along
``dynamics_excitation``'s trajectory). OUT receives ``identified.urdf`` (the nominal
URDF with identified inertials), ``identified.yaml`` (BASE with that URDF and the
identified friction: serve it with ``--params-file``), ``report.md`` and
``identification.png`` (see :mod:`manip_dynamics.identification`). The files are
written into a temporary directory beside OUT and moved into place only when all are
written and the served model has been checked against the fit: OUT never holds a
partial result. Any problem is one line on stderr and a non-zero exit (2: the input,
1: no consistent fit).
"""

import argparse
import os
import shutil
import sys
import tempfile
import time
from typing import Dict
from typing import List
from typing import Optional

from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.identification import pipeline
from manip_dynamics.identification.bag import sha256
from manip_dynamics.identification.errors import IdentificationError
from manip_dynamics.identification.output import identified_urdf
from manip_dynamics.identification.output import identified_values
from manip_dynamics.identification.output import params_yaml
from manip_dynamics.identification.output import served_check
from manip_dynamics.identification.report import figure
from manip_dynamics.identification.report import markdown
from manip_dynamics.identification.signals import FilterSettings
from manip_dynamics.node.config import DEFAULT_FQN
from manip_dynamics.node.config import load_config

PROG = 'dynamics_identify'
OUTPUTS = ('identified.urdf', 'identified.yaml', 'report.md', 'identification.png')


def parse_args(argv: List[str]) -> argparse.Namespace:
    """Parse the command line."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split('\n')[0].split(
        ': ', 1)[1])
    parser.add_argument('--params-file', action='append', required=True, metavar='BASE',
                        help="the arm's dynamics_node params file (repeat: applied in order)")
    parser.add_argument('--bag', required=True, help='rosbag2 directory, or one .mcap / .db3')
    parser.add_argument('--output-dir', required=True, metavar='OUT',
                        help='directory to write (created; an earlier result is replaced)')
    parser.add_argument('--topic', default='/joint_states', help='JointState topic '
                        '(default /joint_states)')
    parser.add_argument('--start', type=float, help='use the bag from S seconds after its '
                        'first joint state')
    parser.add_argument('--end', type=float, help='use the bag up to S seconds after its '
                        'first joint state')
    parser.add_argument('--validate', metavar='BAG2', help='evaluate on this second bag '
                        '(the whole first bag is fitted) instead of the last 20 %%')
    parser.add_argument('--node', default=DEFAULT_FQN, help='the node name BASE configures '
                        f'(default {DEFAULT_FQN})')
    parser.add_argument('--cutoff', type=float, default=FilterSettings.cutoff,
                        help='low-pass cutoff [Hz] (default %(default)g)')
    parser.add_argument('--fit-rate', type=float, default=FilterSettings.fit_rate,
                        help='rate of the decimated samples [Hz] (default %(default)g)')
    parser.add_argument('--min-velocity', type=float, default=pipeline.MIN_VELOCITY,
                        help='leave out rows of a joint slower than this [rad/s] (default '
                        '%(default)g)')
    parser.add_argument('--max-condition', type=float, default=pipeline.MAX_CONDITION,
                        help='refuse data whose condition number is larger (default '
                        '%(default)g)')
    args = parser.parse_args(argv)
    if not (args.cutoff > 0.0 and args.fit_rate > 0.0 and args.max_condition > 1.0
            and args.min_velocity >= 0.0):
        parser.error('--cutoff and --fit-rate must be > 0, --max-condition > 1, '
                     '--min-velocity >= 0')
    if args.start is not None and args.end is not None and not args.end > args.start:
        parser.error('--end must be after --start')
    return args


def check_output_dir(out: str) -> None:
    """Refuse an OUT that is a file or holds files other than an earlier result's."""
    out = os.path.abspath(out)
    if os.path.exists(out):
        if not os.path.isdir(out):
            raise IdentificationError(f'--output-dir {out} is a file; give a directory')
        foreign = sorted(set(os.listdir(out)) - set(OUTPUTS))
        if foreign:
            raise IdentificationError(
                f'--output-dir {out} holds other files ({", ".join(foreign[:3])}); give a new '
                'or an earlier output directory')


def _prepare(out: str) -> str:
    """Check OUT can be written; return the temporary directory beside it."""
    check_output_dir(out)
    parent = os.path.dirname(os.path.abspath(out))
    try:
        os.makedirs(parent, exist_ok=True)
        return tempfile.mkdtemp(prefix=f'.{os.path.basename(out)}.', dir=parent)
    except OSError as err:
        raise IdentificationError(f'--output-dir {out}: cannot be written ({err})') from None


def check_writable(out: str) -> None:
    """Refuse an OUT that cannot be written, before the work: a trial directory beside it."""
    shutil.rmtree(_prepare(out), ignore_errors=True)


def _replace(temporary: str, out: str) -> None:
    """Move the finished directory to OUT (an earlier result there is removed)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(temporary, 0o777 & ~umask)  # as a new directory would be, not mkdtemp's 0700
    old = None
    if os.path.exists(out):
        old = tempfile.mkdtemp(prefix=f'.{os.path.basename(out)}.old.',
                               dir=os.path.dirname(out))
        os.rename(out, os.path.join(old, 'previous'))
    os.rename(temporary, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def write(identification: pipeline.Identification, out: str, command: str,
          inputs: Dict[str, str]) -> float:
    """Write OUT's files (module doc); return the served-model check's misfit [N·m]."""
    out = os.path.abspath(out)
    temporary = _prepare(out)
    try:
        urdf_path = os.path.join(temporary, 'identified.urdf')
        with open(urdf_path, 'w', encoding='utf-8') as stream:
            stream.write(identified_urdf(identification))
        final_urdf = os.path.join(out, 'identified.urdf')
        yaml_path = os.path.join(temporary, 'identified.yaml')
        base = ', '.join(f.path for f in identification.config.files)
        comment = (f'Written by {command}\nThe dynamics_node configuration of the identified '
                   f'arm: BASE ({base}) with urdf_path the identified URDF and the identified '
                   'friction; see report.md.')
        with open(yaml_path, 'w', encoding='utf-8') as stream:
            stream.write(params_yaml(identified_values(identification, final_urdf), comment))
        misfit = served_check(identification, yaml_path, urdf_path)
        figure(identification, os.path.join(temporary, 'identification.png'))
        outputs = {name: sha256([os.path.join(temporary, name)]) for name in OUTPUTS
                   if name != 'report.md'}
        with open(os.path.join(temporary, 'report.md'), 'w', encoding='utf-8') as stream:
            stream.write(markdown(identification, command, inputs, outputs, misfit))
        _replace(temporary, out)
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        raise
    return misfit


def summary(identification: pipeline.Identification) -> str:
    """Return the before/after table printed at the end."""
    ev = identification.evaluation
    names = identification.regressor.joint_names
    rms0, rms1 = ev.rms('nominal'), ev.rms('identified')
    width = max(len(n) for n in names)
    lines = [f'{"joint":<{width}}  RMS nominal [N·m]  RMS identified [N·m]']
    lines += [f'{name:<{width}}  {rms0[j]:17.4f}  {rms1[j]:20.4f}'
              for j, name in enumerate(names)]
    lines.append(f'{"all (relative)":<{width}}  {100 * ev.error("nominal"):16.3f}%  '
                 f'{100 * ev.error("identified"):19.3f}%')
    return '\n'.join(lines)


def run(args: argparse.Namespace, command: str) -> int:
    """Identify and write OUT; return the exit code."""
    start = time.monotonic()
    check_writable(args.output_dir)
    try:
        config = load_config(args.params_file, args.node)
    except DynamicsError as err:
        raise IdentificationError(f'--params-file: {err}') from None
    options = pipeline.Options(
        topic=args.topic, start=args.start, end=args.end, validate=args.validate,
        settings=FilterSettings(cutoff=args.cutoff, fit_rate=args.fit_rate),
        max_condition=args.max_condition, min_velocity=args.min_velocity)
    identification = pipeline.identify(config, args.bag, options)
    if identification.recording.bag.time_base != 'header stamp':
        print(f'{PROG}: warning: the header stamps of {args.topic} are zero; the record time '
              'is the time base', file=sys.stderr)
    files = [f.path for f in config.files]
    inputs = {path: sha256([path]) for path in files}
    inputs[args.bag] = sha256(identification.recording.bag.files)
    if args.validate and identification.validation is not None:
        inputs[args.validate] = sha256(identification.validation.bag.files)
    misfit = write(identification, args.output_dir, command, inputs)
    fit = identification.fit
    out = os.path.abspath(args.output_dir)
    print(f'{PROG}: {identification.regressor.n} joints from {identification.recording.raw} '
          f'joint states of {args.topic}; condition number {fit.condition:.3g}, '
          f'{identification.base.size} base parameters; held out: '
          f'{identification.evaluation.source}')
    print(summary(identification))
    print(f'{PROG}: wrote {out}/ ({", ".join(OUTPUTS)}; served model = fit within '
          f'{misfit:.1g} N·m) in {time.monotonic() - start:.1f} s\n'
          f'serve it: dynamics_node --ros-args --params-file {out}/identified.yaml')
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    """Run dynamics_identify; exit 0, 2 for a problem of the input, 1 for a failed fit."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parse_args(argv)
    command = ' '.join([PROG] + argv)
    try:
        return run(args, command)
    except IdentificationError as err:
        print(f'{PROG}: {err}', file=sys.stderr)
        return 2 if err.input_error else 1
    except DynamicsError as err:
        print(f'{PROG}: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'{PROG}: interrupted; nothing written', file=sys.stderr)
        return 130
    except Exception as err:  # noqa: B902 - one line, never a traceback
        print(f'{PROG}: internal error ({type(err).__name__}: {err}); nothing written, '
              'please report it', file=sys.stderr)
        return 1


if __name__ == '__main__':
    sys.exit(main())
