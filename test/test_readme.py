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


"""The docs, the configs and the node agree with the one source of each fact.

The interface table (manip_dynamics/node/interface.py) is the source of the topics and
services: the node creates exactly its endpoints, and the README's tables and
doc/interface.md are generated from it. The parameter schema
(manip_dynamics/node/dynamics_node_parameters.yaml) is the source of the parameters:
doc/parameters.md's table and config/reference.yaml are generated from it, the node declares
exactly its parameters with their descriptors and defaults, and the robot and demo configs
hold only what they change. The README is a front page that links every doc/ page, and
every link of the docs resolves.
"""

import difflib
import os
import re

import pytest
import rclpy
from rclpy.parameter import Parameter

from manip_dynamics import DynamicsModel
from manip_dynamics.node import params_files
from manip_dynamics.node import validators
from manip_dynamics.node.config import load_config
from manip_dynamics.node.dynamics_node import DynamicsNode
from manip_dynamics.node.interface import INTERFACE
from manip_dynamics.node.interface_docs import details
from manip_dynamics.node.interface_docs import summary_tables
from manip_dynamics.node.parameter_docs import generate_parameter_library
from manip_dynamics.node.parameter_docs import parameter_table
from manip_dynamics.node.parameter_docs import reference_config
from manip_dynamics.node.parameter_docs import TABLE_BEGIN
from manip_dynamics.node.parameter_docs import TABLE_END
from manip_dynamics.node.parameters import PARAMETER_TYPES
from manip_dynamics.node.schema import Schema
from manip_dynamics.node.validators import resolve_default

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NODE_INTERNAL_TOPICS = {'/rosout', '/parameter_events'}
ABSOLUTE_TOPICS = {'/diagnostics'}
ROS_OWN_PARAMETERS = {'use_sim_time', 'start_type_description_service'}
SCHEMA = Schema()


def read(*path):
    """Return the text of a file of the repository."""
    with open(os.path.join(REPO, *path), encoding='utf-8') as stream:
        return stream.read()


def readme_section(title, path=('README.md',)):
    """Return the text of the section '## title' of the README (or of another page)."""
    text = read(*path)
    match = re.search(rf'^## {re.escape(title)}\n(.*?)(?=^## |\Z)', text, re.S | re.M)
    assert match, f'{"/".join(path)} has no "## {title}" section'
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


def test_the_node_creates_exactly_the_interface_table(nodes):
    """Every topic and service of the node is a row of INTERFACE (name, type, direction),
    and every row is created (robot_description by the node waiting for it)."""
    rows = {e.name: (e.type_name, e.kind) for e in INTERFACE if e.kind != 'service'}
    actual = node_topics(nodes)
    assert set(rows) == set(actual), (
        f'table only: {sorted(set(rows) - set(actual))}; '
        f'node only: {sorted(set(actual) - set(rows))}')
    for name, value in actual.items():
        assert rows[name] == value, f'{name}: table {rows[name]}, node {value}'
    services = {e.name: e.type_name for e in INTERFACE if e.kind == 'service'}
    assert node_services(nodes) == services


def test_interface_docs_are_generated_from_the_table():
    """The README's tables and doc/interface.md's details are what the table renders
    (regenerate with `make docs`), and the README's rows read back as the table's."""
    readme = read('README.md')
    assert summary_tables() in readme, 'README interface tables are stale; run `make docs`'
    assert details() in read('doc', 'interface.md'), \
        'doc/interface.md is stale; run `make docs`'
    documented = {row[0].strip('`'): (row[1], row[2]) for row in
                  table_rows(readme_section('Topics and services'))}
    for endpoint in INTERFACE:
        assert endpoint.name in documented, endpoint.name
        assert documented[endpoint.name][0] == endpoint.type_name, endpoint.name
        if endpoint.kind != 'service':
            assert documented[endpoint.name][1] == endpoint.kind, endpoint.name
        assert len(endpoint.summary) <= 110, f'{endpoint.name}: a one-line summary, please'


