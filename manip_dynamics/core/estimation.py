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

"""What the measured joint torques tell: forward dynamics and the inverse-dynamics residual.

* :func:`forward_dynamics`: qdd = B^-1 (tau - C qd - F_v qd - F_s sign(qd) - g - J^T h_e),
  by Pinocchio's articulated-body algorithm (Featherstone), without forming B^-1.
* :func:`task_space_inertia`: Lambda = (J B^-1 J^T)^-1 of the end effector.
* :func:`external_torques`: the inverse-dynamics residual
  tau_ext = tau_meas - (B qdd + C qd + F_v qd + F_s sign(qd) + g + J^T h_known), which is
  J^T h_e for an unmodelled wrench h_e exerted by the end effector (the seed's sign).

The wrench that explains tau_ext is :func:`manip_dynamics.core.wrench_estimate.estimate_wrench`
(damped least squares, or the directions it cannot see).
"""

from typing import Optional
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray
import pinocchio as pin

from manip_dynamics.core.frames import Frame
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.terms import DynamicsTerms
from manip_dynamics.core.wrench import as_wrench
from manip_dynamics.core.wrench import end_effector_jacobian
from manip_dynamics.core.wrench import to_base_axes

if TYPE_CHECKING:
    from manip_dynamics.core.model import DynamicsModel


def forward_dynamics(model: 'DynamicsModel', q: ArrayLike, qd: Optional[ArrayLike],
                     tau: ArrayLike, h_e: Optional[ArrayLike] = None,
                     wrench_frame: Optional[Frame] = None,
                     friction: Optional[Friction] = None) -> NDArray[np.float64]:
    """Return qdd = B^-1 (tau - C qd - F_v qd - F_s sign(qd) - g - J^T h_e), by ABA.

    Args:
        model: The :class:`~manip_dynamics.core.model.DynamicsModel`.
        q, qd: Joint positions and velocities, in joint order.
        tau: Joint torques applied by the actuators [N·m] (e.g. measured efforts).
        h_e: Wrench the end effector exerts on the environment [N, N·m] (default none).
        wrench_frame: Frame whose axes h_e is given in (default: base).
        friction: A :class:`~manip_dynamics.core.friction.Friction` (default none).

    Returns:
        qdd [rad/s^2 or m/s^2], a fresh array in joint order.
    """
    coords = model.coordinates
    q = coords.vector(q, 'q')
    qd = coords.vector(qd, 'qd')
    net = np.array(coords.vector(tau, 'tau'), dtype=float)
    if friction is not None:
        net -= friction.torques(qd)
    qp = coords.config(q)
    if h_e is not None:
        h = as_wrench(h_e)
        fid = model.wrench_frame_id(wrench_frame)
        J = end_effector_jacobian(model, qp)
        net -= J.T @ to_base_axes(model, h, fid)
    qdd = pin.aba(model.pinocchio_model, model.pinocchio_data, qp, coords.to_model(qd),
                  coords.to_model(net))
    return coords.vec_out(np.asarray(qdd)).copy()


def task_space_inertia(model: 'DynamicsModel', q: ArrayLike,
                       B: Optional[NDArray[np.float64]] = None,
                       J: Optional[NDArray[np.float64]] = None,
                       rcond: float = 1e-6) -> Optional[NDArray[np.float64]]:
    """Return the operational-space inertia Lambda = (J B^-1 J^T)^-1, or None.

    Args:
        model: The :class:`~manip_dynamics.core.model.DynamicsModel`.
        q: Joint positions.
        B: B(q) if already computed (joint order).
        J: The end-effector Jacobian in base axes if already computed.
        rcond: J must have 6 singular values above rcond times the largest;
            otherwise (fewer than 6 joints, or a singularity) None is returned.

    Returns:
        6 x 6 symmetric matrix [kg, kg·m, kg·m^2] in base axes (linear first), or None.
    """
    if J is None:
        J = model.jacobian(q)
    if B is None:
        B = model.inertia(q)
    if J.shape[1] < 6:
        return None
    sigma = np.linalg.svd(J, compute_uv=False)
    if sigma[-1] <= rcond * sigma[0]:
        return None
    X = np.linalg.solve(B, J.T)
    Lambda = np.linalg.inv(J @ X)
    return 0.5 * (Lambda + Lambda.T)


def external_torques(tau_measured: ArrayLike, terms: DynamicsTerms,
                     out: Optional[NDArray[np.float64]] = None) -> NDArray[np.float64]:
    """Return the inverse-dynamics residual tau_ext = tau_meas - tau [N·m].

    tau is the model's torque at the sample, B qdd + C qd + F_v qd + F_s sign(qd) + g
    + J^T h_known, with the KNOWN wrench h_known (``~/external_wrench``) in it: the known
    wrench is part of the model, so only the unknown one, J^T h_e, is left in tau_ext (in
    the seed's sign: +J^T h_e for a wrench h_e the end effector exerts).

    Args:
        tau_measured: Measured joint torques, in joint order.
        terms: The :class:`~manip_dynamics.core.terms.DynamicsTerms` of the same state,
            with tau planned.
        out: Optional float64 array of shape (n,) to write the residual into.
    """
    return np.subtract(tau_measured, terms.tau, out=out)
