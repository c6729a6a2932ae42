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


"""dynamics_demo: dynamics_node, a demo joint-state source and the live view, together.

What ``make run`` starts. Three child processes, with this Python:

1. ``dynamics_node --ros-args --params-file <robot>.yaml --params-file
   demo_<robot>.yaml``, the demo's overrides on the robot's config (every term of
   tau non-zero: friction set, ``acceleration_source: topic``; only the first with
   ``--plain-config``), taken from the source tree's ``config/``, else from the
   package's share directory (found through the ament index after sourcing a
   colcon install, or under this Python's prefix after a pip install);
2. ``demo_joint_states`` on the model those files name (robot_model,
   urdf_path or robot_description, and joints), at ``--rate`` Hz, also
   publishing its analytic accelerations on ``dynamics_node/reference_acceleration``
   when the node's acceleration_source is ``topic``;
3. ``dynamics_live_view``, printing to this process's standard output (a
   table redrawn in place on a terminal, plain blocks otherwise).

With ``--namespace NS`` all three run in /NS; the files' sections that apply to
/NS/dynamics_node are merged as rcl merges them (a file keyed ``dynamics_node:``
reaches only the root namespace, so it is refused there).
Ctrl-C or SIGTERM stops them in order, source, view, node, each with
SIGTERM, and exits 0 once every one has stopped cleanly. If one of them
exits by itself, the others are stopped, the one that exited is named and
the exit code is 1. The children are in sessions of their own, so a
terminal's Ctrl-C reaches them once, through this process, and they get
SIGTERM should this process die. Example::

    dynamics_demo --robot ur5 --rate 1000
"""

import argparse
import ctypes
import os
import signal
import subprocess
import sys
import tempfile
import time

import manip_dynamics
from manip_dynamics.core.errors import ConfigurationError
from manip_dynamics.node import params_files

PACKAGE = 'manip_dynamics'
NODE_NAME = 'dynamics_node'
#: How long each child may take to stop before it is killed [s].
STOP_TIMEOUT = 10.0
#: Exit codes of a child that count as a clean stop: rclpy's handler (0), or
#: the signal itself when it came before the child had set rclpy up.
CLEAN_EXITS = (0, -signal.SIGTERM)
PR_SET_PDEATHSIG = 1
#: Prefix of the config files made for the demo.
DEMO_PREFIX = 'demo_'
#: Show the cursor and reset the attributes: the view's own clean-up, repeated in case it
#: was killed before it could restore the terminal.
TERMINAL_RESET = '\x1b[0m\x1b[?25h'


class LaunchError(RuntimeError):
    """The demo cannot be started as asked."""


