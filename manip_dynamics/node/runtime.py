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

"""The process around a node: init, spin, signals, clean shutdown and exit codes.

Shared by dynamics_node and the demo tools. :func:`run_node` initialises rclpy, builds
the node, spins it until SIGINT/SIGTERM and shuts down without a traceback: exit 0 on a
signal, 1 on a configuration error (one ``configuration error:`` line). :func:`spin`
drives rclpy's EventsExecutor, measured cheapest (BENCHMARKS.md).
"""

import os
import signal
import sys
from typing import Callable
from typing import Optional
from typing import Sequence
from typing import TypeVar

import numpy as np
import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor
from rclpy.executors import ExternalShutdownException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from manip_dynamics.core.errors import DynamicsError

#: Environment variable choosing the executor of :func:`spin`: 'events' (default) or
#: 'single' (SingleThreadedExecutor).
EXECUTOR_ENV = 'MANIP_DYNAMICS_EXECUTOR'
#: What a bad configuration raises while the node is built.
CONFIGURATION_ERRORS = (DynamicsError, ParameterException)

#: The node type :func:`run_node` builds and runs.
NodeT = TypeVar('NodeT', bound=Node)
#: A tool's parsed options (whatever its ``parse_args`` returns).
Options = TypeVar('Options')


def describe(err: BaseException) -> str:
    """Return one readable line for a start-up error."""
    if isinstance(err, InvalidParameterValueException):
        # rclpy formats 'Invalid parameter value (v) for parameter. Reason: r': keep r,
        # which names the parameter and what it accepts.
        text = err.args[0] if err.args else str(err)
        return text.split('Reason: ', 1)[-1]
    return str(err)


def describe_rcl(err: BaseException) -> str:
    """Return one line for an error rcl raised while parsing the command line."""
    text = str(err).replace('failed to initialize rcl: ', '')
    first = text.split('\n', 1)[0]
    if len(first) > 240:
        first = first[:240] + '...'
    if 'params file' in text and 'same type' in text:
        return f'{first} (array entries must all be doubles, write 0.0 not 0)'
    if 'parameter override rule' in text:
        return (f'{first} (a -p value must be one YAML value; give robot_description in a '
                'params file or use urdf_path)')
    return first


def spin(node: Node, stopped: Callable[[], bool] = lambda: False) -> None:
    """Spin ``node`` until ``stopped()`` or shutdown, with the executor measured fastest.

    rclpy's EventsExecutor (C++, an event queue) costs less CPU per message than
    SingleThreadedExecutor, which rebuilds its wait set in Python at every wake-up, at a
    cost that grows with the node's entities (publishers, their QoS event handlers,
    services, timers; BENCHMARKS.md has the figures). In rclpy 7.1.6 its ``spin()``
    busy-loops and runs no callback, so it is driven by ``spin_once``.
    ``MANIP_DYNAMICS_EXECUTOR=single`` selects SingleThreadedExecutor, driven the same way.

    Args:
        node: The node.
        stopped: Says whether a stop was requested (see :func:`run_node`); checked
            between steps, at least every 0.1 s.
    """
    choice = os.environ.get(EXECUTOR_ENV, 'events')
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        choice = 'single'
    executor: Executor
    if choice == 'single':
        executor = SingleThreadedExecutor(context=node.context)
    else:
        executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    try:
        while node.context.ok() and not stopped():
            # short: a signal does not wake the executor, the loop must notice it
            executor.spin_once(timeout_sec=0.1)
    finally:
        ignore_signals()
        executor.shutdown()


def run_node(argv: list[str], make_node: Callable[[], NodeT],
             run: Callable[[NodeT, Callable[[], bool]], None] = spin,
             name: str = 'node') -> int:
    """Init rclpy with ``argv``, build ``make_node()``, ``run(node, stopped)``, shut down.

    The process handles SIGINT/SIGTERM itself; rclpy installs no handler. A signal is
    only recorded, ``run`` ends at its next step (``stopped()`` turns true), and then
    the executor, the node and the context are shut down in that order, further signals
    ignored. rclpy's own handler would shut the context down from another thread at any
    moment, which an executor that is just starting does not survive cleanly (the
    EventsExecutor can abort the process when destroyed, SingleThreadedExecutor prints
    an AttributeError).

    Args:
        argv: Command-line arguments (with --ros-args).
        make_node: Builds the node; a configuration error it raises ends the process.
        run: Spins the node until ``stopped()`` (default :func:`spin`).
        name: Logger name of the ``configuration error:`` line.

    Returns:
        0 after a signal, 1 after a configuration error.
    """
    pending: list[int] = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: pending.append(signum))
    # Absurd inputs (1e308) overflow inside numpy; every result is checked for
    # finiteness and such a sample is rejected, so numpy's own warning is noise.
    np.seterr(over='ignore', invalid='ignore')
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as err:  # rcl's RCLError: arguments or a params file it refuses
        rclpy.logging.get_logger(name).fatal(f'configuration error: {describe_rcl(err)}')
        return 1
    node: Optional[NodeT] = None
    code = 0
    try:
        if pending:  # a signal while rclpy started: a stop
            return 0
        node = make_node()
        run(node, lambda: bool(pending))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except CONFIGURATION_ERRORS as err:
        rclpy.logging.get_logger(name).fatal(f'configuration error: {describe(err)}')
        code = 1
    except Exception:  # noqa: B902 - decided by rclpy.ok() below
        if rclpy.ok():
            raise
    finally:
        # A second Ctrl-C (or a SIGTERM) must not interrupt the clean-up, nor end the
        # process by the signal while the interpreter finalizes (it restores the default
        # action of handled signals then, but leaves ignored ones ignored).
        ignore_signals()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def ignore_signals() -> None:
    """Ignore SIGINT and SIGTERM from now on: a stop is under way."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def main_of(run: Callable[[], int], interrupted: int = 0) -> int:
    """Wrap a ``run() -> exit code`` so a late KeyboardInterrupt is still a clean stop.

    rclpy's SIGINT handler chains to Python's, so a KeyboardInterrupt can land during
    imports or clean-up after spin has already returned: still a clean stop, exit code
    ``interrupted``.
    """
    try:
        return run()
    except KeyboardInterrupt:
        return interrupted


def tool_main(args: Optional[Sequence[str]], parse_args: Callable[[list[str]], Options],
              run: Callable[[list[str], Options], int], interrupted: int = 0) -> int:
    """Run a tool as its ``main()``: parse its own options (ROS arguments removed), run.

    Args:
        args: The command line (default sys.argv), ROS arguments included.
        parse_args: f(tool arguments) -> options.
        run: f(argv, options) -> exit code.
        interrupted: Exit code of a KeyboardInterrupt (see :func:`main_of`).
    """
    argv = list(sys.argv if args is None else args)
    options = parse_args(remove_ros_args(argv)[1:])
    return main_of(lambda: run(argv, options), interrupted)
