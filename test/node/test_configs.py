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

"""The shipped configs apply in any namespace; a params file that reaches nothing is named.

The shipped configs are keyed /**/dynamics_node, so a node in a namespace (as a launch
file or `-r __ns:=/left` puts it) gets their values, the demo's overrides on top of the
robot's. A file keyed for another name applies to nothing, which the node says at
start-up, naming the file's keys and its own name. The node reads the command line as
the console script does, in this process (test/node/inprocess.py); a file rcl refuses is
one configuration-error line of the console script itself.
"""

import os
import subprocess

import pytest

from inprocess import command_line_node
from manip_dynamics.node import params_files
from manip_dynamics.node.config import load_config
from manip_dynamics.node.runtime import describe_rcl
from ros_harness import node_command
from ros_harness import REPO


@pytest.mark.parametrize('robot', ['panda', 'ur5'])
def test_the_robot_and_demo_configs_apply_in_a_namespace(robot, capfd):
    """In /left with <robot>.yaml and demo_<robot>.yaml as they are: both files' values."""
    configs = [os.path.join(REPO, 'config', f'{name}.yaml') for name in (robot, f'demo_{robot}')]
    expected = load_config(configs, f'/left_{robot}/dynamics_node')
    with command_line_node(['-r', f'__ns:=/left_{robot}', '--params-file', configs[0],
                            '--params-file', configs[1]]) as node:
        model, joints, source, viscous = node.get_parameters(
            'robot_model', 'joints', 'acceleration_source', 'friction.viscous')
    assert model == expected.params.robot_model
    assert joints == list(expected.model.joint_names)
    assert source == 'topic'
    assert viscous == list(expected.friction.viscous) and any(viscous)
    output = capfd.readouterr().err
    assert 'serving' in output and 'none of its entries' not in output, output


def test_a_params_file_for_another_name_is_warned_about(tmp_path, capfd):
    """A file keyed dynamics_node: for a node in /left: a warning with keys and name."""
    path = tmp_path / 'plain.yaml'
    path.write_text('dynamics_node:\n  ros__parameters:\n    robot_model: ur5\n')
    with command_line_node(['-r', '__ns:=/left', '--params-file', str(path)]):
        pass
    output = capfd.readouterr().err
    assert f"params file {path}: none of its entries ['dynamics_node'] applies to this " \
        'node, /left/dynamics_node' in output, output
    assert "robot_model 'panda'" in output, 'the file should not have applied'


@pytest.mark.parametrize('key, fqn, matches', [
    ('/**/dynamics_node', '/dynamics_node', True),
    ('/**/dynamics_node', '/left/arm/dynamics_node', True),
    ('dynamics_node', '/dynamics_node', True),
    ('dynamics_node', '/left/dynamics_node', False),
    ('/left/dynamics_node', '/left/dynamics_node', True),
    ('/*/dynamics_node', '/left/dynamics_node', True),
    ('/*/dynamics_node', '/dynamics_node', False),
    ('/**', '/anything/at/all', True),
    ('/right/dynamics_node', '/left/dynamics_node', False),
])
def test_key_matching_follows_rcl(key, fqn, matches):
    """Node-name keys: exact names, * for one namespace token, ** for any number."""
    assert params_files.key_matches(key, fqn) is matches


def test_a_section_without_ros_parameters_is_one_line_without_a_wrong_hint(tmp_path):
    """A params file whose section lacks ros__parameters: one configuration-error line that
    names the section and what to write, no hint about doubles (which does not apply)."""
    path = tmp_path / 'flat.yaml'
    path.write_text('/**:\n  use_sim_time: false\n/**/dynamics_node:\n  ros__parameters:\n'
                    '    robot_model: ur5\n')
    done = subprocess.run(node_command() + ['--ros-args', '--params-file', str(path)],
                          capture_output=True, text=True, timeout=60)
    output = done.stdout + done.stderr
    assert done.returncode == 1, output
    lines = [line for line in output.splitlines() if line.strip()]
    assert len(lines) == 1, output
    assert "section '/**' has no ros__parameters: mapping ('use_sim_time' is directly under " \
        'it)' in lines[0], output
    assert 'doubles' not in output


def test_rcl_errors_get_the_doubles_hint_only_for_mixed_arrays():
    """describe_rcl: the 'write 0.0 not 0' hint for rcl's mixed-sequence error only."""
    mixed = ("failed to initialize rcl: Couldn't parse params file: '--params-file x.yaml'. "
             "Error: Sequence should be of same type. Value type 'double' do not belong at "
             'line_num 4')
    assert describe_rcl(RuntimeError(mixed)).endswith('(array entries must all be doubles, '
                                                      'write 0.0 not 0)')
    other = ("failed to initialize rcl: Couldn't parse params file: '--params-file x.yaml'. "
             'Error: Cannot have a value before ros__parameters at line 2')
    assert 'doubles' not in describe_rcl(RuntimeError(other))
