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


"""dynamics_plot: tau along a trajectory, split into its terms, and the energies, as a PNG.

One panel per joint shows tau and its contributions, inertial B qdd,
Coriolis C qd, gravity g, friction and external J^T h_e; the last panel
shows the kinetic and potential energy. The data comes from one of:

* the core, offline, along a generated smooth trajectory (no ROS needed)::

      dynamics_plot --robot panda --duration 10 --output dynamics_panda.png

* a recording of a running dynamics_node's topics (``dynamics_record``)::

      dynamics_plot --from-recording recording.npz --output recording.png

* a recording made on the spot (runs ``dynamics_record`` for SECONDS)::

      dynamics_plot --record 5 --output live.png

``--scenario push`` plots instead a push while the arm moves, simulated with the core
(:mod:`manip_dynamics.tools.push`): per joint, the true external torque J^T h_e, the
momentum observer's estimate and the inverse-dynamics estimate with qdd = 0, with the
contact flag::

      dynamics_plot --scenario push --robot panda --output doc/push.png

Whatever the source, the plotted terms are :data:`TERMS` and they add up
to tau sample by sample. Drawing uses matplotlib's Agg canvas: no display.

Arguments are checked before anything is computed or recorded (finite numbers, at
most :data:`MAX_SAMPLES` samples offline, a node name, files that can be written; a
``--save-recording`` without ``.npz`` gets it). A Ctrl-C (SIGINT, or SIGTERM) while
``--record`` records ends the recording early: what was recorded is plotted. A
recording that cannot be plotted is kept, and the error line says where.
"""

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile

import numpy as np

from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.tools import push
from manip_dynamics.tools.arguments import file_to_write
from manip_dynamics.tools.arguments import finite
from manip_dynamics.tools.arguments import in_range
from manip_dynamics.tools.arguments import positive
from manip_dynamics.tools.arguments import ros_name
from manip_dynamics.tools.demo_motion import SAMPLE_WRENCH
from manip_dynamics.tools.demo_motion import SinusoidTrajectory
from manip_dynamics.tools.demo_motion import wrench_is_on
from manip_dynamics.tools.figures import finish_grid
from manip_dynamics.tools.figures import joint_grid

#: The contributions of tau, in plotting order: (data key, label, colour).
TERMS = (
    ('inertial', 'inertial B qdd', 'tab:blue'),
    ('coriolis', 'Coriolis C qd', 'tab:orange'),
    ('gravity', 'gravity g', 'tab:green'),
    ('friction', 'friction', 'tab:red'),
    ('external', 'external J^T h_e', 'tab:purple'),
)
#: Per-sample arrays (N x n) every data set holds, besides t, kinetic, potential.
JOINT_ARRAYS = ('q', 'qd', 'tau') + tuple(key for key, _, _ in TERMS)
TAU_LABEL = 'tau'
#: Most samples (duration x rate + 1) an offline plot computes.
MAX_SAMPLES = 1_000_000


class RecordingError(ValueError):
    """A recording file is missing, unreadable or inconsistent."""


def trajectory_data(model, duration=10.0, rate=200.0, friction=None, wrench=SAMPLE_WRENCH,
                    wrench_on=2.0, wrench_off=2.0, trajectory=None):
    """Compute every term along a smooth trajectory with the core.

    Args:
        model: A :class:`DynamicsModel`.
        duration: Length of the trajectory [s].
        rate: Samples per second [Hz].
        friction: A :class:`Friction` (default: none).
        wrench: h_e in base axes [N, N·m] applied while switched on, or None.
        wrench_on: Seconds on per cycle [s].
        wrench_off: Seconds off per cycle [s].
        trajectory: A :class:`SinusoidTrajectory` (default: inside the model's limits).

    Returns:
        dict: ``t`` (N,) [s], ``joint_names``, the N x n arrays of
        :data:`JOINT_ARRAYS` plus ``qdd``, ``kinetic`` and ``potential`` (N,) [J].
    """
    trajectory = trajectory or SinusoidTrajectory.from_model(model)
    t = np.arange(int(round(duration * rate)) + 1) / rate
    q, qd, qdd = trajectory.sample(t)
    on = wrench_is_on(t, wrench_on, wrench_off) if wrench is not None else np.zeros(t.size, bool)
    n = model.n
    out = {key: np.empty((t.size, n)) for key in JOINT_ARRAYS}
    kinetic = np.empty(t.size)
    potential = np.empty(t.size)
    for k in range(t.size):
        terms = model.compute(q[k], qd[k], qdd[k], wrench if on[k] else None, None, friction)
        out['q'][k] = terms.q
        out['qd'][k] = terms.qd
        out['tau'][k] = terms.tau
        out['inertial'][k] = terms.B @ terms.qdd
        out['coriolis'][k] = terms.coriolis
        out['gravity'][k] = terms.g
        out['friction'][k] = terms.friction
        out['external'][k] = terms.external
        kinetic[k] = terms.kinetic
        potential[k] = terms.potential
    out.update(t=t, qdd=qdd, kinetic=kinetic, potential=potential,
               joint_names=list(model.joint_names), source=model.source)
    return out


