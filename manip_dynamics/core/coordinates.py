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

"""The chosen joint coordinates of a model, and their conversion to Pinocchio's order.

The caller names the joints that are the generalized coordinates, in the order every
vector and matrix uses (rows and columns of B and C, entries of g and tau). Pinocchio
orders its v (and q) by the joints' place in the kinematic tree, and stores a
continuous joint's angle as a (cos, sin) pair in q. :class:`JointCoordinates` converts
between the two without a Python loop over joints, and checks the caller's vectors
(length, finiteness) on the way in.
"""

import math
from typing import Optional
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray
import pinocchio as pin

from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import NonFiniteError


def is_coordinate_joint(joint: pin.JointModel) -> bool:
    """Say whether a Pinocchio joint model is usable as one generalized coordinate."""
    if joint.nv != 1:
        return False
    return joint.nq == 1 or is_continuous(joint)


def is_continuous(joint: pin.JointModel) -> bool:
    """Say whether a joint is an unbounded revolute joint (nq = 2: cos, sin)."""
    return joint.nq == 2 and joint.nv == 1


def coordinate_map(model: pin.Model, joints: Sequence[str]) -> dict[str, NDArray[np.intp]]:
    """Index arrays that turn per-joint scalars into Pinocchio's q and v.

    Returns:
        dict with ``v_index`` (model v index of each joint, in ``joints``
        order), ``q_scalar`` / ``q_scalar_src`` (q slots filled directly and
        the joint each comes from) and ``q_cos``, ``q_sin``, ``q_angle_src``
        for continuous joints.
    """
    v_index = np.empty(len(joints), dtype=np.intp)
    q_scalar: list[int] = []
    q_scalar_src: list[int] = []
    q_cos: list[int] = []
    q_sin: list[int] = []
    q_angle_src: list[int] = []
    for i, name in enumerate(joints):
        joint = model.joints[model.getJointId(name)]
        v_index[i] = joint.idx_v
        if is_continuous(joint):
            q_cos.append(joint.idx_q)
            q_sin.append(joint.idx_q + 1)
            q_angle_src.append(i)
        else:
            q_scalar.append(joint.idx_q)
            q_scalar_src.append(i)
    as_index = np.asarray
    return {
        'v_index': v_index,
        'q_scalar': as_index(q_scalar, dtype=np.intp),
        'q_scalar_src': as_index(q_scalar_src, dtype=np.intp),
        'q_cos': as_index(q_cos, dtype=np.intp),
        'q_sin': as_index(q_sin, dtype=np.intp),
        'q_angle_src': as_index(q_angle_src, dtype=np.intp),
    }


def position_limits(model: pin.Model,
                    joints: Sequence[str]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return (lower, upper) position limits [rad or m] of ``joints`` (+-inf if none).

    Args:
        model: A Pinocchio model.
        joints: Joint names, in the order of the result.
    """
    lower = np.empty(len(joints))
    upper = np.empty(len(joints))
    for i, name in enumerate(joints):
        joint = model.joints[model.getJointId(name)]
        if is_continuous(joint):
            lower[i], upper[i] = -np.inf, np.inf
        else:
            lower[i] = model.lowerPositionLimit[joint.idx_q]
            upper[i] = model.upperPositionLimit[joint.idx_q]
    return lower, upper


class JointCoordinates:
    """Joint order <-> Pinocchio order for one reduced model.

    Args:
        model: The reduced Pinocchio model.
        joints: The coordinate joint names, in the caller's order.

    Attributes:
        n: Number of coordinates.
        joints: The joint names (a tuple), in the caller's order.
        perm: Pinocchio v index of each joint, in the caller's order.
        identity: True when the caller's order is Pinocchio's (no permutation needed).
    """

    def __init__(self, model: pin.Model, joints: Sequence[str]) -> None:
        self.joints = tuple(joints)
        self.n = len(self.joints)
        cmap = coordinate_map(model, self.joints)
        self.perm = cmap['v_index']
        self.identity = bool(np.array_equal(self.perm, np.arange(self.n)))
        self._cmap = cmap
        self._simple_q = self.identity and model.nq == self.n
        self._q_pin = pin.neutral(model)
        self._ix = np.ix_(self.perm, self.perm)
        self.zeros = np.zeros(self.n)
        self.zeros.flags.writeable = False
        self._shape = (self.n,)
        # One dot product with ones tells "all finite" for the common case
        # (a NaN or Inf, or an overflowing sum, sends it to the exact check).
        self._ones = np.ones(self.n)
        self._ones.flags.writeable = False

    def vector(self, x: Optional[ArrayLike], what: str) -> NDArray[np.float64]:
        """Return a checked per-joint vector as a float array (None stands for zeros).

        Raises:
            DimensionError: not n values.
            NonFiniteError: a NaN or Inf entry (named by its joint).
        """
        if x is None:
            return self.zeros
        x = np.asarray(x, dtype=float)
        if x.shape != self._shape:
            raise DimensionError(f'{what} ({", ".join(self.joints)})',
                                 x.size if x.ndim == 1 else x.shape, self.n)
        if not math.isfinite(x.dot(self._ones)) and not np.isfinite(x).all():
            raise NonFiniteError(what, int(np.flatnonzero(~np.isfinite(x))[0]), self.joints)
        return x

    def config(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return Pinocchio's configuration (size nq) for checked joint positions q.

        The array may be a buffer reused by the next call: copy it to keep it.
        """
        if self._simple_q:
            return q
        c = self._cmap
        qp = self._q_pin
        qp[c['q_scalar']] = q[c['q_scalar_src']]
        if c['q_angle_src'].size:
            angle = q[c['q_angle_src']]
            qp[c['q_cos']] = np.cos(angle)
            qp[c['q_sin']] = np.sin(angle)
        return qp

    def to_model(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return a per-joint vector in Pinocchio's v order."""
        if self.identity:
            return x
        out = np.empty(self.n)
        out[self.perm] = x
        return out

    def vec_out(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return a Pinocchio-ordered vector in the caller's joint order."""
        return x if self.identity else x[self.perm]

    def mat_out(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return a Pinocchio-ordered n x n matrix in the caller's joint order."""
        return X if self.identity else X[self._ix]

    def cols_out(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return a matrix whose columns follow Pinocchio's v order with the caller's columns."""
        if X.ndim == 1:  # eigenpy hands a k x 1 matrix (one joint) back as a vector
            X = X.reshape(-1, 1)
        return X if self.identity else X[:, self.perm]
