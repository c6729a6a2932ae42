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


"""The ros2 run path: colcon builds an ament_python package whose installed executable runs.

``colcon build`` (colcon-core, colcon-ros, colcon-python-setup-py) of the
repository into a temporary directory must identify the package as
``ros.ament_python`` (a package.xml that catkin_pkg rejects silently makes
it a plain Python package, without the ament index marker), install every
console script under lib/manip_dynamics with the marker, package.xml and
the configs and the launch files, and the executable that ``ros2 run
manip_dynamics dynamics_node`` resolves through the ament index once
install/setup.sh is sourced must serve ~/torques over DDS, importing the
package from the install tree rather than from this source tree.

The installed launch files are resolved with the stand-in launch API of
:mod:`launch_model` against the install tree: every executable and config
file they name exists there, and the command dynamics.launch.py builds for
``robot:=demo_panda namespace:=<ns> use_robot_description_topic:=true`` runs
and serves in that namespace with the file's friction and acceleration
source and the URDF from the robot_description topic.
"""

import glob
import os
import re
import signal
import subprocess
import sys

import launch_model  # test/launch_model.py
import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from checks import assert_allclose
from manip_dynamics import DynamicsModel
from manip_dynamics.core.robot_model import urdf_path_from_robot_name
from manip_dynamics.node.config import load_config
from ros_harness import Probe

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = 'manip_dynamics'
SCRIPTS = ('dynamics_node', 'dynamics_terms', 'dynamics_plot', 'demo_joint_states',
           'dynamics_live_view', 'dynamics_record', 'dynamics_demo', 'dynamics_identify',
           'dynamics_excitation')
RESOLVE = ('import manip_dynamics.node.dynamics_node as m\n'
           'from ament_index_python.packages import get_package_prefix\n'
           "print(get_package_prefix('manip_dynamics'))\n"
           'print(m.__file__)\n')


def colcon_command():
    """Return the argv prefix that runs colcon with this Python."""
    script = os.path.join(os.path.dirname(sys.executable), 'colcon')
    if os.path.exists(script):
        return [script]
    return [sys.executable, '-c', 'import sys; from colcon_core.command import main; '
            'sys.exit(main())']


def sourced_environment(install):
    """Return the environment after ``. install/setup.sh``, as a ROS user's shell has it."""
    done = subprocess.run(['sh', '-c', '. "$1/setup.sh" && env -0', 'sh', install],
                          capture_output=True, check=True, timeout=60)
    pairs = (item.split('=', 1) for item in done.stdout.decode().split('\0') if '=' in item)
    return dict(pairs)


class InstalledNode:
    """The installed dynamics_node run as a subprocess, as Probe.spin_until reports on it."""

    def __init__(self, argv, env, directory):
        self.log = open(directory / 'node.log', 'w+', encoding='utf-8')
        self.proc = subprocess.Popen(argv, env=env, cwd=directory, stdout=self.log,
                                     stderr=subprocess.STDOUT)

    def alive(self):
        """Say whether the process is still running."""
        return self.proc.poll() is None

    def output(self):
        """Return everything the node printed so far."""
        self.log.flush()
        self.log.seek(0)
        return self.log.read()

    def stop(self, timeout=20.0):
        """Send SIGINT (as Ctrl-C after ros2 run) and return the exit code."""
        if self.alive():
            self.proc.send_signal(signal.SIGINT)
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise AssertionError(f'dynamics_node did not exit within {timeout} s of SIGINT:\n'
                                 f'{self.output()}')


