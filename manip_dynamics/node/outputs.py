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

"""Which per-sample outputs a sample builds, and their messages for one model.

The outputs are the rows of :data:`manip_dynamics.node.interface.INTERFACE` that carry an
:class:`~manip_dynamics.node.interface.Output` (:data:`~manip_dynamics.node.interface.OUTPUTS`,
in publication order). :func:`allocate` builds every output's message for one served
model: allocated once, its float64[] fields bound to numpy views that the core writes
into, and a fill function that completes it per sample. :class:`OutputSet` decides, from
subscriber counts re-read every :data:`REFRESH_S`, which outputs a sample builds:
``~/torques`` always, the others only while someone listens; :class:`Active` is that
choice for one sample (its TermPlan, the entries to fill and publish).
"""

import math
from typing import Any
from typing import Callable
from typing import Mapping
from typing import Optional
from typing import Protocol
from typing import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from rclpy.publisher import Publisher

from manip_dynamics.core.terms import DynamicsTerms
from manip_dynamics.core.terms import TermPlan
from manip_dynamics.core.wrench_estimate import WrenchEstimate
from manip_dynamics.node.external_estimate import DETECTION_TERMS
from manip_dynamics.node.interface import Endpoint
from manip_dynamics.node.interface import Output
from manip_dynamics.node.interface import output_of
from manip_dynamics.node.interface import OUTPUTS
from manip_dynamics.node.interface import TORQUES
from manip_dynamics.node.messages import Built
from manip_dynamics.node.messages import Fill
from manip_dynamics.node.schema import Snapshot

if TYPE_CHECKING:
    from manip_dynamics.node.external_estimate import ExternalTorques
    from manip_dynamics.node.served_model import ServedModel

#: Subscriber counts are re-read this often while joint_states stream [s] ...
REFRESH_S = 0.25
#: ... and on the first sample after a pause longer than this [s].
IDLE_S = 0.02


def stamp_time(stamp: Any, received: float) -> tuple[int, int, bool]:
    """Return the time (sec, nanosec, unstamped) of a sample for the estimators.

    The header stamp; for stamp 0 (a driver that does not stamp its messages), the
    receive time, and unstamped True.

    Args:
        stamp: The sample's header stamp (builtin_interfaces/Time).
        received: When the node received the sample [s] (time.monotonic()).
    """
    sec = stamp.sec
    nanosec = stamp.nanosec
    if sec or nanosec:
        return sec, nanosec, False
    whole = int(received)
    return whole, int((received - whole) * 1e9), True


class Sample:
    """What a fill function may read of the current sample besides its terms.

    Attributes:
        header: The joint_states header (stamp and frame copied to the outputs).
        tau_meas: Measured efforts in joint order, or None when the sample has none.
        tau_ext: The external-torque estimate J^T h_e [N·m] of this sample, or None when
            it was not computed (no efforts, nobody needs it, or it failed).
        in_contact: Whether the contact detector is in contact after this sample.
        estimate: The served model's
            :class:`~manip_dynamics.node.external_estimate.ExternalTorques`.
        received: When the node received the sample [s] (time.monotonic()).
        unstamped: Whether :meth:`time` fell back on ``received`` (header stamp 0).
    """

    __slots__ = ('header', 'tau_meas', 'tau_ext', 'in_contact', 'estimate', 'received',
                 'unstamped', '_terms', '_wrench')

    def __init__(self) -> None:
        self.header: Any = None
        self.tau_meas: Optional[NDArray[np.float64]] = None
        self.tau_ext: Optional[NDArray[np.float64]] = None
        self.in_contact = False
        self.estimate: Optional['ExternalTorques'] = None
        self.received = 0.0
        self.unstamped = False
        self._terms: Optional[DynamicsTerms] = None
        self._wrench: Optional[WrenchEstimate] = None

    def start(self, header: Any, tau_meas: Optional[NDArray[np.float64]], terms: DynamicsTerms,
              estimate: 'ExternalTorques', received: float) -> None:
        """Begin a new sample."""
        self.header = header
        self.received = received
        self.unstamped = False
        self.tau_meas = tau_meas
        self._terms = terms
        self.estimate = estimate
        self.tau_ext = None
        self.in_contact = False
        self._wrench = None

    def time(self) -> tuple[int, int]:
        """Return the (sec, nanosec) the estimators integrate over: see :func:`stamp_time`.

        :attr:`unstamped` then says whether it is the receive time.
        """
        sec, nanosec, unstamped = stamp_time(self.header.stamp, self.received)
        self.unstamped = self.unstamped or unstamped
        return sec, nanosec

    @property
    def wrench(self) -> Optional[WrenchEstimate]:
        """The WrenchEstimate of this sample's tau_ext, computed once when first read.

        None when the sample has no tau_ext.
        """
        if self._wrench is None and self.tau_ext is not None:
            # start() set both before a tau_ext could be
            assert self.estimate is not None and self._terms is not None
            self._wrench = self.estimate.wrench(self._terms, self.tau_ext)
        return self._wrench


