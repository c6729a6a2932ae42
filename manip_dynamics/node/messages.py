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

"""How each output's message is allocated for one model and filled per sample.

Each function here is the ``build`` of a row of
:data:`~manip_dynamics.node.outputs.OUTPUTS`: given a
:class:`~manip_dynamics.node.served_model.ServedModel` it allocates the message once,
binds its float64[] fields to numpy views (:func:`bind`: the core writes the terms
straight into them), and returns ``(message, fill)``; ``fill(terms, sample)`` completes
the message for a sample and returns True to publish it, False to skip it quietly, or a
warning text to skip it with a (throttled) warning. ``fill`` is None where the core's
writes are the whole message.
"""

from array import array
from typing import Any
from typing import Callable
from typing import Optional
from typing import TYPE_CHECKING
from typing import Union

from geometry_msgs.msg import WrenchStamped
import numpy as np
from numpy.typing import NDArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_msgs.msg import Float64MultiArray
from std_msgs.msg import MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory
from trajectory_msgs.msg import JointTrajectoryPoint

from manip_dynamics.core import estimation
from manip_dynamics.core.checks import is_positive_definite
from manip_dynamics.core.terms import DynamicsTerms
from manip_dynamics.core.wrench import rotate_from_base

if TYPE_CHECKING:
    from manip_dynamics.node.outputs import Sample
    from manip_dynamics.node.served_model import ServedModel

#: fill(terms, sample): True to publish the message, a warning text to skip this sample
#: with a (throttled) warning, False to skip it quietly.
Fill = Callable[[DynamicsTerms, 'Sample'], Union[bool, str]]
#: What a build function returns: the message, and its fill (None: the core's writes
#: into the bound buffers are the whole message).
Built = tuple[Any, Optional[Fill]]

#: Why an output that solves with B is skipped for a sample.
SINGULAR_B = ('{topic} not published: B(q) is not positive definite at this state (a joint '
              'moves no mass here: give it armature or lock it)')
#: Why an output whose result overflowed is skipped for a sample.
NOT_FINITE = '{topic} not published: the result is not finite (inputs too large)'


def matrix_layout(msg: Any, n: int, m: int) -> None:
    """Set a Float64MultiArray layout to n x m row-major (dims 'rows', 'cols')."""
    msg.layout.dim = [MultiArrayDimension(label='rows', size=n, stride=n * m),
                      MultiArrayDimension(label='cols', size=m, stride=m)]
    msg.layout.data_offset = 0


def bind(msg: Any, field: str, size: int) -> NDArray[np.float64]:
    """Give a float64[] message field zeroed storage; return a writable numpy view of it.

    Writing into the view fills the field in place: no array.array is built and the
    field's setter (which copies) is not called per sample. The field must not be
    reassigned afterwards, or the view would no longer be the message's.
    """
    setattr(msg, field, array('d', bytes(8 * size)))
    return np.frombuffer(getattr(msg, field))


def joint_state_term(served: 'ServedModel', field: str) -> Built:
    """Build a JointState whose effort is the term ``field`` of the served terms."""
    msg = JointState(name=list(served.model.joint_names))
    setattr(served.terms, field, bind(msg, 'effort', served.model.n))
    return msg, None


def matrix_term(served: 'ServedModel', field: str) -> Built:
    """Build an n x n Float64MultiArray whose data is the matrix term ``field``."""
    n = served.model.n
    msg = Float64MultiArray()
    matrix_layout(msg, n, n)
    setattr(served.terms, field, bind(msg, 'data', n * n).reshape(n, n))
    return msg, None


def torques(served: 'ServedModel') -> Built:
    """Build ~/torques: q, qd and tau of the sample (the core writes all three)."""
    n = served.model.n
    msg = JointState(name=list(served.model.joint_names))
    terms = served.terms
    terms.q = bind(msg, 'position', n)
    terms.qd = bind(msg, 'velocity', n)
    terms.tau = bind(msg, 'effort', n)
    return msg, None


