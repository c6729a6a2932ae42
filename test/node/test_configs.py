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

Each config/*.yaml is keyed /**/dynamics_node, so a node in a namespace (as a launch file
or `-r __ns:=/left` puts it) gets its values. A file keyed for another name applies to
nothing, which the node says at start-up, naming the file's keys and its own name.
"""

import glob
import os
import time

import pytest
import yaml

from manip_dynamics.node import params_files
from ros_harness import NodeProcess
from ros_harness import REPO
from ros_harness import Session

CONFIGS = sorted(glob.glob(os.path.join(REPO, 'config', '*.yaml')))


@pytest.mark.parametrize('config', CONFIGS, ids=os.path.basename)
def test_each_config_applies_in_a_namespace(config):
    """Started in /left with the file as is, the node serves the file's robot and values."""
    with open(config, encoding='utf-8') as stream:
        (key, section), = yaml.safe_load(stream).items()
    assert key == '/**/dynamics_node'
    wanted = section['ros__parameters']
    session = Session(None, namespace=f'left_{os.path.basename(config)[:-5]}',
                      params_file=config)
    try:
        robot, joints, source, viscous = session.get_parameters(
            'robot_model', 'joints', 'acceleration_source', 'friction.viscous')
        assert robot == wanted['robot_model'] and joints == wanted['joints']
        assert source == wanted['acceleration_source']
        assert viscous == [float(v) for v in wanted['friction']['viscous']]
        assert 'none of its entries' not in session.node.output()
    finally:
        assert session.close() == 0, session.node.output()


def test_a_params_file_for_another_name_is_warned_about(tmp_path):
    """A file keyed dynamics_node: for a node in /left: a warning with keys and name."""
    path = tmp_path / 'plain.yaml'
    path.write_text('dynamics_node:\n  ros__parameters:\n    robot_model: ur5\n')
    node = NodeProcess(params_file=str(path), namespace='left')
    try:
        end = time.monotonic() + 20.0
        while 'serving' not in node.output() and time.monotonic() < end and node.alive():
            time.sleep(0.05)  # waiting for the node's own log line, not for a duration
        output = node.output()
        assert f"params file {path}: none of its entries ['dynamics_node'] applies to this " \
            'node, /left/dynamics_node' in output, output
        assert "robot_model 'panda'" in output, 'the file should not have applied'
    finally:
        assert node.stop() == 0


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
