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

"""The package's console scripts run as subprocesses by the demo and tool tests.

:func:`command` finds a console script beside the interpreter (``python -m`` its module
where it is not installed); :class:`Tool` runs one in a session of its own, keeps its
output in files and stops it as a user would (a signal to it, or Ctrl-C to its group).
"""

import os
import signal
import subprocess
import sys
import tempfile
import time

#: The modules of the console scripts the tests start.
MODULES = {'demo_joint_states': 'manip_dynamics.demo.demo_source',
           'dynamics_live_view': 'manip_dynamics.demo.live_view',
           'dynamics_record': 'manip_dynamics.demo.recorder',
           'dynamics_demo': 'manip_dynamics.demo.launcher',
           'dynamics_plot': 'manip_dynamics.tools.plot'}


def command(name):
    """Return the argv prefix of one of the package's console scripts."""
    script = os.path.join(os.path.dirname(sys.executable), name)
    return [script] if os.path.exists(script) else [sys.executable, '-m', MODULES[name]]


class Tool:
    """A console script run as a subprocess in a session of its own, its output in files."""

    def __init__(self, argv, cwd=None):
        self.name = os.path.basename(argv[0])
        self.out = tempfile.TemporaryFile(mode='w+')
        self.err = tempfile.TemporaryFile(mode='w+')
        self.proc = subprocess.Popen(argv, stdout=self.out, stderr=self.err, cwd=cwd,
                                     start_new_session=True)

    @staticmethod
    def _read(stream):
        stream.flush()
        stream.seek(0)
        return stream.read()

    def stdout(self):
        """Return what the tool printed on stdout so far."""
        return self._read(self.out)

    def stderr(self):
        """Return what the tool printed on stderr so far."""
        return self._read(self.err)

    def output(self):
        """Return both streams, for failure messages."""
        return f'--- stdout:\n{self.stdout()[-4000:]}\n--- stderr:\n{self.stderr()[-4000:]}'

    def alive(self):
        """Say whether the process is still running."""
        return self.proc.poll() is None

    def wait_for(self, condition, timeout, what):
        """Poll ``condition()`` until true; fail with ``what`` and the output otherwise."""
        deadline = time.monotonic() + timeout
        while not condition():
            if not self.alive():
                raise AssertionError(f'{self.name} exited ({self.proc.returncode}) while '
                                     f'waiting for {what}:\n{self.output()}')
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {timeout} s waiting for {what}:\n'
                                     f'{self.output()}')
            time.sleep(0.1)

    def ctrl_c(self):
        """Send SIGINT to its whole process group, as a terminal's Ctrl-C does."""
        os.killpg(self.proc.pid, signal.SIGINT)

    def stop(self, sig=signal.SIGINT, timeout=30.0):
        """Send ``sig`` to the tool alone, wait for the exit and return its code."""
        if self.alive():
            self.proc.send_signal(sig)
        return self._wait(timeout, f' of {sig!r}')

    def wait(self, timeout=60.0):
        """Wait for the exit; return the code (kill and fail after ``timeout`` s)."""
        return self._wait(timeout, '')

    def _wait(self, timeout, after):
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.close()
            raise AssertionError(f'{self.name} did not exit within {timeout} s{after}:\n'
                                 f'{self.output()}') from None

    def close(self):
        """Kill the process group if a failed test left it running."""
        if self.alive():
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()
