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

"""The payload in dynamics_node: ~/payload, and its estimation from quasi-static poses.

* :class:`PayloadFeed` (one per served model, on the hot path): the core
  :class:`~manip_dynamics.core.payload_estimation.PayloadEstimator` fed with every
  sample that carries efforts for every joint. Its residual is the inverse-dynamics
  residual tau_meas - tau, tau = B qdd + C qd + F_v qd + F_s sign(qd) + g (+ J^T h of a
  known wrench) with the configured payload, which needs only tau (always computed:
  ~/torques carries it). The estimator's judgement of a sample is too costly for every
  sample of a kHz stream on the hot path, so the feed averages the samples of each
  :data:`FEED_PERIOD` (a few in-place sums per sample) and hands the estimator one
  average per period: at most 100 calls per second whatever the input rate, with the
  noise of every sample averaged in. It restarts when something the residual depends
  on changes (see :meth:`PayloadFeed.configure`).
* :class:`PayloadFeature` (the node's wiring): ``~/payload`` (the payload in use,
  latched), ``~/estimate_payload`` (std_srvs/Trigger) and ``~/estimated_payload``, and
  :meth:`PayloadFeature.reset`, the estimator's reset, registered with ``~/reset_estimator``
  (:mod:`~manip_dynamics.node.resets`).
"""

import traceback
from typing import Any
from typing import Callable
from typing import Dict
from typing import Mapping
from typing import Optional
from typing import Tuple
from typing import TYPE_CHECKING

from geometry_msgs.msg import InertiaStamped
import numpy as np
from numpy.typing import NDArray
from rclpy.node import Node
from rclpy.publisher import Publisher

from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.estimation import external_torques
from manip_dynamics.core.payload import param_set_snippet
from manip_dynamics.core.payload import Payload
from manip_dynamics.core.payload import validate_payload
from manip_dynamics.core.payload import yaml_snippet
from manip_dynamics.core.payload_estimation import PayloadEstimate
from manip_dynamics.core.payload_estimation import PayloadEstimator
from manip_dynamics.core.terms import DynamicsTerms
from manip_dynamics.node.estimators import OLDER_LIMIT
from manip_dynamics.node.schema import Snapshot

if TYPE_CHECKING:
    from manip_dynamics.core.model import DynamicsModel
    from manip_dynamics.node.outputs import Sample
    from manip_dynamics.node.serve import SampleServer
    from manip_dynamics.node.served_model import ServedModel

#: Samples stamped within this span are averaged into one estimator sample [s].
FEED_PERIOD = 0.01


def _payload_in_use(params: Snapshot) -> Payload:
    payload = params.payload
    return validate_payload(payload.mass, payload.com, payload.inertia)


#: What the residual depends on, by snapshot field: a change restarts the estimator.
RESIDUAL_INPUTS: Dict[str, Callable[[Snapshot], Any]] = {
    'payload': _payload_in_use,
    'gravity': lambda params: params.gravity,
    'friction': lambda params: params.friction,
    'acceleration_source': lambda params: (params.acceleration_source,
                                           params.acceleration_filter_cutoff),
}


