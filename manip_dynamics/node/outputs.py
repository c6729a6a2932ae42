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

"""Every output of dynamics_node in one table: topic, type, buffers, fill, what it needs.

:data:`OUTPUTS` lists them in publication order (``~/torques`` last, so a consumer that
gets ``~/torques`` knows every other output of that sample is out). Each
:class:`Output` says which terms it reads (the union over the subscribed outputs is the
:class:`~manip_dynamics.core.terms.TermPlan` of a sample), whether it needs the measured
efforts, which parameter enables it, and how to build its message for one model: the
message is allocated once, its float64[] fields bound to numpy views that the core
writes into, and its fill function completes it per sample
(:mod:`manip_dynamics.node.messages` builds them).

:class:`OutputSet` owns the publishers and decides, from subscriber counts re-read every
:data:`REFRESH_S`, which outputs a sample builds: ``~/torques`` always, the others only
while someone listens. To add an output: one row in :data:`OUTPUTS` with its build
function, and one README table row.
"""

import dataclasses
from functools import partial
import math
from typing import Callable
from typing import Optional

from geometry_msgs.msg import WrenchStamped
import numpy as np
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_msgs.msg import Float64
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from manip_dynamics.core.terms import DynamicsTerms
from manip_dynamics.core.terms import TermPlan
from manip_dynamics.node import messages
from manip_dynamics.node.external_estimate import DETECTION_TERMS
from manip_dynamics.node.external_estimate import ESTIMATE_TERMS
from manip_dynamics.node.torque_limits import capacity_output

TORQUES = '~/torques'
#: QoS of every output: reliable, keep-last 5.
OUTPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                        reliability=ReliabilityPolicy.RELIABLE)
#: Subscriber counts are re-read this often while joint_states stream [s] ...
REFRESH_S = 0.25
#: ... and on the first sample after a pause longer than this [s].
IDLE_S = 0.02


class Sample:
    """What a fill function may read of the current sample besides its terms.

    Attributes:
        header: The joint_states header (stamp and frame copied to the outputs).
        tau_meas: Measured efforts in joint order, or None when the sample has none.
        tau_ext: The external-torque estimate J^T h_e [N·m] of this sample, or None when
            it was not computed (no efforts, nobody needs it, or it failed).
        in_contact: Whether the contact detector is in contact after this sample.
        estimate: The served model's
            :class:`~manip_dynamics.node.external_estimate.ExternalEstimate`.
    """

    __slots__ = ('header', 'tau_meas', 'tau_ext', 'in_contact', 'estimate', '_terms',
                 '_wrench')

    def __init__(self):
        self.header = None
        self.tau_meas = None
        self.tau_ext = None
        self.in_contact = False
        self.estimate = None
        self._terms = None
        self._wrench = None

    def start(self, header, tau_meas, terms, estimate):
        """Begin a new sample."""
        self.header = header
        self.tau_meas = tau_meas
        self._terms = terms
        self.estimate = estimate
        self.tau_ext = None
        self.in_contact = False
        self._wrench = None

    @property
    def wrench(self):
        """The WrenchEstimate of this sample's tau_ext, computed once when first read.

        None when the sample has no tau_ext.
        """
        if self._wrench is None and self.tau_ext is not None:
            self._wrench = self.estimate.wrench(self._terms, self.tau_ext)
        return self._wrench


@dataclasses.dataclass(frozen=True)
class Output:
    """One row of the outputs table.

    Attributes:
        topic: Topic name (private ``~/...``).
        msg_type: Message class.
        needs: Terms the output reads (names of :data:`~manip_dynamics.core.terms.TERM_NAMES`).
        build: f(served) -> (message, fill): the message allocated for one model and
            fill(terms, sample) -> True to publish, a warning text to skip this sample,
            or False to skip it silently (None for messages whose buffers the core fills
            directly).
        needs_efforts: Only for samples whose effort carries every joint.
        needs_estimate: Reads the external-torque estimate (``sample.tau_ext``).
        enabled_by: A bool parameter that switches the output off, or None.
        stamped: Whether the message takes the sample's header (a JointState or
            JointTrajectory; other types have no header or fill it themselves).
    """

    topic: str
    msg_type: type
    needs: frozenset
    build: Callable
    needs_efforts: bool = False
    enabled_by: Optional[str] = None
    needs_estimate: bool = False

    @property
    def stamped(self):
        """True when the message takes the sample's header as is."""
        return self.msg_type in (JointState, JointTrajectory)


def _terms(*names):
    return frozenset(names)