def load_recording(path):
    """Read a ``dynamics_record`` .npz into the same dict as :func:`trajectory_data`.

    The inertial part is recomputed as tau minus every other term, so the
    contributions add up to tau whatever the recorder stored.

    Raises:
        RecordingError: the file is missing, lacks an array or sizes disagree.
    """
    try:
        with np.load(path, allow_pickle=False) as npz:
            raw = {key: npz[key] for key in npz.files}
    except (OSError, ValueError) as err:
        raise RecordingError(f'{path}: cannot read a .npz recording ({err})') from err
    required = ('t', 'joint_names', 'q', 'qd', 'tau', 'coriolis', 'gravity', 'friction',
                'external', 'kinetic', 'potential')
    missing = [key for key in required if key not in raw]
    if missing:
        raise RecordingError(f'{path}: not a dynamics_record file, missing {missing}')
    t = np.asarray(raw['t'], dtype=float).reshape(-1)
    names = [str(name) for name in raw['joint_names']]
    if t.size < 2:
        raise RecordingError(f'{path}: {t.size} samples; need at least 2')
    data = {'t': t, 'joint_names': names,
            'source': str(raw['node']) if 'node' in raw else os.path.basename(path)}
    for key in ('q', 'qd', 'tau', 'coriolis', 'gravity', 'friction', 'external'):
        value = np.asarray(raw[key], dtype=float)
        if value.shape != (t.size, len(names)):
            raise RecordingError(f'{path}: {key} has shape {value.shape}, expected '
                                 f'{(t.size, len(names))} (samples x joints)')
        data[key] = value
    for key in ('kinetic', 'potential'):
        value = np.asarray(raw[key], dtype=float).reshape(-1)
        if value.size != t.size:
            raise RecordingError(f'{path}: {key} has {value.size} samples, t has {t.size}')
        data[key] = value
    data['inertial'] = data['tau'] - (data['coriolis'] + data['gravity'] + data['friction']
                                      + data['external'])
    if 'qdd' in raw:
        data['qdd'] = np.asarray(raw['qdd'], dtype=float)
    return data


def make_figure(data, title=None):
    """Draw tau and its contributions per joint, and the energies; return the Figure.

    Each joint's axes hold one line per entry of :data:`TERMS` (labelled as
    there) and one labelled :data:`TAU_LABEL`.
    """
    names = data['joint_names']
    n = len(names)
    t = data['t']
    fig, axes, columns = joint_grid(n, 2.4, 0.8)
    for i, name in enumerate(names):
        ax = axes[i]
        for key, label, colour in TERMS:
            ax.plot(t, data[key][:, i], color=colour, linewidth=1.0, label=label)
        ax.plot(t, data['tau'][:, i], color='black', linewidth=1.8, label=TAU_LABEL)
        ax.axhline(0.0, color='0.7', linewidth=0.6, zorder=0)
        ax.set_title(name, fontsize=10)
        ax.set_ylabel('torque [N·m]')
        ax.grid(True, linewidth=0.3)
    energy = axes[n]
    energy.plot(t, data['potential'], color='tab:brown', label='potential U')
    energy.set_ylabel('U [J]', color='tab:brown')
    energy.set_title('energy', fontsize=10)
    energy.grid(True, linewidth=0.3)
    kinetic = energy.twinx()
    kinetic.plot(t, data['kinetic'], color='tab:cyan', label='kinetic T')
    kinetic.set_ylabel('T [J]', color='tab:cyan')
    energy.legend(handles=energy.get_lines() + kinetic.get_lines(), loc='upper right',
                  fontsize=8)
    finish_grid(axes, n, columns)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc='outside lower center', ncols=len(labels), fontsize=9)
    fig.suptitle(title or f'tau = B qdd + C qd + g + friction + J^T h_e: '
                 f'{data.get("source", "")}', fontsize=11)
    return fig


