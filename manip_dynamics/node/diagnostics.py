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

"""What dynamics_node tells about its health: throttled warnings, staleness, /diagnostics.

* :class:`ThrottledLog`: at most one line per kind of fault every :data:`THROTTLE_S`.
* :class:`Staleness`: joint_states stopping for longer than ``joint_state_timeout``.
* :func:`report`: the DiagnosticArray of ``/diagnostics``: the input status (rate,
  compute time, accepted and rejected counts by reason, ages, stale), the model
  status (B positive definite, Bdot - 2C skew-symmetric at the latest state) and the
  external-torque status (estimator, contact state, count and last onset, the wrench
  estimate or why it is refused).
"""

import time
from typing import Optional
from typing import TYPE_CHECKING

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
import numpy as np
from numpy.typing import NDArray
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.node import Node

from manip_dynamics.core.checks import model_checks
from manip_dynamics.node.health import CAVEATS
from manip_dynamics.node.health import SampleStats

if TYPE_CHECKING:
    from manip_dynamics.node.inputs import ReferenceLatch
    from manip_dynamics.node.inputs import WrenchLatch
    from manip_dynamics.node.served_model import ServedModel

#: (q, qd) of a sample: positions [rad or m] and velocities (None: the sample had none).
State = tuple[NDArray[np.float64], Optional[NDArray[np.float64]]]

THROTTLE_S = 2.0
#: Largest relative |N + N^T| of N = Bdot - 2C (finite-difference Bdot) deemed skew.
SKEW_TOLERANCE = 1e-5


class ThrottledLog:
    """The node's logger, throttled per kind of fault.

    rclpy's own ``throttle_duration_sec`` inspects the caller's frame on every call,
    which would make each rejected message cost more than a computed one; this check
    costs a dictionary look-up.

    Args:
        logger: The rclpy logger.
    """

    def __init__(self, logger: RcutilsLogger) -> None:
        self.logger = logger
        self._after: dict[str, float] = {}

    def allow(self, key: str) -> bool:
        """Say whether kind ``key`` may log now (at most once per THROTTLE_S)."""
        now = time.monotonic()
        if now < self._after.get(key, 0.0):
            return False
        self._after[key] = now + THROTTLE_S
        return True

    def warning(self, key: str, text: str) -> None:
        """Log a warning of kind ``key`` unless one was logged within THROTTLE_S."""
        if self.allow(key):
            self.logger.warning(text)

    def info(self, key: str, text: str) -> None:
        """Log an info line of kind ``key`` unless one was logged within THROTTLE_S."""
        if self.allow(key):
            self.logger.info(text)

    def error(self, key: str, text: str) -> None:
        """Log an error of kind ``key`` unless one was logged within THROTTLE_S."""
        if self.allow(key):
            self.logger.error(text)


class Staleness:
    """Notices when joint_states stop for longer than ``joint_state_timeout``.

    Its warning and the 'resumed' line are throttled like every other kind of fault
    (an input that stalls and resumes many times a second logs once per THROTTLE_S).

    Args:
        log: The node's :class:`ThrottledLog`.

    Attributes:
        stale: True from the check that found the input stale until the next sample.
        episodes: How many times the input went stale.
    """

    def __init__(self, log: ThrottledLog) -> None:
        self.log = log
        self.stale = False
        self.episodes = 0

    def check(self, stats: SampleStats, served: Optional['ServedModel'], now: float) -> None:
        """Mark the input stale (warning, filter restart) once its last sample is too old."""
        last = stats.last_sample
        if last is None or self.stale or served is None:
            return
        age = now - last
        timeout = served.params.joint_state_timeout
        if age > timeout:
            self.stale = True
            self.episodes += 1
            if served.differentiator is not None:
                served.differentiator.reset()
            self.log.warning('stale', f'no joint_states for {age:.2f} s (joint_state_timeout '
                             f'{timeout} s): nothing is published until a new sample '
                             f'arrives ({self.episodes} times stale so far)')

    def resumed(self) -> None:
        """Note that a sample arrived while the input was stale."""
        self.stale = False
        self.log.info('resumed', f'joint_states resumed ({self.episodes} times stale so far)')


