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

"""dynamics_record refuses what it cannot do before recording, and never loses a recording.

The recorder runs as its console script against an in-process stand-in for a
dynamics_node (test/recording_source.py) in a namespace of this test process: bad
arguments exit 2 with argparse's line and no traceback, before any waiting; an output
without ``.npz`` gets it and the message names the file written; a recording that cannot
be written where asked (its directory removed while recording) is written elsewhere
and the error line says where; SIGINT ends a recording early and keeps it.
"""

import os
import shutil
import subprocess
import time

import numpy as np
import pytest

from manip_dynamics.demo import recorder
from manip_dynamics.tools import plot
from recording_source import FakeDynamicsNode
from recording_source import publish_until_exit
from recording_source import publish_while
from ros_harness import Probe
from tool_process import command
from tool_process import Tool


def node_name(what):
    """Return a dynamics_node name unique to this test process."""
    return f'/record_{what}_{os.getpid()}/dynamics_node'


@pytest.mark.parametrize('arguments,needle', [
    (['--output', '{tmp}/missing/run.npz'], 'directory {tmp}/missing does not exist'),
    (['--output', '/proc/run.npz'], 'cannot write into /proc'),
    (['--output', '{tmp}/taken'], '{tmp}/taken.npz is a directory'),
    (['--output', '{tmp}'], '{tmp} is a directory: name a file in it, e.g. {tmp}/name.npz'),
    (['--output', '.'], '. is a directory: name a file in it'),
    (['--node', 'bad!name'], "'bad!name' is not a valid ROS name"),
    (['--node', '/right//dynamics_node'], 'is not a valid ROS name'),
    (['--duration', 'nan'], "'nan' is not a finite number"),
    (['--duration', 'inf'], "'inf' is not a finite number"),
    (['--timeout', '-1'], "'-1' must be > 0"),
])
def test_bad_arguments_are_refused(tmp_path, capsys, arguments, needle):
    """Exit 2 with argparse's error line naming the argument and what is wrong."""
    (tmp_path / 'taken.npz').mkdir()
    with pytest.raises(SystemExit) as raised:
        recorder.parse_args([a.format(tmp=tmp_path) for a in arguments])
    assert raised.value.code == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith('dynamics_record: error: argument') and \
        needle.format(tmp=tmp_path) in last, last


def test_a_missing_output_directory_is_refused_before_waiting_for_the_node(tmp_path):
    """The console script: exit 2 at once with the error line, no traceback, no waiting."""
    output = tmp_path / 'missing' / 'run.npz'
    start = time.monotonic()
    done = subprocess.run(command('dynamics_record') + [
        '--node', node_name('missing'), '--timeout', '20', '--output', str(output)],
        capture_output=True, text=True, timeout=60)
    seconds = time.monotonic() - start
    assert done.returncode == 2, done.stderr
    assert 'Traceback' not in done.stderr, done.stderr
    assert done.stderr.strip().splitlines()[-1] == (
        'dynamics_record: error: argument --output/-o: directory '
        f'{tmp_path / "missing"} does not exist: create it or write elsewhere')
    assert seconds < 15.0, f'refused only after {seconds:.1f} s: it waited for the node'


@pytest.fixture
def source():
    """A Probe with a FakeDynamicsNode factory; closed afterwards."""
    probe = Probe()
    yield lambda name: FakeDynamicsNode(probe, name)
    probe.close()


def test_an_output_without_npz_gets_it_and_the_message_names_the_file(tmp_path, source):
    """--output run1 writes run1.npz and says '-> .../run1.npz'; plot reads it back."""
    name = node_name('suffix')
    fake = source(name)
    tool = Tool(command('dynamics_record') + ['--node', name, '--duration', '0.5',
                                              '--output', str(tmp_path / 'run1')])
    try:
        code = publish_until_exit(fake, tool)
    finally:
        tool.close()
    assert code == 0, tool.output()
    written = tmp_path / 'run1.npz'
    assert f'-> {written};' in tool.stdout(), tool.output()
    assert sorted(os.listdir(tmp_path)) == ['run1.npz']
    data = plot.load_recording(written)
    assert data['t'].size > 10 and data['joint_names'] == ['joint_1', 'joint_2', 'joint_3']


def test_a_save_error_keeps_the_recording_elsewhere_and_says_where(tmp_path, source):
    """The output's directory removed while recording: saved in a temporary file, exit 1."""
    name = node_name('save_error')
    fake = source(name)
    directory = tmp_path / 'gone'
    directory.mkdir()
    tool = Tool(command('dynamics_record') + ['--node', name, '--duration', '1',
                                              '--output', str(directory / 'run.npz')])
    kept = None
    try:
        publish_while(fake, tool, fake.matched, 'the recorder to subscribe')
        shutil.rmtree(directory)  # after the check at start-up, before the save
        code = publish_until_exit(fake, tool)
        err = tool.stderr()
        assert code == 1, tool.output()
        assert 'Traceback' not in err, err
        line = err.strip().splitlines()[-1]
        prefix = f'dynamics_record: cannot write {directory / "run.npz"} ('
        assert line.startswith(prefix) and 'the recording is saved in ' in line, err
        kept = line.split('the recording is saved in ')[1].split(' instead')[0]
        assert f'-> {kept};' in tool.stdout(), tool.output()
        data = plot.load_recording(kept)
        assert data['t'].size > 20, data['t'].size
    finally:
        tool.close()
        if kept and os.path.exists(kept):
            os.remove(kept)


def test_sigint_ends_the_recording_early_and_keeps_it(tmp_path, source):
    """SIGINT, twice, 30 s into a 30 s recording's first second: written, exit 0."""
    name = node_name('sigint')
    fake = source(name)
    output = tmp_path / 'early.npz'
    tool = Tool(command('dynamics_record') + ['--node', name, '--duration', '30',
                                              '--output', str(output)])
    try:
        publish_while(fake, tool, fake.matched, 'the recorder to subscribe')
        first = fake.k
        publish_while(fake, tool, lambda: fake.k - first >= 60, '60 more samples')
        tool.ctrl_c()
        tool.ctrl_c()  # impatient: the second must not lose the first's recording
        code = publish_until_exit(fake, tool, timeout=20.0)
    finally:
        tool.close()
    assert code == 0, tool.output()
    assert 'Traceback' not in tool.stderr(), tool.output()
    with np.load(output) as raw:
        assert 20 <= raw['t'].size <= 200, raw['t'].size
