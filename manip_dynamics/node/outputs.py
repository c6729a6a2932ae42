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
writes into (:func:`bind`), and its fill function completes it per sample.

:class:`OutputSet` owns the publishers and decides, from subscriber counts re-read every
:data:`REFRESH_S`, which outputs a sample builds: ``~/torques`` always, the others only
while someone listens. To add an output: one row in :data:`OUTPUTS` with its build
function, and one README table row.
"""

from array import array
import dataclasses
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
from std_msgs.msg import MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from manip_dynamics.core import estimation
from manip_dynamics.core.checks import is_positive_definite
from manip_dynamics.core.terms import DynamicsTerms
from manip_dynamics.core.terms import TermPlan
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
#: Why an output that solves with B is skipped for a sample.
SINGULAR_B = ('{topic} not published: B(q) is not positive definite at this state (a joint '
              'moves no mass here: give it armature or lock it)')
#: Why an output whose result overflowed is skipped for a sample.
NOT_FINITE = '{topic} not published: the result is not finite (inputs too large)'


def matrix_layout(msg, n, m):
    """Set a Float64MultiArray layout to n x m row-major (dims 'rows', 'cols')."""
    msg.layout.dim = [MultiArrayDimension(label='rows', size=n, stride=n * m),
                      MultiArrayDimension(label='cols', size=m, stride=m)]
    msg.layout.data_offset = 0


def bind(msg, field, size):
    """Give a float64[] message field zeroed storage; return a writable numpy view of it.

    Writing into the view fills the field in place: no array.array is built and the
    field's setter (which copies) is not called per sample. The field must not be
    reassigned afterwards, or the view would no longer be the message's.
    """
    setattr(msg, field, array('d', bytes(8 * size)))
    return np.frombuffer(getattr(msg, field))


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


# -- building each output's message for one model -----------------------------------------

def _joint_state(served, field):
    msg = JointState(name=list(served.model.joint_names))
    setattr(served.terms, field, bind(msg, 'effort', served.model.n))
    return msg, None


def _matrix(served, field):
    n = served.model.n
    msg = Float64MultiArray()
    matrix_layout(msg, n, n)
    setattr(served.terms, field, bind(msg, 'data', n * n).reshape(n, n))
    return msg, None


def _torques(served):
    n = served.model.n
    msg = JointState(name=list(served.model.joint_names))
    terms = served.terms
    terms.q = bind(msg, 'position', n)
    terms.qd = bind(msg, 'velocity', n)
    terms.tau = bind(msg, 'effort', n)
    return msg, None


def _energy(served):
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='kinetic,potential', size=2, stride=2)]
    data = bind(msg, 'data', 2)

    def fill(terms, sample):
        data[0] = terms.kinetic
        data[1] = terms.potential
        return True
    return msg, fill


def _effort_command(served):
    m = len(served.command_joints)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='joints', size=m, stride=m)]
    data = bind(msg, 'data', m)
    index, identity = served.command_index, served.command_identity

    def fill(terms, sample):
        command = terms.tau - terms.g if served.params.command_excludes_gravity else terms.tau
        data[:] = command if identity else command[index]
        if served.params.command_clamp_to_limits:
            served.limits.clamp(data)
        return True
    return msg, fill


def _jacobian(served):
    n = served.model.n
    msg = Float64MultiArray()
    matrix_layout(msg, 6, n)
    data = bind(msg, 'data', 6 * n).reshape(6, n)

    def fill(terms, sample):
        np.copyto(data, terms.J)
        return True
    return msg, fill


def _task_space_inertia(served):
    model = served.model
    msg = Float64MultiArray()
    matrix_layout(msg, 6, 6)
    data = bind(msg, 'data', 36).reshape(6, 6)

    def fill(terms, sample):
        if not is_positive_definite(terms.B):
            return SINGULAR_B.format(topic='~/task_space_inertia')
        Lambda = estimation.task_space_inertia(model, terms.q, B=terms.B, J=terms.J)
        if Lambda is None:
            return ('~/task_space_inertia not published: J has no full row rank here '
                    f'({model.n} joints, or a singular configuration)')
        if not np.isfinite(Lambda).all():
            return NOT_FINITE.format(topic='~/task_space_inertia')
        np.copyto(data, Lambda)
        return True
    return msg, fill


def _forward_acceleration(served):
    n = served.model.n
    msg = JointTrajectory(joint_names=list(served.model.joint_names))
    point = JointTrajectoryPoint()
    positions = bind(point, 'positions', n)
    velocities = bind(point, 'velocities', n)
    accelerations = bind(point, 'accelerations', n)
    msg.points = [point]
    point = msg.points[0]  # the message keeps its own reference: bind through it
    model = served.model

    def fill(terms, sample):
        if not is_positive_definite(terms.B):
            return SINGULAR_B.format(topic='~/forward_acceleration')
        h = terms.h_e if terms.external.any() else None
        qdd = estimation.forward_dynamics(model, terms.q, terms.qd, sample.tau_meas, h, None,
                                          served.friction)
        if not np.isfinite(qdd).all():
            return NOT_FINITE.format(topic='~/forward_acceleration')
        positions[:] = terms.q
        velocities[:] = terms.qd
        accelerations[:] = qdd
        return True
    return msg, fill


def _estimated_external_torques(served):
    msg = JointState(name=list(served.model.joint_names))
    effort = bind(msg, 'effort', served.model.n)

    def fill(terms, sample):
        tau_ext = sample.tau_ext
        if tau_ext is None:
            return False
        if not np.isfinite(tau_ext).all():
            return NOT_FINITE.format(topic='~/estimated_external_torques')
        effort[:] = tau_ext
        return True
    return msg, fill


def _estimated_wrench(served):
    msg = WrenchStamped()
    f, m = msg.wrench.force, msg.wrench.torque
    model, estimate = served.model, served.estimate
    ee = model.end_effector_frame

    def fill(terms, sample):
        result = sample.wrench
        if result is None:
            return False
        if not result.ok:
            return f'~/estimated_wrench not published: {result.reason}'
        h = result.wrench
        if estimate.in_end_effector_axes:
            h = result.in_axes(model.frame_placement(terms.q, ee)[0])
        if not np.isfinite(h).all():
            return NOT_FINITE.format(topic='~/estimated_wrench')
        msg.header.stamp = sample.header.stamp
        msg.header.frame_id = estimate.wrench_frame
        f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in h)
        return True
    return msg, fill


def _contact(served):
    msg = Bool()

    def fill(terms, sample):
        if sample.tau_ext is None:
            return False
        msg.data = sample.in_contact
        return True
    return msg, fill


def _terms(*names):
    return frozenset(names)


#: Every output, in publication order; ~/torques last.
OUTPUTS = (
    Output('~/jacobian', Float64MultiArray, _terms('J'), _jacobian,
           enabled_by='publish_jacobian'),
    Output('~/task_space_inertia', Float64MultiArray, _terms('B', 'J'), _task_space_inertia,
           enabled_by='publish_task_space_inertia'),
    Output('~/forward_acceleration', JointTrajectory, _terms('B'), _forward_acceleration,
           needs_efforts=True),
    Output('~/estimated_external_torques', JointState, ESTIMATE_TERMS,
           _estimated_external_torques, needs_efforts=True, needs_estimate=True),
    Output('~/estimated_wrench', WrenchStamped, ESTIMATE_TERMS | {'J'}, _estimated_wrench,
           needs_efforts=True, needs_estimate=True),
    Output('~/contact', Bool, ESTIMATE_TERMS, _contact, needs_efforts=True,
           needs_estimate=True),
    Output('~/inertia_matrix', Float64MultiArray, _terms('B'), lambda s: _matrix(s, 'B')),
    Output('~/coriolis_matrix', Float64MultiArray, _terms('C'), lambda s: _matrix(s, 'C')),
    Output('~/gravity_torques', JointState, _terms('g'), lambda s: _joint_state(s, 'g')),
    Output('~/coriolis_torques', JointState, _terms('coriolis'),
           lambda s: _joint_state(s, 'coriolis')),
    Output('~/friction_torques', JointState, _terms('friction'),
           lambda s: _joint_state(s, 'friction')),
    Output('~/external_torques', JointState, _terms('external'),
           lambda s: _joint_state(s, 'external')),
    Output('~/energy', Float64MultiArray, _terms('kinetic', 'potential'), _energy),
    Output('~/effort_command', Float64MultiArray, _terms('tau', 'g'), _effort_command),
    Output('~/payload_capacity', Float64, _terms('g', 'J'), capacity_output),
    Output(TORQUES, JointState, _terms('tau'), _torques),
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
        enabled: {parameter name: bool} of the ``enabled_by`` parameters.
    """

    def __init__(self, node, enabled):
        self.publishers = {o.topic: node.create_publisher(o.msg_type, o.topic, OUTPUT_QOS)
                           for o in OUTPUTS}
        self._enabled = tuple(o for o in OUTPUTS
                              if o.enabled_by is None or enabled.get(o.enabled_by, True))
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
