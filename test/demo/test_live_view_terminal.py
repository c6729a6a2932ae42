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


"""The live view on a terminal: one table redrawn in place, never stacked; clean on exit.

Output is written to real pseudo-terminals and interpreted by the screen
model of :mod:`terminal_model`, which keeps what scrolls off the top: a
redraw that stacks tables (the "wall of numbers" of a frame taller than the
terminal) fills that scrollback, an in-place redraw leaves it empty. The
same frames through the old plain CLEAR + lines show the model does see
stacking. Then the real tools: dynamics_live_view fed with a dynamics_node's
outputs (published here, including ~/estimated_external_torques and
~/contact) on a terminal and through a pipe, and dynamics_demo on a terminal
stopped by a typed Ctrl-C.
"""

import io
import os
import signal
import struct
import subprocess
import sys
import tempfile
import time

from builtin_interfaces.msg import Time
import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import Header
from terminal_model import PtyProcess  # test/demo/terminal_model.py
from terminal_model import Terminal

from manip_dynamics.demo import screen
from manip_dynamics.demo.live_view import COLUMNS
from ros_harness import Probe

JOINTS = [f'joint_{i}' for i in range(1, 8)]
HEADER = 'joint' + ' ' * 10


def frame(k, width=108):
    """Return a table-like frame of 10 lines, different for each k."""
    lines = [f'frame {k}: head line'.ljust(width, '.')]
    lines += [f'joint_{i}  {k:4d}'.ljust(width, '-') for i in range(1, 10)]
    return lines


def pty_stream(columns, rows):
    """Return (master fd, a text stream on the slave) of a pseudo-terminal of that size."""
    import fcntl
    import pty
    import termios

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack('HHHH', rows, columns, 0, 0))
    return master, io.open(slave, 'w', encoding='utf-8', closefd=True)


def read_all(master):
    """Return what is waiting on a pseudo-terminal's master side, decoded."""
    import select

    data = b''
    while select.select([master], [], [], 0.05)[0]:
        chunk = os.read(master, 65536)
        if not chunk:
            break
        data += chunk
    return data.decode('utf-8')


def test_in_place_frames_replace_each_other():
    """On a tall enough terminal, 30 frames leave one frame on screen and none scrolled off."""
    master, stream = pty_stream(120, 30)
    try:
        view = screen.open_screen(stream)
        assert isinstance(view, screen.InPlaceScreen)
        terminal = Terminal(120, 30)
        for k in range(30):
            view.draw(frame(k))
            terminal.feed(read_all(master))
            assert not terminal.cursor_visible, 'the cursor flickers over the table'
        assert terminal.scrollback == [], 'a redraw scrolled: tables stack in the scrollback'
        assert terminal.lines()[:10] == frame(29)
        assert all(not line for line in terminal.lines()[10:])
        view.close()
        terminal.feed(read_all(master))
    finally:
        stream.close()
        os.close(master)
    assert terminal.cursor_visible and terminal.attributes_reset
    assert (terminal.row, terminal.col) == (10, 0), 'not on a fresh line below the table'


def test_frames_taller_than_the_terminal_are_cut_not_scrolled():
    """On 60 x 8, wrapped 10-line frames stay on one screen, ending with a note."""
    master, stream = pty_stream(60, 8)
    try:
        view = screen.open_screen(stream)
        terminal = Terminal(60, 8)
        for k in range(20):
            view.draw(frame(k))
            terminal.feed(read_all(master))
        view.close()
        terminal.feed(read_all(master))
    finally:
        stream.close()
        os.close(master)
    assert terminal.scrollback == []
    shown = terminal.lines()
    assert shown[0] == frame(19)[0][:60] and shown[1] == frame(19)[0][60:]
    assert shown[6].startswith('... 7 more lines: enlarge the terminal'), shown
    # The model does see stacking: the same frames with the plain clear of before scroll.
    before = Terminal(60, 8)
    for k in range(20):
        before.feed(screen.CLEAR + ''.join(line + '\r\n' for line in frame(k)))
    assert sum(line.startswith('frame') for line in before.scrollback) >= 19


def test_fit_keeps_what_fits():
    """fit() counts wrapped rows and keeps a row for the cursor."""
    lines = ['a' * 10, 'b' * 25, 'c' * 5]
    assert screen.fit(lines, 10, 6) == lines                 # 1 + 3 + 1 rows <= 5
    assert screen.fit(lines, 10, 5) == ['a' * 10, '... 2 more']  # note cut at 10 columns
    assert screen.fit(lines, 80, 2) == ['... 3 more lines: enlarge the terminal']


