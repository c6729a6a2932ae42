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

"""Start-up from a command line: what is accepted, and one clear line for what is not.

A bad configuration (a params file, a -p value, a parameter the model refuses) ends
dynamics_node with exit code 1 and exactly one ``configuration error:`` line naming
what is wrong, never a traceback; a misspelled parameter, a params file that reaches
nothing and joints off the end-effector branch are warned about; YAML integers where
doubles are expected are accepted. The messages are checked in this process, through
the console script's own ``main`` (on rclpy's default Context, signal handlers and
numpy's error state restored afterwards); one real process per kind of error checks
the exit code and the output of the installed console script.
"""

import signal
import subprocess
import tempfile

import numpy as np
import pytest

from inprocess import command_line_node
from inprocess import state
from manip_dynamics import DynamicsModel
from manip_dynamics.core.robot_model import urdf_from_file
from manip_dynamics.core.robot_model import urdf_path_from_robot_name
from manip_dynamics.node import dynamics_node
from ros_harness import node_command
from ros_harness import write_params

PANDA = [f'panda_joint{i}' for i in range(1, 8)]
ANY_NAMESPACE = '/**/dynamics_node'
COM = [0.01, -0.02, 0.05]


@pytest.fixture
def main(capfd):
    """Run dynamics_node's main(argv after --ros-args) here; return (exit code, output).

    Only for command lines that do not start serving (main would then spin).
    """
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    errors = np.geterr()

    def run(args):
        capfd.readouterr()
        try:
            code = dynamics_node.main(['dynamics_node', '--ros-args'] + list(args))
        finally:
            for sig, handler in handlers.items():
                signal.signal(sig, handler)
            np.seterr(**errors)
        captured = capfd.readouterr()
        return code, captured.out + captured.err
    return run


def params(tmp_path, parameters, key='dynamics_node'):
    """Return ['--params-file', <a file holding ``parameters`` under ``key``>].

    The default key reaches /dynamics_node only (main's node); an in-process node has a
    namespace of its own and needs ANY_NAMESPACE.
    """
    return ['--params-file', write_params(parameters, node_name=key, directory=tmp_path)]


def write_text(tmp_path, name, text):
    """Write a file under tmp_path; return its path."""
    path = tmp_path / name
    path.write_text(text, encoding='utf-8')
    return str(path)


def assert_one_configuration_error(code, output, needle):
    """Exit 1, ``needle`` in the output, one configuration error line, no traceback."""
    assert code == 1, output
    assert needle in output, output
    assert 'Traceback' not in output, output
    assert output.count('configuration error') == 1, output


@pytest.mark.parametrize('parameters, needle', [
    ({'joints': ['panda_joint1', 'no_such_joint']}, "joints: unknown joint 'no_such_joint'"),
    ({'friction': {'viscous': [0.1, 0.2]}}, 'friction.viscous: expected length 7'),
    ({'friction': {'coulomb': [0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0]}},
     'friction.coulomb[3] (panda_joint4): must be finite and >= 0'),
    ({'armature': [0.1] * 3}, 'armature: expected length 7'),
    ({'gravity': [0.0, -9.81]}, 'gravity: expected length 3'),
    ({'gravity': []}, 'gravity: expected length 3, got 0'),
    ({'gravity': [0.0, 0.0, 1e308]}, 'gravity[2]: must be in [-1000.0, 1000.0]'),
    ({'end_effector_frame': 'no_frame'}, "end_effector_frame: unknown frame 'no_frame'"),
    ({'urdf_path': '/no/such/robot.urdf'},
     "urdf_path: cannot load robot model from urdf file '/no/such/robot.urdf': no such file"),
    ({'urdf_path': '/'}, 'is a directory'),
    ({'robot_description': '<robot name="x"><link name="a"/>'}, 'robot_description: '),
    ({'robot_description': '<notarobot/>'}, 'expected <robot>'),
    ({'robot_model': 'no_such_robot'},
     "robot_model: cannot load robot model from robot_model 'no_such_robot': unknown"),
    ({'acceleration_source': 'guess'},
     'acceleration_source: must be one of zero, topic, differentiate'),
    ({'command_joints': ['panda_joint9']}, "command_joints: unknown joint 'panda_joint9'"),
    ({'joints': 3}, "parameter 'joints': expected type STRING_ARRAY"),
    ({'payload': {'mass': 1.0, 'com': COM, 'inertia': [0.01, 0.0, 0.0, 0.01, 0.0, 0.05]}},
     'configuration error: payload.inertia'),
    ({'payload': {'mass': -1.0}}, 'payload.mass'),
])
def test_a_parameter_the_model_refuses_is_one_configuration_line(main, tmp_path, parameters,
                                                                 needle):
    """Each bad value in a params file: exit 1 with one line that names it."""
    code, output = main(params(tmp_path, parameters))
    assert_one_configuration_error(code, output, needle)