@pytest.fixture(scope='module')
def built(tmp_path_factory):
    """Run colcon build with its build, install and log directories in a temporary one."""
    base = tmp_path_factory.mktemp('colcon')
    before = {name: os.path.exists(os.path.join(REPO, name))
              for name in ('build', 'install', 'log')}
    env = dict(os.environ, COLCON_HOME=str(base / 'colcon_home'))
    done = subprocess.run(colcon_command() + [
        '--log-base', str(base / 'log'), 'build', '--base-paths', REPO,
        '--build-base', str(base / 'build'), '--install-base', str(base / 'install')],
        cwd=base, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f'colcon build failed:\n{done.stdout}\n{done.stderr}'
    after = {name: os.path.exists(os.path.join(REPO, name)) for name in before}
    assert after == before, 'colcon wrote build/, install/ or log/ into the repository'
    return base


def test_identified_as_ros_ament_python(built):
    """colcon identified the package as ros.ament_python, in the build and by its API."""
    with open(built / 'log' / 'latest_build' / 'logger_all.log', encoding='utf-8') as stream:
        log = stream.read()
    assert f"with type 'ros.ament_python' and name '{PACKAGE}'" in log, \
        'colcon build did not take the package for ros.ament_python'
    # What `colcon list` prints, from colcon's own identification (that verb
    # comes with colcon-package-information, which is not needed otherwise).
    from colcon_core.package_identification import get_package_identification_extensions
    from colcon_core.package_identification import identify
    descriptor = identify(get_package_identification_extensions(), REPO)
    assert (descriptor.name, descriptor.type) == (PACKAGE, 'ros.ament_python')


def test_install_layout(built):
    """Every console script, the ament index marker, package.xml and the configs are there."""
    prefix = built / 'install' / PACKAGE
    for name in SCRIPTS:
        path = prefix / 'lib' / PACKAGE / name
        assert path.is_file() and os.access(path, os.X_OK), f'{path} missing or not executable'
    with open(prefix / 'lib' / PACKAGE / 'dynamics_node', encoding='utf-8') as stream:
        shebang = stream.readline()[2:].strip()
    assert os.path.realpath(shebang) == os.path.realpath(sys.executable), shebang
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE).is_file()
    assert (prefix / 'share' / PACKAGE / 'package.xml').is_file()
    pattern = os.path.join(REPO, 'config', '*.yaml')
    configs = sorted(os.path.basename(p) for p in glob.glob(pattern))
    installed = sorted(os.listdir(prefix / 'share' / PACKAGE / 'config'))
    assert configs and installed == configs
    pattern = os.path.join(REPO, 'launch', '*.launch.py')
    launch_files = sorted(os.path.basename(p) for p in glob.glob(pattern))
    installed = sorted(os.listdir(prefix / 'share' / PACKAGE / 'launch'))
    assert launch_files == ['demo.launch.py', 'dynamics.launch.py'] and installed == launch_files
    assert glob.glob(str(prefix / 'lib' / 'python3*' / 'site-packages' / PACKAGE / 'demo'
                         / 'launcher.py')), 'the demo subpackage is not installed'
    assert glob.glob(str(prefix / 'lib' / 'python3*' / 'site-packages' / PACKAGE
                         / 'identification' / 'pipeline.py')), 'identification is not installed'


