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

"""A payload held by the end effector: validated, and merged into the model's inertia.

The payload is a rigid body of mass m [kg] whose centre of mass ``com`` [m] is
given in the end-effector frame and whose inertia tensor about that centre
of mass is ``inertia`` = (ixx, ixy, ixz, iyy, iyz, izz) [kg·m^2] in the
end-effector frame's axes (URDF's <inertia> convention). Attaching it adds
its spatial inertia to the body that carries the end-effector frame, exactly
as a URDF link welded to the end effector would be merged.

What counts as a payload is judged by the values together, so that a user
may set them one at a time in any order:

* mass == 0: no payload, whatever ``com`` and ``inertia`` hold (they are not
  checked for physics, only for shape and finiteness, and are not attached).
* mass > 0: a physical rigid body. Its inertia about the CoM must be
  symmetric positive semi-definite with principal moments I1 <= I2 <= I3
  satisfying the triangle inequality I1 + I2 >= I3, each within a slack of
  :data:`MOMENT_TOLERANCE` times the trace. These are exactly the inertias
  of a non-negative mass distribution, degenerate ones included: all zeros
  is a point mass (what most users know of a grasped object), one zero
  moment with the other two equal is a thin rod. A negative moment, or
  one moment larger than the sum of the other two, is refused.
"""

from typing import NamedTuple
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray
import pinocchio as pin

from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.values import finite_vector
from manip_dynamics.core.values import FloatSequence
from manip_dynamics.core.values import number

if TYPE_CHECKING:
    from manip_dynamics.core.model import DynamicsModel

#: Slack on the principal-moment checks (>= 0 and triangle), relative to the trace.
#: Rounding in eigvalsh is ~1e-16 of the trace; 1e-9 accepts values typed with a few
#: digits that sit exactly on a limit (a thin rod) and still refuses any real violation.
MOMENT_TOLERANCE = 1e-9

ZERO_COM = (0.0, 0.0, 0.0)
ZERO_INERTIA = (0.0,) * 6


class Payload(NamedTuple):
    """A validated payload (a tuple, so ``mass, com, inertia = payload`` works).

    Attributes:
        mass: Mass [kg], >= 0; 0 means no payload.
        com: Centre of mass in the end-effector frame [m].
        inertia: (ixx, ixy, ixz, iyy, iyz, izz) about the CoM, end-effector axes [kg·m^2].
    """

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]


NO_PAYLOAD = Payload(0.0, ZERO_COM, ZERO_INERTIA)

#: (mass [kg], com [m], inertia [kg·m^2]) not yet validated: a :class:`Payload` or any
#: tuple of the same three.
PayloadValues = tuple[float, ArrayLike, ArrayLike]


def inertia_matrix(values: FloatSequence) -> NDArray[np.float64]:
    """Return the symmetric 3x3 tensor of (ixx, ixy, ixz, iyy, iyz, izz)."""
    ixx, ixy, ixz, iyy, iyz, izz = values
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _mass(mass: float) -> float:
    return number('payload.mass', mass, 'must be finite and >= 0 [kg]', lambda x: x >= 0.0)


def _vector(name: str, value: ArrayLike, size: int, what: str,
            unit: str) -> NDArray[np.float64]:
    return finite_vector(name, value, size, unit, what)


def check_physical_inertia(values: FloatSequence) -> NDArray[np.float64]:
    """Check that an inertia about the CoM is a physical one (module doc) and return it.

    Args:
        values: (ixx, ixy, ixz, iyy, iyz, izz) [kg·m^2], finite.

    Returns:
        The 3x3 tensor.

    Raises:
        InvalidParameterError: a negative principal moment, or the triangle
            inequality violated (both beyond :data:`MOMENT_TOLERANCE`).
    """
    tensor = inertia_matrix(values)
    shown = [float(v) for v in values]
    moments = np.linalg.eigvalsh(tensor)
    slack = MOMENT_TOLERANCE * float(np.abs(moments).sum())
    if moments[0] < -slack:
        raise InvalidParameterError(
            'payload.inertia', shown,
            'must be positive semi-definite, i.e. principal moments >= 0 (zeros for a '
            f'point mass); principal moments {moments.tolist()}')
    if moments[0] + moments[1] < moments[2] - slack:
        raise InvalidParameterError(
            'payload.inertia', shown,
            'principal moments must satisfy the triangle inequalities '
            f'(I1 + I2 >= I3; got {moments.tolist()})')
    return tensor


