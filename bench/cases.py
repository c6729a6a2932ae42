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


"""What the compute benchmark measures: node configurations and their bare baselines.

A :class:`Case` is one dynamics_node configuration: its model, extra parameters, which
outputs have a subscriber, whether the JointState carries efforts, and which bare
Pinocchio baseline of :data:`BARE` it is compared with. :data:`GROUPS` lists what
``make bench`` times: the cases of one group and their baselines are timed in the same
interleaved loop (:func:`bench.compute.measure_group`), so they see the same machine.

To add a row for a new node configuration (e.g. the momentum observer): append
``(Case('panda + observer', 'panda', parameters={...}, efforts=True),)`` to
:data:`GROUPS`, or put the case in the ``pair('panda')`` group to time it in the same
loop as ``panda``; add a baseline to :data:`BARE` if none of them fits.
"""

import dataclasses
import time

from bench.common import MODELS
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
import numpy as np
import pinocchio as pin
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.node.dynamics_node import DynamicsNode

STATES = 64
#: Stamp step between two of the messages [ns] (1 kHz).
PERIOD_NS = 1_000_000
TORQUES = '~/torques'
#: ``Case.subscribed`` for every output.
ALL = 'all'
#: The outputs of the seed's terms (B, C, g, C qd, friction, J^T h_e, the energies, the
#: effort command, tau): what the bare ``terms`` baseline computes too.
SEED_OUTPUTS = ('~/inertia_matrix', '~/coriolis_matrix', '~/gravity_torques',
                '~/coriolis_torques', '~/friction_torques', '~/external_torques',
                '~/energy', '~/effort_command', TORQUES)
#: Friction of every case [N·m·s/rad], [N·m] (per joint).
VISCOUS, COULOMB = 0.3, 0.5


@dataclasses.dataclass(frozen=True)
class Case:
    """One node configuration to time.

    Attributes:
        label: The row's name in the report.
        model: A key of :data:`bench.common.MODELS`.
        subscribed: ALL, or the topics with a subscriber (``~/torques`` is always built;
            default: :data:`SEED_OUTPUTS`).
        parameters: Node parameters besides robot_model, joints and friction.
        efforts: Whether the JointState messages carry efforts (enables the estimates).
        wrench: Latch an ~/external_wrench and a ~/reference_acceleration
            (acceleration_source: topic).
        bare: The key of the baseline in :data:`BARE`.
    """

    label: str
    model: str
    subscribed: object = SEED_OUTPUTS
    parameters: dict = dataclasses.field(default_factory=dict)
    efforts: bool = False
    wrench: bool = False
    bare: str = 'terms'

    @property
    def torques_only(self):
        """True when nothing but ~/torques has a subscriber."""
        return self.subscribed != ALL and set(self.subscribed) <= {TORQUES}

    @property
    def subscribed_label(self):
        """'all', 'seed', 'torques' or the subscribed topics, for the report."""
        if self.subscribed == ALL:
            return 'all'
        if set(self.subscribed) == set(SEED_OUTPUTS):
            return 'seed'
        return 'torques' if self.torques_only else ', '.join(self.subscribed)


#: The seed's terms only: the optional outputs are off unless a case switches them on.
SEED_ONLY = {'publish_jacobian': False, 'publish_task_space_inertia': False}


def pair(model):
    """Return two cases of a model: the seed's outputs subscribed, only ~/torques."""
    return (Case(model, model),
            Case(model, model, subscribed=(TORQUES,), bare='tau'))


def every_output(model):
    """Return the case of a model with every output it builds without efforts subscribed."""
    return Case(model, model, subscribed=ALL)


#: The Panda's pair from messages that carry efforts, as drivers (and the latency
#: benchmark's load) send them: every sample with efforts also feeds the payload estimator.
PANDA_EFFORTS = (Case('panda, efforts in the message', 'panda', efforts=True),
                 Case('panda, efforts in the message', 'panda', subscribed=(TORQUES,),
                      efforts=True, bare='tau'))

#: The external-torque estimators (#11) on their own rows, from messages with efforts in
#: one loop: ~/estimated_external_torques and ~/torques subscribed; the difference of the
#: two rows is the momentum observer's own cost (both compute the same terms).
ESTIMATORS = tuple(
    Case(f'panda + {name} estimate (efforts)', 'panda', efforts=True,
         subscribed=('~/estimated_external_torques', TORQUES),
         parameters={'external_torque_estimator': name})
    for name in ('momentum_observer', 'inverse_dynamics'))

#: The payload capacity (#12) alone besides ~/torques.
CAPACITY = (Case('panda + ~/payload_capacity', 'panda',
                 subscribed=('~/payload_capacity', TORQUES), bare='tau'),)

#: Each group is timed in one interleaved loop.
GROUPS = (
    pair('panda') + (every_output('panda'),) + PANDA_EFFORTS + ESTIMATORS + CAPACITY,
    pair('ur5') + (every_output('ur5'),),
    (Case('panda + h_e + qdd (topic)', 'panda', wrench=True),),
    (Case('panda + J, Lambda and the estimates (efforts)', 'panda', subscribed=ALL,
          parameters={'publish_jacobian': True, 'publish_task_space_inertia': True},
          efforts=True),),
)


