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


"""The launch files, without ros2 launch: they compile, declare what is documented, and wire.

launch_ros is not on the pip path, so the files are checked three ways:
their source (py_compile, the linters, the DeclareLaunchArgument calls read
with ``ast``), the README section that documents them, and an import against
the stand-in modules of :mod:`launch_model`, whose classes take exactly the
Jazzy keywords: the resulting nodes are resolved as ``ros2 launch`` would
(package, executable, name, namespace, parameter files, arguments) and their
arguments parsed by the package's own argument parsers. The install tree
(colcon build) is checked in test_colcon_install.py.
"""

import ast
import glob
import os
import py_compile
import re
import subprocess
import sys
import tempfile

import launch_model  # test/launch_model.py
import pytest
from rclpy.utilities import remove_ros_args
import yaml

from manip_dynamics.demo import demo_source
from manip_dynamics.demo import live_view

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LAUNCH = os.path.join(REPO, 'launch')
PACKAGE = 'manip_dynamics'
PREFIX = '/opt/example/install/manip_dynamics'
#: The arguments of dynamics.launch.py and their defaults, as the issue and README give them
#: (None: a computed default, the robot's config).
DYNAMICS_ARGUMENTS = {'robot': 'panda', 'params_file': None, 'namespace': '',
                      'use_sim_time': 'false', 'use_robot_description_topic': 'false',
                      'log_level': 'info'}
DEMO_ARGUMENTS = {'robot': 'panda', 'namespace': '', 'rate': '500', 'refresh': '4',
                  'live_view': 'true'}
README_COMMAND = 'ros2 launch manip_dynamics dynamics.launch.py robot:=ur5 namespace:=left'


def launch_path(name):
    """Return the path of launch/<name>."""
    return os.path.join(LAUNCH, name)


def console_scripts():
    """Return the console script names setup.py declares."""
    with open(os.path.join(REPO, 'setup.py'), encoding='utf-8') as stream:
        return set(re.findall(r"'(\w+) = manip_dynamics\.[\w.]+:\w+'", stream.read()))


def declared_in_source(path):
    """Return {name: default} of the DeclareLaunchArgument calls, read with ast.

    A default that is not a plain string (a substitution) is returned as None.
    """
    with open(path, encoding='utf-8') as stream:
        tree = ast.parse(stream.read(), path)
    found = {}
    for call in ast.walk(tree):
        if isinstance(call, ast.Call) and getattr(call.func, 'id', None) == \
                'DeclareLaunchArgument':
            name = call.args[0].value
            default = next((k.value for k in call.keywords if k.arg == 'default_value'), None)
            assert name not in found, f'{name} declared twice in {path}'
            found[name] = default.value if isinstance(default, ast.Constant) else None
    return found


def readme_section():
    """Return doc/install.md, where the launch files and their arguments are documented."""
    with open(os.path.join(REPO, 'doc', 'install.md'), encoding='utf-8') as stream:
        return stream.read()


def readme_argument_table(launch_file):
    """Return {argument: default} from the README table that follows ``launch_file``'s title."""
    section = readme_section()
    start = section.index(f'Arguments of `{launch_file}`')
    rows = {}
    for line in section[start:].splitlines()[1:]:
        if line.startswith('| `'):
            cells = [c.strip() for c in line.strip().strip('|').split('|')]
            rows[cells[0].strip('`')] = cells[1]
        elif rows and not line.startswith('|'):
            break
    return rows


#: Where the resolved nodes' parameter files go; removed when the test process ends.
PARAMETER_FILES = tempfile.TemporaryDirectory(prefix='launch_model_')


def resolve(name, **overrides):
    """Load launch/<name> against the stand-ins and resolve it; return {node name: node}."""
    description = launch_model.load_launch_file(launch_path(name))
    directory = tempfile.mkdtemp(dir=PARAMETER_FILES.name)
    _, nodes = launch_model.resolve(description, {PACKAGE: PREFIX}, overrides, directory)
    return {node.name: node for node in nodes}


@pytest.mark.parametrize('path', sorted(glob.glob(os.path.join(LAUNCH, '*.launch.py'))))
def test_launch_files_compile(path, tmp_path):
    """Each launch file compiles."""
    py_compile.compile(path, cfile=str(tmp_path / 'compiled.pyc'), doraise=True)