def validate_payload(mass: float, com: ArrayLike = ZERO_COM,
                     inertia: ArrayLike = ZERO_INERTIA) -> Payload:
    """Validate payload values together and return the payload they describe.

    Args:
        mass: Payload mass [kg], >= 0; 0 = no payload.
        com: Centre of mass in the end-effector frame [m], 3 values.
        inertia: (ixx, ixy, ixz, iyy, iyz, izz) about the CoM [kg·m^2], 6 values.

    Returns:
        The :class:`Payload` in use: :data:`NO_PAYLOAD` when the mass is 0
        (``com`` and ``inertia`` are then only checked for shape and finiteness).

    Raises:
        InvalidParameterError: a negative/NaN mass, a non-finite com or inertia,
            or with mass > 0 a non-physical inertia (see the module doc).
        DimensionError: com not 3 values or inertia not 6.
    """
    m = _mass(mass)
    c = _vector('payload.com', com, 3, '[x, y, z] in the end-effector frame', '[m]')
    values = _vector('payload.inertia', inertia, 6, 'ixx, ixy, ixz, iyy, iyz, izz',
                     '[kg·m^2]')
    if m == 0.0:
        return NO_PAYLOAD
    check_physical_inertia(values)
    x, y, z = (float(v) for v in c)
    ixx, ixy, ixz, iyy, iyz, izz = (float(v) for v in values)
    return Payload(m, (x, y, z), (ixx, ixy, ixz, iyy, iyz, izz))


def payload_inertia(mass: float, com: ArrayLike = ZERO_COM,
                    inertia: ArrayLike = ZERO_INERTIA) -> pin.Inertia:
    """Validate a payload (:func:`validate_payload`) and return its spatial inertia.

    Returns:
        pinocchio.Inertia of the payload in the end-effector frame; the zero
        inertia when the mass is 0.

    Raises:
        DynamicsError: as :func:`validate_payload`.
    """
    return spatial_inertia(validate_payload(mass, com, inertia))


def spatial_inertia(payload: Payload) -> pin.Inertia:
    """Return a validated payload's pinocchio.Inertia in the end-effector frame."""
    if payload.mass == 0.0:
        return pin.Inertia.Zero()
    return pin.Inertia(payload.mass, np.array(payload.com), inertia_matrix(payload.inertia))


def merged_inertia(body_inertia: pin.Inertia, frame_placement: pin.SE3,
                   payload: pin.Inertia) -> pin.Inertia:
    """Return a body's inertia with a payload attached at a frame of that body.

    Args:
        body_inertia: The body's pinocchio.Inertia in its joint frame.
        frame_placement: Placement (pin.SE3) of the end-effector frame in the joint frame.
        payload: The payload's pinocchio.Inertia in the end-effector frame.
    """
    return body_inertia + frame_placement.act(payload)


class PayloadMount:
    """The body of a Pinocchio model that carries the end-effector frame, and its payload.

    Attaching a payload writes the body's own inertia plus the payload's (moved from the
    end-effector frame to the body's joint frame) into the model: every term then is
    that of the URDF with the payload welded to the end-effector link.

    Args:
        model: The Pinocchio model (its inertias are changed in place).
        frame_id: The end-effector frame's id.
    """

    def __init__(self, model: pin.Model, frame_id: int) -> None:
        frame = model.frames[frame_id]
        self._model = model
        self._joint = frame.parentJoint
        self._placement = frame.placement
        self._body = model.inertias[frame.parentJoint].copy()
        self.payload = NO_PAYLOAD

    def attach(self, mass: float, com: ArrayLike = ZERO_COM,
               inertia: ArrayLike = ZERO_INERTIA) -> Payload:
        """Validate and attach a payload (mass 0: none), replacing any previous one.

        Raises:
            DynamicsError: a non-physical payload (the model is then unchanged).
        """
        payload = validate_payload(mass, com, inertia)
        self._model.inertias[self._joint] = merged_inertia(self._body, self._placement,
                                                           spatial_inertia(payload))
        self.payload = payload
        return payload