def test_parameter_table_is_generated_from_the_schema():
    """doc/parameters.md's table is exactly what the schema renders: names, types, defaults,
    units, ranges, access and descriptions cannot drift (regenerate with `make docs`)."""
    section = read('doc', 'parameters.md')
    table = parameter_table(SCHEMA)
    assert table in section, (
        'doc/parameters.md table differs from the schema; run `make docs`:\n'
        + '\n'.join(difflib.unified_diff(
            section[section.find(TABLE_BEGIN):section.find(TABLE_END) + len(TABLE_END)]
            .splitlines(), table.splitlines(), 'doc', 'schema', lineterm='')))
    names = {row[0].strip('`') for row in table_rows(section)}
    assert names == {spec.name for spec in SCHEMA.specs}


DOC = os.path.join(REPO, 'doc')


def test_the_readme_is_a_front_page_linking_every_doc_page():
    """README: at most 250 lines of at most 300 characters, linking every doc/ page."""
    readme = read('README.md')
    lines = readme.splitlines()
    assert len(lines) <= 250, f'README has {len(lines)} lines'
    long = [i + 1 for i, line in enumerate(lines) if len(line) > 300]
    assert not long, f'README lines over 300 characters: {long}'
    pages = sorted(f for f in os.listdir(DOC) if f.endswith('.md'))
    missing = [p for p in pages if f'(doc/{p})' not in readme]
    assert not missing, f'README does not link {missing}'


@pytest.mark.parametrize('page', ['README.md'] + sorted(
    os.path.join('doc', f) for f in os.listdir(DOC) if f.endswith('.md')))
def test_every_relative_link_of_the_docs_resolves(page):
    """Every [text](path) link that is not a URL names a file of the repository."""
    text = read(page)
    base = os.path.dirname(os.path.join(REPO, page))
    prose = re.sub(r'^```.*?^```', '', text, flags=re.S | re.M)  # not code blocks
    for target in re.findall(r'\]\(([^)#\s]+)', prose):
        if '://' in target:
            continue
        assert os.path.exists(os.path.join(base, target)), f'{page}: {target} does not exist'
    assert 'shared/seed' not in text, f'{page} points outside the repository'


def test_node_declares_exactly_the_schema(nodes):
    """Every declared parameter is in the schema with its type, access, description (with
    the unit), range and default, and every schema parameter is declared."""
    node = nodes[0]
    model = DynamicsModel.from_robot_name('panda')
    declared = set()
    for name in node._parameters:
        if name in ROS_OWN_PARAMETERS:
            continue
        spec = SCHEMA.spec(name)
        assert spec is not None, f'{name}: declared but not in the schema'
        declared.add(spec.name)
        descriptor = node.describe_parameter(name)
        assert Parameter.Type(descriptor.type) == PARAMETER_TYPES[spec.type], name
        assert descriptor.read_only == spec.read_only, name
        unit = f' [{spec.unit}]' if spec.unit else ''
        assert descriptor.description == spec.description + unit, name
        bounds = spec.validator('bounds<>')
        if bounds and spec.type == 'double':
            (fp_range,) = descriptor.floating_point_range
            assert (fp_range.from_value, fp_range.to_value) == tuple(bounds), name
        else:
            assert not descriptor.floating_point_range, name
        if not spec.is_pattern:
            value = node.get_parameter(name).value
            expected = resolve_default(spec, model)
            assert (list(value) if spec.is_array else value) == \
                (list(expected) if spec.is_array else expected), name
    assert declared == {spec.name for spec in SCHEMA.specs}


def test_every_parameter_has_a_description(nodes):
    """Each parameter is declared with a description (what `ros2 param describe` shows)."""
    node = nodes[0]
    for name in node._parameters:
        if name not in ROS_OWN_PARAMETERS:
            assert node.describe_parameter(name).description, name


#: What a robot config sets although it may be the default: the robot it is for.
ROBOT_KEYS = {'robot_model', 'joints', 'end_effector_frame'}