class PayloadFeed:
    """The payload estimator of one served model and its per-sample feed.

    Args:
        model: The :class:`~manip_dynamics.core.model.DynamicsModel`.

    Attributes:
        needs: The terms a fed sample needs (declared to the TermPlan).
        needs_efforts: Fed only with samples whose efforts cover every joint.
        estimator: The core PayloadEstimator.
        received: Samples with efforts fed since the last restart.
        stamps: (first, last) stamp of those samples [s].
        restarted: When the estimator last restarted, as a phrase ('at start-up',
            'after the last estimate', ...).
        older: Samples skipped since the last restart because their stamp was older than
            the last one fed (a second publisher with its own clock), and clock_resets:
            restarts because the stamps kept going back (see :meth:`add`).
    """

    needs = frozenset({'tau'})
    needs_efforts = True

    def __init__(self, model: 'DynamicsModel') -> None:
        n = model.n
        self.estimator = PayloadEstimator(model)
        self._q = np.zeros(n)
        self._qd = np.zeros(n)
        self._qdd = np.zeros(n)
        self._r = np.zeros(n)
        self._residual = np.zeros(n)
        self._count = 0
        self._t0 = 0.0
        self._t_sum = 0.0
        self._velocity = True
        self.received = 0
        self.stamps = (0.0, 0.0)
        self.restarted = 'at start-up'
        self.older = 0
        self.clock_resets = 0
        self._last: Optional[float] = None
        self._older_run = 0

    def add(self, terms: DynamicsTerms, sample: 'Sample',
            qd: Optional[NDArray[np.float64]]) -> None:
        """Feed one accepted sample with efforts (the hot path: in-place sums only).

        Args:
            terms: The sample's DynamicsTerms (q, the qdd in tau, and tau are read).
            sample: The :class:`~manip_dynamics.node.outputs.Sample` (stamp, tau_meas).
            qd: The sample's measured velocities, or None when it had none.
        """
        sec, nanosec = sample.time()
        t = sec + 1e-9 * nanosec
        # As the momentum observer: a stamp older than the last one fed is another clock's
        # (two publishers on joint_states) and is skipped; stamps that keep going back are
        # a reset clock, from which the estimator starts afresh.
        if self._last is not None and t < self._last:
            self._older_run += 1
            if self._older_run < OLDER_LIMIT:
                self.older += 1
                return
            self.clock_resets += 1
        self._older_run = 0
        self._last = t
        if self._count and not 0.0 <= t - self._t0 < FEED_PERIOD:
            self._flush()
        # The raw inverse-dynamics residual, not the sample's tau_ext: that one may be
        # the momentum observer's, or tared by ~/reset_estimator.
        assert sample.tau_meas is not None  # needs_efforts: only samples with efforts
        residual = external_torques(sample.tau_meas, terms, out=self._residual)
        if self._count == 0:
            self._t0 = self._t_sum = t
            np.copyto(self._q, terms.q)
            np.copyto(self._qdd, terms.qdd)
            np.copyto(self._r, residual)
            self._velocity = qd is not None
            if qd is not None:
                np.copyto(self._qd, qd)
        else:
            self._t_sum += t
            self._q += terms.q
            self._qdd += terms.qdd
            self._r += residual
            if qd is None:
                self._velocity = False
            elif self._velocity:
                self._qd += qd
        self._count += 1
        if not self.received:
            self.stamps = (t, t)
        else:
            self.stamps = (self.stamps[0], t)
        self.received += 1

    def _flush(self) -> None:
        count, self._count = self._count, 0
        qd = self._qd / count if self._velocity else None
        try:
            self.estimator.add(self._t_sum / count, self._q / count, qd, self._r / count,
                               self._qdd / count)
        except DynamicsError:
            pass  # a non-finite average (overflowing inputs): the period is left out

    def estimate(self) -> PayloadEstimate:
        """Return the core PayloadEstimate of what was fed (the caller then resets)."""
        if self._count:
            self._flush()
        return self.estimator.estimate()

    def reset(self, why: str) -> int:
        """Forget every sample; return how many samples with efforts were forgotten.

        Args:
            why: When, as a phrase for the next estimate's message ('on ~/reset_estimator').
        """
        forgotten = self.received
        self.estimator.reset()
        self._count = 0
        self.received = 0
        self.restarted = why
        self.older = 0
        self.clock_resets = 0
        self._last = None
        self._older_run = 0
        return forgotten

    def configure(self, params: Snapshot, previous: Optional[Snapshot]) -> None:
        """Apply a parameter snapshot; restart if the residual's model changed.

        Samples before and after a change of the configured payload, gravity, friction or
        the acceleration source are residuals of two different models: the fit adds the
        residual's payload to the configured one, so mixing them would fit neither. A new
        model (a robot_description) builds a new feed.

        Args:
            params: The new snapshot; previous: the one in use (None at start).
        """
        self.estimator.window = params.payload_estimation.window
        if previous is None:
            return
        changed = [name for name, value in RESIDUAL_INPUTS.items()
                   if value(params) != value(previous)]
        if changed:
            self.reset(f'when {", ".join(changed)} changed')


