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

"""The live view in-process: a node that stops, and arguments it refuses.

The LiveView is driven through its subscription callbacks with a fake monotonic clock
(no DDS traffic, no waiting): the table of a node that stopped publishing is marked
stale with its age, then forgotten for "waiting for ...". Bad arguments are argparse
errors (exit 2) before any node is made.
"""

import io

from builtin_interfaces.msg import Time
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import Header

from manip_dynamics.demo import live_view
from manip_dynamics.demo.live_view import LiveView

JOINTS = ['joint_1', 'joint_2']


class Clock:
    """A monotonic clock the test moves by hand [s]."""

    def __init__(self):
        self.now = 1000.0

    def __call__(self):
        return self.now


def publish(view, k):
    """Hand the view sample k as the node's callbacks would: terms, energy, contact, tau."""
    def state(effort):
        return JointState(header=Header(stamp=Time(sec=10 + k)), name=JOINTS,
                          position=[0.1, 0.2], velocity=[0.0, 0.0], effort=effort)
    for _, column in live_view.TERM_TOPICS:
        view._store(column, state([1.0, 2.0]))
    view._on_energy(Float64MultiArray(data=[0.5, 4.0]))
    view._on_contact(Bool(data=False))
    view._on_torques(state([5.0, 9.0 + k]))


@pytest.fixture
def view(context):
    """A LiveView on a fake clock, printing nowhere."""
    clock = Clock()
    made = LiveView('/stale/dynamics_node', stream=io.StringIO(), context=context, clock=clock)
    made.fake_clock = clock
    yield made
    made.destroy_node()


def test_a_node_that_stops_is_marked_stale_with_its_age_then_waited_for(view):
    """Fresh table; after 1 s without a sample 'STALE: last sample N s ago'; after 10 s
    'waiting for'; a new sample brings the table back, fresh."""
    publish(view, 0)
    lines, fresh = view.lines()
    assert fresh and 'STALE' not in lines[0], lines[0]
    assert any(line.startswith('joint_2') for line in lines)
    view.fake_clock.now += 0.9
    lines, fresh = view.lines()
    assert fresh and 'STALE' not in lines[0], lines[0]
    view.fake_clock.now += 2.6
    lines, fresh = view.lines()
    assert not fresh, 'a stale table is not a table with fresh data (--count)'
    assert 'STALE: last sample 3.5 s ago (is /stale/dynamics_node still running?)' in \
        lines[0], lines[0]
    assert 'input 0.0 Hz' in lines[0] and 'latency -' in lines[0], lines[0]
    assert any(line.startswith('joint_2') for line in lines), 'the last table stays'
    view.fake_clock.now += 7.0  # 10.5 s
    lines, fresh = view.lines()
    assert not fresh and len(lines) == 2, lines
    assert lines[1].startswith('waiting for /stale/dynamics_node/torques'), lines
    assert 'contact' not in lines[0] and ' T ' not in lines[0], lines[0]
    publish(view, 1)
    lines, fresh = view.lines()
    assert fresh and 'STALE' not in lines[0], lines
    assert [line.split()[-1] for line in lines if line.startswith('joint_2')] == ['10.000']


@pytest.mark.parametrize('arguments,needle', [
    (['--node', 'bad!name'], "argument --node: 'bad!name' is not a valid ROS name"),
    (['--refresh', '1e-12'], "argument --refresh: '1e-12' must be between 0.01 and 100 Hz"),
    (['--refresh', 'inf'], "argument --refresh: 'inf' is not a finite number"),
    (['--refresh', 'nan'], "argument --refresh: 'nan' is not a finite number"),
    (['--refresh', '0'], "argument --refresh: '0' must be between 0.01 and 100 Hz"),
    (['--window', 'inf'], "argument --window: 'inf' is not a finite number"),
    (['--window', '1e308'], "argument --window: '1e308' must be between 0.01 and 60 s"),
    (['--count', '-1'], 'argument --count: -1 must be >= 0'),
])
def test_bad_arguments_are_argparse_errors(capsys, arguments, needle):
    """Exit 2 with argparse's error line, before any node or timer is made."""
    with pytest.raises(SystemExit) as raised:
        live_view.main(['dynamics_live_view'] + arguments)
    assert raised.value.code == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith(f'dynamics_live_view: error: {needle}'), last
