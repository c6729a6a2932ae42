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

"""dynamics_trajectory: the check it prints, the YAML it writes, its refusals, the docs.

The efforts it writes are compared with DynamicsModel.compute per point (the model,
friction and payload of the params file set by hand), the YAML is loaded into
trajectory_msgs/JointTrajectory field by field (the form ``ros2 topic pub`` takes), and
the worked example of doc/trajectories.md is the tool's output on its example files.
"""

import os
import re

from matplotlib import image
import numpy as np
import pytest
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint
import yaml

from checks import assert_allclose
from manip_dynamics import DynamicsModel
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.limits import effort_limits
from manip_dynamics.tools import dynamics_trajectory

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLES = os.path.join(REPO, 'doc', 'examples')
PARAMS = os.path.join(EXAMPLES, 'trajectory_params.yaml')
MOVE = os.path.join(EXAMPLES, 'fast_move.yaml')


def example_model():
    """Return (model, friction) of doc/examples/trajectory_params.yaml, set by hand."""
    model = DynamicsModel.from_robot_name('panda')
    model.set_payload(5.0, (0.0, 0.0, 0.1))
    friction = Friction([0.2, 0.2, 0.2, 0.2, 0.1, 0.1, 0.1],
                        [0.27, 0.44, 0.32, 0.64, 0.42, 0.15, 0.28], 0.2)
    return model, friction


def filled(msg, data):
    """Set a message's fields from a dict, recursively (an unknown field fails)."""
    for key, value in data.items():
        if key == 'points':
            msg.points = [filled(JointTrajectoryPoint(), point) for point in value]
        elif isinstance(value, dict):
            filled(getattr(msg, key), value)
        else:
            assert hasattr(msg, key), key
            setattr(msg, key, value)
    return msg


def as_message(data):
    """Build a JointTrajectory from the YAML dict (as ``ros2 topic pub`` would)."""
    return filled(JointTrajectory(), data)


def run(tmp_path, capsys, *extra, params=PARAMS, move=MOVE):
    """Run the tool in-process; return (status, stdout, stderr, efforts path, retimed)."""
    efforts, retimed = tmp_path / 'efforts.yaml', tmp_path / 'retimed.yaml'
    status = dynamics_trajectory.main(['--params-file', params, '--input', move, '--efforts',
                                       str(efforts), '--retimed', str(retimed), *extra])
    out, err = capsys.readouterr()
    return status, out, err, efforts, retimed


def load(path):
    """Return the YAML file's dict."""
    with open(path, encoding='utf-8') as stream:
        return yaml.safe_load(stream)


def test_uniform_check_efforts_and_retimed(tmp_path, capsys):
    """ERROR (exit 1), the efforts per point, and the stretched trajectory within limits."""
    status, out, err, efforts, retimed = run(tmp_path, capsys)
    assert status == 1 and err == ''
    assert out.startswith('/dynamics_node: trajectory: ERROR: exceeds the effort limit of '
                          'panda_joint2')
    values = dict(re.findall(r'^  (\w+): (.*)$', out, re.M))
    k = float(values['time_scale'])
    assert 1.3 < k < 1.4 and values['points'] == '29'
    model, friction = example_model()
    limits = effort_limits(model)
    written = as_message(load(efforts))
    planned = as_message(load(MOVE))
    assert list(written.joint_names) == list(model.joint_names)
    assert written.header.frame_id == 'panda_link0'
    for p, w in zip(planned.points, written.points):
        assert list(w.positions) == list(p.positions)
        assert w.time_from_start == p.time_from_start
        tau = model.compute(p.positions, p.velocities, p.accelerations, friction=friction).tau
        assert_allclose(w.effort, tau, 1e-9, 'written effort')
    stretched = as_message(load(retimed))
    assert len(stretched.points) == 29
    for p, s in zip(planned.points, stretched.points):
        t = p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec
        ts = s.time_from_start.sec + 1e-9 * s.time_from_start.nanosec
        assert abs(ts - k * t) < 2e-9
        tau = model.compute(s.positions, s.velocities, s.accelerations, friction=friction).tau
        assert_allclose(s.effort, tau, 1e-9, 'retimed effort')
        assert (np.abs(tau) <= limits).all()


