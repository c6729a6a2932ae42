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

"""Every topic and service of dynamics_node in one table: :data:`INTERFACE`.

Each :class:`Endpoint` is one subscription (``in``), publisher (``out``) or service of
the node: its name as the node declares it, its type, QoS, the handler that serves it,
and what a user needs to know (a one-line summary for the README's tables and the details
of doc/interface.md, both generated from here by ``make docs``). A per-sample output also
carries its :class:`Output`: the terms it reads (their union over the subscribed outputs is
a sample's :class:`~manip_dynamics.core.terms.TermPlan`), whether it needs the measured
efforts, the parameter that switches it off, and the function that builds its message for
one model (:mod:`manip_dynamics.node.messages`).

The node creates its endpoints from this table (:func:`create`), the outputs' publication
order is the table's (``~/torques`` last), and the tests compare the running node and the
docs with it. To add an output: a build function and one row here, then ``make docs``.
"""

import dataclasses
from functools import partial
from typing import Any
from typing import Callable
from typing import Optional
from typing import TYPE_CHECKING

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import InertiaStamped
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_msgs.msg import Float64
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from manip_dynamics.node import messages
from manip_dynamics.node.external_estimate import ESTIMATE_TERMS
from manip_dynamics.node.torque_limits import capacity_output

if TYPE_CHECKING:
    from manip_dynamics.node.served_model import ServedModel

#: QoS of joint_states: reliable (what joint_state_broadcaster and drivers publish),
#: keep-last 5, so a burst is dropped from the old end and the node serves the latest.
JOINT_STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                             reliability=ReliabilityPolicy.RELIABLE)
#: QoS of every per-sample output and of the other inputs: reliable, keep-last 5.
OUTPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                        reliability=ReliabilityPolicy.RELIABLE)
#: QoS of a value a late subscriber must still get: reliable, transient local, keep-last 1
#: (robot_description as robot_state_publisher publishes it, ~/payload).
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: QoS of /diagnostics (what diagnostic_aggregator subscribes with).
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE)
#: QoS of ~/trajectory and its outputs: reliable, keep-last 10.
TRAJECTORY_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                            reliability=ReliabilityPolicy.RELIABLE)
#: The name of the output every accepted sample publishes, last.
TORQUES = '~/torques'


@dataclasses.dataclass(frozen=True)
class Output:
    """What the hot path needs to know of a per-sample output.

    Attributes:
        needs: Terms the output reads (names of :data:`~manip_dynamics.core.terms.TERM_NAMES`).
        build: f(served) -> (message, fill): the message allocated for one model and
            fill(terms, sample) -> True to publish, a warning text to skip this sample,
            or False to skip it silently (None for messages whose buffers the core fills
            directly).
        needs_efforts: Only for samples whose effort carries every joint.
        needs_estimate: Reads the external-torque estimate (``sample.tau_ext``).
        enabled_by: A read-only bool parameter that switches the output off, or None.
    """

    needs: frozenset[str]
    build: Callable[['ServedModel'], messages.Built]
    needs_efforts: bool = False
    needs_estimate: bool = False
    enabled_by: Optional[str] = None


@dataclasses.dataclass(frozen=True)
class Endpoint:
    """One topic or service of the node.

    Attributes:
        name: As the node declares it: private ``~/x``, relative ``x`` (in the node's
            namespace) or absolute ``/x``.
        kind: ``in`` (a subscription), ``out`` (a publisher) or ``service``.
        type: The message or service class.
        summary: One line for the README's tables.
        qos: The QoS profile (None for a service).
        handler: For ``in`` and ``service``: the attribute path, on the node, of the
            callback (e.g. ``payload.on_estimate``).
        details: (label, text) pairs for doc/interface.md (contents, frame, layout, stamp,
            when it is published ...).
        output: The per-sample output spec, for the rows the hot path publishes.
        lazy: Created only when the node needs it (``robot_description``: while waiting
            for a model from the topic).
        raw: For ``in``: the callback gets the serialized message (bytes), to be decoded
            off the executor.
    """

    name: str
    kind: str
    type: type
    summary: str
    qos: Optional[QoSProfile] = None
    handler: str = ''
    details: tuple[tuple[str, str], ...] = ()
    output: Optional[Output] = None
    lazy: bool = False
    raw: bool = False

    @property
    def type_name(self) -> str:
        """The type as ``package/Name`` (e.g. ``sensor_msgs/JointState``)."""
        return f'{self.type.__module__.split(".")[0]}/{self.type.__name__}'

    @property
    def stamped(self) -> bool:
        """Whether a per-sample message takes the input sample's header as is."""
        return self.type in (JointState, JointTrajectory)