def test_launch_files_pass_the_linters():
    """The launch files pass flake8, pydocstyle and carry the Apache-2.0 header."""
    paths = sorted(glob.glob(os.path.join(LAUNCH, '*.launch.py')))
    assert [os.path.basename(p) for p in paths] == ['demo.launch.py', 'dynamics.launch.py']
    done = subprocess.run(
        [sys.executable, '-m', 'flake8', '--max-line-length', '99', '--import-order-style',
         'google', '--application-import-names', 'manip_dynamics', '--inline-quotes',
         'single'] + paths, cwd=REPO, capture_output=True, text=True)
    assert done.returncode == 0, f'flake8 found:\n{done.stdout}{done.stderr}'
    done = subprocess.run([sys.executable, '-m', 'pydocstyle', '--convention=pep257'] + paths,
                          cwd=REPO, capture_output=True, text=True)
    assert done.returncode == 0, f'pydocstyle found:\n{done.stdout}{done.stderr}'
    for path in paths:
        with open(path, encoding='utf-8') as stream:
            assert stream.read(60).startswith('# Copyright 2026 manip_dynamics contributors')


def test_declared_arguments_are_the_documented_ones():
    """The source declares the issue's arguments with their defaults; the README lists them."""
    declared = declared_in_source(launch_path('dynamics.launch.py'))
    assert declared == DYNAMICS_ARGUMENTS
    assert declared_in_source(launch_path('demo.launch.py')) == DEMO_ARGUMENTS
    for name, wanted in (('dynamics.launch.py', DYNAMICS_ARGUMENTS),
                         ('demo.launch.py', DEMO_ARGUMENTS)):
        table = readme_argument_table(name)
        assert set(table) == set(wanted), f'README table of {name}: {sorted(table)}'
        for argument, default in wanted.items():
            if default is not None:
                assert table[argument] == (f'`{default}`' if default else 'empty'), \
                    f'README default of {argument}: {table[argument]}'
        # The same, seen through the stand-in launch API.
        description = launch_model.load_launch_file(launch_path(name))
        assert [n for n, _ in launch_model.declared_arguments(description)] == list(wanted)


def test_readme_shows_the_launch_commands():
    """The README shows the issue's command; every ros2 launch line uses declared arguments."""
    section = readme_section()
    assert README_COMMAND in section
    commands = re.findall(r'ros2 launch manip_dynamics ([\w.]+\.launch\.py)((?: \w+:=\S+)*)',
                          section)
    assert len(commands) >= 3, commands
    for name, arguments in commands:
        assert os.path.isfile(launch_path(name)), f'README launches {name}: no such file'
        declared = declared_in_source(launch_path(name))
        for argument in re.findall(r'(\w+):=', arguments):
            assert argument in declared, f'README: {name} declares no {argument}'
    scripts = console_scripts()
    for executable in re.findall(r'ros2 run manip_dynamics (\w+)', section):
        assert executable in scripts, f'README runs {executable}: not a console script'


def params_files(node):
    """Return the --params-file paths of a resolved node's command line, in rcl's order."""
    return [node.argv[i + 1] for i, word in enumerate(node.argv) if word == '--params-file']


def test_dynamics_launch_defaults():
    """Defaults: the installed dynamics_node as /dynamics_node on share/.../config/panda.yaml."""
    node = resolve('dynamics.launch.py')['dynamics_node']
    assert (node.package, node.executable, node.namespace) == (PACKAGE, 'dynamics_node', '/')
    assert node.executable in console_scripts()
    assert node.path == f'{PREFIX}/lib/{PACKAGE}/dynamics_node'
    config = f'{PREFIX}/share/{PACKAGE}/config/panda.yaml'
    # The config reaches the node as its own --params-file (never dropped by launch_ros),
    # before the launch arguments' file, whose values win.
    assert params_files(node) == [config] + node.parameter_files
    with open(node.parameter_files[0], encoding='utf-8') as stream:
        assert yaml.safe_load(stream) == {'/dynamics_node': {'ros__parameters': {
            'use_sim_time': False, 'use_robot_description_topic': False}}}
    assert node.argv[1:6] == ['--ros-args', '--params-file', config, '--log-level', 'info']
    assert node.argv[6:] == ['--ros-args', '-r', '__node:=dynamics_node', '-r', '__ns:=/',
                             '--params-file', node.parameter_files[0]]
    assert node.action.options['output'] == 'screen'