def config_directories():
    """Yield the directories that may hold the package's config/*.yaml, in search order."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(manip_dynamics.__file__)))
    if os.path.isfile(os.path.join(root, 'package.xml')):
        yield os.path.join(root, 'config')
    try:
        from ament_index_python.packages import get_package_share_directory
        yield os.path.join(get_package_share_directory(PACKAGE), 'config')
    except (ImportError, KeyError, LookupError, OSError, ValueError):
        pass  # no ament index: not a sourced ROS 2 / colcon install
    yield os.path.join(sys.prefix, 'share', PACKAGE, 'config')


def find_configs(robot, demo=True):
    """Return the params files to serve for ``robot``; raise LaunchError if there is none.

    Args:
        robot: Name of the robot: ``<robot>.yaml`` in the first directory of
            :func:`config_directories` holding one.
        demo: Also serve the demo's overrides, ``demo_<robot>.yaml`` beside it (every
            term of tau set), after the robot's file.
    """
    searched = []
    for directory in config_directories():
        path = os.path.join(directory, f'{robot}.yaml')
        if os.path.isfile(path):
            overrides = os.path.join(directory, f'{DEMO_PREFIX}{robot}.yaml')
            return [path] + ([overrides] if demo and os.path.isfile(overrides) else [])
        searched.append(directory)
    available = sorted({os.path.splitext(f)[0] for d in searched if os.path.isdir(d)
                        for f in os.listdir(d) if f.endswith('.yaml')
                        and not f.startswith(DEMO_PREFIX) and f != 'reference.yaml'})
    raise LaunchError(f'no config for robot {robot!r} in {", ".join(searched)}'
                      + (f'; available: {", ".join(available)}' if available else ''))


def node_parameters(configs, fqn=f'/{NODE_NAME}'):
    """Return the parameters params files give dynamics_node ``fqn``, merged as rcl does.

    Args:
        configs: The --params-file paths, in command-line order.
        fqn: The node's fully qualified name.

    Returns:
        {dotted parameter name: value} (see :func:`manip_dynamics.node.params_files.node_values`).

    Raises:
        LaunchError: a file cannot be read, or none of its sections applies to ``fqn``.
    """
    try:
        files = [params_files.read(config)[0] for config in configs]
    except ConfigurationError as err:
        raise LaunchError(str(err)) from None
    for info in params_files.unmatched_files(files, fqn):
        raise LaunchError(f'{info.path}: none of its sections {info.keys} applies to {fqn}; '
                          f'key it /**/{NODE_NAME}: (any namespace)')
    return params_files.node_values(files, fqn)


def source_options(parameters, directory, acceleration_source=None):
    """Return demo_joint_states options naming the model the node will serve.

    Args:
        parameters: The node's ros__parameters.
        directory: Where a robot_description may be written as a file.
        acceleration_source: The node's acceleration_source if overridden
            (else the one of ``parameters``); ``topic`` makes the source
            publish its reference accelerations.
    """
    options = []
    if parameters.get('robot_description'):
        path = os.path.join(directory, 'robot_description.urdf')
        with open(path, 'w', encoding='utf-8') as stream:
            stream.write(parameters['robot_description'])
        options += ['--urdf', path]
    elif parameters.get('urdf_path'):
        options += ['--urdf', parameters['urdf_path']]
    elif parameters.get('use_robot_description_topic'):
        raise LaunchError('the config waits for the robot_description topic; the demo '
                          'source needs robot_model, urdf_path or robot_description')
    else:
        options += ['--robot', parameters.get('robot_model') or 'panda']
    if parameters.get('joints'):
        options += ['--joints'] + [str(j) for j in parameters['joints']]
    if (acceleration_source or parameters.get('acceleration_source')) == 'topic':
        options.append('--reference-acceleration')
    return options


def _die_with_launcher():
    """In a child, before exec: ask Linux for SIGTERM when the launcher dies."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (AttributeError, OSError):
        pass  # not Linux: the launcher still stops its children on every normal exit


class Child:
    """One child process: a module of this package run with this Python."""

    def __init__(self, name, module, arguments):
        self.name = name
        self.argv = [sys.executable, '-m', module] + list(arguments)
        self.proc = subprocess.Popen(self.argv, start_new_session=True,
                                     preexec_fn=_die_with_launcher)
        say(f'started {name} (pid {self.proc.pid})')

    def terminate(self):
        """Send SIGTERM if the child still runs (see :meth:`stop`)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)

    def stop(self, timeout=STOP_TIMEOUT):
        """Send SIGTERM, wait, kill after ``timeout``; return True for a clean stop."""
        if self.proc.poll() is None:
            self.terminate()
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                say(f'{self.name} did not stop within {timeout:g} s: killed')
                return False
        if self.proc.returncode not in CLEAN_EXITS:
            say(f'{self.name} exited with code {self.proc.returncode}')
            return False
        return True


def say(text):
    """Print one line of the launcher's own on standard error."""
    print(f'dynamics_demo: {text}', file=sys.stderr, flush=True)