def write_png(data, output, title=None):
    """Draw :func:`make_figure` into the PNG file ``output``."""
    directory = os.path.dirname(os.path.abspath(output))
    os.makedirs(directory, exist_ok=True)
    make_figure(data, title).savefig(output, format='png')


def record(seconds, node, output, timeout):
    """Run ``dynamics_record`` for ``seconds`` into ``output``; return whether it was stopped.

    A SIGINT or SIGTERM meanwhile (a terminal's Ctrl-C reaches both processes) is
    passed on to the recorder as a SIGINT, which ends its recording early and writes
    what it has; this process waits for that instead of being interrupted.

    Returns:
        True when a signal ended the recording early.

    Raises:
        RecordingError: the recorder failed (it has said why).
    """
    command = [sys.executable, '-m', 'manip_dynamics.demo.recorder', '--duration', str(seconds),
               '--node', node, '--output', output, '--timeout', str(timeout)]
    stopped = []
    child = subprocess.Popen(command)

    def stop(signum, frame):
        stopped.append(signum)
        if child.poll() is None:
            child.send_signal(signal.SIGINT)
    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        code = child.wait()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if code != 0:
        raise RecordingError(f'dynamics_record exited with {code}')
    return bool(stopped)


def keep(path, output):
    """Move a temporary recording out of the way of its deletion; return where it went."""
    fd, kept = tempfile.mkstemp(prefix=os.path.splitext(os.path.basename(output))[0] + '_',
                                suffix='.npz', dir=tempfile.gettempdir())
    os.close(fd)
    shutil.move(path, kept)
    return kept


def parse_args(argv):
    """Parse the command line."""
    parser = argparse.ArgumentParser(
        prog='dynamics_plot', description=__doc__.split('\n')[0].split(': ', 1)[1])
    source = parser.add_mutually_exclusive_group()
    source.add_argument('--robot', help='example-robot-data name, offline (default: panda)')
    source.add_argument('--urdf', help='URDF file path, offline')
    source.add_argument('--from-recording', metavar='NPZ',
                        help='plot a dynamics_record .npz file')
    source.add_argument('--record', type=positive, metavar='SECONDS',
                        help='record a running dynamics_node for SECONDS, then plot (Ctrl-C '
                        'ends it early and plots what was recorded)')
    parser.add_argument('--joints', nargs='+', help='joint names, offline (default: arm chain)')
    parser.add_argument('--duration', type=positive,
                        help='trajectory length, offline [s] (default 10; push: 3)')
    parser.add_argument('--rate', type=positive,
                        help='samples per second, offline [Hz] (default 200; push: 1000)')
    parser.add_argument('--viscous', nargs='+', type=finite, help='F_v per joint, offline')
    parser.add_argument('--coulomb', nargs='+', type=finite, help='F_s per joint, offline')
    parser.add_argument('--no-wrench', action='store_true',
                        help='offline: no switched sample wrench')
    parser.add_argument('--node', type=ros_name, default='/dynamics_node',
                        help='--record: full name of the node (default /dynamics_node)')
    parser.add_argument('--timeout', type=positive, default=30.0,
                        help='--record: how long to wait for the node [s] (default 30)')
    parser.add_argument('--save-recording', metavar='NPZ', type=file_to_write('.npz'),
                        help='--record: keep the recording in this file (.npz added if '
                        'missing)')
    parser.add_argument('--scenario', choices=('terms', 'push'), default='terms',
                        help='offline: terms (tau split into its terms, the default) or push '
                        '(external-torque estimates during a simulated push while moving)')
    parser.add_argument('--gain', type=positive, default=push.GAIN,
                        help=f'--scenario push: observer gain K_O [1/s] (default {push.GAIN:g})')
    parser.add_argument('--threshold', type=in_range(0.0, float('inf')),
                        default=push.THRESHOLD,
                        help='--scenario push: contact threshold of every joint [N·m] '
                        f'(default {push.THRESHOLD:g})')
    parser.add_argument('--output', '-o', type=file_to_write('', new_directories=True),
                        help='PNG to write (default dynamics_<robot>.png)')
    args = parser.parse_args(argv)
    push_scenario = args.scenario == 'push'
    if push_scenario and (args.from_recording or args.record is not None):
        parser.error('--scenario push is simulated offline: no --from-recording or --record')
    if args.duration is None:
        args.duration = 3.0 if push_scenario else 10.0
    if args.rate is None:
        args.rate = 1000.0 if push_scenario else 200.0
    samples = round(args.duration * args.rate) + 1
    if not 2 <= samples <= MAX_SAMPLES:
        parser.error(f'--duration {args.duration:g} s at --rate {args.rate:g} Hz is '
                     f'{samples:g} samples; make it 2 to {MAX_SAMPLES:,}')
    if args.output is None:
        try:
            args.output = file_to_write('', new_directories=True)(default_output(args))
        except argparse.ArgumentTypeError as err:
            parser.error(f'the default --output: {err}')
    return args