def test_dynamics_launch_arguments_reach_the_node():
    """robot, params_file, namespace, the two booleans and log_level each reach the node."""
    node = resolve('dynamics.launch.py', robot='ur5', namespace='left')['dynamics_node']
    assert params_files(node)[0] == f'{PREFIX}/share/{PACKAGE}/config/ur5.yaml'
    assert node.full_name == '/left/dynamics_node'
    assert ['-r', '__ns:=/left'] == node.argv[node.argv.index('__ns:=/left') - 1:][:2]
    node = resolve('dynamics.launch.py', robot='ur5', params_file='/my/robot.yaml',
                   use_sim_time='true', use_robot_description_topic='True',
                   log_level='debug')['dynamics_node']
    assert params_files(node)[0] == '/my/robot.yaml', 'params_file must win over robot'
    with open(params_files(node)[1], encoding='utf-8') as stream:
        assert yaml.safe_load(stream)['/dynamics_node']['ros__parameters'] == {
            'use_sim_time': True, 'use_robot_description_topic': True}
    assert node.argv[4:6] == ['--log-level', 'debug']
    # Typed as bool: a word that is not one fails at launch instead of reaching the node.
    with pytest.raises(TypeError, match='not a bool'):
        resolve('dynamics.launch.py', use_sim_time='maybe')
    # The config files the documented robots select are in the package.
    for robot in ('panda', 'ur5'):
        assert os.path.isfile(os.path.join(REPO, 'config', f'{robot}.yaml')), robot


def test_demo_launch_wiring():
    """demo.launch.py: node on <robot>.yaml + demo_<robot>.yaml, a source and a view."""
    nodes = resolve('demo.launch.py', robot='ur5', namespace='right', rate='250')
    assert set(nodes) == {'dynamics_node', 'demo_joint_states', 'dynamics_live_view'}
    scripts = console_scripts()
    for node in nodes.values():
        assert node.package == PACKAGE and node.executable in scripts, node.executable
        assert node.namespace == '/right'
        assert node.action.options['output'] == 'screen'
    node = nodes['dynamics_node']
    assert params_files(node) == [f'{PREFIX}/share/{PACKAGE}/config/ur5.yaml',
                                  f'{PREFIX}/share/{PACKAGE}/config/demo_ur5.yaml']
    with open(os.path.join(REPO, 'config', 'demo_ur5.yaml'), encoding='utf-8') as stream:
        config = yaml.safe_load(stream)
    assert config['/**/dynamics_node']['ros__parameters']['acceleration_source'] == 'topic'

    # The tools' own parsers accept what the launch file passes them.
    source = demo_source.parse_args(remove_ros_args(nodes['demo_joint_states'].argv)[1:])
    assert (source.robot, source.rate, source.node) == ('ur5', 250.0, 'dynamics_node')
    assert source.reference_acceleration, 'the demo config takes qdd from the source'
    assert source.config == [f'{PREFIX}/share/{PACKAGE}/config/ur5.yaml',
                             f'{PREFIX}/share/{PACKAGE}/config/demo_ur5.yaml']
    view = nodes['dynamics_live_view']
    options = live_view.parse_args(remove_ros_args(view.argv)[1:])
    assert (options.node, options.refresh) == ('dynamics_node', 4.0)
    assert view.action.options.get('emulate_tty') is True, 'the view needs a terminal'
    assert node.argv[1] == '--ros-args', 'dynamics_node takes ROS arguments only'

    nodes = resolve('demo.launch.py', live_view='false')
    assert set(nodes) == {'dynamics_node', 'demo_joint_states'}
    assert params_files(nodes['dynamics_node']) == [
        f'{PREFIX}/share/{PACKAGE}/config/panda.yaml',
        f'{PREFIX}/share/{PACKAGE}/config/demo_panda.yaml']
    with pytest.raises(ValueError, match='not one of'):
        resolve('demo.launch.py', robot='ur10')


def test_stand_ins_refuse_what_jazzy_refuses():
    """The stand-in API fails on the mistakes it is there to catch."""
    modules = launch_model.fake_modules()
    node_class = modules['launch_ros.actions'].Node
    with pytest.raises(TypeError, match='node_executable'):
        node_class(package=PACKAGE, executable='x', node_executable='dynamics_node')
    with pytest.raises(TypeError):
        node_class(package=PACKAGE)  # no executable
    with pytest.raises(ValueError, match='output'):
        node_class(package=PACKAGE, executable='x', output='terminal')
    join = modules['launch.substitutions'].PathJoinSubstitution
    configuration = modules['launch.substitutions'].LaunchConfiguration
    with pytest.raises(TypeError, match='Jazzy'):
        join(['config', [configuration('robot'), '.yaml']])
    with pytest.raises(LookupError, match='not declared'):
        resolve('dynamics.launch.py', robots='ur5')
