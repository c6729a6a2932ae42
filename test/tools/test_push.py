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

"""Tests of tools.push (``dynamics_plot --scenario push``) and of the PNG the README shows.

The plant is checked by a route it does not use (its measured torques against the
recursive Newton-Euler inverse dynamics of its own motion, the push included), the
estimates against the plant's truth, the drawn lines against the data.
"""

import os
import subprocess

import numpy as np
import pytest
from test_plot import check_png
from test_plot import console_script

from checks import assert_allclose
from manip_dynamics import DynamicsModel
from manip_dynamics import Friction
from manip_dynamics.tools import plot
from manip_dynamics.tools import push

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(scope='module')
def data():
    """The default push scenario on the Panda, with friction."""
    model = DynamicsModel.from_robot_name('panda')
    friction = Friction([0.3] * 7, [0.4] * 7, 0.05)
    return model, friction, push.push_data(model, friction, duration=3.0)


def test_the_plant_obeys_the_equation_of_motion(data):
    """tau_meas = B qdd + C qd + F + g + J^T h_e (RNEA route) at every 50th sample."""
    model, friction, run = data
    h = np.array(run['wrench'])
    for k in range(0, run['t'].size, 50):
        terms = model.compute(run['q'][k], run['qd'][k], run['qdd'][k],
                              h if run['pushing'][k] else None, None, friction)
        assert_allclose(terms.tau, run['tau'][k], 1e-8, f'tau at t = {run["t"][k]}')
        assert_allclose(terms.external, run['true'][k], 1e-12, 'the truth is J^T h_e')
    assert np.abs(run['qdd']).max() > 10.0, 'the arm accelerates'


def test_the_estimates_against_the_truth(data):
    """Observer: ~0 in free motion, converged during the push; qdd = 0 off by B qdd."""
    model, _, run = data
    t, true = run['t'], run['true']
    free = (t < 1.0) | (t > 2.0 + 10.0 / push.GAIN)
    assert np.abs(run['observer'][free]).max() < 5e-3
    settled = (t > 1.0 + 5.0 / push.GAIN) & (t < 2.0)
    assert np.abs(run['observer'][settled] - true[settled]).max() < 0.05 * np.abs(true).max()
    for k in (0, 500, 1500, 2500):
        assert_allclose(run['qdd_zero'][k] - true[k],
                        model.inertia(run['q'][k]) @ run['qdd'][k], 1e-8, 'qdd = 0: B qdd off')
    assert np.abs(run['qdd_zero'][free]).max() > 0.2 * np.abs(true).max()
    edges = t[np.flatnonzero(np.diff(run['contact'].astype(int))) + 1]
    assert edges.size == 2 and run['onsets'] == 1, edges
    assert 1.0 < edges[0] < 1.0 + 1.0 / push.GAIN and 2.0 < edges[1] < 2.0 + 5.0 / push.GAIN


def test_the_figure_draws_the_data(data):
    """Each joint's panel holds the truth and the two estimates, as computed."""
    _, _, run = data
    fig = push.make_figure(run)
    axes = [ax for ax in fig.axes if ax.get_title() in run['joint_names']]
    assert [ax.get_title() for ax in axes] == run['joint_names']
    for i, ax in enumerate(axes):
        lines = {line.get_label(): np.asarray(line.get_ydata()) for line in ax.get_lines()}
        for key, label, _, _ in push.LINES:
            assert_allclose(lines[label], run[key][:, i], 0.0, f'{label} of joint {i + 1}')
    flags = [ax for ax in fig.axes if ax.get_title() == 'push and contact flag']
    assert len(flags) == 1


def test_console_script_writes_the_png(tmp_path):
    """dynamics_plot --scenario push writes a busy PNG; the README's copy is there too."""
    output = tmp_path / 'push.png'
    done = subprocess.run(console_script('dynamics_plot') + [
        '--scenario', 'push', '--duration', '1.5', '--output', str(output)],
        capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert f'wrote {output} (1500 samples, 7 joints' in done.stdout
    check_png(output)
    check_png(os.path.join(REPO, 'doc', 'push.png'))
    with open(os.path.join(REPO, 'doc', 'external_torques.md'), encoding='utf-8') as stream:
        assert '(push.png)' in stream.read()


def test_push_is_offline_only(capsys):
    """--scenario push with a recording is refused (exit 2)."""
    with pytest.raises(SystemExit) as raised:
        plot.parse_args(['--scenario', 'push', '--from-recording', 'x.npz'])
    assert raised.value.code == 2
    assert 'offline' in capsys.readouterr().err
