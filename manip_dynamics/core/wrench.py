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


"""The external-wrench convention: h_e = [f; mu] exerted BY the end-effector.

h_e is the wrench the end-effector exerts on the environment (the seed's
sign: B qdd + C qd + F_v qd + F_s sign(qd) + g = tau - J^T h_e, so the joint
torque needed to hold it is +J^T h_e). Force f [N] first, moment mu [N·m]
second, both acting at the end-effector frame's origin. The caller may give
the components in the axes of any frame of the model; they are rotated to
the base frame's axes (the URDF root link, Sigma_0) before multiplying by
the geometric Jacobian J = [J_P; J_O] in base axes (Pinocchio's
LOCAL_WORLD_ALIGNED frame Jacobian). Rotating never moves the point of
application: only the axes change.
"""

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray
import pinocchio as pin

from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import NonFiniteError

if TYPE_CHECKING:
    from manip_dynamics.core.model import DynamicsModel

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
WRENCH_LABELS = ('force.x', 'force.y', 'force.z', 'torque.x', 'torque.y', 'torque.z')


def as_wrench(h_e: ArrayLike) -> NDArray[np.float64]:
    """Validate a wrench [fx, fy, fz, mx, my, mz] and return it as a float array.

    Raises:
        DimensionError: not 6 values.
        NonFiniteError: a NaN or Inf component.
    """
    h = np.asarray(h_e, dtype=float).reshape(-1)
    if h.size != 6:
        raise DimensionError('h_e (external wrench [f; mu])', h.size, 6)
    if not np.isfinite(h).all():
        bad = int(np.flatnonzero(~np.isfinite(h))[0])
        raise NonFiniteError('h_e (external wrench)', bad, WRENCH_LABELS)
    return h


def rotate_to_base(h: NDArray[np.float64], R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Express a wrench given in frame F's axes in base axes, R being F's orientation.

    Args:
        h: Wrench [f; mu] in F's axes.
        R: 3x3 rotation of F with respect to the base frame (base <- F).

    Returns:
        [R f; R mu], a new array.
    """
    out = np.empty(6)
    out[:3] = R @ h[:3]
    out[3:] = R @ h[3:]
    return out


def rotate_from_base(h: NDArray[np.float64], R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Express a wrench given in base axes in frame F's axes, R being F's orientation.

    The inverse of :func:`rotate_to_base`: [R^T f; R^T mu], a new array.
    """
    return rotate_to_base(h, R.T)


def end_effector_jacobian(model: 'DynamicsModel', qp: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the end-effector Jacobian [J_P; J_O] in base axes, columns in joint order.

    This is the one place the wrench's Jacobian is built. It also leaves the joint
    placements of Pinocchio's data current for :func:`to_base_axes` at the same state.

    Args:
        model: The :class:`~manip_dynamics.core.model.DynamicsModel`.
        qp: Pinocchio's configuration vector (``model.coordinates.config(q)``).

    Returns:
        A 6 x n array (a fresh one).
    """
    pm, data = model.pinocchio_model, model.pinocchio_data
    pin.computeJointJacobians(pm, data, qp)
    J = pin.getFrameJacobian(pm, data, model.end_effector_frame_id, LWA)
    return model.coordinates.cols_out(J)


def to_base_axes(model: 'DynamicsModel', h: NDArray[np.float64],
                 fid: int) -> NDArray[np.float64]:
    """Express a wrench given in frame ``fid``'s axes in base axes, at the current state.

    Call after :func:`end_effector_jacobian` at the same state (it computes the joint
    placements this reads). Frames fixed to the base with the base's orientation need
    no rotation and cost nothing.

    Args:
        model: The :class:`~manip_dynamics.core.model.DynamicsModel`.
        h: Wrench [f; mu] in frame ``fid``'s axes.
        fid: Pinocchio frame id (``model.wrench_frame_id(frame)``).
    """
    if fid in model.base_aligned_frames:
        return h
    pm, data = model.pinocchio_model, model.pinocchio_data
    pin.updateFramePlacement(pm, data, fid)
    return rotate_to_base(h, data.oMf[fid].rotation)
