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
the console script does, in this process (test/node/inprocess.py).
"""

import os

import pytest

from inprocess import command_line_node
from manip_dynamics.node import params_files
from manip_dynamics.node.config import load_config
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
