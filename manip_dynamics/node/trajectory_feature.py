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

"""Planned trajectories in dynamics_node: ~/trajectory in, check, efforts and retiming out.

The hot path serves joint_states at 1-2 kHz on the executor, and a 5000-point trajectory
is a megabyte of message and thousands of dynamics evaluations, so nothing of it runs on
the executor but the hand-over. ``~/trajectory`` is a raw (serialized) subscription: the
executor only takes the bytes and a :class:`~manip_dynamics.core.trajectory.efforts.
PathDynamics` (a copy of the model with the payload, gravity and friction configured at
that moment) and queues them. One worker thread then decodes the bytes
with numpy (:mod:`~manip_dynamics.node.trajectory_wire`; rclpy's own conversion would hold
the GIL for the whole message, many sample periods), computes and checks the efforts in batches
(:func:`~manip_dynamics.core.trajectory.assessment.assess`), encodes the outputs and
publishes them serialized. Between batches it sleeps briefly, and while it works the
interpreter's switch interval is :data:`SWITCH_INTERVAL_S`, so that the executor, which
needs the GIL for every sample, waits for it no more than about that long.

The time-optimal retiming's packages (toppra, which imports scipy and matplotlib) take
seconds to import and hold the GIL for many sample periods at a time meanwhile: they are
imported at start-up when ``trajectory.retiming`` is ``time_optimal`` then
(:meth:`TrajectoryFeature.preload`), else by the worker for the first trajectory that asks
for a time-optimal retiming (that trajectory's outputs take those seconds longer, and the
stream may pause that once).

Per trajectory: ``~/trajectory_efforts`` and ``~/trajectory_retimed`` (when there is a
retiming) while someone subscribes to them, then ``~/trajectory_check`` always, last. At
most :data:`QUEUE` trajectories wait; the oldest waiting one beyond that is answered
with an ERROR check and dropped.
"""

import collections
import dataclasses
import sys
import threading
import time
import traceback
from typing import Any
from typing import Deque
from typing import List
from typing import Mapping
from typing import Optional
from typing import Tuple
from typing import TYPE_CHECKING

from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
from rclpy.node import Node
from rclpy.publisher import Publisher

from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.trajectory import fit
from manip_dynamics.core.trajectory.assessment import assess
from manip_dynamics.core.trajectory.efforts import PathDynamics
from manip_dynamics.node import trajectory_wire

if TYPE_CHECKING:
    from manip_dynamics.node.serve import SampleServer

#: The topics, as the interface table names them.
TRAJECTORY = '~/trajectory'
CHECK = '~/trajectory_check'
EFFORTS = '~/trajectory_efforts'
RETIMED = '~/trajectory_retimed'
#: Trajectories that may wait for the worker.
QUEUE = 10
#: The worker's pause between two batches of work [s]: it hands the GIL to the executor.
PAUSE_S = 0.0002
#: Python's thread switch interval while the worker processes a trajectory [s] (default
#: 0.005): a thread waiting for the GIL (the executor, with a sample) forces a switch after
#: this long instead, so pure-Python work (TOPP-RA's loops) delays a sample less.
SWITCH_INTERVAL_S = 0.0005
#: How long stop() waits for the worker to finish its trajectory [s].
STOP_TIMEOUT_S = 5.0
#: diagnostic_msgs levels by the core's level numbers.
LEVELS = {fit.OK: DiagnosticStatus.OK, fit.WARN: DiagnosticStatus.WARN,
          fit.ERROR: DiagnosticStatus.ERROR}


@dataclasses.dataclass
class _Job:
    raw: bytes
    dynamics: Optional[PathDynamics]
    params: Any
    error: Optional[str] = None


