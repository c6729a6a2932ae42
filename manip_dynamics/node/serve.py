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

"""The hot path: one joint_states sample in, the subscribed outputs out.

:meth:`SampleServer.serve` gathers the model's joints from the message by name, takes
qdd from the chosen source and h_e from the wrench latch, computes only the terms the
subscribed outputs and the feeds need (their :class:`~manip_dynamics.core.terms.TermPlan`)
straight into the preallocated messages, checks the result is finite, records the load
against the effort limits, runs the external-torque estimate and contact detection for a
sample with efforts that needs them (:mod:`~manip_dynamics.node.external_estimate`), fills
and publishes each output in table order (``~/torques`` last), then feeds the samples with
efforts to the payload estimator. A bad sample is rejected whole: counted by reason, a
throttled warning, nothing published. The work of a sample costs no Python loop over
joints and allocates no message.
"""

from array import array
import math
import time
from typing import Optional
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.errors import SampleError
from manip_dynamics.node.diagnostics import State
from manip_dynamics.node.diagnostics import ThrottledLog
from manip_dynamics.node.health import classify
from manip_dynamics.node.health import SampleStats
from manip_dynamics.node.inputs import ReferenceLatch
from manip_dynamics.node.inputs import WrenchLatch
from manip_dynamics.node.outputs import OutputSet
from manip_dynamics.node.outputs import Sample
from manip_dynamics.node.outputs import stamp_time
from manip_dynamics.node.served_model import ServedModel

if TYPE_CHECKING:
    from sensor_msgs.msg import JointState


