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

"""The efforts along a trajectory, split by how each part scales with a uniform stretch.

    tau = B(q) qdd + C(q, qd) qd + F_v qd + F_s sign(qd) + g(q)

Stretched by k (t k, qd / k, qdd / k^2), the inertial and velocity-quadratic parts
B qdd + C qd scale with 1/k^2, the viscous part F_v qd with 1/k, the static part g(q)
(the payload included) not at all, and F_s sign(qd / k) = F_s sign(qd) for the exact sign
(for the smoothed sign tanh(qd / (k eps)) it changes with k).
:class:`EffortSplit` keeps the parts, so efforts at any stretch cost no further dynamics.

:class:`PathDynamics` evaluates them for all points in batches: Pinocchio's
``rneaInParallel`` on two copies of the model taken when it is built (one with the
model's gravity for g(q), one without for B qdd + C qd; armature and payload as the
model had them). It owns those copies and their workspaces, so it may run in another
thread than the model's while the model keeps serving; one PathDynamics serves one thread.
"""

import dataclasses
from typing import Callable
from typing import Optional

import numpy as np
from numpy.typing import NDArray
import pinocchio as pin

from manip_dynamics.core.coordinates import coordinate_map
from manip_dynamics.core.friction import Friction
from manip_dynamics.core.limits import effort_limits
from manip_dynamics.core.model import DynamicsModel
from manip_dynamics.core.trajectory.points import Trajectory

#: Points per batched dynamics call: short enough that a caller's ``between_chunks``
#: runs every millisecond or two, long enough that the per-call cost is negligible.
CHUNK_POINTS = 256


def velocity_limits(model: DynamicsModel) -> NDArray[np.float64]:
    """Return the URDF velocity limits of a model's joints [rad/s or m/s], in its order.

    A joint whose URDF gives no positive finite limit has none (+inf).
    """
    pm = model.pinocchio_model
    limits = np.empty(model.n)
    for i, name in enumerate(model.joint_names):
        limit = float(pm.velocityLimit[pm.joints[pm.getJointId(name)].idx_v])
        limits[i] = limit if 0.0 < limit < np.inf else np.inf
    return limits


@dataclasses.dataclass(frozen=True)
class EffortSplit:
    """The parts of tau along a trajectory, shape (N, n) each, in its joint order.

    Attributes:
        gravity: g(q), the payload included [N·m or N].
        inertial: B(q) qdd + C(q, qd) qd [N·m or N].
        qd: The velocities the friction acts on [rad/s or m/s].
        friction: The friction model.
    """

    gravity: NDArray[np.float64]
    inertial: NDArray[np.float64]
    qd: NDArray[np.float64]
    friction: Friction

    def friction_torques(self, k: float = 1.0) -> NDArray[np.float64]:
        """Return F_v qd / k + F_s sign(qd / k) at stretch k [N·m or N]."""
        if not self.friction.active:
            return np.zeros_like(self.qd)
        return self.friction.torques(self.qd if k == 1.0 else self.qd / k)

    def efforts(self, k: float = 1.0) -> NDArray[np.float64]:
        """Return tau at every point of the trajectory stretched by k [N·m or N].

        Args:
            k: The stretch (1: the trajectory as given).
        """
        inertial = self.inertial if k == 1.0 else self.inertial / (k * k)
        return inertial + self.friction_torques(k) + self.gravity


class PathDynamics:
    """Batched inverse dynamics along trajectories for one model as it is now.

    Args:
        model: The model; its Pinocchio model (gravity, armature, payload) is copied.
        friction: The friction model (default: none).

    Attributes:
        joints: The joint order of every array.
        friction: The friction model.
        effort_limits: URDF effort limits (+inf: none) [N·m or N].
        velocity_limits: URDF velocity limits (+inf: none) [rad/s or m/s].
    """

    def __init__(self, model: DynamicsModel, friction: Optional[Friction] = None):
        pm = model.pinocchio_model
        self.joints = tuple(model.joint_names)
        self.n = model.n
        self.friction = friction if friction is not None else Friction.zero(self.n)
        if self.friction.n != self.n:
            raise ValueError(f'friction has {self.friction.n} joints, the model {self.n}')
        self.effort_limits = effort_limits(model)
        self.velocity_limits = velocity_limits(model)
        self._with_gravity = pin.ModelPool(pm, 1)
        free = pin.Model(pm)
        free.gravity = pin.Motion.Zero()
        self._without_gravity = pin.ModelPool(free, 1)
        cmap = coordinate_map(pm, self.joints)
        self._perm = cmap['v_index']
        self._cmap = cmap
        self._neutral = pin.neutral(pm)
        self._nq = pm.nq
        self._nv = pm.nv

    def split(self, trajectory: Trajectory,
              between_chunks: Optional[Callable[[], None]] = None) -> EffortSplit:
        """Return the parts of tau at every point of ``trajectory`` (in its joint order).

        Args:
            trajectory: In this object's joint order.
            between_chunks: Called after each batch of :data:`CHUNK_POINTS` points (e.g.
                to let another thread run).
        """
        q, qd, qdd = trajectory.q, trajectory.qd, trajectory.qdd
        zeros = np.zeros_like(qd)
        gravity = self.evaluate(q, zeros, zeros, True, between_chunks)
        inertial = self.evaluate(q, qd, qdd, False, between_chunks)
        return EffortSplit(gravity, inertial, np.array(qd), self.friction)

    def evaluate(self, q: NDArray[np.float64], qd: NDArray[np.float64],
                 qdd: NDArray[np.float64], gravity: bool = True,
                 between_chunks: Optional[Callable[[], None]] = None) -> NDArray[np.float64]:
        """Return rnea(q, qd, qdd) = B qdd + C qd (+ g) per row, in joint order.

        Args:
            q, qd, qdd: (N, n) arrays in this object's joint order.
            gravity: Include g(q) (False: the model without gravity).
            between_chunks: As for :meth:`split`.
        """
        q = np.asarray(q, dtype=float)
        count = q.shape[0]
        config = self.configurations(q)
        v = self._to_model(qd)
        a = self._to_model(qdd)
        out = np.empty((count, self._nv))
        pool = self._with_gravity if gravity else self._without_gravity
        for start in range(0, count, CHUNK_POINTS):
            part = slice(start, min(start + CHUNK_POINTS, count))
            # (N, k) C arrays seen transposed are the (k, N) column-major batches
            # rneaInParallel reads and writes, without copies.
            pin.rneaInParallel(1, pool, config[part].T, v[part].T, a[part].T, out[part].T)
            if between_chunks is not None:
                between_chunks()
        return out[:, self._perm]

    def configurations(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return Pinocchio's configuration of each row of joint positions (N, n -> N, nq)."""
        c = self._cmap
        config = np.empty((q.shape[0], self._nq))
        config[:] = self._neutral
        config[:, c['q_scalar']] = q[:, c['q_scalar_src']]
        if c['q_angle_src'].size:
            angle = q[:, c['q_angle_src']]
            config[:, c['q_cos']] = np.cos(angle)
            config[:, c['q_sin']] = np.sin(angle)
        return config

    def _to_model(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        out = np.zeros((x.shape[0], self._nv))
        out[:, self._perm] = x
        return out