class TrajectoryFeature:
    """~/trajectory and its three outputs, served by a worker thread.

    Args:
        node: The rclpy node (its name and logger).
        server: The :class:`~manip_dynamics.node.serve.SampleServer` (its ``served``).
        topics: The node's publishers by name.

    Attributes:
        received: Trajectories received.
        answered: Trajectories whose check was published.
    """

    def __init__(self, node: Node, server: 'SampleServer',
                 topics: Mapping[str, Publisher]) -> None:
        self._name = f'{node.get_fully_qualified_name()}: trajectory'
        self._logger = node.get_logger()
        self._server = server
        self._check = topics[CHECK]
        self._efforts = topics[EFFORTS]
        self._retimed = topics[RETIMED]
        self._jobs: Deque[_Job] = collections.deque()
        self._ready = threading.Condition()
        self._stopping = False
        self._busy = False
        self._thread: Optional[threading.Thread] = None
        self.received = 0
        self.answered = 0

    @staticmethod
    def preload(retiming: str) -> None:
        """Import the time-optimal retiming now (before serving) if ``retiming`` asks for it."""
        if retiming == 'time_optimal':
            from manip_dynamics.core.trajectory import retiming as _  # noqa: F401

    # -- executor side ---------------------------------------------------------------------

    def on_trajectory(self, raw: bytes) -> None:
        """Take one serialized JointTrajectory (on the executor): queue it for the worker."""
        self.received += 1
        served = self._server.served
        if served is None:
            job = _Job(raw, None, None, 'no model loaded yet (waiting for the '
                       'robot_description topic)')
        else:
            job = _Job(raw, PathDynamics(served.model, served.friction),
                       served.params.trajectory)
        dropped = None
        with self._ready:
            if len(self._jobs) >= QUEUE:
                dropped = self._jobs.popleft()
            self._jobs.append(job)
            self._ready.notify()
        if dropped is not None:
            self._publish_check(self._error(f'not processed: more than {QUEUE} trajectories '
                                            'were waiting; this was the oldest', dropped.raw))
        if self._thread is None:
            self._thread = threading.Thread(target=self._work, name='trajectory', daemon=True)
            self._thread.start()

    def idle(self) -> bool:
        """Say whether no trajectory is waiting or being processed."""
        with self._ready:
            return not self._jobs and not self._busy

    def stop(self) -> None:
        """Stop the worker after the trajectory it is processing (before the node goes)."""
        with self._ready:
            self._stopping = True
            self._jobs.clear()
            self._ready.notify()
        if self._thread is not None:
            self._thread.join(STOP_TIMEOUT_S)

    # -- worker side -----------------------------------------------------------------------

    def _work(self) -> None:
        while True:
            with self._ready:
                while not self._jobs and not self._stopping:
                    self._ready.wait()
                if self._stopping:
                    return
                job = self._jobs.popleft()
                self._busy = True
            interval = sys.getswitchinterval()
            sys.setswitchinterval(min(interval, SWITCH_INTERVAL_S))
            try:
                self._process(job)
            except Exception as err:  # noqa: B902 - the worker must outlive a bug here
                self._logger.error(f'{TRAJECTORY}: unexpected {type(err).__name__}: {err}\n'
                                   f'{traceback.format_exc()}')
                self._publish_check(self._error(f'internal error: {type(err).__name__}: '
                                                f'{err}', job.raw))
            finally:
                sys.setswitchinterval(interval)
                with self._ready:
                    self._busy = False

    @staticmethod
    def _pause() -> None:
        time.sleep(PAUSE_S)

    def _process(self, job: _Job) -> None:
        if job.error is not None or job.dynamics is None:
            self._publish_check(self._error(job.error or 'no model', job.raw))
            return
        try:
            msg = trajectory_wire.decode(job.raw)
        except trajectory_wire.WireError as err:
            self._publish_check(self._error(f'not a JointTrajectory: {err}', job.raw))
            return
        self._pause()
        dynamics = job.dynamics
        try:
            traj = trajectory_wire.to_trajectory(msg, dynamics.joints)
        except DynamicsError as err:
            self._publish_check(self._error(f'cannot be served: {err}', job.raw, msg.points))
            return
        self._pause()
        params = job.params
        result = assess(dynamics, traj, params.warn_ratio, params.retiming,
                        params.no_faster_than_planned, self._pause)
        if self._efforts.get_subscription_count() > 0:
            self._pause()
            self._efforts.publish(trajectory_wire.encode(
                trajectory_wire.efforts_message(msg, result)))
        retimed = trajectory_wire.retimed_message(msg, result)
        if retimed is not None and self._retimed.get_subscription_count() > 0:
            self._pause()
            self._retimed.publish(trajectory_wire.encode(retimed))
        status = DiagnosticStatus(level=LEVELS[result.level], name=self._name,
                                  message=result.message, hardware_id=self._name)
        status.values = [KeyValue(key=k, value=v) for k, v in result.values()]
        self._publish_check(status)

    def _error(self, text: str, raw: bytes, points: Optional[int] = None) -> DiagnosticStatus:
        """Return the ERROR check of a trajectory that cannot be served."""
        values: List[Tuple[str, str]] = []
        if points is not None:
            values.append(('points', str(points)))
        status = DiagnosticStatus(level=DiagnosticStatus.ERROR, name=self._name,
                                  message=text, hardware_id=self._name)
        status.values = [KeyValue(key=k, value=v) for k, v in values]
        return status

    def _publish_check(self, status: DiagnosticStatus) -> None:
        self._check.publish(status)
        self.answered += 1