def inertia_message(frame: str, payload: Payload) -> InertiaStamped:
    """Return an InertiaStamped of a payload (mass, com, inertia) in ``frame``'s axes."""
    msg = InertiaStamped()
    msg.header.frame_id = frame
    mass, com, inertia = payload
    msg.inertia.m = float(mass)
    msg.inertia.com.x, msg.inertia.com.y, msg.inertia.com.z = (float(c) for c in com)
    i = msg.inertia
    i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz = (float(v) for v in inertia)
    return msg


class PayloadFeature:
    """~/payload, ~/estimate_payload, ~/estimated_payload and the estimator's reset.

    Args:
        node: The rclpy node (its clock, name and logger).
        server: The :class:`~manip_dynamics.node.serve.SampleServer` (its ``served``).
        topics: The node's publishers by name (``~/payload``, ``~/estimated_payload``).
    """

    def __init__(self, node: Node, server: 'SampleServer',
                 topics: Mapping[str, Publisher]) -> None:
        self._node = node
        self._server = server
        self._payload = topics['~/payload']
        self._estimated = topics['~/estimated_payload']

    def publish(self, served: 'ServedModel') -> None:
        """Publish the payload in use on ~/payload (at start, on every change, new model)."""
        model = served.model
        msg = inertia_message(model.end_effector_frame, model.payload)
        msg.header.stamp = self._node.get_clock().now().to_msg()
        self._payload.publish(msg)

    def reset(self) -> Optional[str]:
        """Restart the payload estimator (``~/reset_estimator``).

        Returns:
            A phrase for the service's answer, or None when there is nothing to reset (no
            model yet): the callback form of issue #11's reset registry.
        """
        served = self._server.served
        if served is None:
            return None
        forgotten = served.payload_feed.reset('on ~/reset_estimator')
        return f'restarted ({forgotten} samples with efforts forgotten)'

    def on_estimate(self, request: Any, response: Any) -> Any:
        """Serve ``~/estimate_payload`` (std_srvs/Trigger)."""
        try:
            response.success, response.message = self.estimate()
        except Exception as err:  # noqa: B902 - a bug must not end the node
            self._node.get_logger().error(
                f'~/estimate_payload: unexpected {type(err).__name__}: {err}\n'
                f'{traceback.format_exc()}')
            response.success = False
            response.message = f'internal error: {type(err).__name__}: {err}'
        return response

    def estimate(self) -> Tuple[bool, str]:
        """Fit the payload, publish it on success and restart; return (success, message)."""
        served = self._server.served
        if served is None:
            return False, 'no model loaded yet (waiting for the robot_description topic)'
        feed = served.payload_feed
        received, since, stamps = feed.received, feed.restarted, feed.stamps
        older, resets = feed.older, feed.clock_resets
        result = feed.estimate()
        feed.reset('after the last estimate')
        restart = 'The estimator restarted: the next estimate uses the samples from now on.'
        if not result.success:
            if received == 0:
                what = ('no joint_states with efforts for every joint were received since the '
                        f'estimator restarted {since}: the estimate needs the measured '
                        'torques in joint_states.effort')
            else:
                what = (f'{received} joint_states with efforts were received since the '
                        f'estimator restarted {since}')
                first, last = stamps
                if received > 1 and last <= first:
                    what += (f', but their header stamps do not advance ({last:.9g} s): '
                             'the estimate judges stillness and poses over stamp time')
            if older or resets:
                what += (f'; {older} more were skipped and the estimator restarted {resets} '
                         'times because their stamps went back (two publishers on '
                         'joint_states with their own clocks, or a clock that was reset?): '
                         'the estimate needs one stream of increasing stamps')
            return False, f'{result.message}. {what}. {restart}'
        payload = result.payload
        assert payload is not None  # result.success
        model = served.model
        msg = inertia_message(model.end_effector_frame, payload)
        msg.header.stamp = self._node.get_clock().now().to_msg()
        self._estimated.publish(msg)
        name = self._node.get_fully_qualified_name()
        return True, (f'{result.message}. Not applied; to configure it:\n'
                      f'{param_set_snippet(name, payload)}\n'
                      f'or in a parameters file:\n{yaml_snippet(name, payload)}{restart}')
