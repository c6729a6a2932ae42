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


"""A small terminal screen model and a pseudo-terminal runner, to test what a terminal shows.

:class:`Terminal` interprets the output bytes the way a VT100-style terminal
(xterm, VTE) does for the sequences the live view, the launcher and rcutils
write: printable text with auto-wrap at the right margin, CR, LF (scrolling
the top row into the scrollback at the bottom), cursor position (``CSI H``),
erase in display and line (``CSI J``, ``CSI K``), attributes (``CSI m``) and
cursor visibility (``CSI ?25 h/l``). Any other control sequence is an error,
so a new one cannot slip by untested. What scrolled off the top is kept in
:attr:`Terminal.scrollback`: a redraw that stacks tables shows up there.

:class:`PtyProcess` runs a command with its standard streams on a
pseudo-terminal of a given size, optionally as the terminal's session leader
so that typing Ctrl-C (byte 3) delivers Ctrl-C's SIGINT as a real terminal does.
"""

import fcntl
import os
import pty
import re
import struct
import subprocess
import termios
import threading
import time

CSI = re.compile(r'\x1b\[([?0-9;]*)([A-Za-z])')


class Terminal:
    """The screen of a terminal of ``columns`` x ``rows`` and its scrollback.

    Args:
        columns: Width [characters].
        rows: Height [lines].
    """

    def __init__(self, columns, rows):
        self.columns = columns
        self.rows = rows
        self.screen = [[' '] * columns for _ in range(rows)]
        self.scrollback = []
        self.row = 0
        self.col = 0
        self.wrap_pending = False
        self.cursor_visible = True
        #: True while the last attribute change was a reset (or none was made).
        self.attributes_reset = True

    def feed(self, text):
        """Interpret ``text`` (already decoded)."""
        i = 0
        while i < len(text):
            char = text[i]
            if char == '\x1b':
                match = CSI.match(text, i)
                if match is None:
                    raise ValueError(f'unsupported escape sequence {text[i:i + 8]!r}')
                self._control(match.group(1), match.group(2))
                i = match.end()
                continue
            if char == '\r':
                self.col = 0
                self.wrap_pending = False
            elif char == '\n':
                self._line_feed()
            elif char == '\x07':
                pass  # bell
            elif char < ' ':
                raise ValueError(f'unsupported control character {char!r}')
            else:
                self._put(char)
            i += 1

    def _put(self, char):
        if self.wrap_pending:
            self.col = 0
            self._line_feed()
            self.wrap_pending = False
        self.screen[self.row][self.col] = char
        if self.col == self.columns - 1:
            self.wrap_pending = True
        else:
            self.col += 1

    def _line_feed(self):
        self.wrap_pending = False
        if self.row == self.rows - 1:
            self.scrollback.append(''.join(self.screen.pop(0)).rstrip())
            self.screen.append([' '] * self.columns)
        else:
            self.row += 1

    def _control(self, params, final):
        self.wrap_pending = False
        if final == 'H':
            parts = [int(p) if p else 1 for p in params.split(';')] if params else [1, 1]
            row, col = (parts + [1])[:2]
            self.row = min(max(row, 1), self.rows) - 1
            self.col = min(max(col, 1), self.columns) - 1
        elif final == 'J' and params in ('', '0'):
            self.screen[self.row][self.col:] = [' '] * (self.columns - self.col)
            for row in range(self.row + 1, self.rows):
                self.screen[row] = [' '] * self.columns
        elif final == 'K' and params in ('', '0'):
            self.screen[self.row][self.col:] = [' '] * (self.columns - self.col)
        elif final == 'm':
            self.attributes_reset = params in ('', '0')
        elif final in 'hl' and params == '?25':
            self.cursor_visible = final == 'h'
        else:
            raise ValueError(f'unsupported control sequence CSI {params}{final}')

    def lines(self):
        """Return the screen's rows, trailing blanks stripped."""
        return [''.join(row).rstrip() for row in self.screen]


class PtyProcess:
    """A command run with stdin, stdout and stderr on a pseudo-terminal.

    Args:
        argv: The command.
        columns: Terminal width [characters].
        rows: Terminal height [lines].
        controlling: Make the pseudo-terminal the process's controlling terminal
            (the process leads a new session), so that :meth:`ctrl_c` works.
        env: The environment (default: this one).
    """

    def __init__(self, argv, columns=120, rows=40, controlling=False, env=None):
        master, slave = pty.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack('HHHH', rows, columns, 0, 0))
        self._master = master
        self._chunks = []
        self._lock = threading.Lock()
        options = {}
        if controlling:
            options = {'start_new_session': True,
                       'preexec_fn': lambda: fcntl.ioctl(0, termios.TIOCSCTTY, 0)}
        self.proc = subprocess.Popen(argv, stdin=slave, stdout=slave, stderr=slave,
                                     env=env, close_fds=True, **options)
        os.close(slave)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        while True:
            try:
                data = os.read(self._master, 65536)
            except OSError:  # EIO: every slave end is closed
                return
            if not data:
                return
            with self._lock:
                self._chunks.append(data)

    def output(self):
        """Return everything written to the terminal so far, decoded."""
        with self._lock:
            data = b''.join(self._chunks)
        return data.decode('utf-8', errors='replace')

    def alive(self):
        """Say whether the process is still running."""
        return self.proc.poll() is None

    def wait_for(self, condition, timeout, what):
        """Poll ``condition(output)`` until true; fail with ``what`` and the output."""
        deadline = time.monotonic() + timeout
        while not condition(self.output()):
            if not self.alive():
                raise AssertionError(f'exited ({self.proc.returncode}) while waiting for '
                                     f'{what}:\n{self.output()[-4000:]!r}')
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {timeout} s waiting for {what}:\n'
                                     f'{self.output()[-4000:]!r}')
            time.sleep(0.05)

    def ctrl_c(self):
        """Type Ctrl-C: the terminal sends SIGINT to its foreground process group."""
        os.write(self._master, b'\x03')

    def finish(self, timeout=30.0):
        """Wait for the exit, drain the output and return the exit code."""
        try:
            code = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise AssertionError(f'did not exit within {timeout} s:\n{self.output()[-4000:]!r}')
        self._reader.join(5.0)
        return code

    def close(self):
        """Kill the process if still running and release the terminal."""
        if self.alive():
            self.proc.kill()
            self.proc.wait()
        self._reader.join(5.0)
        try:
            os.close(self._master)
        except OSError:
            pass
