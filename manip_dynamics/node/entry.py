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

Importing rclpy, Pinocchio and numpy takes a while; a SIGINT or SIGTERM in that time
would end the process with a KeyboardInterrupt traceback or by the signal
(exit -2 / -15). This module imports nothing heavy: it installs handlers that end the
process with exit code 0 at once (nothing runs yet that needs a clean-up), then imports
the node, whose runtime takes the signals over (and ignores a second one while it stops).
"""

import os
import signal
import sys


def _stop(signum: int, frame: object) -> None:
    # frame is typed object, not Optional[FrameType]: importing typing for it would delay
    # the handlers this module exists to install first.
    # Nothing has started yet (rclpy is not even initialised): end the process here.
    # Not SystemExit: the interpreter restores the default action of every handled
    # signal while it finalizes, and a second Ctrl-C then would end the process by the
    # signal (exit -2); ignoring the signals instead has Python report a signal that
    # arrived with the first one as "ignored due to race condition".
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(0)


def dynamics_node() -> int:
    """Run the node with signal handlers in place first (see dynamics_node.main)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _stop)
    from manip_dynamics.node.dynamics_node import main
    return main()


if __name__ == '__main__':
    sys.exit(dynamics_node())
