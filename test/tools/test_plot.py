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


"""Tests of tools.plot: the PNG is written, non-trivial, and its lines add up to tau.

Offline data comes from the core along the generated trajectory; the
recording case uses a synthetic .npz in ``dynamics_record``'s format, built
here from the core, so no ROS is needed. The contributions are checked to
sum to tau both in the data and in the lines actually drawn.
"""

import os
import signal
import subprocess
import sys
import tempfile

from matplotlib import image
import numpy as np
import pytest

from checks import assert_allclose
from manip_dynamics import DynamicsModel
from manip_dynamics import Friction
from manip_dynamics.tools import plot
from manip_dynamics.tools.demo_motion import SAMPLE_WRENCH
from manip_dynamics.tools.demo_motion import SinusoidTrajectory

TERM_KEYS = [key for key, _, _ in plot.TERMS]


def console_script(name):
    """Return the argv prefix of a console script of the package."""
    script = os.path.join(os.path.dirname(sys.executable), name)
    if os.path.exists(script):
        return [script]
    return [sys.executable, '-m', 'manip_dynamics.tools.plot']


def check_png(path, min_bytes=30_000):
    """Assert that ``path`` is a real, busy PNG: size, dimensions and pixel variance."""
    assert os.path.getsize(path) > min_bytes, f'{path}: only {os.path.getsize(path)} bytes'
    pixels = image.imread(path)
    assert pixels.ndim == 3 and pixels.shape[0] >= 600 and pixels.shape[1] >= 600, pixels.shape
    rgb = pixels[..., :3]
    assert rgb.std() > 0.05, f'{path}: almost uniform image (std {rgb.std():.3f})'
    inked = (rgb.min(axis=-1) < 0.9).mean()
    assert inked > 0.03, f'{path}: only {inked:.1%} of the pixels are drawn on'
    coloured = (rgb.max(axis=-1) - rgb.min(axis=-1) > 0.3).mean()
    assert coloured > 0.005, f'{path}: the coloured term lines are missing'


def check_terms_sum_to_tau(data, msg):
    """Assert that the contributions add up to tau sample by sample."""
    total = sum(data[key] for key in TERM_KEYS)
    assert_allclose(total, data['tau'], atol=1e-9, msg=f'{msg}: sum of the terms vs tau')


def check_drawn_lines(data):
    """Assert that, in the figure, each joint's term lines add up to its tau line."""
    fig = plot.make_figure(data)
    axes = [ax for ax in fig.axes if ax.get_title() in data['joint_names']]
    assert [ax.get_title() for ax in axes] == list(data['joint_names'])
    for ax in axes:
        lines = {line.get_label(): line.get_ydata() for line in ax.get_lines()}
        labels = [label for _, label, _ in plot.TERMS]
        assert set(labels + [plot.TAU_LABEL]) <= set(lines), sorted(lines)
        assert_allclose(sum(np.asarray(lines[label]) for label in labels),
                        lines[plot.TAU_LABEL], atol=1e-9, msg=f'drawn lines of {ax.get_title()}')


def synthetic_recording(path, model, seconds=2.0, rate=250.0):
    """Write a recording in dynamics_record's format from the core; return its arrays."""
    friction = Friction(np.full(model.n, 0.3), np.full(model.n, 0.5))
    trajectory = SinusoidTrajectory.from_model(model, frequency=0.4)
    data = plot.trajectory_data(model, seconds, rate, friction, SAMPLE_WRENCH, 0.5, 0.5,
                                trajectory)
    B = np.array([model.inertia(q) for q in data['q']])
    arrays = {key: data[key] for key in ['q', 'qd', 'qdd', 'tau', 'inertial', 'kinetic',
                                         'potential'] + TERM_KEYS}
    stamp = 1000.0 + data['t']
    np.savez(path, t=data['t'], stamp=stamp, joint_names=np.array(model.joint_names), B=B,
             energy_residual=np.zeros(stamp.size), node=np.array('/synthetic/dynamics_node'),
             **arrays)
    return data


@pytest.fixture(scope='module')
def panda():
    """The Panda core model."""
    return DynamicsModel.from_robot_name('panda')