def offline_data(args):
    """Build the model named on the command line and compute its trajectory data."""
    options = {'joints': args.joints}
    if args.urdf:
        model = DynamicsModel.from_urdf_file(args.urdf, **options)
    else:
        model = DynamicsModel.from_robot_name(args.robot or 'panda', **options)
    friction = None
    if args.viscous or args.coulomb:
        n = model.n
        friction = Friction(args.viscous or np.zeros(n), args.coulomb or np.zeros(n),
                            names=model.joint_names)
    if args.scenario == 'push':
        start = min(1.0, args.duration / 3.0)
        pushes = ((start, start + min(1.0, args.duration / 3.0)),)
        return push.push_data(model, friction, args.duration, args.rate, pushes,
                              SAMPLE_WRENCH, args.gain, args.threshold)
    return trajectory_data(model, args.duration, args.rate, friction,
                           None if args.no_wrench else SAMPLE_WRENCH)


def default_output(args):
    """Name the PNG after the robot, URDF or recording."""
    if args.from_recording:
        return os.path.splitext(args.from_recording)[0] + '.png'
    if args.record is not None:
        return 'dynamics_recording.png'
    suffix = '_push' if args.scenario == 'push' else ''
    if args.urdf:
        return f'dynamics_{os.path.splitext(os.path.basename(args.urdf))[0]}{suffix}.png'
    return f'dynamics_{args.robot or "panda"}{suffix}.png'


def main(argv=None):
    """Write the PNG; exit 2 with one line on bad input or a failed recording or write.

    A Ctrl-C while the PNG is computed or drawn ends the tool with one line (exit 1).
    A recording made with ``--record`` that is not plotted is kept (the line says where).
    """
    args = parse_args(sys.argv[1:] if argv is None else argv)
    with tempfile.TemporaryDirectory() as tmp:
        return _plot(args, os.path.join(tmp, 'recording.npz'))


class Interrupts:
    """While entered, a Ctrl-C raises KeyboardInterrupt and is remembered.

    Matplotlib can turn a KeyboardInterrupt raised inside its drawing into another error
    (a ValueError of a half-built transform); :attr:`seen` still tells it was the Ctrl-C.
    """

    def __init__(self):
        self.seen = False
        self._previous = None

    def _on_signal(self, signum, frame):
        self.seen = True
        raise KeyboardInterrupt

    def __enter__(self):
        self._previous = signal.signal(signal.SIGINT, self._on_signal)
        return self

    def __exit__(self, *exc):
        signal.signal(signal.SIGINT, self._previous)
        return False


def _plot(args, temporary):
    output = args.output
    path = None
    interrupts = Interrupts()
    try:
        if args.from_recording:
            data = load_recording(args.from_recording)
        elif args.record is not None:
            path = args.save_recording or temporary
            if record(args.record, args.node, path, args.timeout):
                print('dynamics_plot: the recording was stopped early: plotting what was '
                      'recorded', file=sys.stderr)
            data = load_recording(path)
        else:
            data = offline_data(args)
        with interrupts:
            if args.scenario == 'push':
                push.write_png(data, output)
            else:
                write_png(data, output)
    except (KeyboardInterrupt, Exception) as err:  # noqa: B902 - the rest is re-raised
        interrupted = isinstance(err, KeyboardInterrupt) or interrupts.seen
        if not interrupted and \
                not isinstance(err, (DynamicsError, RecordingError, OSError)):
            raise
        if interrupted:
            what = 'interrupted: no PNG written'
        elif isinstance(err, OSError):  # from writing the PNG: the rest raises its own
            what = f'cannot write {output} ({err.strerror or err})'
        else:
            what = str(err)
        if path is not None and os.path.exists(path):
            kept = path if path != temporary else keep(path, output)
            what += f'; the recording is kept in {kept}'
        print(f'dynamics_plot: {what}', file=sys.stderr)
        return 1 if interrupted else 2
    print(f'dynamics_plot: wrote {output} ({data["t"].size} samples, '
          f'{len(data["joint_names"])} joints, {data["t"][-1] - data["t"][0]:.2f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