def test_time_optimal_and_the_plot(tmp_path, capsys):
    """--retiming time_optimal adds retimed_duration; --plot writes a busy PNG."""
    png = tmp_path / 'check.png'
    status, out, _, _, retimed = run(tmp_path, capsys, '--retiming', 'time_optimal',
                                     '--plot', str(png))
    assert 'WARN' not in out and 'the uniform stretch)' in out
    assert status == 1
    values = dict(re.findall(r'^  (\w+): (.*)$', out, re.M))
    duration = float(values['retimed_duration'])
    assert 0.0 < duration < float(values['time_scale']) * 1.4
    fast = as_message(load(retimed))
    last = fast.points[-1].time_from_start
    assert abs(last.sec + 1e-9 * last.nanosec - duration) < 1e-6
    pixels = image.imread(png)
    assert pixels.shape[0] > 500 and pixels[..., :3].std() > 0.05


def test_within_limits_writes_no_retimed(tmp_path, capsys):
    """A trajectory within the limits: exit 0, efforts written, no retimed file."""
    params = tmp_path / 'params.yaml'
    params.write_text('/**/dynamics_node:\n  ros__parameters:\n    robot_model: panda\n')
    status, out, _, efforts, retimed = run(tmp_path, capsys, params=str(params))
    assert status == 0 and efforts.exists() and not retimed.exists()
    assert ': OK: ' in out or ': WARN: ' in out


@pytest.mark.parametrize('change, expected', [
    (lambda d: d['joint_names'].pop(), "model joint 'panda_joint7' is missing"),
    (lambda d: d['points'][4]['velocities'].pop(), 'point 4: velocities has 6 entries'),
    (lambda d: d['points'][2].__setitem__('position', [0.0] * 7),
     "unknown field(s) ['position']"),
])
def test_refusals_are_one_line(tmp_path, capsys, change, expected):
    """A trajectory that cannot be served: exit 2, one line naming the problem."""
    data = load(MOVE)
    change(data)
    move = tmp_path / 'move.yaml'
    move.write_text(yaml.safe_dump(data))
    status, out, err, efforts, _ = run(tmp_path, capsys, move=str(move))
    assert status == 2 and out == '' and not efforts.exists()
    assert err.startswith('dynamics_trajectory: ') and err.count('\n') == 1
    assert expected in err, err


def test_bad_files_are_one_line(tmp_path, capsys):
    """A missing or non-YAML input and a params file the node would refuse: exit 2."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text('joint_names: [a\n')
    for move, params in ((str(tmp_path / 'none.yaml'), PARAMS), (str(bad), PARAMS)):
        status, out, err, _, _ = run(tmp_path, capsys, move=move, params=params)
        assert status == 2 and err.count('\n') == 1, err
    params = tmp_path / 'params.yaml'
    params.write_text('/**/dynamics_node:\n  ros__parameters:\n    trajectory:\n'
                      '      retiming: fastest\n')
    status, _, err, _, _ = run(tmp_path, capsys, params=str(params))
    assert status == 2 and 'trajectory.retiming' in err


NUMBER = re.compile(r'-?\d+(?:\.\d+)?(?:e-?\d+)?')


def same_text(actual, documented):
    """Say whether two outputs agree: the same words, numbers within 1e-6 relative."""
    if NUMBER.sub('#', actual) != NUMBER.sub('#', documented):
        return False
    return all(abs(float(a) - float(b)) <= 1e-6 * max(1.0, abs(float(b)))
               for a, b in zip(NUMBER.findall(actual), NUMBER.findall(documented)))


@pytest.mark.parametrize('marker', ['uniform', 'time_optimal'])
def test_the_worked_example_is_current(tmp_path, capsys, monkeypatch, marker):
    """doc/trajectories.md shows what the tool prints for its example files."""
    with open(os.path.join(REPO, 'doc', 'trajectories.md'), encoding='utf-8') as stream:
        doc = stream.read()
    block = re.search(rf'<!-- dynamics_trajectory example: {marker} -->\n```\n\$ (.*?)\n'
                      r'(.*?)```', doc, re.S)
    assert block, f'doc/trajectories.md has no {marker} example'
    command, documented = block.group(1).split(), block.group(2)
    assert command[0] == 'dynamics_trajectory'
    for name in ('trajectory_params.yaml', 'fast_move.yaml'):
        (tmp_path / name).write_text(open(os.path.join(EXAMPLES, name)).read())
    monkeypatch.chdir(tmp_path)
    dynamics_trajectory.main(command[1:])
    actual = capsys.readouterr().out
    assert same_text(actual, documented), f'doc/trajectories.md shows:\n{documented}\n' \
        f'the tool prints:\n{actual}'