def parse_args(argv):
    """Parse the command line."""
    parser = argparse.ArgumentParser(
        prog='dynamics_demo', description=__doc__.split('\n')[0].split(': ', 1)[1])
    parser.add_argument('--robot', default='panda',
                        help='config/demo_<robot>.yaml (else <robot>.yaml) to serve: panda or '
                        'ur5 (default panda)')
    parser.add_argument('--plain-config', action='store_true',
                        help='serve config/<robot>.yaml, the starting point for real robots '
                        '(no friction, acceleration_source zero), not the demo one')
    parser.add_argument('--config', action='append',
                        help='a --params-file to serve instead of the robot ones (repeat it '
                        'for several, applied in order)')
    parser.add_argument('--namespace', default='', help='run all three in this namespace')
    parser.add_argument('--rate', type=float, default=500.0,
                        help='joint states per second [Hz] (default 500)')
    parser.add_argument('--refresh', type=float, default=4.0,
                        help='live view tables per second [Hz] (default 4)')
    parser.add_argument('--acceleration-source', choices=('zero', 'topic', 'differentiate'),
                        help="override the config's acceleration_source")
    return parser.parse_args(argv)


def start(args, directory, children):
    """Start node, view and source, appending each to ``children`` as it starts."""
    configs = args.config or find_configs(args.robot, demo=not args.plain_config)
    namespace = args.namespace.strip('/')
    parameters = node_parameters(configs, f'/{namespace}/{NODE_NAME}' if namespace
                                 else f'/{NODE_NAME}')
    ros_args = ['--ros-args'] + (['-r', f'__ns:=/{namespace}'] if namespace else [])
    say(f'serving {" + ".join(configs)}' + (f' in /{namespace}' if namespace else ''))
    node_args = ros_args + [arg for config in configs for arg in ('--params-file', config)]
    if args.acceleration_source:
        node_args += ['-p', f'acceleration_source:={args.acceleration_source}']
    source_args = source_options(parameters, directory, args.acceleration_source)
    children.append(Child(NODE_NAME, f'{PACKAGE}.node.dynamics_node', node_args))
    children.append(Child('dynamics_live_view', f'{PACKAGE}.demo.live_view',
                          ['--refresh', str(args.refresh), '--node', NODE_NAME] + ros_args))
    children.append(Child('demo_joint_states', f'{PACKAGE}.demo.demo_source',
                          source_args + ['--rate', str(args.rate), '--node', NODE_NAME]
                          + [arg for config in configs for arg in ('--config', config)]
                          + ros_args))


def supervise(children, stop):
    """Wait for a signal (return None) or a child exiting by itself (return that child)."""
    while not stop:
        for child in children:
            if child.proc.poll() is not None:
                return child
        time.sleep(0.1)
    return None


def restore_terminal():
    """Show the cursor and reset the attributes if this process's output is a terminal."""
    try:
        if sys.stdout.isatty():
            sys.stdout.write(TERMINAL_RESET)
            sys.stdout.flush()
    except (OSError, ValueError):
        pass  # stdout closed: nothing to restore


def main(argv=None):
    """Run the demo until Ctrl-C/SIGTERM (exit 0); exit 1 if a part failed, 2 on bad input."""
    args = parse_args(sys.argv[1:] if argv is None else argv)
    if not (args.rate > 0.0 and args.refresh > 0.0):
        say('--rate and --refresh must be > 0')
        return 2
    stop = []
    previous = {sig: signal.signal(sig, lambda signum, frame: stop.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    children = []
    try:
        with tempfile.TemporaryDirectory(prefix='dynamics_demo_') as directory:
            try:
                start(args, directory, children)
            except (LaunchError, OSError) as err:
                say(str(err))
                for child in reversed(children):
                    child.stop()
                return 2
            exited = supervise(children, stop)
            # All at once, source first: each takes ~0.2 s to stop, and one by one the node
            # would outlive its input by more than joint_state_timeout and warn.
            running = [child for child in reversed(children) if child is not exited]
            for child in running:
                child.terminate()
            clean = all([child.stop() for child in running])
            restore_terminal()
            if exited is not None:
                # Said once the view is gone: its next redraw would have wiped the line.
                say(f'{exited.name} exited by itself with code {exited.proc.returncode}; '
                    'stopped the others')
                return 1
            if clean:
                say('stopped')
            return 0 if clean else 1
    finally:
        for child in children:
            if child.proc.poll() is None:
                child.proc.kill()
                child.proc.wait()
        for sig, handler in previous.items():
            signal.signal(sig, handler)


if __name__ == '__main__':
    sys.exit(main())