def combine_point_masses(m0: float, c0: ArrayLike, m1: float,
                         c1: ArrayLike) -> tuple[float, NDArray[np.float64]]:
    """Return (m, c) of two masses carried together: m = m0 + m1, c = (m0 c0 + m1 c1) / m.

    m1 may be negative (a correction that removes mass). When m <= 0 the CoM
    is undefined and returned as zeros.

    Args:
        m0, c0: First mass [kg] and its CoM [m].
        m1, c1: Second mass [kg] and its CoM [m], same axes.
    """
    m = float(m0) + float(m1)
    if m <= 0.0:
        return m, np.zeros(3)
    return m, (float(m0) * np.asarray(c0, float) + float(m1) * np.asarray(c1, float)) / m


def skew(v: FloatSequence) -> NDArray[np.float64]:
    """Return S(v), the matrix with S(v) w = v x w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def payload_regressor(model: 'DynamicsModel', q: ArrayLike) -> NDArray[np.float64]:
    """Return Y(q) (n x 4): the gravity torques of a payload are Y(q) [m, m c] [N·m].

    Y = [-J_P^T g0, J_O^T S(g0) R_ee], with J_P, J_O the linear and angular rows of
    the end-effector Jacobian in base axes and R_ee its orientation: the gradient
    of the payload's potential -m g0^T (p_ee + R_ee c), derived in
    :mod:`manip_dynamics.core.payload_estimation`. Added to g(q) in the package's
    sign (the joints must supply it), like a payload set with ``set_payload``.

    Args:
        model: A DynamicsModel (its gravity and end-effector frame are used).
        q: Joint positions [rad or m].
    """
    J = model.jacobian(q)
    R, _ = model.frame_placement(q, model.end_effector_frame)
    g0 = model.gravity
    return np.hstack([-(J[:3].T @ g0)[:, None], J[3:].T @ skew(g0) @ R])


def _double(x: float, decimals: int) -> str:
    """Format x as a YAML double (always with a '.', never '-0.0')."""
    text = f'{round(float(x), decimals) + 0.0:.{decimals}f}'.rstrip('0')
    return text + '0' if text.endswith('.') else text


def _significant(x: float, digits: int = 6) -> str:
    """Format x as a YAML double with ``digits`` significant digits ('4.0e-07', '0.012')."""
    text = f'{float(x) + 0.0:.{digits}g}'
    mantissa, _, exponent = text.partition('e')
    if '.' not in mantissa:
        mantissa += '.0'
    return mantissa + ('e' + exponent if exponent else '')


def _fields(payload: PayloadValues, decimals: int) -> tuple[str, str, str]:
    mass, com, inertia = validate_payload(*payload)
    return (_double(mass, decimals), '[' + ', '.join(_double(c, decimals) for c in com) + ']',
            '[' + ', '.join(_significant(i) for i in inertia) + ']')


def _node(node_name: str) -> str:
    name = str(node_name).strip()
    return name if name.startswith('/') else '/' + name


def param_set_snippet(node_name: str, payload: PayloadValues, decimals: int = 4) -> str:
    """Return the ``ros2 param set`` commands that configure a payload, one per line.

    The order inertia, com, mass is accepted from any current payload: with a
    mass > 0 a zero inertia is a valid point mass, and with mass 0 com and
    inertia are kept for later; the mass comes last. Numbers are always
    written with a decimal point, as ROS double parameters need.

    Args:
        node_name: The node's name, with or without namespace ('dynamics_node').
        payload: (mass [kg], com [m], inertia [kg·m^2]), validated.
        decimals: Decimals of mass [kg] and com [m]; inertia gets 6 significant digits.
    """
    mass, com, inertia = _fields(payload, decimals)
    node = _node(node_name)
    return (f"ros2 param set {node} payload.inertia '{inertia}'\n"
            f"ros2 param set {node} payload.com '{com}'\n"
            f'ros2 param set {node} payload.mass {mass}')


def yaml_snippet(node_name: str, payload: PayloadValues, decimals: int = 4) -> str:
    """Return a ``--params-file`` YAML block that configures a payload.

    Args:
        node_name: The node's name, with or without namespace.
        payload: (mass [kg], com [m], inertia [kg·m^2]), validated.
        decimals: As for :func:`param_set_snippet`.
    """
    mass, com, inertia = _fields(payload, decimals)
    return (f'{_node(node_name)}:\n  ros__parameters:\n'
            f'    payload: {{mass: {mass}, com: {com}, inertia: {inertia}}}\n')
