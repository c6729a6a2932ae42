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


"""The README's topic and parameter tables match the node, so they cannot drift.

Every topic the node publishes or subscribes and every parameter it declares
appears in the README's tables, and vice versa, with the same type and the
same access (read-only or runtime).
"""

import os
import re

import pytest
import rclpy
from rclpy.parameter import Parameter

from manip_dynamics.node.dynamics_node import DynamicsNode

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NODE_INTERNAL_TOPICS = {'/rosout', '/parameter_events'}
ABSOLUTE_TOPICS = {'/diagnostics'}
ROS_OWN_PARAMETERS = {'use_sim_time', 'start_type_description_service'}
TYPE_NAMES = {'STRING': 'string', 'BOOL': 'bool', 'DOUBLE': 'double',
              'STRING_ARRAY': 'string[]', 'DOUBLE_ARRAY': 'double[]'}


def readme_section(title):
    """Return the text of the README section '## title'."""
    with open(os.path.join(REPO, 'README.md'), encoding='utf-8') as stream:
        text = stream.read()
    match = re.search(rf'^## {re.escape(title)}\n(.*?)(?=^## )', text, re.S | re.M)
    assert match, f'README has no "## {title}" section'
    return match.group(1)


def table_rows(section):
    """Return the cells of each table row whose first cell is a `code` name."""
    rows = []
    for line in section.splitlines():
        if line.startswith('| `'):
            rows.append([cell.strip() for cell in line.strip().strip('|').split('|')])
    return rows


@pytest.fixture(scope='module')
def nodes():
    """The node as configured by default, and in robot_description-topic mode."""
    context = rclpy.Context()
    rclpy.init(context=context)
    made = [
        DynamicsNode(context=context, parameter_overrides=[
            Parameter('locked_joint_positions.panda_finger_joint1', value=0.01)]),
        DynamicsNode(context=context, namespace='topic_mode', parameter_overrides=[
            Parameter('use_robot_description_topic', value=True)]),
    ]
    yield made
    for node in made:
        node.destroy_node()
    rclpy.try_shutdown(context=context)


def relative(name, node):
    """Write a topic name as the README does: ~/x for private, x for relative ones."""
    if name in ABSOLUTE_TOPICS:
        return name
    private = node.get_fully_qualified_name() + '/'
    if name.startswith(private):
        return '~/' + name[len(private):]
    ns = node.get_namespace().rstrip('/') + '/'
    return name[len(ns):] if name.startswith(ns) else name


def node_topics(nodes):
    """Map README-style topic name -> (message type name, direction)."""
    topics = {}
    for node in nodes:
        for pub in node.publishers:
            if pub.topic_name not in NODE_INTERNAL_TOPICS:
                topics[relative(pub.topic_name, node)] = (pub.msg_type, 'out')
        for sub in node.subscriptions:
            topics[relative(sub.topic_name, node)] = (sub.msg_type, 'in')
    return {name: (f'{t.__module__.split(".")[0]}/{t.__name__}', d)
            for name, (t, d) in topics.items()}


def test_topic_table_matches_node(nodes):
    """Every topic of the node is in the README with its type and direction, and only those."""
    documented = {row[0].strip('`'): (row[1], row[2]) for row in
                  table_rows(readme_section('Topics'))}
    actual = node_topics(nodes)
    assert set(documented) == set(actual), (
        f'README only: {sorted(set(documented) - set(actual))}; '
        f'node only: {sorted(set(actual) - set(documented))}')
    for name, value in actual.items():
        assert documented[name] == value, f'{name}: README {documented[name]}, node {value}'


def test_parameter_table_matches_node(nodes):
    """Every declared parameter is in the README with its type and access, and only those."""
    documented = {}
    for row in table_rows(readme_section('Parameters')):
        name = row[0].strip('`')
        documented[re.sub(r'<\w+>', '*', name)] = (row[1], row[-1])
    node = nodes[0]
    actual = {}
    for name in node._parameters:
        if name in ROS_OWN_PARAMETERS:
            continue
        descriptor = node.describe_parameter(name)
        ptype = TYPE_NAMES[Parameter.Type(descriptor.type).name]
        key = re.sub(r'^locked_joint_positions\..*', 'locked_joint_positions.*', name)
        actual[key] = (ptype, 'read-only' if descriptor.read_only else 'runtime')
    assert set(documented) == set(actual), (
        f'README only: {sorted(set(documented) - set(actual))}; '
        f'node only: {sorted(set(actual) - set(documented))}')
    for name, (ptype, access) in actual.items():
        doc_type, doc_access = documented[name]
        assert re.sub(r'\[\w+\]', '[]', doc_type) == ptype, f'{name}: {doc_type} vs {ptype}'
        assert doc_access == access, f'{name}: README says {doc_access}, node is {access}'


def test_every_parameter_has_a_description(nodes):
    """Each parameter is declared with a description (what `ros2 param describe` shows)."""
    node = nodes[0]
    for name in node._parameters:
        if name not in ROS_OWN_PARAMETERS:
            assert node.describe_parameter(name).description, name


def test_configs_mirror_every_parameter():
    """config/*.yaml set every parameter of the README table (a commented template)."""
    import yaml

    names = {row[0].strip('`') for row in table_rows(readme_section('Parameters'))}
    for config in ('panda.yaml', 'ur5.yaml'):
        with open(os.path.join(REPO, 'config', config), encoding='utf-8') as stream:
            params = yaml.safe_load(stream)['dynamics_node']['ros__parameters']
        flat = set()
        for key, value in params.items():
            if isinstance(value, dict):
                flat |= {f'{key}.{sub}' for sub in value}
            else:
                flat.add(key)
        wanted = {n for n in names if '<' not in n}
        assert wanted <= flat, f'{config} lacks {sorted(wanted - flat)}'