def install_publish_mode(node, mode, subscribed):
    """Patch ``node``'s output publishers for ``mode`` (see the module docstring)."""
    for topic, publisher in node.outputs.publishers.items():
        if mode == 'stub':
            publisher.publish = lambda msg: None
        if mode == 'rcl_all':
            publisher.get_subscription_count = lambda: 1
        elif mode == 'stub':
            count = int(subscribed == ALL or topic in subscribed)
            publisher.get_subscription_count = lambda count=count: count
    node.outputs.refresh()


def make_node(context, case, mode='stub'):
    """Build a dynamics_node for ``case`` (friction on) with its publishers patched."""
    robot, joints = MODELS[case.model]
    n = DynamicsModel.from_robot_name(robot, joints=joints).n
    values = dict(SEED_ONLY, **case.parameters)
    values.update({'robot_model': robot, 'friction.viscous': [VISCOUS] * n,
                   'friction.coulomb': [COULOMB] * n})
    if joints:
        values['joints'] = list(joints)
    if case.wrench:
        values.update(acceleration_source='topic', reference_timeout=0.0, wrench_timeout=0.0)
    node = DynamicsNode(context=context,
                        parameter_overrides=[Parameter(k, value=v) for k, v in values.items()],
                        namespace=f'/bench_compute_{time.monotonic_ns()}')
    install_publish_mode(node, mode, case.subscribed)
    model = node.server.served.model
    if case.wrench:
        h = WrenchStamped()
        h.header.frame_id = model.end_effector_frame
        h.wrench.force.x, h.wrench.force.y, h.wrench.force.z = 3.0, -2.0, 10.0
        h.wrench.torque.x, h.wrench.torque.y, h.wrench.torque.z = 0.4, -0.3, 0.2
        node._on_wrench(h)
        ref = JointTrajectory(joint_names=list(model.joint_names), points=[
            JointTrajectoryPoint(accelerations=list(np.linspace(-1.0, 1.0, n)))])
        node._on_reference(ref)
    return node


def states(model, count=STATES, seed=0, effort=False):
    """Return ``count`` JointState messages and their (q, v) in Pinocchio's order.

    The messages are stamped :data:`PERIOD_NS` apart, as a 1 kHz stream; the timing loops
    restamp them as they cycle through them (bench.compute.Stamps), so the stamps keep
    increasing.
    """
    rng = np.random.default_rng(seed)
    lower, upper = model.position_limits
    lower = np.where(np.isfinite(lower), lower, -np.pi)
    upper = np.where(np.isfinite(upper), upper, np.pi)
    to_model = model.coordinates.to_model
    msgs, pin_states = [], []
    for k in range(count):
        q = rng.uniform(lower, upper)
        qd = rng.uniform(-1.0, 1.0, model.n)
        msg = JointState()
        msg.header.stamp = Time(sec=1, nanosec=k * PERIOD_NS)
        msg.name = list(model.joint_names)
        msg.position = q.tolist()
        msg.velocity = qd.tolist()
        if effort:
            msg.effort = rng.uniform(-5.0, 5.0, model.n).tolist()
        msgs.append(msg)
        pin_states.append((model.configuration(q), np.array(to_model(qd))))
    return msgs, pin_states


def bare_terms(model, wrench):
    """Return f(q, v): B, C, g, U (+ the end-effector Jacobian and J^T h_e with a wrench)."""
    pm = model.pinocchio_model
    data = pm.createData()
    ee = model.frame_id(model.end_effector_frame)
    crba, coriolis = pin.crba, pin.computeCoriolisMatrix
    gravity, potential = pin.computeGeneralizedGravity, pin.computePotentialEnergy
    jacobians, frame_jacobian = pin.computeJointJacobians, pin.getFrameJacobian
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    h = np.array([3.0, -2.0, 10.0, 0.4, -0.3, 0.2])

    def terms(q, v):
        crba(pm, data, q)
        coriolis(pm, data, q, v)
        gravity(pm, data, q)
        potential(pm, data, q)

    def terms_with_jacobian(q, v):
        terms(q, v)
        jacobians(pm, data, q)
        frame_jacobian(pm, data, ee, lwa).T.dot(h)
    return terms_with_jacobian if wrench else terms


def bare_tau(model, wrench):
    """Return f(q, v): rnea(q, qd, 0) + F_v qd + F_s sign(qd) in place, the ~/torques floor."""
    if wrench:
        raise ValueError('bare tau has no wrench variant')
    pm = model.pinocchio_model
    data = pm.createData()
    rnea, sign, multiply = pin.rnea, np.sign, np.multiply
    zero = np.zeros(model.n)
    F_v, F_s = np.full(model.n, VISCOUS), np.full(model.n, COULOMB)
    work = np.empty(model.n)

    def tau(q, v):
        t = rnea(pm, data, q, v, zero)
        multiply(sign(v, out=work), F_s, out=work)
        t += work
        multiply(F_v, v, out=work)
        t += work
    return tau


#: Bare baselines: name -> (f(model, wrench) -> f(q, v), what the report calls it).
BARE = {'terms': (bare_terms, 'crba + computeCoriolisMatrix + computeGeneralizedGravity + '
                              'computePotentialEnergy'),
        'tau': (bare_tau, 'rnea + friction (numpy, in place)')}
