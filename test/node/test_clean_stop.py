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

"""SIGINT and SIGTERM stop the dynamics_node process cleanly at any moment: exit 0.

A stop is exit code 0 with no traceback and no hang, whenever the signal lands: while
the interpreter imports rclpy and Pinocchio, while rclpy starts, while the node is
built, just as it starts serving (as the executor starts), while a stream is served,
and when a second signal (Ctrl-C twice, or Ctrl-C then SIGTERM) lands during the stop.
These need the real console script, one process per trial; the start-up trials sample
signal times across the start-up's stages and run a few processes at a time.
"""

import concurrent.futures
import signal
import subprocess
import time

import numpy as np

from ros_harness import joint_state
from ros_harness import node_command
from ros_harness import Session

PANDA = [f'panda_joint{i}' for i in range(1, 8)]
#: Trials running at once: enough to overlap one trial's waits with another's start-up.
PARALLEL = 4


def catches(pid, sig):
    """Say whether process ``pid`` has a handler for ``sig`` (/proc/<pid>/status SigCgt)."""
    try:
        with open(f'/proc/{pid}/status', encoding='ascii') as stream:
            for line in stream:
                if line.startswith('SigCgt:'):
                    return bool(int(line.split()[1], 16) >> (sig - 1) & 1)
    except OSError:
        pass
    return False


class Trial:
    """One dynamics_node process signalled at one moment of its start-up.

    Args:
        since: The moment the delay counts from: 'handler' (the process catches
            SIGTERM: the console script's own handlers are in place and the heavy
            imports follow) or 'serving' (the node printed its 'serving' line; the
            executor starts next).
        after: Delay from that moment to the first signal [s].
        first: The first signal.
        second: A signal sent again and again while the process stops, or None.
    """

    def __init__(self, since, after, first, second=None):
        self.since = since
        self.after = after
        self.first = first
        self.second = second

    def __str__(self):
        twice = f', then {self.second.name} during the stop' if self.second else ''
        return f'{self.first.name} {self.after} s after {self.since}{twice}'

    def run(self, k):
        """Run the trial in namespace /signal_<k>; return a failure text, or None."""
        proc = subprocess.Popen(node_command() + ['--ros-args', '-r', f'__ns:=/signal_{k}'],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        head = ''
        if self.since == 'serving':
            while 'serving' not in head and proc.poll() is None:
                head += proc.stdout.readline()
        else:
            watched = signal.SIGTERM
            deadline = time.monotonic() + 20.0
            while not catches(proc.pid, watched) and proc.poll() is None and \
                    time.monotonic() < deadline:
                time.sleep(0.001)
            if not catches(proc.pid, watched):
                proc.kill()
                return f'{self}: the process never caught {watched.name}\n{proc.communicate()[0]}'
        time.sleep(self.after)
        proc.send_signal(self.first)
        if self.second is not None:
            for _ in range(40):  # somewhere in the stop, until it is over
                time.sleep(0.005)
                if proc.poll() is not None:
                    break
                proc.send_signal(self.second)
        try:
            output, _ = proc.communicate(timeout=10.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            return f'{self}: still running 10 s later\n{head}{proc.communicate()[0]}'
        output = head + output
        if proc.returncode != 0 or 'Traceback' in output or 'Error' in output:
            return f'{self}: exit {proc.returncode}\n{output}'
        return None


def run_trials(trials):
    """Run the trials, PARALLEL at a time; fail listing every trial that failed."""
    with concurrent.futures.ThreadPoolExecutor(PARALLEL) as pool:
        failures = [f for f in pool.map(lambda kt: kt[1].run(kt[0]), enumerate(trials)) if f]
    assert not failures, f'{len(failures)} of {len(trials)} trials failed:\n' + \
        '\n'.join(failures)


def test_a_signal_at_any_moment_of_the_start_up_is_a_clean_stop():
    """SIGINT/SIGTERM while importing, while rclpy starts and the node is built: exit 0.

    The delays count from the moment the console script's handlers are in place (a few
    milliseconds into the interpreter's start, before which only the interpreter's own
    start-up runs); the imports of rclpy and Pinocchio take about 0.4 s from there, then
    rclpy starts and the node is built.
    """
    trials = [Trial('handler', after, sig) for after in (0.0, 0.1, 0.2, 0.3, 0.5, 0.8)
              for sig in (signal.SIGINT, signal.SIGTERM)]
    run_trials(trials)


def test_a_signal_just_as_serving_starts_is_a_clean_stop():
    """A signal 0-5 ms after the 'serving' line, as the executor starts: exit 0 every time.

    A handler that shut the context down from another thread while the EventsExecutor
    started made its destruction abort the process ('Destroying callback manager with
    callbacks remaining', exit -6).
    """
    trials = [Trial('serving', k * 0.001, sig)
              for k in range(6) for sig in (signal.SIGINT, signal.SIGTERM)]
    run_trials(trials)


def test_a_second_signal_during_the_stop_is_still_a_clean_stop():
    """Ctrl-C twice, or Ctrl-C then SIGTERM, while the node starts or serves: exit 0.

    The first signal starts the stop; the interpreter restores the default action of
    every handled signal while it finalizes, where a second signal would end the
    process by the signal (exit -2 or -15). The first signals land late in the start-up
    (0.3-0.5 s after the handlers are in place, as rclpy starts) and just as serving
    starts.
    """
    late = [Trial('handler', after, signal.SIGINT, second) for after in (0.3, 0.4, 0.5)
            for second in (signal.SIGINT, signal.SIGTERM)]
    serving = [Trial('serving', after, signal.SIGINT, second) for after in (0.0, 0.003)
               for second in (signal.SIGINT, signal.SIGTERM)]
    run_trials(late + serving)


def stream(session, rate, seconds):
    """Publish joint_states at ``rate`` Hz for ``seconds``, spinning the probe."""
    msg = joint_state(PANDA, np.zeros(7))
    start = time.monotonic()
    sent = 0
    while time.monotonic() - start < seconds:
        while sent <= (time.monotonic() - start) * rate:
            session.states.publish(msg)
            sent += 1
        session.probe.executor.spin_once(timeout_sec=0.001)


def test_a_signal_while_serving_a_stream_exits_promptly():
    """SIGINT and SIGTERM during a 1 kHz stream: exit 0 within 4 s, no traceback."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        session = Session({'robot_model': 'panda'}, namespace=f'stream_{sig.name}',
                          outputs=('torques',))
        try:
            session.publish_until_output(joint_state(PANDA, np.zeros(7)))
            stream(session, 1000.0, 0.5)
            session.node.proc.send_signal(sig)
            start = time.monotonic()
            stream(session, 1000.0, 0.2)
            code = session.node.proc.wait(timeout=5.0)
            elapsed = time.monotonic() - start
            assert code == 0, session.node.output()
            assert elapsed < 4.0, f'{sig!r}: exit took {elapsed:.2f} s'
            assert 'Traceback' not in session.node.output()
        finally:
            session.probe.close()
            if session.node.alive():
                session.node.proc.kill()