def _terms(*names: str) -> frozenset[str]:
    return frozenset(names)


_JOINT_SPACE = ('frame', 'joint space')
_SAMPLE_HEADER = ('stamp', "the input sample's header")
_JOINTS_ORDER = ('layout', 'name = `joints`')
_NO_STAMP = ('stamp', 'none (follows `~/torques`)')
_MATRIX = ('layout', 'n×n row-major: dim[0] `rows` size n stride n·n, dim[1] `cols` size n '
           'stride n, data_offset 0')
_WITH_EFFORTS = ('when', 'for samples whose `effort` carries every joint')

#: Every topic and service of the node. Per-sample outputs are in publication order
#: (``~/torques`` last, so a consumer that has a sample's ``~/torques`` knows every other
#: output of that sample is out).
INTERFACE = (
    # -- inputs ---------------------------------------------------------------------------
    Endpoint('joint_states', 'in', JointState,
             'the state: `q` = position, `qd` = velocity (empty: 0), `effort` = measured '
             'torques (optional)',
             JOINT_STATE_QOS, '_on_joint_state', (
                 ('contents', '`q` = position, `qd` = velocity (empty: 0), `effort` the '
                  'measured joint torques (optional; the estimates need them); matched by '
                  'name, any order, extra joints ignored'),
                 ('layout', 'name/position/velocity (and effort) arrays of equal length'),
                 ('stamp', 'copied to the outputs; the time base of `acceleration_source: '
                  'differentiate` and of the estimators'))),
    Endpoint('~/external_wrench', 'in', WrenchStamped,
             '`h_e`, the wrench the end effector exerts on the environment (known, modelled)',
             OUTPUT_QOS, '_on_wrench', (
                 ('contents', '`h_e`: force, torque exerted **by** the end effector **on** the '
                  "environment, at `end_effector_frame`'s origin; part of the model "
                  '(`~/external_torques`, `tau`), not estimated again'),
                 ('frame', 'axes of `header.frame_id` (any model frame: base link, end '
                  'effector, ...)'),
                 ('stamp', 'ignored; its age is measured from receipt (`wrench_timeout`)'))),
    Endpoint('~/reference_acceleration', 'in', JointTrajectory,
             '`qdd` = `points[0].accelerations` (with `acceleration_source: topic`)',
             OUTPUT_QOS, '_on_reference', (
                 ('contents', '`qdd` = `points[0].accelerations`, matched by `joint_names` '
                  '(used when `acceleration_source: topic`)'),
                 ('stamp', 'ignored; its age is measured from receipt (`reference_timeout`)'))),
    Endpoint('robot_description', 'in', String,
             'URDF (only with `use_robot_description_topic: true`)',
             LATCHED_QOS, '_on_description', (
                 ('contents', 'the URDF, as robot_state_publisher publishes it (only with '
                  '`use_robot_description_topic: true`)'),), lazy=True),
    Endpoint('~/trajectory', 'in', JointTrajectory,
             'a planned trajectory: its efforts, effort-limit check and retiming come out on '
             '`~/trajectory_*`',
             TRAJECTORY_QOS, 'trajectory.on_trajectory', (
                 ('contents', 'positions, velocities and accelerations of every point for '
                  'every model joint (`joint_names` in any order, other joints ignored), '
                  '`time_from_start` strictly increasing; `effort` ignored (see '
                  'doc/trajectories.md)'),
                 ('when', 'processed off the executor, one at a time (at most 10 waiting); '
                  'the payload, gravity and friction are those configured when it arrives')),
             raw=True),
    # -- per-sample outputs, in publication order ----------------------------------------
    Endpoint('~/jacobian', 'out', Float64MultiArray,
             '`J(q)` of `end_effector_frame`, 6×n, base axes, linear rows first',
             OUTPUT_QOS, details=(
                 ('contents', '`J(q)` of `end_effector_frame`: rows 0–2 linear (`J_P`), 3–5 '
                  'angular (`J_O`); `J qd` = [v; ω] of its origin'),
                 ('frame', 'base-frame axes'),
                 ('layout', '6×n row-major, dims `rows`/`cols` as `~/inertia_matrix`'),
                 _NO_STAMP, ('when', 'with `publish_jacobian`')),
             output=Output(_terms('J'), messages.jacobian, enabled_by='publish_jacobian')),
    Endpoint('~/task_space_inertia', 'out', Float64MultiArray,
             '`Λ = (J B⁻¹ Jᵀ)⁻¹`, 6×6, while `J` has full row rank',
             OUTPUT_QOS, details=(
                 ('contents', '`Λ = (J B⁻¹ Jᵀ)⁻¹`'),
                 ('frame', 'base-frame axes, linear first'), ('layout', '6×6 row-major'),
                 _NO_STAMP,
                 ('when', 'with `publish_task_space_inertia`, while `J` has full row rank '
                  '(n ≥ 6, away from singularities)')),
             output=Output(_terms('B', 'J'), messages.task_space_inertia,
                           enabled_by='publish_task_space_inertia')),
    Endpoint('~/forward_acceleration', 'out', JointTrajectory,
             '`qdd` the measured efforts produce (forward dynamics, ABA)',
             OUTPUT_QOS, details=(
                 ('contents', 'one point: positions `q`, velocities `qd`, accelerations '
                  '`qdd = B⁻¹(τ_meas − C qd − F_v qd − F_s sign(qd) − g − Jᵀ h_e)` by '
                  "Pinocchio's ABA, `τ_meas` = the sample's `effort`"),
                 _JOINT_SPACE, ('layout', 'joint_names = `joints`'), _SAMPLE_HEADER,
                 _WITH_EFFORTS),
             output=Output(_terms('B'), messages.forward_acceleration, needs_efforts=True)),
    Endpoint('~/estimated_external_torques', 'out', JointState,
             '`τ_ext`, the estimate of `Jᵀ h_e` of the unknown wrench',
             OUTPUT_QOS, details=(
                 ('contents', 'effort = `τ_ext`, the estimate of `Jᵀ h_e` for the **unknown** '
                  'wrench (the known `~/external_wrench` is part of the model and not in '
                  'it), by `external_torque_estimator`: the momentum observer (default) or '
                  '`τ_meas − τ` (see doc/external_torques.md)'),
                 _JOINT_SPACE, _JOINTS_ORDER, _SAMPLE_HEADER, _WITH_EFFORTS),
             output=Output(ESTIMATE_TERMS, messages.estimated_external_torques,
                           needs_efforts=True, needs_estimate=True)),
    Endpoint('~/estimated_wrench', 'out', WrenchStamped,
             '`ĥ_e` from `τ_ext` (damped least squares); not published where `J` cannot '
             'reveal it',
             OUTPUT_QOS, details=(
                 ('contents', '`ĥ_e` from `τ_ext` by damped least squares '
                  '(`wrench_estimate_damping`) over `wrench_estimate_directions`: the wrench '
                  'the end effector exerts on the environment (same sign as '
                  "`~/external_wrench`), at `end_effector_frame`'s origin; **not published** "
                  'where `J` cannot reveal those directions (fewer joints than directions, a '
                  'near-singular pose: `/diagnostics` names the directions)'),
                 ('frame', '`estimated_wrench_frame`: `base` (the URDF root link) or '
                  '`end_effector` axes; `header.frame_id` names it'),
                 ('layout', 'components outside `wrench_estimate_directions` are 0'),
                 ('stamp', "the input sample's stamp"), _WITH_EFFORTS),
             output=Output(ESTIMATE_TERMS | {'J'}, messages.estimated_wrench,
                           needs_efforts=True, needs_estimate=True)),
    Endpoint('~/contact', 'out', Bool,
             'in contact: hysteresis on `τ_ext` (`contact.*` thresholds)',
             OUTPUT_QOS, details=(
                 ('contents', 'data = in contact: hysteresis on `τ_ext` '
                  '(`contact.torque_thresholds`, `contact.release_ratio`, '
                  '`contact.force_threshold`); false while detection is off (all thresholds '
                  '0)'),
                 _NO_STAMP, _WITH_EFFORTS),
             output=Output(ESTIMATE_TERMS, messages.contact, needs_efforts=True,
                           needs_estimate=True)),
    Endpoint('~/inertia_matrix', 'out', Float64MultiArray, '`B(q)`, n×n row-major',
             OUTPUT_QOS, details=(('contents', '`B(q)`'), _JOINT_SPACE, _MATRIX, _NO_STAMP),
             output=Output(_terms('B'), partial(messages.matrix_term, field='B'))),
    Endpoint('~/coriolis_matrix', 'out', Float64MultiArray,
             '`C(q, qd)` (Christoffel symbols), n×n row-major',
             OUTPUT_QOS, details=(
                 ('contents', '`C(q, qd)` from the Christoffel symbols of the first kind'),
                 _JOINT_SPACE, ('layout', 'as `~/inertia_matrix`'), _NO_STAMP),
             output=Output(_terms('C'), partial(messages.matrix_term, field='C'))),
    Endpoint('~/gravity_torques', 'out', JointState, 'effort = `g(q)`',
             OUTPUT_QOS, details=(('contents', 'effort = `g(q)`'), _JOINT_SPACE, _JOINTS_ORDER,
                                  _SAMPLE_HEADER),
             output=Output(_terms('g'), partial(messages.joint_state_term, field='g'))),
    Endpoint('~/coriolis_torques', 'out', JointState, 'effort = `C(q, qd) qd`',
             OUTPUT_QOS, details=(('contents', 'effort = `C(q, qd) qd`'), _JOINT_SPACE,
                                  _JOINTS_ORDER, _SAMPLE_HEADER),
             output=Output(_terms('coriolis'),
                           partial(messages.joint_state_term, field='coriolis'))),
    Endpoint('~/friction_torques', 'out', JointState, 'effort = `F_v qd + F_s sign(qd)`',
             OUTPUT_QOS, details=(('contents', 'effort = `F_v qd + F_s sign(qd)`'),
                                  _JOINT_SPACE, _JOINTS_ORDER, _SAMPLE_HEADER),
             output=Output(_terms('friction'),
                           partial(messages.joint_state_term, field='friction'))),
    Endpoint('~/external_torques', 'out', JointState,
             'effort = `J(q)ᵀ h_e` of the known wrench (0 without a fresh one)',
             OUTPUT_QOS, details=(
                 ('contents', 'effort = `J(q)ᵀ h_e` of `~/external_wrench` (0 without a fresh '
                  'wrench)'),
                 ('frame', 'joint space; `J` in base axes'), _JOINTS_ORDER, _SAMPLE_HEADER),
             output=Output(_terms('external'),
                           partial(messages.joint_state_term, field='external'))),
    Endpoint('~/energy', 'out', Float64MultiArray,
             '[kinetic `½ qdᵀ B qd`, potential `U`] [J]',
             OUTPUT_QOS, details=(
                 ('contents', 'data = [kinetic `½ qdᵀ B qd`, potential `U`] [J]'),
                 ('frame', 'base frame (U is 0 where the link CoMs are at the base origin '
                  'height)'),
                 ('layout', 'one dim labelled `kinetic,potential`, size 2'), _NO_STAMP),
             output=Output(_terms('kinetic', 'potential'), messages.energy)),
    Endpoint('~/effort_command', 'out', Float64MultiArray,
             '`tau` (or `tau − g`) in `command_joints` order, for an effort controller',
             OUTPUT_QOS, details=(
                 ('contents', '`tau` (or `tau − g` with `command_excludes_gravity`; clamped to '
                  'the URDF effort limits with `command_clamp_to_limits`) in `command_joints` '
                  'order'),
                 _JOINT_SPACE, ('layout', 'one dim `joints`, size m'), _NO_STAMP),
             output=Output(_terms('tau', 'g'), messages.effort_command)),
    Endpoint('~/payload_capacity', 'out', Float64,
             'the largest extra point mass [kg] the joints hold statically at this pose',
             OUTPUT_QOS, details=(
                 ('contents', "the largest extra point mass [kg] at `end_effector_frame`'s "
                  "origin that the joints hold statically at this sample's pose before the "
                  'first reaches its URDF effort limit, with the configured payload and '
                  '`gravity` (0: a joint is already over its limit)'),
                 ('when', 'not published where no joint with a limit is loaded (see '
                  'doc/payload.md)')),
             output=Output(_terms('g', 'J'), capacity_output)),
    Endpoint(TORQUES, 'out', JointState,
             'position = `q`, velocity = `qd`, effort = `tau` (the full equation)',
             OUTPUT_QOS, details=(
                 ('contents', 'position = `q`, velocity = `qd`, effort = `tau` (the full '
                  'equation of motion)'),
                 _JOINT_SPACE, _JOINTS_ORDER, _SAMPLE_HEADER,
                 ('when', 'every accepted sample, whether anyone subscribes or not')),
             output=Output(_terms('tau'), messages.torques)),
    # -- other outputs ---------------------------------------------------------------------
    Endpoint('~/payload', 'out', InertiaStamped,
             'the payload in use (latched)',
             LATCHED_QOS, details=(
                 ('contents', 'the payload in use: `m` [kg], `com` [m], `ixx … izz` about the '
                  'CoM [kg·m²] (zeros: a point mass; `m` 0: none)'),
                 ('frame', '`end_effector_frame` axes (`header.frame_id`)'),
                 ('stamp', 'node clock at publication'),
                 ('when', 'at start, on every accepted `payload.*` change and on a new model; '
                  'a late subscriber gets the last one'))),
    Endpoint('~/estimated_payload', 'out', InertiaStamped,
             'the payload a successful `~/estimate_payload` fitted (latched)',
             LATCHED_QOS, details=(
                 ('contents', 'the payload to configure (configured + what the residual '
                  'adds); inertia zeros (not observable from static poses)'),
                 ('frame', 'as `~/payload`'), ('stamp', 'node clock at the estimate'))),
    Endpoint('~/trajectory_check', 'out', DiagnosticStatus,
             'per `~/trajectory`: OK / WARN / ERROR against the URDF effort limits, '
             '`time_scale`',
             TRAJECTORY_QOS, details=(
                 ('contents', 'name `<node>: trajectory`; level OK (every |effort| within its '
                  'URDF limit), WARN (above `trajectory.warn_ratio` of one), ERROR (over a '
                  'limit, or a trajectory that cannot be served: the message names the joint '
                  'and the 0-based point); values `points`, `worst_joint`, `worst_point`, '
                  '`worst_time` [s], `worst_ratio`, `time_scale`, `duration` [s], '
                  '`worst_velocity_ratio` (and `retimed_duration` [s] for a time-optimal '
                  'retiming)'),
                 ('when', 'once per trajectory received, whether anyone subscribes or not, '
                  'after its other outputs'))),
    Endpoint('~/trajectory_efforts', 'out', JointTrajectory,
             "the trajectory's points in `joints` order with `effort` = tau of each",
             TRAJECTORY_QOS, details=(
                 ('contents', "the input's points reordered to `joints`, `effort` = `B qdd + "
                  'C qd + F_v qd + F_s sign(qd) + g` (configured friction and payload, no '
                  'external wrench): the feed-forward for joint_trajectory_controller'),
                 ('stamp', "the input's header"),
                 ('when', 'for every trajectory that can be served, over the limits or not, '
                  'while someone subscribes'))),
    Endpoint('~/trajectory_retimed', 'out', JointTrajectory,
             'the same path slowed down to fit the limits, efforts filled',
             TRAJECTORY_QOS, details=(
                 ('contents', '`trajectory.retiming: uniform`: every time × `time_scale`, qd / '
                  'k, qdd / k², published when 1 < `time_scale` < inf; `time_optimal`: the '
                  'path retimed by TOPP-RA under the effort and URDF velocity limits, '
                  'published when the input exceeds one (always with '
                  '`trajectory.no_faster_than_planned: false`); every point within the limits'),
                 ('layout', 'joint_names = `joints`, efforts filled'),
                 ('stamp', "the input's header"), ('when', 'while someone subscribes'))),
    Endpoint('/diagnostics', 'out', DiagnosticArray,
             'health every `diagnostics_period`: input, model, estimators, effort limits',
             DIAGNOSTICS_QOS, details=(
                 ('contents', 'statuses `<node>: joint_states`, `<node>: model`, `<node>: '
                  'external torques`, `<node>: effort limits` (their keys: '
                  'doc/failures.md)'),
                 ('layout', 'key/value strings'), ('stamp', 'node clock'))),
    # -- services --------------------------------------------------------------------------
    Endpoint('~/estimate_payload', 'service', Trigger,
             'fits the payload mass and CoM from quasi-static samples; never applies it',
             handler='payload.on_estimate', details=(
                 ('what', 'fits the payload mass and CoM from the quasi-static samples with '
                  'efforts since the last reset (see doc/payload.md); `success` false with '
                  'what is missing when the samples cannot determine it; on success '
                  'publishes `~/estimated_payload` and answers with the values, `ros2 param '
                  'set` lines and a YAML block. It never applies the result; the estimator '
                  'restarts after every call'),)),
    Endpoint('~/reset_estimator', 'service', Trigger,
             'the tare: every estimator of the node resets',
             handler='_on_reset_estimator', details=(
                 ('what', 'the tare: every estimator of the node resets (the external-torque '
                  'estimator as it defines its reset, a contact in progress ends without a '
                  'release edge, the payload estimator forgets its samples); `success` is '
                  'true when something was reset; `message` says what, one `component: what` '
                  'per estimator'),)),
)