def test_offline_data_is_the_core_along_the_trajectory(panda):
    """Offline data: inside the limits, inertial = B qdd, terms add up to tau, T = 1/2 qd'B qd."""
    data = plot.trajectory_data(panda, duration=4.0, rate=50.0)
    assert data['t'].size == 201 and data['q'].shape == (201, 7)
    lower, upper = panda.position_limits
    assert np.all((data['q'] > lower) & (data['q'] < upper))
    check_terms_sum_to_tau(data, 'offline')
    for k in (0, 77, 200):
        B = panda.inertia(data['q'][k])
        assert_allclose(data['inertial'][k], B @ data['qdd'][k], atol=1e-9, msg='B qdd')
        assert_allclose(data['kinetic'][k], 0.5 * data['qd'][k] @ B @ data['qd'][k],
                        atol=1e-9, msg='T')
        assert_allclose(data['gravity'][k], panda.gravity_torques(data['q'][k]), atol=1e-9,
                        msg='g')
    on = np.abs(data['external']).sum(axis=1) > 0
    assert on[0] and not on[100] and on.any() and not on.all(), 'wrench not switched'


@pytest.mark.parametrize('robot', ['panda', 'ur5'])
def test_offline_png(tmp_path, robot):
    """dynamics_plot --robot writes a busy PNG with one panel per joint plus the energies."""
    output = tmp_path / f'{robot}.png'
    assert plot.main(['--robot', robot, '--duration', '4', '--output', str(output)]) == 0
    check_png(output)


