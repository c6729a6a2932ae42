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

"""Test-session set-up: a DDS domain of this run's own, on loopback only, and helpers."""

import os
import random
import sys

import pytest

# Set before any rclpy.init or node subprocess, so they all inherit it. A
# random domain per run keeps concurrent runs (two CI jobs, a developer's
# shell) from hearing each other's topics.
if 'MANIP_DYNAMICS_KEEP_DOMAIN' not in os.environ:
    os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(1, 100))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')

# The shared helpers (checks, ros_harness) live here, beside the mirrored test folders.
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(scope='module')
def context():
    """Yield a private rclpy Context for in-process nodes (one per test module)."""
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)