#: The per-sample outputs, in publication order.
OUTPUTS = tuple(e for e in INTERFACE if e.output is not None)
#: Every endpoint by name.
BY_NAME = {e.name: e for e in INTERFACE}


def resolve(node: Node, path: str) -> Callable[..., Any]:
    """Return the callback an endpoint's ``handler`` names on ``node``."""
    target: Any = node
    for part in path.split('.'):
        target = getattr(target, part)
    return target


def output_of(endpoint: Endpoint) -> Output:
    """Return the per-sample output spec of a row of :data:`OUTPUTS`.

    Raises:
        ValueError: the endpoint is no per-sample output.
    """
    if endpoint.output is None:
        raise ValueError(f'{endpoint.name}: not a per-sample output')
    return endpoint.output


def _topic_qos(endpoint: Endpoint) -> QoSProfile:
    if endpoint.qos is None:
        raise ValueError(f'{endpoint.name}: a topic needs a QoS profile')
    return endpoint.qos


def create(node: Node, endpoint: Endpoint, callback: Optional[Callable[..., Any]] = None) -> Any:
    """Create ``endpoint`` on ``node``: a publisher, or a subscription/service with ``callback``.

    Args:
        node: The node.
        endpoint: The row.
        callback: For ``in`` and ``service``: the callback (default: the handler resolved
            on the node).
    """
    if endpoint.kind == 'out':
        return node.create_publisher(endpoint.type, endpoint.name, _topic_qos(endpoint))
    callback = callback or resolve(node, endpoint.handler)
    if endpoint.kind == 'in':
        return node.create_subscription(endpoint.type, endpoint.name, callback,
                                        _topic_qos(endpoint), raw=endpoint.raw)
    if endpoint.kind == 'service':
        return node.create_service(endpoint.type, endpoint.name, callback)
    raise ValueError(f'{endpoint.name}: unknown kind {endpoint.kind!r}')
