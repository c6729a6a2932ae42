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

"""Joint effort limits, how loaded each joint is, and the payload the arm can still hold.

The limits are the URDF's ``<limit effort="...">`` [N·m or N] as Pinocchio reads
them (``model.effortLimit``, indexed by the velocity index, kept by reduced
models). What a URDF says and what :func:`effort_limits` returns:

* revolute / prismatic: urdfdom requires ``<limit effort=...>``; its value.
* continuous without ``<limit>``: Pinocchio gives +inf; returned as +inf
  (no limit). With ``<limit effort=...>``: its value.
* ``effort="0"`` (what CAD exporters write for "unspecified"): +inf. A joint
  that can hold nothing would make every diagnostic a warning and the
  capacity always 0, so a non-positive limit is read as "no limit given".

The payload capacity is static: at pose q a point mass m at the
end-effector frame's origin needs the joint torques g(q) + m a(q), with
a(q) = -J_P(q)^T g0 the gravity torque per kilogram (J_P the linear rows of
the end-effector Jacobian in base axes, g0 the model's gravity). g(q)
includes everything the model carries (links, configured payload).
"""

from typing import Optional
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray

from manip_dynamics.core.errors import DimensionError
from manip_dynamics.core.errors import NonFiniteError

if TYPE_CHECKING:
    from manip_dynamics.core.model import DynamicsModel

#: |a_i| below this [N·m/kg] means a point mass at the end effector does not load joint i.
UNLOADED = 1e-9


def effort_limits(model: 'DynamicsModel') -> NDArray[np.float64]:
    """Return the effort limits of a DynamicsModel's joints, in its joint order.

    Args:
        model: A :class:`~manip_dynamics.core.model.DynamicsModel`.

    Returns:
        Limits [N·m for revolute, N for prismatic], +inf where the URDF gives
        none (see the module doc), one per entry of ``model.joint_names``.
    """
    pm = model.pinocchio_model
    limits = np.empty(model.n)
    for i, name in enumerate(model.joint_names):
        limit = float(pm.effortLimit[pm.joints[pm.getJointId(name)].idx_v])
        limits[i] = limit if limit > 0.0 else np.inf
    return limits


def _as_limits(limits: ArrayLike, n: int) -> NDArray[np.float64]:
    limits = np.asarray(limits, dtype=float).reshape(-1)
    if limits.size != n:
        raise DimensionError('effort limits', limits.size, n)
    if np.isnan(limits).any():
        raise NonFiniteError('effort limits', int(np.flatnonzero(np.isnan(limits))[0]))
    return limits


def limit_ratio(tau: ArrayLike, limits: ArrayLike) -> NDArray[np.float64]:
    """Return |tau| / limit per joint: 1 is at the limit; 0 where the limit is +inf.

    Args:
        tau: Joint torques [N·m or N].
        limits: Effort limits, same length (from :func:`effort_limits`).
    """
    tau = np.asarray(tau, dtype=float).reshape(-1)
    limits = _as_limits(limits, tau.size)
    ratio = np.zeros(tau.size)
    finite = np.isfinite(limits)
    ratio[finite] = np.abs(tau[finite]) / limits[finite]
    return ratio


def torques_per_kilogram(model: 'DynamicsModel', q: ArrayLike) -> NDArray[np.float64]:
    """Return a(q) = -J_P(q)^T g0: joint torques per kg of a point mass at the EE origin.

    Args:
        model: A DynamicsModel (its gravity and end-effector frame are used).
        q: Joint positions [rad or m].

    Returns:
        [N·m/kg] per joint, in the package's sign (added to g(q) it is the
        torque the joints must produce to hold the mass still).
    """
    return _per_kilogram(model.jacobian(q), model.gravity)


def _per_kilogram(J: ArrayLike, g0: ArrayLike) -> NDArray[np.float64]:
    return -np.asarray(J)[:3].T @ np.asarray(g0, dtype=float)


def capacity_per_joint(model: 'DynamicsModel', q: ArrayLike,
                       limits: Optional[ArrayLike] = None) -> NDArray[np.float64]:
    """Return, per joint, the largest extra point mass at the EE origin it can hold at q.

    Joint i holds m >= 0 while |g_i(q) + m a_i(q)| <= L_i. The entry is 0 if
    |g_i| already exceeds L_i, and +inf if the limit is +inf or the mass
    does not load the joint (|a_i| < :data:`UNLOADED`, e.g. an axis parallel
    to gravity).

    Args:
        model: A DynamicsModel.
        q: Joint positions [rad or m].
        limits: Effort limits (default: :func:`effort_limits` of the model).

    Returns:
        Masses [kg], one per joint.
    """
    limits = effort_limits(model) if limits is None else limits
    return capacity_from_terms(model.gravity_torques(q), model.jacobian(q), model.gravity,
                               limits)


def capacity_from_terms(g: ArrayLike, J: ArrayLike, g0: ArrayLike,
                        limits: ArrayLike) -> NDArray[np.float64]:
    """Return :func:`capacity_per_joint` from terms already computed at the pose.

    For a caller that has g(q) and the end-effector Jacobian at hand (the node's
    planned terms), so that neither is computed twice.

    Args:
        g: Gravity torques g(q) of the model with its payload [N·m or N].
        J: End-effector Jacobian [J_P; J_O] in base axes (6 x n).
        g0: Gravity acceleration in the base frame [m/s^2].
        limits: Effort limits, one per joint (+inf: none).

    Returns:
        Masses [kg], one per joint (0: already over; +inf: not limited or not loaded).
    """
    g = np.asarray(g, dtype=float).reshape(-1)
    a = _per_kilogram(J, g0)
    if a.size != g.size:
        raise DimensionError('Jacobian columns', a.size, g.size)
    limits = _as_limits(limits, g.size)
    # Moving along a from g, joint i first meets +L_i if a_i > 0, -L_i if a_i < 0; only
    # loaded joints with a finite limit bound the mass (the others stay +inf).
    abs_a = np.abs(a)
    room = limits - np.where(a > 0.0, g, -g)
    capacity = np.divide(room, abs_a, out=np.full(g.size, np.inf),
                         where=(abs_a >= UNLOADED) & np.isfinite(limits))
    capacity[np.abs(g) > limits] = 0.0
    return np.maximum(capacity, 0.0, out=capacity)


def payload_capacity(model: 'DynamicsModel', q: ArrayLike,
                     limits: Optional[ArrayLike] = None) -> float:
    """Return the largest extra point mass [kg] at the EE origin the joints hold at q.

    The minimum over joints of :func:`capacity_per_joint` (its argmin is the
    joint that reaches its limit first): 0 when a joint is already over its
    limit at q, +inf when no limited joint is loaded by the mass. Static: the
    pose held still, with the model's gravity and current payload.

    Args:
        model: A DynamicsModel.
        q: Joint positions [rad or m].
        limits: Effort limits (default: :func:`effort_limits` of the model).
    """
    return float(np.min(capacity_per_joint(model, q, limits)))
