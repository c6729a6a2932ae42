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

"""dynamics_plot --record over DDS: the recording it keeps, and a Ctrl-C while it records.

The console script records an in-process stand-in for a dynamics_node
(test/recording_source.py) in a namespace of this test process. ``--save-recording
keep`` writes keep.npz and plots it; a Ctrl-C 30 s before the end of ``--record 30``,
given to the process group as a terminal gives it, or to dynamics_plot alone, ends the
recording early and plots what was recorded, without a traceback.
"""

import itertools
import os
import signal

import pytest

from manip_dynamics.tools import plot
from recording_source import FakeDynamicsNode
from recording_source import publish_until_exit
from recording_source import publish_while
from ros_harness import Probe
from tool_process import command
from tool_process import Tool

COUNT = itertools.count()


@pytest.fixture
def fake():
    """A FakeDynamicsNode of a name of its own, in a Probe closed afterwards."""
    probe = Probe()
    yield FakeDynamicsNode(probe, f'/plot_{os.getpid()}_{next(COUNT)}/dynamics_node')
    probe.close()


def test_save_recording_without_npz_is_kept_as_npz_and_plotted(tmp_path, fake):
    """--save-recording keep: keep.npz is written, read back and plotted."""
    tool = Tool(command('dynamics_plot') + ['--record', '0.5', '--node', fake.name,
                                            '--save-recording', 'keep', '--output', 'k.png'],
                cwd=tmp_path)
    try:
        code = publish_until_exit(fake, tool)
    finally:
        tool.close()
    assert code == 0, tool.output()
    assert sorted(os.listdir(tmp_path)) == ['k.png', 'keep.npz'], tool.output()
    assert plot.load_recording(tmp_path / 'keep.npz')['t'].size > 10
    assert 'dynamics_plot: wrote k.png' in tool.stdout(), tool.output()


@pytest.mark.parametrize('to', ['group', 'plot'])
def test_ctrl_c_while_recording_plots_what_was_recorded(tmp_path, fake, to):
    """SIGINT 30 s early: the recorder stops and writes, the PNG is drawn, exit 0."""
    output = tmp_path / 'early.png'
    tool = Tool(command('dynamics_plot') + ['--record', '30', '--node', fake.name,
                                            '--output', str(output)])
    try:
        publish_while(fake, tool, fake.matched, 'the recorder to subscribe')
        first = fake.k
        publish_while(fake, tool, lambda: fake.k - first >= 60, '60 more samples')
        if to == 'group':
            tool.ctrl_c()
        else:
            os.kill(tool.proc.pid, signal.SIGINT)
        code = publish_until_exit(fake, tool, timeout=30.0)
    finally:
        tool.close()
    err = tool.stderr()
    assert code == 0, tool.output()
    assert 'Traceback' not in err, err
    assert 'the recording was stopped early: plotting what was recorded' in err, err
    assert f'dynamics_plot: wrote {output}' in tool.stdout(), tool.output()
    assert output.stat().st_size > 30_000
