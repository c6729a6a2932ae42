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

"""tools.arguments: the checks agree with rclpy's name rules and refuse what they say."""

import argparse
import os

import pytest
from rclpy.expand_topic_name import expand_topic_name
from rclpy.validate_full_topic_name import validate_full_topic_name

from manip_dynamics.tools import arguments

NAMES = ['dynamics_node', '/right/dynamics_node', '/right/dynamics_node/', '~', 'a/b_1/_c',
         '{node}', '/{ns}/dynamics_node', '{ns}/dynamics_node', 'a/{namespace}', 'a/{node}',
         'bad!name', '/right//dynamics_node', '1node', '/a/2b', 'a b', 'a-b', '~x', 'x/~',
         '{bad}', 'ünï', 'a.b']


def rclpy_accepts(name):
    """Say whether rclpy accepts <name>/torques as the topic of a node in /left."""
    try:
        validate_full_topic_name(expand_topic_name(f'{name.rstrip("/")}/torques',
                                                   'dynamics_record', '/left'))
    except Exception:  # noqa: B902 - rclpy raises several types for a bad name
        return False
    return True


@pytest.mark.parametrize('name', NAMES)
def test_ros_name_agrees_with_rclpy(name):
    """A name is accepted exactly when rclpy takes ``<name>/torques``."""
    try:
        arguments.ros_name(name)
        accepted = True
    except argparse.ArgumentTypeError:
        accepted = False
    assert accepted == rclpy_accepts(name), name


@pytest.mark.parametrize('name', ['', '/', '//'])
def test_an_empty_name_is_refused(name):
    """No node name at all (rclpy would watch /torques) is refused."""
    with pytest.raises(argparse.ArgumentTypeError):
        arguments.ros_name(name)


@pytest.mark.parametrize('text', ['nan', 'inf', '-inf', 'x', '0', '-1'])
def test_positive_refuses(text):
    """NaN, infinities, non-numbers and values <= 0 are refused."""
    with pytest.raises(argparse.ArgumentTypeError):
        arguments.positive(text)


def test_ranges_and_files(tmp_path):
    """in_range bounds; file_to_write adds the suffix and probes without leaving a file."""
    check = arguments.in_range(0.1, 10.0, ' Hz')
    assert check('0.1') == 0.1 and check('10') == 10.0
    for text in ('0.09', '11', 'nan', 'inf'):
        with pytest.raises(argparse.ArgumentTypeError):
            check(text)
    npz = arguments.file_to_write('.npz')
    assert npz(str(tmp_path / 'run')) == str(tmp_path / 'run.npz')
    assert npz(str(tmp_path / 'run.npz')) == str(tmp_path / 'run.npz')
    assert os.listdir(tmp_path) == []
    with pytest.raises(argparse.ArgumentTypeError, match='does not exist'):
        npz(str(tmp_path / 'a' / 'run'))
    made = arguments.file_to_write('', new_directories=True)
    assert made(str(tmp_path / 'a' / 'b' / 'x.png')) == str(tmp_path / 'a' / 'b' / 'x.png')
    with pytest.raises(argparse.ArgumentTypeError, match='cannot write into /proc'):
        made('/proc/a/b/x.png')
