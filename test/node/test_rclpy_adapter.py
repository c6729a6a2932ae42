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

"""rclpy's private API is used in node/rclpy_adapter.py only, behind a start-up check.

The check passes on the rclpy in use (Jazzy's), refuses another major version or an rclpy
that lacks one of the internals with one line, and no other module of the package
touches an rclpy internal.
"""

import ast
import glob
import os

import pytest
from rclpy.node import Node

from manip_dynamics.core.errors import ConfigurationError
from manip_dynamics.node import rclpy_adapter

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
#: Private names of rclpy the package uses (all of them in the adapter).
PRIVATE_NAMES = {'_parameter_overrides', '_set_parameters_atomically_common',
                 '_set_parameters_callback', '_set_parameters_atomically_callback',
                 '_list_parameters_callback', '_get_node'}


def test_the_rclpy_in_use_passes_the_check():
    """Jazzy's rclpy (7.x): the version is found and every internal is there."""
    assert rclpy_adapter.rclpy_version().startswith(f'{rclpy_adapter.RCLPY_MAJOR}.')
    rclpy_adapter.check_rclpy()


def test_another_rclpy_is_refused_with_one_line(monkeypatch):
    """Another major version, or a missing internal: a ConfigurationError, one line."""
    monkeypatch.setattr(rclpy_adapter, 'rclpy_version', lambda: '9.0.1')
    monkeypatch.delenv(rclpy_adapter.SKIP_ENV, raising=False)
    with pytest.raises(ConfigurationError, match=r'^rclpy 9\.0\.1: manip_dynamics uses rclpy '
                       r'internals of ROS 2 Jazzy \(rclpy 7\.x\)') as error:
        rclpy_adapter.check_rclpy()
    assert '\n' not in str(error.value)
    monkeypatch.setenv(rclpy_adapter.SKIP_ENV, '1')
    rclpy_adapter.check_rclpy()  # the version part skipped; the internals are there
    monkeypatch.delattr(Node, '_set_parameters_atomically_common')
    with pytest.raises(ConfigurationError, match='lacks .*Node._set_parameters_atomically_'):
        rclpy_adapter.check_rclpy()


def test_no_other_module_uses_rclpy_internals():
    """The private names appear in manip_dynamics/node/rclpy_adapter.py and nowhere else."""
    users = {}
    for path in glob.glob(os.path.join(REPO, 'manip_dynamics', '**', '*.py'), recursive=True):
        with open(path, encoding='utf-8') as stream:
            tree = ast.parse(stream.read())
        names = {node.attr for node in ast.walk(tree) if isinstance(node, ast.Attribute)}
        names |= {node.name for node in ast.walk(tree) if isinstance(node, ast.FunctionDef)}
        used = names & PRIVATE_NAMES
        if used:
            users[os.path.relpath(path, REPO)] = sorted(used)
    assert set(users) == {os.path.join('manip_dynamics', 'node', 'rclpy_adapter.py')}, users