@pytest.mark.parametrize('name, content, args, needle', [
    ('syntax.yaml', '/**/dynamics_node:\n  ros__parameters:\n    gravity: [0, 0\n', (),
     'is not valid YAML (line'),
    ('list.yaml', '- just\n- a list\n', (), 'expected a mapping of node names'),
    (None, None, ['-p', 'robot_description:=<robot name="x"><!-- a: b --></robot>'],
     '-p robot_description: the value is not valid YAML'),
    (None, None, ['-p', 'joints:=[a, b'], '-p joints: the value is not valid YAML'),
    # Arrays of more than one kind: no parameter type holds them (rcl blamed integers).
    ('kinds.yaml', '/**/dynamics_node:\n  ros__parameters:\n    gravity: [0, 0.5, true]\n',
     (), "parameter 'gravity': the array [0, 0.5, True] mixes bool and number entries"),
    (None, None, ['-p', 'joints:=[panda_joint1, 2]'],
     "parameter 'joints': the array ['panda_joint1', 2] mixes number and string entries"),
])
def test_a_yaml_error_is_one_configuration_line(main, tmp_path, name, content, args, needle):
    """A YAML error in a file or a -p value: exit 1 with one line, no traceback."""
    argv = list(args)
    if name:
        argv = ['--params-file', write_text(tmp_path, name, content)] + argv
    code, output = main(argv)
    assert_one_configuration_error(code, output, needle)


def test_a_urdf_given_with_p_says_how_to_pass_it(main):
    """The UR5's URDF (a comment holds ': ') given with -p: the hint names the ways."""
    urdf = urdf_from_file(urdf_path_from_robot_name('ur5'))
    code, output = main(['-p', f'robot_description:={urdf}'])
    assert code == 1 and 'Traceback' not in output, output
    assert 'params file' in output and 'urdf_path' in output, output


def test_the_console_script_exits_1_with_one_line_for_each_kind_of_error(tmp_path):
    """The installed dynamics_node, run: exit 1 and one line for each route to an error.

    A value the model refuses, a wrong parameter type, a YAML error in a params file
    and an argument rcl refuses; run side by side.
    """
    cases = [
        (params(tmp_path, {'joints': ['panda_joint1', 'no_such_joint']}),
         "joints: unknown joint 'no_such_joint'"),
        (params(tmp_path, {'joints': 3}), "parameter 'joints': expected type STRING_ARRAY"),
        (['--params-file', write_text(tmp_path, 'syntax.yaml', 'a: [0\n')],
         'is not valid YAML (line'),
        (['-p', f'robot_description:={urdf_from_file(urdf_path_from_robot_name("ur5"))}'],
         'urdf_path'),
    ]
    runs = [subprocess.Popen(node_command() + ['--ros-args'] + args, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True) for args, _ in cases]
    for proc, (_, needle) in zip(runs, cases):
        output, _ = proc.communicate(timeout=30)
        assert_one_configuration_error(proc.returncode, output, needle)