class GraphWatch:
    """Start-up checks of the ROS graph that need discovery: a twin node, a silent /clock.

    * Two nodes with the same fully qualified name both serve, each output twice: warn
      (once) when the graph shows another node of our name during the first
      :data:`TWIN_CHECK_S` seconds.
    * ``use_sim_time`` with no /clock leaves the ROS clock at 0: warn (throttled) while
      samples arrive and the clock has not moved for :data:`CLOCK_GRACE_S`.

    Args:
        node: The rclpy node.
        log: The node's :class:`ThrottledLog`.
        started: Monotonic time the node started [s].
    """

    TWIN_CHECK_S = 10.0
    CLOCK_GRACE_S = 3.0

    def __init__(self, node: Node, log: ThrottledLog, started: float) -> None:
        self.node = node
        self.log = log
        self.started = started
        self.twin_warned = False

    def check(self, now: float, stats: SampleStats) -> None:
        """Run the checks (from a timer on the steady clock)."""
        node = self.node
        if not self.twin_warned and now - self.started <= self.TWIN_CHECK_S:
            me = (node.get_name(), node.get_namespace())
            if node.get_node_names_and_namespaces().count(me) > 1:
                self.twin_warned = True
                self.log.warning('twin', f'another node named {node.get_fully_qualified_name()}'
                                 ' is running: both serve every output (give one another '
                                 'name or namespace)')
        if node.get_parameter('use_sim_time').value and stats.last_sample is not None and \
                now - stats.last_sample < 1.0 and now - self.started > self.CLOCK_GRACE_S \
                and node.get_clock().now().nanoseconds == 0:
            self.log.warning('clock', 'use_sim_time is true but no /clock has arrived: the '
                             'node clock stays at 0 (stamps of /diagnostics); start the '
                             'simulator clock or set use_sim_time false')


def _text(value: object) -> str:
    if value is None:
        return ''
    return f'{value:.6g}' if isinstance(value, float) else str(value)


def report(name: str, now: float, stats: SampleStats, served: Optional['ServedModel'],
           last_state: Optional[State], stale: bool, wrench: 'WrenchLatch',
           reference: 'ReferenceLatch') -> DiagnosticArray:
    """Return the /diagnostics statuses of the node (without the header stamp).

    Args:
        name: The node's fully qualified name.
        now: Monotonic time [s].
        stats: The :class:`~manip_dynamics.node.health.SampleStats` (its window restarts).
        served: The served model, or None while waiting for robot_description.
        last_state: (q, qd) of the last accepted sample, or None.
        stale: Whether joint_states are stale.
        wrench, reference: The input latches, for their counts and the wrench's age.
    """
    figures = stats.report(now)
    inputs = DiagnosticStatus(name=f'{name}: joint_states', hardware_id=name)
    age = figures['last_sample_age_s']
    if served is None:
        inputs.level, inputs.message = DiagnosticStatus.WARN, 'waiting for robot_description'
    elif age is None:
        inputs.level, inputs.message = DiagnosticStatus.WARN, 'no joint_states received yet'
    elif stale:
        inputs.level = DiagnosticStatus.WARN
        inputs.message = f'stale: no joint_states for {age:.2f} s'
    else:
        inputs.level, inputs.message = DiagnosticStatus.OK, 'serving'
        caveats = [f'{figures[f"samples_{kind}_in_period"]} samples this period: {text}'
                   for kind, text in CAVEATS.items() if figures[f'samples_{kind}_in_period']]
        if caveats:
            inputs.level, inputs.message = DiagnosticStatus.WARN, '; '.join(caveats)
    figures['wrench_age_s'] = None if wrench.received_at is None else now - wrench.received_at
    figures['reference_age_s'] = reference.age(now)
    for latch in (wrench, reference):
        figures[f'rejected_{latch.topic}'] = latch.rejected
    inputs.values = [KeyValue(key=k, value=_text(v)) for k, v in figures.items()]
    statuses = [inputs]
    if served is not None:
        model = served.model
        status = DiagnosticStatus(name=f'{name}: model', hardware_id=model.source)
        status.level, status.message = DiagnosticStatus.OK, 'no state yet'
        values: dict[str, object] = {
            'source': model.source, 'joints': model.n, 'base_frame': model.base_frame,
            'end_effector_frame': model.end_effector_frame}
        if last_state is not None:
            q, qd = last_state
            checks = model_checks(model, q, np.zeros(model.n) if qd is None else qd)
            values.update(checks)
            healthy = checks['b_positive_definite'] and \
                checks['skew_residual'] < SKEW_TOLERANCE
            status.level = DiagnosticStatus.OK if healthy else DiagnosticStatus.ERROR
            status.message = ('B(q) positive definite, Bdot - 2C skew-symmetric' if healthy
                              else 'model check failed at the latest state')
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        statuses.append(status)
        warn, message, values = served.external_torques.status()
        status = DiagnosticStatus(name=f'{name}: external torques', hardware_id=name,
                                  message=message)
        status.level = DiagnosticStatus.WARN if warn else DiagnosticStatus.OK
        status.values = [KeyValue(key=k, value=_text(v)) for k, v in values.items()]
        statuses.append(status)
    return DiagnosticArray(status=statuses)