def energy(served: 'ServedModel') -> Built:
    """Build ~/energy: [T, U]."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='kinetic,potential', size=2, stride=2)]
    data = bind(msg, 'data', 2)

    def fill(terms: DynamicsTerms, sample: 'Sample') -> Union[bool, str]:
        data[0] = terms.kinetic
        data[1] = terms.potential
        return True
    return msg, fill


def effort_command(served: 'ServedModel') -> Built:
    """Build ~/effort_command: tau (or tau - g) in command_joints order, clamped if asked."""
    m = len(served.command_joints)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='joints', size=m, stride=m)]
    data = bind(msg, 'data', m)
    index, identity = served.command_index, served.command_identity

    def fill(terms: DynamicsTerms, sample: 'Sample') -> Union[bool, str]:
        command = terms.tau - terms.g if served.params.command_excludes_gravity else terms.tau
        data[:] = command if identity else command[index]
        if served.params.command_clamp_to_limits:
            served.limits.clamp(data)
        return True
    return msg, fill


def jacobian(served: 'ServedModel') -> Built:
    """Build ~/jacobian: J, 6 x n in base axes."""
    n = served.model.n
    msg = Float64MultiArray()
    matrix_layout(msg, 6, n)
    data = bind(msg, 'data', 6 * n).reshape(6, n)

    def fill(terms: DynamicsTerms, sample: 'Sample') -> Union[bool, str]:
        assert terms.J is not None  # planned: the output needs 'J'
        np.copyto(data, terms.J)
        return True
    return msg, fill


def task_space_inertia(served: 'ServedModel') -> Built:
    """Build ~/task_space_inertia: Lambda = (J B^-1 J^T)^-1 where it exists."""
    model = served.model
    msg = Float64MultiArray()
    matrix_layout(msg, 6, 6)
    data = bind(msg, 'data', 36).reshape(6, 6)

    def fill(terms: DynamicsTerms, sample: 'Sample') -> Union[bool, str]:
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


def forward_acceleration(served: 'ServedModel') -> Built:
    """Build ~/forward_acceleration: qdd from the measured efforts, by ABA."""
    n = served.model.n
    msg = JointTrajectory(joint_names=list(served.model.joint_names))
    point = JointTrajectoryPoint()
    positions = bind(point, 'positions', n)
    velocities = bind(point, 'velocities', n)
    accelerations = bind(point, 'accelerations', n)
    msg.points = [point]
    point = msg.points[0]  # the message keeps its own reference: bind through it
    model = served.model

    def fill(terms: DynamicsTerms, sample: 'Sample') -> Union[bool, str]:
        if not is_positive_definite(terms.B):
            return SINGULAR_B.format(topic='~/forward_acceleration')
        h = terms.h_e if terms.external.any() else None
        assert sample.tau_meas is not None  # needs_efforts: only samples with efforts
        qdd = estimation.forward_dynamics(model, terms.q, terms.qd, sample.tau_meas, h, None,
                                          served.friction)
        if not np.isfinite(qdd).all():
            return NOT_FINITE.format(topic='~/forward_acceleration')
        positions[:] = terms.q
        velocities[:] = terms.qd
        accelerations[:] = qdd
        return True
    return msg, fill


def estimated_external_torques(served: 'ServedModel') -> Built:
    """Build ~/estimated_external_torques: the sample's tau_ext."""
    msg = JointState(name=list(served.model.joint_names))
    effort = bind(msg, 'effort', served.model.n)

    def fill(terms: DynamicsTerms, sample: 'Sample') -> Union[bool, str]:
        tau_ext = sample.tau_ext
        if tau_ext is None:
            return False
        if not np.isfinite(tau_ext).all():
            return NOT_FINITE.format(topic='~/estimated_external_torques')
        effort[:] = tau_ext
        return True
    return msg, fill


def estimated_wrench(served: 'ServedModel') -> Built:
    """Build ~/estimated_wrench: the wrench estimate, in the chosen frame."""
    msg = WrenchStamped()
    f, m = msg.wrench.force, msg.wrench.torque
    model, estimate = served.model, served.external_torques
    ee = model.end_effector_frame

    def fill(terms: DynamicsTerms, sample: 'Sample') -> Union[bool, str]:
        result = sample.wrench
        if result is None:
            return False
        h = result.wrench
        if h is None:
            return f'~/estimated_wrench not published: {result.reason}'
        if estimate.in_end_effector_axes:
            h = rotate_from_base(h, model.frame_placement(terms.q, ee)[0])
        if not np.isfinite(h).all():
            return NOT_FINITE.format(topic='~/estimated_wrench')
        msg.header.stamp = sample.header.stamp
        msg.header.frame_id = estimate.wrench_frame
        f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in h)
        return True
    return msg, fill


def contact(served: 'ServedModel') -> Built:
    """Build ~/contact: the contact flag of the sample."""
    msg = Bool()

    def fill(terms: DynamicsTerms, sample: 'Sample') -> Union[bool, str]:
        if sample.tau_ext is None:
            return False
        msg.data = sample.in_contact
        return True
    return msg, fill