class SampleServer:
    """Serves joint_states samples for the current :class:`ServedModel`.

    Args:
        outputs: The :class:`~manip_dynamics.node.outputs.OutputSet`.
        wrench: The :class:`~manip_dynamics.node.inputs.WrenchLatch`.
        reference: The :class:`~manip_dynamics.node.inputs.ReferenceLatch`.
        stats: The :class:`~manip_dynamics.node.health.SampleStats`.
        log: The node's :class:`~manip_dynamics.node.diagnostics.ThrottledLog`.

    Attributes:
        served: The :class:`~manip_dynamics.node.served_model.ServedModel` in use (None:
            no model yet; samples are ignored). Replaced between two samples.
        last_state: (q, qd) of the last accepted sample (its own arrays), or None.
    """

    __slots__ = ('served', 'last_state', 'outputs', 'wrench', 'reference', 'stats', 'log',
                 '_sample')

    def __init__(self, outputs: OutputSet, wrench: WrenchLatch, reference: ReferenceLatch,
                 stats: SampleStats, log: ThrottledLog) -> None:
        self.served: Optional[ServedModel] = None
        self.last_state: Optional[State] = None
        self.outputs = outputs
        self.wrench = wrench
        self.reference = reference
        self.stats = stats
        self.log = log
        self._sample = Sample()

    def use(self, served: Optional[ServedModel]) -> None:
        """Serve ``served`` from the next sample on; forget what belonged to the old model."""
        self.served = served
        self.last_state = None

    def serve(self, msg: 'JointState') -> bool:
        """Serve one JointState; return True if it was accepted and published."""
        served = self.served
        if served is None:
            return False
        start = time.perf_counter()
        params = served.params
        try:
            names = msg.name
            count = len(names)
            position = msg.position
            if len(position) != count:
                raise SampleError(f'position has {len(position)} entries for {count} names')
            idx = served.joint_index.lookup(names)
            q = np.frombuffer(position)[idx]
            velocity = msg.velocity
            if len(velocity) == 0:
                qd = None
            elif len(velocity) != count:
                raise SampleError(f'velocity has {len(velocity)} entries for {count} names')
            else:
                qd = np.frombuffer(velocity)[idx]
            now = time.monotonic()
            source = params.acceleration_source
            qdd = None if source == 'zero' else \
                self._acceleration(msg, qd, served, source, now)
            h_e, fid = self.wrench.current(served, now, params.wrench_timeout)
            active = self.outputs.active(served, now)
            estimate = served.external_torques
            efforts = len(msg.effort)
            has_efforts = efforts == count
            # The estimate runs for a sample with efforts that an output reads it from,
            # or for contact detection, which runs whether anyone listens or not.
            estimating = has_efforts and (active.wants_estimate or estimate.detecting)
            terms = served.model.compute_into(
                served.terms, q, qd, qdd, h_e, fid, served.friction,
                active.detection_plan if estimating else active.plan)
            total = terms.kinetic + terms.potential if active.energy else 0.0
            for values, ones in active.finite:
                total += values.dot(ones)
            if not math.isfinite(total):
                raise SampleError('the result overflowed (non-finite); inputs too large',
                                  'overflow')
        except DynamicsError as err:
            stats = self.stats
            reason = classify(err)
            if reason == 'ignored':
                stats.ignored += 1  # another device's joint states: not a fault
                return False
            stats.reject(reason)
            self.log.warning(f'joint_states:{reason}', f'joint_states sample rejected '
                             f'({stats.rejected_total} so far): {err} '
                             f'({stats.rejected[reason]} rejected as {reason})')
            return False
        if efforts and not has_efforts:
            self._partial_efforts(efforts, count)
        if source == 'topic' and qdd is None:
            self._without_reference(now, params.reference_timeout)
        over = served.limits.check(terms.tau)
        if over >= 0:
            self.log.warning('effort_limit', served.limits.over_text(over, terms.tau))
        tau_meas = self._efforts(msg.effort, idx, count) \
            if active.wants_efforts or estimating else None
        sample = self._sample
        header = msg.header
        sample.start(header, tau_meas, terms, estimate, now)
        if estimating:
            if tau_meas is not None:
                estimate.update(terms, sample, self.log)
        elif has_efforts:
            estimate.idle()
        for topic, publish, message, fill, stamped, needs_efforts in active.entries:
            if needs_efforts and tau_meas is None:
                continue
            if fill is not None:
                try:
                    outcome = fill(terms, sample)
                except Exception as err:  # noqa: B902 - an optional output must not take
                    # the others (and ~/torques) down: skip it for this sample, count it
                    outcome = f'{topic} not published: {type(err).__name__}: {err}'
                if outcome is not True:
                    if outcome:
                        self.stats.skip(topic)
                        self.log.warning(topic, outcome)
                    continue
            if stamped:
                message.header = header
            publish(message)
        if tau_meas is not None:
            for feed in active.feeds:
                try:
                    feed.add(terms, sample, qd)
                except Exception as err:  # noqa: B902 - as for a fill: the sample is served
                    self.log.warning(f'feed:{type(feed).__name__}',
                                     f'{type(feed).__name__} skipped this sample: '
                                     f'{type(err).__name__}: {err}')
        if sample.unstamped and source != 'differentiate':
            self._unstamped()
        self.stats.accept(now, time.perf_counter() - start)
        # q and qd are this sample's own arrays (gathered by index), not the reused
        # message buffers, so a later rejected sample cannot alter them.
        self.last_state = (q, qd)
        return True

    def _acceleration(self, msg: 'JointState', qd: Optional[NDArray[np.float64]],
                      served: ServedModel, source: str,
                      now: float) -> Optional[NDArray[np.float64]]:
        if source == 'topic':
            return self.reference.current(served, now, served.params.reference_timeout)
        sec, nanosec, unstamped = stamp_time(msg.header.stamp, now)
        if unstamped:
            self._unstamped()
        t = sec + 1e-9 * nanosec
        assert served.differentiator is not None  # configure() creates it
        return served.differentiator.update(t, np.zeros(served.model.n) if qd is None else qd)

    def _unstamped(self) -> None:
        """Count and warn about a sample whose stamp 0 the estimators replace."""
        stats = self.stats
        stats.caveat('unstamped')
        self.log.warning('unstamped', 'joint_states header stamp is 0 (a driver that does not '
                         'stamp its messages?): the estimators and acceleration_source '
                         'differentiate use the receive time instead, with its jitter '
                         f'({stats.caveats["unstamped"]} such samples so far); stamp '
                         'each state with its measurement time')

    def _partial_efforts(self, efforts: int, count: int) -> None:
        """Count and warn about a sample whose effort does not cover its names."""
        stats = self.stats
        stats.caveat('partial_effort')
        self.log.warning('partial_effort', f'joint_states effort has {efforts} entries for '
                         f'{count} names: read as no efforts, so no external-torque, contact '
                         f'or payload estimate from it ({stats.caveats["partial_effort"]} '
                         'such samples so far); publish one effort per name, or none')

    def _without_reference(self, now: float, timeout: float) -> None:
        """Count and warn about a topic-sourced sample served without a fresh reference."""
        stats = self.stats
        stats.caveat('without_reference')
        age = self.reference.age(now)
        why = ('no ~/reference_acceleration received yet' if age is None else
               f'the last ~/reference_acceleration arrived {age:.3g} s ago (reference_timeout '
               f'{timeout:g} s)')
        self.log.warning('without_reference', f'acceleration_source is topic but {why}: '
                         f'qdd = 0 ({stats.caveats["without_reference"]} samples so far)')

    def _efforts(self, effort: 'array[float]', idx: NDArray[np.intp],
                 count: int) -> Optional[NDArray[np.float64]]:
        """Return the sample's measured efforts in joint order, or None if it has none."""
        if len(effort) != count:
            return None  # no (or partial) efforts: nothing to estimate from
        tau_meas = np.frombuffer(effort)[idx]
        if not np.isfinite(tau_meas).all():
            self.log.warning('effort', 'joint_states effort has NaN/Inf: no forward dynamics, '
                             'external-torque or payload estimate from this sample')
            return None
        return tau_meas
