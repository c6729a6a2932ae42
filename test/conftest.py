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

"""Test-session set-up: a DDS domain of this run's own, on loopback only, and helpers.

``pytest --no-ros`` (``make test-core``) makes every ROS package unimportable, so that
the tests it runs prove they need no ROS.
"""

import importlib.abc
import os
import random
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))

# Set before any rclpy.init or node subprocess, so they all inherit it. A
# random domain per run keeps concurrent runs (two CI jobs, a developer's
# shell) from hearing each other's topics.
if 'MANIP_DYNAMICS_KEEP_DOMAIN' not in os.environ:
    # Under pytest-xdist each worker (gw0, gw1, ...) is a process of its own, started by
    # the same controller: one domain each, from the controller's pid and the worker's
    # number, so that two workers never share one.
    _worker = os.environ.get('PYTEST_XDIST_WORKER')
    if _worker:
        _domain = os.getppid() % 45 * 2 + 1 + int(_worker[2:]) % 2
    else:
        _domain = random.SystemRandom().randint(1, 100)
    os.environ['ROS_DOMAIN_ID'] = str(_domain)
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
# Participants announce themselves every 0.25 s instead of 3 s (see the file).
os.environ.setdefault('FASTRTPS_DEFAULT_PROFILES_FILE',
                      os.path.join(HERE, 'fastdds_discovery.xml'))

# The shared helpers (checks, ros_harness) live here, beside the mirrored test folders;
# the in-process node (inprocess) in node/.
sys.path.insert(0, HERE)
sys.path.insert(1, os.path.join(HERE, 'node'))

#: Top-level packages that --no-ros refuses to import: rclpy, the message packages and
#: the launch system.
ROS_PACKAGES = ('rclpy', 'rcl_interfaces', 'builtin_interfaces', 'std_msgs', 'std_srvs',
                'sensor_msgs', 'geometry_msgs', 'trajectory_msgs', 'diagnostic_msgs',
                'launch', 'launch_ros', 'ament_index_python', 'rosidl_runtime_py')


class _NoRos(importlib.abc.MetaPathFinder):
    """Refuses the ROS packages, so a test that needs ROS fails under --no-ros."""

    def find_spec(self, fullname, path=None, target=None):
        """Raise ImportError for a ROS package; leave every other import alone."""
        if fullname.split('.', 1)[0] in ROS_PACKAGES:
            raise ImportError(f'{fullname}: ROS is not available under --no-ros '
                              '(make test-core runs only the tests that need no ROS)')
        return None


def pytest_addoption(parser):
    """Add --no-ros."""
    parser.addoption('--no-ros', action='store_true',
                     help='make rclpy and the ROS message packages unimportable')


def pytest_configure(config):
    """Install the --no-ros import guard before any test module is collected."""
    if config.getoption('--no-ros'):
        sys.meta_path.insert(0, _NoRos())


#: Folders whose tests start processes first: with the files shared among parallel
#: processes (make test), the long files start early and the short ones fill the end.
FIRST = ('demo', 'node', 'tools', 'launch_files')


def pytest_collection_modifyitems(session, config, items):
    """Order the test files by FIRST (a stable sort: each file keeps its own order)."""
    root = os.path.dirname(os.path.abspath(__file__))

    def rank(item):
        folder = os.path.relpath(str(item.path), root).split(os.sep)[0]
        return FIRST.index(folder) if folder in FIRST else len(FIRST)
    items.sort(key=rank)


@pytest.fixture(scope='module')
def context():
    """Yield a private rclpy Context for in-process nodes (one per test module)."""
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)