def test_joints_empty_is_the_arm_chain():
    """joints: [] serves the model's arm chain (the Panda's seven joints)."""
    with command_line_node(['-p', 'joints:=[]']) as node:
        assert node.get_parameters('joints') == [PANDA]


def test_a_misspelled_parameter_is_warned_about(tmp_path, capfd):
    """wrench_timout in the file: a warning naming the closest parameter."""
    path = write_text(tmp_path, 'typo.yaml',
                      '/**/dynamics_node:\n  ros__parameters:\n    wrench_timout: 2.0\n')
    with command_line_node(['--params-file', path]):
        pass
    assert "unknown parameter 'wrench_timout' ignored (did you mean wrench_timeout?)" in \
        capfd.readouterr().err


def test_integers_in_double_arrays_are_read_as_doubles(tmp_path, capfd):
    """The README's own `gravity: [0, 0, -9.81]`, in a file and with -p, is served."""
    path = write_text(tmp_path, 'mixed.yaml', '/**/dynamics_node:\n  ros__parameters:\n'
                      '    gravity: [0, 0, -9.81]\n    wrench_timeout: 1\n')
    with command_line_node(['--params-file', path, '-p', 'payload.com:=[0, 0.01, 0]']) as node:
        assert node.get_parameters('gravity', 'payload.com', 'wrench_timeout') == \
            [[0.0, 0.0, -9.81], [0.0, 0.01, 0.0], 1.0]
    assert 'read as doubles' in capfd.readouterr().err


def test_the_doubles_only_copy_of_a_params_file_goes_with_the_node(
        main, tmp_path, monkeypatch):
    """A file with integers in double arrays is served from a copy, removed at exit."""
    scratch = tmp_path / 'tmp'
    scratch.mkdir()
    monkeypatch.setattr(tempfile, 'tempdir', str(scratch))
    path = write_text(tmp_path, 'mixed.yaml', '/**/dynamics_node:\n  ros__parameters:\n'
                      '    gravity: [0, 0, -9.81]\n    acceleration_source: guess\n')
    code, output = main(['--params-file', path])
    assert_one_configuration_error(code, output, 'acceleration_source: must be one of')
    assert 'read as doubles' in output
    assert list(scratch.iterdir()) == []


def test_integer_lists_from_yaml_serve_the_model(tmp_path):
    """gravity: [0, 0, -5] (all integers) in a params file: the node computes with it."""
    parameters = {'robot_model': 'ur5', 'gravity': [0, 0, -5], 'wrench_timeout': 1}
    with command_line_node(params(tmp_path, parameters, ANY_NAMESPACE),
                           subscribed=['~/gravity_torques']) as node:
        assert node.get_parameters('gravity', 'wrench_timeout') == [[0.0, 0.0, -5.0], 1.0]
        core = DynamicsModel.from_robot_name('ur5', gravity=[0.0, 0.0, -5.0])
        q = np.full(6, 0.2)
        out = node.sample(state(core.joint_names, q))
        np.testing.assert_allclose(out['~/gravity_torques'].effort, core.gravity_torques(q),
                                   atol=1e-12)


def test_joints_off_the_end_effector_branch_are_named(capfd):
    """Both Baxter arms in joints: the end effector ends one, the other arm is named."""
    left = ['left_s0', 'left_s1', 'left_e0', 'left_e1', 'left_w0', 'left_w1', 'left_w2']
    right = [name.replace('left', 'right') for name in left]
    joints = '[' + ', '.join(left + right) + ']'
    with command_line_node(['-p', 'robot_model:=baxter', '-p', f'joints:={joints}']):
        pass
    output = capfd.readouterr().err
    assert 'end effector right_gripper_base_link' in output, output
    assert f"joints {left} do not move end_effector_frame 'right_gripper_base_link'" in \
        output, output