def test_offline_console_script(tmp_path):
    """The installed dynamics_plot console script works, with friction given on its line."""
    output = tmp_path / 'panda.png'
    done = subprocess.run(console_script('dynamics_plot') + [
        '--robot', 'panda', '--duration', '3', '--viscous', '0.5', '0.5', '0.5', '0.5', '0.2',
        '0.2', '0.2', '--output', str(output)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f'wrote {output}' in done.stdout
    check_png(output)


def test_recording_png_and_data(tmp_path, panda):
    """--from-recording: the loaded data is the recording's, adds up to tau, and plots."""
    path = tmp_path / 'recording.npz'
    written = synthetic_recording(path, panda)
    data = plot.load_recording(path)
    assert data['joint_names'] == list(panda.joint_names)
    assert data['source'] == '/synthetic/dynamics_node'
    check_terms_sum_to_tau(data, 'recording')
    assert_allclose(data['inertial'], written['inertial'], atol=1e-9,
                    msg='inertial recomputed as tau - the others')
    assert np.abs(data['friction']).max() > 0.1 and np.abs(data['inertial']).max() > 0.1
    check_drawn_lines(data)
    output = tmp_path / 'recording.png'
    assert plot.main(['--from-recording', str(path), '--output', str(output)]) == 0
    check_png(output)


def test_offline_lines_add_up(panda):
    """Offline, the drawn term lines of every joint add up to its drawn tau."""
    check_drawn_lines(plot.trajectory_data(panda, duration=2.0, rate=50.0))


def test_plot_needs_no_ros():
    """Importing the plot module (and through it the core) does not import rclpy."""
    done = subprocess.run([sys.executable, '-c', 'import sys; import manip_dynamics.tools.plot; '
                           "print(sorted(m for m in sys.modules if m.startswith('rclpy')))"],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == '[]', f'rclpy modules imported: {done.stdout}'


def test_bad_recording_is_one_line(tmp_path, capsys):
    """A missing or foreign .npz exits 2 with a one-line reason, writing no PNG."""
    foreign = tmp_path / 'foreign.npz'
    np.savez(foreign, t=np.arange(3.0))
    output = tmp_path / 'none.png'
    for path, needle in ((tmp_path / 'missing.npz', 'cannot read'),
                         (foreign, 'not a dynamics_record file')):
        assert plot.main(['--from-recording', str(path), '--output', str(output)]) == 2
        err = capsys.readouterr().err
        assert needle in err and err.count('\n') == 1, err
    assert not output.exists()


@pytest.mark.parametrize('arguments,needle', [
    (['--duration', 'nan'], "argument --duration: 'nan' is not a finite number"),
    (['--duration', 'inf'], "argument --duration: 'inf' is not a finite number"),
    (['--rate', 'inf'], "argument --rate: 'inf' is not a finite number"),
    (['--rate', '0'], "argument --rate: '0' must be > 0"),
    (['--duration', '1e9'], 'samples; make it 2 to 1,000,000'),
    (['--duration', '1e-9'], 'samples; make it 2 to 1,000,000'),
    (['--output', '/proc/x.png'], 'argument --output/-o: cannot write into /proc'),
    (['--output', '{tmp}'], 'is a directory'),
    (['--viscous', 'nan'], "argument --viscous: 'nan' is not a finite number"),
    (['--scenario', 'push', '--threshold', 'nan'], "'nan' is not a finite number"),
    (['--scenario', 'push', '--gain', 'inf'], "'inf' is not a finite number"),
    (['--record', 'nan'], "argument --record: 'nan' is not a finite number"),
    (['--record', '1', '--timeout', 'inf'], "argument --timeout: 'inf' is not a finite"),
    (['--record', '1', '--node', 'bad!name'], "'bad!name' is not a valid ROS name"),
    (['--record', '1', '--save-recording', '{tmp}/no/keep'], 'directory {tmp}/no does not'),
])
def test_bad_arguments_are_one_argparse_line(tmp_path, capsys, arguments, needle):
    """Each is refused by argparse (exit 2) before anything is computed or recorded."""
    with pytest.raises(SystemExit) as raised:
        plot.main([a.format(tmp=tmp_path) for a in arguments])
    assert raised.value.code == 2
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    assert last.startswith('dynamics_plot: error: ') and needle.format(tmp=tmp_path) in last, err


def test_a_png_that_cannot_be_written_is_one_line(tmp_path, capsys):
    """A write that fails all the same (a link into /proc) exits 2 with one line."""
    output = tmp_path / 'x.png'
    os.symlink('/proc/none/x.png', output)
    assert plot.main(['--duration', '1', '--output', str(output)]) == 2
    err = capsys.readouterr().err
    assert err.startswith('dynamics_plot: ') and err.count('\n') == 1, err
    assert f'cannot write {output} (No such file or directory)' in err, err


def test_a_missing_png_directory_is_made():
    """--output into a directory that does not exist yet: it is created (as before)."""
    with tempfile.TemporaryDirectory() as tmp:
        output = os.path.join(tmp, 'new', 'deeper', 'x.png')
        assert plot.main(['--duration', '1', '--rate', '20', '--output', output]) == 0
        assert os.path.getsize(output) > 10_000


@pytest.mark.parametrize('raised', [KeyboardInterrupt, ValueError])
def test_ctrl_c_while_drawing_keeps_the_recording(tmp_path, capsys, monkeypatch, panda,
                                                  raised):
    """A Ctrl-C during the drawing, even one matplotlib turns into another error (a
    ValueError of a half-built transform): one line, exit 1, the recording kept."""
    def recorded(seconds, node, output, timeout):
        synthetic_recording(output, panda)
        return False

    def drawing(data, output):
        try:
            os.kill(os.getpid(), signal.SIGINT)  # the tool's handler raises here
        except KeyboardInterrupt:
            if raised is KeyboardInterrupt:
                raise
            raise ValueError('Invalid affine transformation matrix') from None
    monkeypatch.setattr(plot, 'record', recorded)
    monkeypatch.setattr(plot, 'write_png', drawing)
    previous = signal.getsignal(signal.SIGINT)
    code = plot.main(['--record', '2', '--output', str(tmp_path / 'x.png')])
    assert signal.getsignal(signal.SIGINT) is previous, 'the handler is restored'
    err = capsys.readouterr().err
    assert code == 1 and err.count('\n') == 1, err
    assert err.startswith('dynamics_plot: interrupted: no PNG written; the recording is '
                          'kept in '), err
    kept = err.strip().rsplit(' ', 1)[1]
    try:
        assert plot.load_recording(kept)['t'].size > 100
    finally:
        os.remove(kept)


def test_an_error_while_drawing_without_a_ctrl_c_is_not_hidden(tmp_path, monkeypatch):
    """Only an interrupt is read as one: another drawing error still raises."""
    def drawing(data, output):
        raise ValueError('a bug')
    monkeypatch.setattr(plot, 'write_png', drawing)
    with pytest.raises(ValueError, match='a bug'):
        plot.main(['--duration', '1', '--rate', '20', '--output', str(tmp_path / 'x.png')])
