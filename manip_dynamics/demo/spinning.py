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

"""Running a demo tool's node until SIGINT/SIGTERM, with a clean, silent stop."""

import signal

import rclpy
from rclpy.executors import ExternalShutdownException


def run_node(argv, make_node, run=rclpy.spin):
    """Init rclpy with ``argv``, build ``make_node()``, ``run(node)``, shut down; return 0.

    A signal shuts the context down from rclpy's handler between two steps of the
    executor, which may then fail (e.g. 'the given context is not valid'): that is
    a requested stop too, not an error, so it exits 0 without a traceback.
    """
    rclpy.init(args=argv)
    node = None
    try:
        node = make_node()
        run(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: B902 - decided by rclpy.ok() below
        if rclpy.ok():
            raise
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