def test_installed_tools_find_the_share_directory(built):
    """From the install tree, dynamics_demo finds the configs through the ament index."""
    install = str(built / 'install')
    env = sourced_environment(install)
    script = os.path.join(install, PACKAGE, 'lib', PACKAGE, 'dynamics_demo')
    done = subprocess.run([script, '--robot', 'nosuch'], env=env, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2, done.stdout + done.stderr
    share = os.path.join(install, PACKAGE, 'share', PACKAGE, 'config')
    assert share in done.stderr and 'available: panda, ur5' in done.stderr, done.stderr


def test_ros2_run_path_serves_torques(built, tmp_path):
    """The executable resolved like `ros2 run` does runs from the install tree and answers."""
    install = str(built / 'install')
    prefix = os.path.join(install, PACKAGE)
    env = sourced_environment(install)
    assert prefix in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
    # -P and a neutral cwd: sys.path as the installed script has it (no source tree first).
    done = subprocess.run([sys.executable, '-P', '-c', RESOLVE], env=env, cwd=tmp_path,
                          capture_output=True, text=True, timeout=60, check=True)
    package_prefix, module = done.stdout.split()
    # ros2run: <prefix of the package in the ament index>/lib/<package>/<executable>
    executable = os.path.join(package_prefix, 'lib', PACKAGE, 'dynamics_node')
    assert os.path.samefile(package_prefix, prefix), package_prefix
    assert module.startswith(prefix + os.sep), f'imported from {module}, not the install tree'
    assert os.access(executable, os.X_OK)

    ns = f'colcon_{os.getpid()}'
    # The installed config as is: keyed /**/dynamics_node, it applies in a namespace too.
    params = os.path.join(prefix, 'share', PACKAGE, 'config', 'panda.yaml')
    node = InstalledNode([executable, '--ros-args', '--params-file', params, '-r',
                          f'__ns:=/{ns}'], env, tmp_path)

    probe = Probe()
    try:
        torques = f'/{ns}/dynamics_node/torques'
        probe.subscribe(torques, JointState)
        states = probe.publisher(f'/{ns}/joint_states', JointState)
        probe.wait_matched(node, timeout=30.0)
        with open(f'/proc/{node.proc.pid}/cmdline', 'rb') as stream:
            argv = stream.read().split(b'\0')
        assert executable.encode() in argv, f'the running process is {argv}'
        model = DynamicsModel.from_robot_name('panda')
        q = np.array([0.1, -0.4, 0.2, -2.0, 0.1, 1.6, 0.7])
        qd = np.linspace(-0.3, 0.3, 7)
        msg = JointState(name=list(model.joint_names), position=list(q), velocity=list(qd))

        def answered():
            # Re-sent until answered: the node's reader may match the probe's writer
            # after the probe's side of the match is complete.
            states.publish(msg)
            return probe.received[torques]
        probe.spin_until(answered, 20.0, '~/torques', node)
        answer = probe.received[torques][0]
    finally:
        probe.close()
        code = node.stop()
    assert list(answer.name) == list(model.joint_names)
    assert_allclose(answer.effort, model.compute(q, qd).tau, atol=1e-9,
                    msg='tau from the installed node')
    assert code == 0, f'installed dynamics_node exited {code}:\n{node.output()}'


#: Launch files and arguments resolved against the install tree.
LAUNCH_CASES = [
    ('dynamics.launch.py', {}),
    ('dynamics.launch.py', {'robot': 'ur5', 'namespace': 'left'}),
    ('dynamics.launch.py', {'robot': 'ur5', 'use_robot_description_topic': 'true'}),
    ('demo.launch.py', {}),
    ('demo.launch.py', {'robot': 'ur5', 'namespace': 'right'}),
]


@pytest.mark.parametrize('name,overrides', LAUNCH_CASES)
def test_installed_launch_files_name_what_is_installed(built, tmp_path, name, overrides):
    """Each installed launch file's executables and parameter files exist in the install tree."""
    prefix = str(built / 'install' / PACKAGE)
    description = launch_model.load_launch_file(
        os.path.join(prefix, 'share', PACKAGE, 'launch', name))
    _, nodes = launch_model.resolve(description, {PACKAGE: prefix}, overrides, str(tmp_path))
    assert nodes
    for node in nodes:
        assert node.path.startswith(prefix + os.sep)
        assert os.path.isfile(node.path) and os.access(node.path, os.X_OK), node.path
        for path in params_files(node.argv):
            assert os.path.isfile(path), f'{name} {overrides}: {path} is not installed'
        namespace = overrides.get('namespace', '')
        assert node.full_name == f'/{namespace}/{node.name}'.replace('//', '/')


def params_files(argv):
    """Return the --params-file paths of a command line, in rcl's order."""
    return [argv[i + 1] for i, word in enumerate(argv) if word == '--params-file']


def test_launch_with_a_robot_without_config_stops_the_node(built, tmp_path):
    """robot:=<no such config> stops dynamics_node with a configuration error naming the file.

    launch_ros drops a parameters=[...] path that is not a file with a warning;
    the launch file hands the config to the node itself, so a typo cannot start
    the node on its defaults (the Panda).
    """
    install = str(built / 'install')
    prefix = os.path.join(install, PACKAGE)
    description = launch_model.load_launch_file(
        os.path.join(prefix, 'share', PACKAGE, 'launch', 'dynamics.launch.py'))
    _, nodes = launch_model.resolve(description, {PACKAGE: prefix}, {'robot': 'ur10'},
                                    str(tmp_path))
    missing = os.path.join(prefix, 'share', PACKAGE, 'config', 'ur10.yaml')
    assert params_files(nodes[0].argv)[0] == missing
    done = subprocess.run(nodes[0].argv, env=sourced_environment(install), cwd=tmp_path,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 1, done.stdout + done.stderr
    assert f'configuration error: params file {missing}: No such file or directory' in \
        done.stderr, done.stderr
    assert 'serving' not in done.stdout + done.stderr


def modified_panda_urdf():
    """Return the Panda's URDF with panda_link5 1 kg heavier: g tells it from robot_model."""
    with open(urdf_path_from_robot_name('panda'), encoding='utf-8') as stream:
        urdf = stream.read()
    start = urdf.index('<link name="panda_link5"')
    mass = urdf.index('<mass value="', start) + len('<mass value="')
    end = urdf.index('"', mass)
    heavier = float(urdf[mass:end]) + 1.0
    return urdf[:mass] + repr(heavier) + urdf[end:]


def test_launch_command_serves_in_a_namespace(built, tmp_path):
    """dynamics.launch.py's command line, run: the /**/ file applies in /<ns>, the flag too.

    The command is the one resolved from the installed launch file for
    params_file:=<share>/config/demo_panda.yaml namespace:=<ns>
    use_robot_description_topic:=true (the demo's overrides alone, on the defaults). The
    node must take the URDF from /<ns>/robot_description (a Panda with a
    heavier link 5, which robot_model: panda would not give), and apply the
    file's friction and acceleration_source: topic (B qdd from
    /<ns>/dynamics_node/reference_acceleration).
    """
    install = str(built / 'install')
    prefix = os.path.join(install, PACKAGE)
    ns = f'launch_{os.getpid()}'
    description = launch_model.load_launch_file(
        os.path.join(prefix, 'share', PACKAGE, 'launch', 'dynamics.launch.py'))
    overrides = os.path.join(prefix, 'share', PACKAGE, 'config', 'demo_panda.yaml')
    _, nodes = launch_model.resolve(description, {PACKAGE: prefix}, {
        'params_file': overrides, 'namespace': ns, 'use_robot_description_topic': 'true'},
        str(tmp_path))
    node = InstalledNode(nodes[0].argv, sourced_environment(install), tmp_path)

    friction = load_config([overrides]).friction
    urdf = modified_panda_urdf()
    model = DynamicsModel.from_urdf(urdf)
    q = np.array([0.1, -0.4, 0.2, -2.0, 0.1, 1.6, 0.7])
    qd = np.linspace(-0.3, 0.3, 7)
    qdd = np.linspace(0.5, -0.5, 7)
    expected = model.compute(q, qd, qdd, friction=friction).tau
    probe = Probe()
    try:
        torques = f'/{ns}/dynamics_node/torques'
        probe.subscribe(torques, JointState)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        probe.publisher(f'/{ns}/robot_description', String, latched).publish(String(data=urdf))
        states = probe.publisher(f'/{ns}/joint_states', JointState)
        references = probe.publisher(f'/{ns}/dynamics_node/reference_acceleration',
                                     JointTrajectory)
        probe.wait_matched(node, timeout=30.0)
        state = JointState(name=list(model.joint_names), position=list(q), velocity=list(qd))
        reference = JointTrajectory(joint_names=list(model.joint_names), points=[
            JointTrajectoryPoint(accelerations=list(qdd))])

        def served():
            # The model arrives by topic and the reference by another: resend both until
            # a sample is computed with them (each new state is served with the latest).
            references.publish(reference)
            states.publish(state)
            return any(np.allclose(m.effort, expected, atol=1e-9)
                       for m in probe.received[torques])
        probe.spin_until(served, 30.0, '~/torques from the topic URDF with qdd', node)
        answers = list(probe.received[torques])
    finally:
        probe.close()
        code = node.stop()
    assert answers
    # Nothing else was ever served: robot_model panda (lighter link 5) would differ.
    light = DynamicsModel.from_robot_name('panda').compute(q, qd, qdd, friction=friction).tau
    assert np.abs(light - expected).max() > 0.5, 'the heavier link changes tau'
    for answer in answers:
        assert list(answer.name) == list(model.joint_names)
        assert np.allclose(answer.effort, expected, atol=1e-9) or \
            np.allclose(answer.effort, model.compute(q, qd, friction=friction).tau, atol=1e-9), \
            f'tau {list(answer.effort)} is neither with nor without the reference qdd'
    assert code == 0, f'dynamics_node exited {code}:\n{node.output()}'


def test_install_doc_names_what_is_installed(built):
    """doc/install.md and the README name only installed paths; doc/install.md lists every
    installed file of lib/, config/ and launch/."""
    with open(os.path.join(REPO, 'doc', 'install.md'), encoding='utf-8') as stream:
        section = stream.read()
    with open(os.path.join(REPO, 'README.md'), encoding='utf-8') as stream:
        readme = stream.read()
    prefix = built / 'install' / PACKAGE
    for path in set(re.findall(r'((?:lib|share)/manip_dynamics/[\w./-]*)', readme)):
        assert (prefix / path).exists(), f'README names {path}: not in the install tree'
    paths = set(re.findall(r'((?:lib|share)/manip_dynamics/[\w./-]*)', section))
    assert len(paths) >= 4, paths
    for path in paths:
        assert (prefix / path).exists(), f'doc/install.md names {path}: not installed'
    # The bullets listing a directory's files list exactly what is installed there.
    for directory in ('lib/manip_dynamics/', 'share/manip_dynamics/config/',
                      'share/manip_dynamics/launch/'):
        bullet = re.search(rf'^- `{re.escape(directory)}`: (.*?)(?=^- |\n\n)', section,
                           re.S | re.M)
        assert bullet, f'doc/install.md lists no files of {directory}'
        named = set(re.findall(r'`([\w.]+)`', bullet.group(1)))
        installed = set(os.listdir(prefix / directory))
        assert named == installed, (f'{directory}: doc/install.md omits '
                                    f'{sorted(installed - named)}, names '
                                    f'{sorted(named - installed)} not installed')