@pytest.mark.parametrize('robot', ['panda', 'ur5'])
def test_configs_hold_only_what_they_change(robot):
    """<robot>.yaml sets the robot and only values away from the defaults; demo_<robot>.yaml
    only values away from <robot>.yaml's; both load as the node loads them."""
    plain = os.path.join(REPO, 'config', f'{robot}.yaml')
    demo = os.path.join(REPO, 'config', f'demo_{robot}.yaml')
    base = load_config([plain])
    assert not base.unknown, f'{plain}: not parameters of the schema: {base.unknown}'
    for name, value in base.values.items():
        spec = SCHEMA.spec(name)
        default = validators.resolve_default(spec, base.model)
        if name not in ROBOT_KEYS:
            assert spec.typed(value) != spec.typed(default), \
                f'{plain}: {name} is the default ({value!r}): leave it out'
    both = load_config([plain, demo])
    assert not both.unknown, both.unknown
    for name, value in params_files.node_values([params_files.read(demo)[0]],
                                                '/dynamics_node').items():
        before = base.params
        for part in name.split('.'):
            before = getattr(before, part)
        assert SCHEMA.spec(name).typed(value) != before, \
            f'{demo}: {name} is what {robot}.yaml gives already: leave it out'
    assert both.params.acceleration_source == 'topic', 'the demo source sends qdd'
    assert all(v > 0 for v in both.params.contact.torque_thresholds), 'the push shows'
    assert all(v > 0 for v in both.friction.viscous) and all(v > 0 for v in both.friction.coulomb)
    assert base.params.acceleration_source == 'zero' and not any(base.friction.viscous), \
        f'{robot}.yaml must stay the clean starting point'


def test_reference_config_is_generated_from_the_schema():
    """config/reference.yaml is what the schema renders (`make docs`) and loads as it is."""
    path = os.path.join(REPO, 'config', 'reference.yaml')
    with open(path, encoding='utf-8') as stream:
        text = stream.read()
    assert text == reference_config(SCHEMA), 'config/reference.yaml is stale; run `make docs`'
    loaded = load_config([path])
    assert not loaded.unknown
    names = set(loaded.values)
    assert names == {spec.name for spec in SCHEMA.specs if not spec.is_pattern}
    for spec in SCHEMA.specs:
        assert spec.description.split()[0] in text, spec.name


def test_schema_is_valid_generate_parameter_library_input():
    """The schema's library form uses only the library's keys, types and validator syntax."""
    exported = generate_parameter_library(SCHEMA)
    assert list(exported) == ['dynamics_node']
    gpl_validators = {'bounds<>', 'lt<>', 'gt<>', 'lt_eq<>', 'gt_eq<>', 'one_of<>',
                      'fixed_size<>', 'size_gt<>', 'size_lt<>', 'not_empty<>', 'unique<>',
                      'subset_of<>', 'element_bounds<>', 'lower_element_bounds<>',
                      'upper_element_bounds<>'}

    def leaves(tree, prefix=''):
        for key, value in tree.items():
            if 'type' in value and isinstance(value['type'], str):
                yield prefix + key, value
            else:
                yield from leaves(value, f'{prefix}{key}.')
    found = dict(leaves(exported['dynamics_node']))
    assert set(found) == {s.name for s in SCHEMA.specs if not s.is_pattern}
    for name, entry in found.items():
        assert set(entry) <= {'type', 'default_value', 'description', 'read_only',
                              'validation'}, name
        for validator in entry.get('validation', {}):
            assert validator in gpl_validators or validator.startswith('manip_dynamics::'), \
                (name, validator)
        spec = SCHEMA.spec(name)
        if spec.unit:
            assert entry['description'].endswith(f'[{spec.unit}]'), name


#: Services every rclpy node with parameter services has (not the node's own contract).
PARAMETER_SERVICES = {'describe_parameters', 'get_parameter_types', 'get_parameters',
                      'list_parameters', 'set_parameters', 'set_parameters_atomically',
                      'get_type_description'}


def node_services(nodes):
    """Map README-style service name -> type name, the parameter services left out."""
    actual = {}
    for node in nodes:
        for service in node.services:
            name = relative(service.srv_name, node)
            if name.rsplit('/', 1)[-1] not in PARAMETER_SERVICES:
                srv = service.srv_type
                actual[name] = f'{srv.__module__.split(".")[0]}/{srv.__name__}'
    return actual