def test_plain_screen_writes_blocks():
    """Not a terminal: plain blocks separated by a blank line, no control sequences."""
    stream = io.StringIO()
    view = screen.open_screen(stream)
    assert isinstance(view, screen.PlainScreen)
    for k in range(3):
        view.draw(frame(k))
    view.close()
    text = stream.getvalue()
    assert '\x1b' not in text
    assert text.split('\n\n')[:3] == ['\n'.join(frame(k)) for k in range(3)]


def stamp_of(k):
    """Return the stamp of fake sample k."""
    return Time(sec=100 + k, nanosec=0)


class FakeNode:
    """Publishes what a dynamics_node in ``ns`` publishes, for sample k."""

    def __init__(self, probe, ns, estimates=True):
        prefix = f'/{ns}/dynamics_node'
        self.topics = {name: probe.publisher(f'{prefix}/{name}', JointState) for name in
                       ('gravity_torques', 'coriolis_torques', 'friction_torques',
                        'external_torques', 'torques')}
        self.energy = probe.publisher(f'{prefix}/energy', Float64MultiArray)
        self.estimate = probe.publisher(f'{prefix}/estimated_external_torques', JointState)
        self.contact = probe.publisher(f'{prefix}/contact', Bool)
        self.estimates = estimates

    @staticmethod
    def terms(k):
        """Return {column: effort} of sample k: each term distinct, tau their sum + B qdd."""
        base = np.arange(1, 8, dtype=float)
        terms = {'g': -10.0 * base, 'C qd': 0.01 * base, 'friction': 0.5 + 0 * base,
                 'J^T h_e': -2.0 * base + k, 'B qdd': 0.25 * base}
        terms['tau'] = sum(terms.values())
        terms['est. ext'] = terms['J^T h_e'] + 0.001
        return terms

    def publish(self, k):
        """Publish sample k: the terms, energy, estimate, contact, then ~/torques."""
        terms = self.terms(k)
        q = np.linspace(-0.3, 0.3, 7)
        qd = np.linspace(0.1, 0.7, 7)

        def state(effort):
            return JointState(header=Header(stamp=stamp_of(k)), name=JOINTS,
                              position=list(q), velocity=list(qd), effort=list(effort))
        for topic, column in (('gravity_torques', 'g'), ('coriolis_torques', 'C qd'),
                              ('friction_torques', 'friction'),
                              ('external_torques', 'J^T h_e')):
            self.topics[topic].publish(state(terms[column]))
        self.energy.publish(Float64MultiArray(data=[0.5, 42.0]))
        if self.estimates:
            self.estimate.publish(state(terms['est. ext']))
            self.contact.publish(Bool(data=True))
        self.topics['torques'].publish(state(terms['tau']))


def view_command(ns):
    """Return the argv of dynamics_live_view watching /<ns>/dynamics_node."""
    script = os.path.join(os.path.dirname(sys.executable), 'dynamics_live_view')
    argv = [script] if os.path.exists(script) else [
        sys.executable, '-m', 'manip_dynamics.demo.live_view']
    return argv + ['--node', f'/{ns}/dynamics_node', '--refresh', '10']


def table_rows(lines):
    """Return {joint: [values]} of the table rows among ``lines``."""
    rows = {}
    for line in lines:
        parts = line.split()
        if parts and parts[0] in JOINTS:
            rows[parts[0]] = [float(v) for v in parts[1:]]
    return rows


def feed_until(probe, fake, process, condition, what, timeout=30.0):
    """Publish samples at about 20 Hz until ``condition(output)``; return the last k."""
    deadline = time.monotonic() + timeout
    k = 0
    while True:
        fake.publish(k)
        if condition(process.output()):
            return k
        if not process.alive():
            raise AssertionError(f'the view exited:\n{process.output()[-3000:]!r}')
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out waiting for {what}:\n'
                                 f'{process.output()[-3000:]!r}')
        probe.executor.spin_once(timeout_sec=0.05)
        k += 1