class Feed(Protocol):
    """A per-sample consumer of a served model that is not a topic (the payload feed).

    Attributes:
        needs: Terms a fed sample needs (added to the TermPlan).
        needs_efforts: Fed only with samples whose efforts cover every joint.
    """

    needs: frozenset[str]
    needs_efforts: bool

    def add(self, terms: DynamicsTerms, sample: Sample,
            qd: Optional[NDArray[np.float64]]) -> None:
        """Take one accepted sample with efforts (its terms, outputs' Sample and qd)."""


#: An entry of :attr:`Active.entries`: (topic, publish, message, fill, stamped,
#: needs_efforts).
Entry = tuple[str, Callable[[Any], None], Any, Optional[Fill], bool, bool]


def allocate(served: 'ServedModel') -> dict[str, Built]:
    """Allocate every output's message for one served model.

    Sets ``served.terms`` (a DynamicsTerms whose arrays are the messages' buffers) and
    returns {topic: (message, fill)}.
    """
    served.terms = DynamicsTerms.empty(served.model.n)
    return {endpoint.name: output_of(endpoint).build(served) for endpoint in OUTPUTS}


class Active:
    """What one sample builds: the planned terms and the outputs to fill and publish.

    Attributes:
        plan: The TermPlan (the union of the outputs' and the feeds' needs).
        detection_plan: The plan of a sample that runs the estimate for contact detection
            alone (plan plus the estimate's terms).
        entries: ((topic, publish, message, fill, stamped, needs_efforts), ...), in table
            order.
        feeds: The served model's per-sample consumers that are not topics (each has
            ``needs``, ``needs_efforts`` and ``add(terms, sample, qd)``; the payload
            estimator), fed after the outputs with the samples that carry efforts.
        wants_efforts: Whether any entry or feed needs the measured efforts.
        wants_estimate: Whether any entry reads the external-torque estimate.
        finite: (array, ones) pairs whose dot products check the result is finite.
        energy: Whether the energies are planned (and checked finite too).
        served: The ServedModel the messages belong to; topics: the active topics.
    """

    __slots__ = ('plan', 'detection_plan', 'entries', 'feeds', 'wants_efforts',
                 'wants_estimate', 'finite', 'energy', 'served', 'topics')

    def __init__(self, served: 'ServedModel', outputs: Sequence[Endpoint],
                 publishers: Mapping[str, Publisher]) -> None:
        needs: set[str] = set()
        for endpoint in outputs:
            needs |= output_of(endpoint).needs
        self.feeds = tuple(served.feeds)
        for feed in self.feeds:
            needs |= feed.needs
        self.plan = TermPlan(needs)
        self.detection_plan = TermPlan(needs | DETECTION_TERMS)
        self.served = served
        self.topics = tuple(e.name for e in outputs)
        self.entries: tuple[Entry, ...] = tuple(
            (e.name, publishers[e.name].publish) + served.messages[e.name]
            + (e.stamped, output_of(e).needs_efforts) for e in outputs)
        self.wants_efforts = any(output_of(e).needs_efforts for e in outputs) or \
            any(feed.needs_efforts for feed in self.feeds)
        self.wants_estimate = any(output_of(e).needs_estimate for e in outputs)
        terms, n = served.terms, served.model.n
        finite: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = [
            (terms.tau, np.ones(n))]
        if self.plan.B:
            finite.append((terms.B.reshape(-1), np.ones(n * n)))
        if self.plan.C:
            finite.append((terms.C.reshape(-1), np.ones(n * n)))
        self.finite = tuple(finite)
        self.energy = self.plan.kinetic or self.plan.potential


def _enabled(output: Output, params: Snapshot) -> bool:
    """Say whether the output's ``enabled_by`` parameter (if any) is true."""
    return output.enabled_by is None or bool(getattr(params, output.enabled_by))


class OutputSet:
    """The publishers of every output, and which of them a sample builds.

    Args:
        publishers: {name: publisher} of the node, holding every per-sample output's.
        params: The parameter snapshot (its ``enabled_by`` parameters switch outputs off).

    Attributes:
        publishers: {name: publisher} of the per-sample outputs.
    """

    def __init__(self, publishers: Mapping[str, Publisher], params: Snapshot) -> None:
        self.publishers = {e.name: publishers[e.name] for e in OUTPUTS}
        self._enabled = tuple(e for e in OUTPUTS if _enabled(output_of(e), params))
        self._active: Optional[Active] = None
        self._refresh_after = -math.inf
        self._previous = -math.inf

    def refresh(self) -> None:
        """Re-read the subscriber counts at the next sample."""
        self._refresh_after = -math.inf

    def active(self, served: 'ServedModel', now: float) -> Active:
        """Return the :class:`Active` outputs for a sample of ``served`` arriving at ``now``.

        Subscriber counts are re-read every REFRESH_S, after a pause of IDLE_S in the
        input, and when the model changes.
        """
        active = self._active
        if active is None or active.served is not served or now >= self._refresh_after \
                or now - self._previous > IDLE_S:
            chosen = tuple(e for e in self._enabled if e.name == TORQUES
                           or self.publishers[e.name].get_subscription_count() > 0)
            if active is None or active.served is not served or \
                    tuple(e.name for e in chosen) != active.topics:
                active = self._active = Active(served, chosen, self.publishers)
            self._refresh_after = now + REFRESH_S
        self._previous = now
        return active
