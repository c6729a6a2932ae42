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

"""The dynamics_node console script: a clean stop from the first instant.

Importing rclpy, Pinocchio and numpy takes about half a second; a SIGINT or SIGTERM in
that time would end the process with a KeyboardInterrupt traceback or by the signal
(exit -2 / -15). This module imports nothing heavy: it installs handlers that end the
process with exit code 0, then imports the node. Once a stop is under way, further
signals are ignored, so a second Ctrl-C cannot turn the clean stop into exit -2.
"""

import signal
import sys


def _stop(signum, frame):
    # Ignore the signals from here on: the interpreter restores the default action of
    # every signal with a Python handler when it finalizes, and a second Ctrl-C in that
    # time would end the process by the signal (exit -2). An ignored one stays ignored.
    ignore_signals()
    raise SystemExit(0)


def ignore_signals():
    """Ignore SIGINT and SIGTERM (a stop is under way: a second one must not end it)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def dynamics_node():
    """Run the node with signal handlers in place first (see dynamics_node.main)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _stop)
    from manip_dynamics.node.dynamics_node import main
    return main()


if __name__ == '__main__':
    sys.exit(dynamics_node())