def test_live_view_on_a_terminal_redraws_in_place_with_estimate_and_contact():
    """On a terminal: frames in place, the estimate column and contact; SIGTERM leaves it clean."""
    ns = f'view_tty_{os.getpid()}'
    process = PtyProcess(view_command(ns), columns=200, rows=30)
    probe = Probe()
    try:
        fake = FakeNode(probe, ns)
        probe.wait_matched(timeout=30.0)
        last = feed_until(probe, fake, process,
                          lambda out: out.count(screen.CLEAR) >= 5 and 'est. ext' in
                          out.rsplit(screen.CLEAR, 1)[-1], 'five frames with the estimate')
    finally:
        probe.close()
        process.proc.send_signal(signal.SIGTERM)
        code = process.finish()
        process.close()
    output = process.output()
    assert code == 0, output[-3000:]
    terminal = Terminal(200, 30)
    terminal.feed(output)
    assert terminal.scrollback == [], f'tables scrolled off: {terminal.scrollback[:12]}'
    shown = terminal.lines()
    assert sum(line.startswith('dynamics_live_view:') for line in shown) == 1
    head = next(line for line in shown if line.startswith('dynamics_live_view:'))
    assert f'/{ns}/dynamics_node' in head and 'contact yes' in head
    titles = shown[shown.index(head) + 1]
    assert titles.split()[-2:] == ['est.', 'ext'], titles
    rows = table_rows(shown)
    assert set(rows) == set(JOINTS)
    # Columns q, qd, g, C qd, friction, J^T h_e, B qdd, tau, est. ext of one sample k.
    for k in range(last, -1, -1):
        terms = FakeNode.terms(k)
        expected = np.column_stack([np.linspace(-0.3, 0.3, 7), np.linspace(0.1, 0.7, 7)] +
                                   [terms[t] for t, _ in COLUMNS[2:]] + [terms['est. ext']])
        got = np.array([rows[j] for j in JOINTS])
        if np.allclose(got[:, 5], expected[:, 5], atol=1e-3):
            break
    assert np.allclose(got, expected, atol=1e-3), f'table {got} vs sample {k} {expected}'
    assert terminal.cursor_visible and terminal.attributes_reset, 'terminal left dirty'
    assert terminal.col == 0 and not shown[terminal.row], 'not on a fresh line'


def test_live_view_piped_prints_plain_blocks():
    """Through a pipe: plain blocks, no control sequences, the same extra column and contact."""
    ns = f'view_pipe_{os.getpid()}'
    out = tempfile.TemporaryFile(mode='w+')
    proc = subprocess.Popen(view_command(ns), stdout=out, stderr=subprocess.STDOUT)

    class Reader:
        def output(self):
            out.flush()
            out.seek(0)
            return out.read()

        def alive(self):
            return proc.poll() is None
    reader = Reader()
    probe = Probe()
    try:
        fake = FakeNode(probe, ns)
        probe.wait_matched(timeout=30.0)
        feed_until(probe, fake, reader, lambda text: text.count('est. ext') >= 3,
                   'three blocks with the estimate')
    finally:
        probe.close()
        proc.send_signal(signal.SIGTERM)
        code = proc.wait(30)
    text = reader.output()
    assert code == 0, text[-3000:]
    assert '\x1b' not in text
    blocks = [b for b in text.split('\n\n') if 'est. ext' in b]
    assert len(blocks) >= 3
    for block in blocks:
        lines = block.strip().split('\n')
        assert lines[0].startswith('dynamics_live_view:') and 'contact yes' in lines[0]
        assert len(table_rows(lines)) == 7
        assert all(len(values) == 9 for values in table_rows(lines).values())


def test_launcher_on_a_terminal_then_ctrl_c():
    """dynamics_demo on a terminal: one table in place; a typed Ctrl-C stops all, cleanly."""
    script = os.path.join(os.path.dirname(sys.executable), 'dynamics_demo')
    argv = [script] if os.path.exists(script) else [
        sys.executable, '-m', 'manip_dynamics.demo.launcher']
    ns = f'demo_tty_{os.getpid()}'
    process = PtyProcess(argv + ['--robot', 'panda', '--namespace', ns, '--refresh', '5'],
                         columns=150, rows=40, controlling=True)
    try:
        # A table row starts a line; the node's 'serving' log line names the joints too.
        process.wait_for(lambda out: out.count(screen.CLEAR) >= 4 and
                         '\npanda_joint7 ' in out.rsplit(screen.CLEAR, 1)[-1], 60.0,
                         'four frames of the live view, the last with a table')
        process.ctrl_c()
        code = process.finish()
    finally:
        process.close()
    output = process.output()
    assert code == 0, output[-3000:]
    terminal = Terminal(150, 40)
    terminal.feed(output)
    assert not any('panda_joint' in line for line in terminal.scrollback), \
        f'tables stacked in the scrollback: {terminal.scrollback}'
    shown = terminal.lines()
    assert sum(line.startswith('dynamics_live_view:') for line in shown) == 1
    assert len([line for line in shown if line.startswith('panda_joint')]) == 7
    assert any(line.startswith('dynamics_demo: stopped') for line in shown), shown
    assert terminal.cursor_visible and terminal.attributes_reset
