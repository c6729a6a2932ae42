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
"""

import numpy as np
import pinocchio as pin

from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import InvalidParameterError

#: Relative slack allowed on the triangle inequalities of the principal moments.
TRIANGLE_TOLERANCE = 1e-9


def inertia_matrix(values):
    """Return the symmetric 3x3 tensor of (ixx, ixy, ixz, iyy, iyz, izz)."""
    ixx, ixy, ixz, iyy, iyz, izz = values
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def payload_inertia(mass, com, inertia):
    """Validate a payload and return it as a Pinocchio spatial inertia.

    Args:
        mass: Payload mass [kg], >= 0.
        com: Centre of mass in the end-effector frame [m], 3 values.
        inertia: (ixx, ixy, ixz, iyy, iyz, izz) about the CoM [kg·m^2].

    Returns:
        pinocchio.Inertia of the payload, in the end-effector frame.

    Raises:
        InvalidParameterError: a negative/NaN mass, an inertia that is not
            positive definite or violates the triangle inequalities, or an
            inertia without mass.
        DimensionError: com not 3 values or inertia not 6.
    """
    try:
        m = float(mass)
    except (TypeError, ValueError):
        m = float('nan')
    if not np.isfinite(m) or m < 0.0:
        raise InvalidParameterError('payload.mass', mass, 'must be finite and >= 0 [kg]')
    c = np.array(com, dtype=float).reshape(-1)
    if c.size != 3:
        raise DimensionError('payload.com ([x, y, z] in the end-effector frame)', c.size, 3)
    if not np.isfinite(c).all():
        raise InvalidParameterError('payload.com', list(com), 'must be finite [m]')
    values = np.array(inertia, dtype=float).reshape(-1)
    if values.size != 6:
        raise DimensionError('payload.inertia (ixx, ixy, ixz, iyy, iyz, izz)', values.size, 6)
    if not np.isfinite(values).all():
        raise InvalidParameterError('payload.inertia', list(inertia), 'must be finite')
    tensor = inertia_matrix(values)
    if m == 0.0:
        if np.any(values):
            raise InvalidParameterError('payload.inertia', list(inertia),
                                        'must be zero when payload.mass is 0')
        return pin.Inertia.Zero()
    moments = np.linalg.eigvalsh(tensor)
    if moments[0] <= 0.0:
        raise InvalidParameterError(
            'payload.inertia', list(inertia),
            f'must be positive definite (principal moments {moments.tolist()})')
    a, b, c3 = moments
    slack = TRIANGLE_TOLERANCE * moments.sum()
    if a + b < c3 - slack:
        raise InvalidParameterError(
            'payload.inertia', list(inertia),
            'principal moments must satisfy the triangle inequalities '
            f'(I1 + I2 >= I3; got {moments.tolist()})')
    return pin.Inertia(m, c, tensor)


def merged_inertia(body_inertia, frame_placement, payload):
    """Return a body's inertia with a payload attached at a frame of that body.

    Args:
        body_inertia: The body's pinocchio.Inertia in its joint frame.
        frame_placement: Placement (pin.SE3) of the end-effector frame in the joint frame.
        payload: The payload's pinocchio.Inertia in the end-effector frame.
    """
    return body_inertia + frame_placement.act(payload)
