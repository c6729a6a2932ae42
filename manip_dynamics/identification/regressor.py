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


"""The joint-torque regressor of a model with friction: tau = Y(q, qd, qdd) pi + tau_known.

The rigid-body part is linear in each moving body's ten inertial parameters
(Pinocchio's ``computeJointTorqueRegressor``): mass m, first moment m c (mx, my, mz),
and the rotational inertia about the body's joint frame origin (Ixx, Ixy, Iyy, Ixz,
Iyz, Izz), all in that joint frame, which is the frame of the joint's child link. Body
j is everything that joint j moves rigidly: its child link and every link fixed to it
or below a locked joint (the Panda's link 8, hand and fingers merge into body 7).

Friction adds two columns per joint, in the node's model (:mod:`manip_dynamics.core.friction`):
viscous F_v,j qd_j and Coulomb F_s,j sgn(qd_j) with sgn = tanh(qd / sign_epsilon), or the
exact sign with sgn(0) = 0 when sign_epsilon is 0.

What the model knows besides the arm's links is subtracted as ``tau_known``: a payload
the configuration sets (welded to the end-effector body, so a payload and body n cannot
be told apart from joint torques: the payload is taken as known) and the configured
armature (reflected rotor inertia, tau = armature qdd).

Columns are ordered body by body in the model's joint order (ten each, see
:data:`LINK_PARAMETERS`), then the n viscous, then the n Coulomb coefficients; rows are
joints in the model's joint order.
"""

from typing import List
from typing import Optional
from typing import Tuple

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray
import pinocchio as pin

from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.core.payload import spatial_inertia
from manip_dynamics.core.payload import validate_payload

#: The ten inertial parameters of one body, in Pinocchio's order.
LINK_PARAMETERS = ('m', 'mx', 'my', 'mz', 'Ixx', 'Ixy', 'Iyy', 'Ixz', 'Iyz', 'Izz')
#: The two friction parameters of one joint.
FRICTION_PARAMETERS = ('fv', 'fc')


def sign_model(qd: NDArray[np.float64], sign_epsilon: float) -> NDArray[np.float64]:
    """Return the node's sgn(qd): tanh(qd / sign_epsilon), or sign(qd) when it is 0."""
    if sign_epsilon > 0.0:
        return np.tanh(np.asarray(qd, dtype=float) / sign_epsilon)
    return np.sign(qd)


class Regressor:
    """Y(q, qd, qdd) and tau_known of a model, in its joint order (see the module doc).

    Args:
        model: The model (its payload and armature are the known part).
        sign_epsilon: The friction sign model's smoothing velocity [rad/s] (0: exact).
        viscous: The nominal F_v per joint [N·m·s/rad] (for :attr:`nominal`).
        coulomb: The nominal F_s per joint [N·m] (for :attr:`nominal`).

    Attributes:
        n: Number of joints.
        size: Number of columns P = 12 n.
        names: Column names, e.g. ``Izz_3`` or ``fc_7`` (joints counted from 1 in
            joint order).
        nominal: The model's parameters pi (the links without the payload, the
            given friction).
        payload: The payload's ten parameters in the end-effector body's frame.
    """

    def __init__(self, model: DynamicsModel, sign_epsilon: float = 0.0,
                 viscous: Optional[ArrayLike] = None,
                 coulomb: Optional[ArrayLike] = None) -> None:
        pm = model.pinocchio_model
        self.model = model
        self.n = model.n
        self.size = 12 * self.n
        self.sign_epsilon = float(sign_epsilon)
        self._pm = pm
        self._data = pm.createData()
        self._coords = model.coordinates
        self._rows = np.asarray(model.coordinates.perm)
        ids = [pm.getJointId(name) for name in model.joint_names]
        self._columns = np.concatenate([np.arange(10 * (i - 1), 10 * i) for i in ids])
        self._ix = np.ix_(self._rows, self._columns)
        names: List[str] = []
        for j in range(self.n):
            names += [f'{p}_{j + 1}' for p in LINK_PARAMETERS]
        for p in FRICTION_PARAMETERS:
            names += [f'{p}_{j + 1}' for j in range(self.n)]
        self.names = tuple(names)
        frame = pm.frames[model.end_effector_frame_id]
        self.payload_body = ids.index(frame.parentJoint)
        payload = spatial_inertia(validate_payload(*model.payload))
        self.payload = np.asarray(frame.placement.act(payload).toDynamicParameters())
        links = np.concatenate([pm.inertias[i].toDynamicParameters() for i in ids])
        links[10 * self.payload_body:10 * self.payload_body + 10] -= self.payload
        zeros = np.zeros(self.n)
        self.nominal = np.concatenate([
            links, zeros if viscous is None else np.asarray(viscous, dtype=float),
            zeros if coulomb is None else np.asarray(coulomb, dtype=float)])
        self.armature = model.armature

    @property
    def joint_names(self) -> Tuple[str, ...]:
        """The joints, in row order."""
        return self.model.joint_names

    def sign(self, qd: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the Coulomb column's sgn(qd) of the node's sign model."""
        return sign_model(qd, self.sign_epsilon)

    def stack(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike,
              sgn: Optional[NDArray[np.float64]] = None,
              out: Optional[NDArray[np.float64]] = None) -> NDArray[np.float64]:
        """Return Y for N states: an N x n x P array.

        Args:
            q, qd, qdd: Joint positions, velocities, accelerations (N x n) [rad, rad/s,
                rad/s^2], joint order.
            sgn: The Coulomb columns' sgn(qd) (N x n); default :meth:`sign` of qd. A
                filtered sign (the same filter as the torques) goes here.
            out: An N x n x P float array to fill.
        """
        q, qd, qdd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, qd, qdd))
        count, n = q.shape
        Y = np.zeros((count, n, self.size)) if out is None else out
        coords = self._coords
        pm, data, ix = self._pm, self._data, self._ix
        for k in range(count):
            qp = coords.config(q[k])
            Yk = pin.computeJointTorqueRegressor(pm, data, qp, coords.to_model(qd[k]),
                                                 coords.to_model(qdd[k]))
            Y[k, :, :10 * n] = Yk[ix]
        rows = np.arange(n)
        Y[:, rows, 10 * n + rows] = qd
        Y[:, rows, 11 * n + rows] = self.sign(qd) if sgn is None else sgn
        return Y

    def known(self, Y: NDArray[np.float64], qdd: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the known torques (N x n) [N·m]: the payload's, and armature times qdd.

        Args:
            Y: :meth:`stack` of the same states.
            qdd: Their accelerations (N x n).
        """
        body = slice(10 * self.payload_body, 10 * self.payload_body + 10)
        return Y[:, :, body] @ self.payload + self.armature * np.atleast_2d(qdd)

    def torques(self, Y: NDArray[np.float64], pi: NDArray[np.float64],
                qdd: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return tau = Y pi + tau_known (N x n) [N·m] for parameters pi (P,)."""
        return Y @ pi + self.known(Y, qdd)