#: Every output, in publication order; ~/torques last.
OUTPUTS = (
    Output('~/jacobian', Float64MultiArray, _terms('J'), messages.jacobian,
           enabled_by='publish_jacobian'),
    Output('~/task_space_inertia', Float64MultiArray, _terms('B', 'J'),
           messages.task_space_inertia, enabled_by='publish_task_space_inertia'),
    Output('~/forward_acceleration', JointTrajectory, _terms('B'),
           messages.forward_acceleration, needs_efforts=True),
    Output('~/estimated_external_torques', JointState, ESTIMATE_TERMS,
           messages.estimated_external_torques, needs_efforts=True, needs_estimate=True),
    Output('~/estimated_wrench', WrenchStamped, ESTIMATE_TERMS | {'J'},
           messages.estimated_wrench, needs_efforts=True, needs_estimate=True),
    Output('~/contact', Bool, ESTIMATE_TERMS, messages.contact, needs_efforts=True,
           needs_estimate=True),
    Output('~/inertia_matrix', Float64MultiArray, _terms('B'),
           partial(messages.matrix_term, field='B')),
    Output('~/coriolis_matrix', Float64MultiArray, _terms('C'),
           partial(messages.matrix_term, field='C')),
    Output('~/gravity_torques', JointState, _terms('g'),
           partial(messages.joint_state_term, field='g')),
    Output('~/coriolis_torques', JointState, _terms('coriolis'),
           partial(messages.joint_state_term, field='coriolis')),
    Output('~/friction_torques', JointState, _terms('friction'),
           partial(messages.joint_state_term, field='friction')),
    Output('~/external_torques', JointState, _terms('external'),
           partial(messages.joint_state_term, field='external')),
    Output('~/energy', Float64MultiArray, _terms('kinetic', 'potential'), messages.energy),
    Output('~/effort_command', Float64MultiArray, _terms('tau', 'g'), messages.effort_command),
    Output('~/payload_capacity', Float64, _terms('g', 'J'), capacity_output),
    Output(TORQUES, JointState, _terms('tau'), messages.torques),
)


def allocate(served):
    """Allocate every output's message for one served model.

    Sets ``served.terms`` (a DynamicsTerms whose arrays are the messages' buffers) and
    returns {topic: (message, fill)}.
    """
    served.terms = DynamicsTerms.empty(served.model.n)
    return {output.topic: output.build(served) for output in OUTPUTS}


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

    def __init__(self, served, outputs, publishers):
        needs = set()
        for output in outputs:
            needs |= output.needs
        self.feeds = tuple(served.feeds)
        for feed in self.feeds:
            needs |= feed.needs
        self.plan = TermPlan(needs)
        self.detection_plan = TermPlan(needs | DETECTION_TERMS)
        self.served = served
        self.topics = tuple(o.topic for o in outputs)
        self.entries = tuple((o.topic, publishers[o.topic].publish) + served.messages[o.topic]
                             + (o.stamped, o.needs_efforts) for o in outputs)
        self.wants_efforts = any(o.needs_efforts for o in tuple(outputs) + self.feeds)
        self.wants_estimate = any(o.needs_estimate for o in outputs)
        terms, n = served.terms, served.model.n
        finite = [(terms.tau, np.ones(n))]
        if self.plan.B:
            finite.append((terms.B.reshape(-1), np.ones(n * n)))
        if self.plan.C:
            finite.append((terms.C.reshape(-1), np.ones(n * n)))
        self.finite = tuple(finite)
        self.energy = self.plan.kinetic or self.plan.potential


class OutputSet:
    """The publishers of every output, and which of them a sample builds.

    Args:
        node: The rclpy node (publishers are created on it).
        params: The parameter snapshot (its ``enabled_by`` parameters switch outputs off).
    """

    def __init__(self, node, params):
        self.publishers = {o.topic: node.create_publisher(o.msg_type, o.topic, OUTPUT_QOS)
                           for o in OUTPUTS}
        self._enabled = tuple(o for o in OUTPUTS
                              if o.enabled_by is None or getattr(params, o.enabled_by))
        self._active = None
        self._refresh_after = -math.inf
        self._previous = -math.inf

    def refresh(self):
        """Re-read the subscriber counts at the next sample."""
        self._refresh_after = -math.inf

    def active(self, served, now):
        """Return the :class:`Active` outputs for a sample of ``served`` arriving at ``now``.

        Subscriber counts are re-read every REFRESH_S, after a pause of IDLE_S in the
        input, and when the model changes.
        """
        active = self._active
        if active is None or active.served is not served or now >= self._refresh_after \
                or now - self._previous > IDLE_S:
            chosen = tuple(o for o in self._enabled if o.topic == TORQUES
                           or self.publishers[o.topic].get_subscription_count() > 0)
            if active is None or active.served is not served or \
                    tuple(o.topic for o in chosen) != active.topics:
                active = self._active = Active(served, chosen, self.publishers)
            self._refresh_after = now + REFRESH_S
        self._previous = now
        return active
