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

"""A planned trajectory as arrays in the model's joint order, checked point by point.

A planner hands over joint names in its own order (possibly with joints the model does
not serve, e.g. a gripper's) and, per point, positions, velocities and accelerations for
every name and a time from start. :func:`from_points` keeps the model's joints, reorders
them to the model's order and refuses what cannot be served, naming the joint and the
0-based point index: a model joint missing, a name given twice, an array of the wrong
length, a non-finite value of a served joint, times that do not strictly increase, no
points at all. Values of joints the model does not serve are not looked at.

Stretching by k >= 1 runs the same path k times slower: every time is multiplied by k,
velocities are divided by k and accelerations by k^2 (:meth:`Trajectory.stretched`).
"""

import dataclasses
from typing import Dict
from typing import Optional
from typing import Sequence
from typing import Tuple
from typing import Union

import numpy as np
from numpy.typing import ArrayLike
from numpy.typing import NDArray

from manip_dynamics.core.errors import DynamicsError
from manip_dynamics.core.values import FloatSequence

#: The per-point arrays every point must carry, in message order.
ARRAYS = ('positions', 'velocities', 'accelerations')

#: One per-point array as a planner gives it: N rows of one value per joint name, or an
#: (N, len(names)) array.
PointValues = Union[Sequence[FloatSequence], NDArray[np.float64]]


class TrajectoryError(DynamicsError):
    """A trajectory that cannot be served.

    Attributes:
        point: The 0-based index of the offending point (None: not one point's fault).
        joint: The offending joint name (None: not one joint's fault).
    """

    def __init__(self, text: str, point: Optional[int] = None, joint: Optional[str] = None):
        self.point = point
        self.joint = joint
        super().__init__(text)


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """Points of a trajectory in one joint order (arrays are read-only).

    Attributes:
        joints: Joint names, the column order of q, qd and qdd.
        t: Time from start of each point [s], strictly increasing, shape (N,).
        q: Positions [rad or m], shape (N, n).
        qd: Velocities [rad/s or m/s], shape (N, n).
        qdd: Accelerations [rad/s^2 or m/s^2], shape (N, n).
    """

    joints: Tuple[str, ...]
    t: NDArray[np.float64]
    q: NDArray[np.float64]
    qd: NDArray[np.float64]
    qdd: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ('t', 'q', 'qd', 'qdd'):
            array = np.array(getattr(self, name), dtype=float)
            array.flags.writeable = False
            object.__setattr__(self, name, array)

    @property
    def points(self) -> int:
        """Number of points N."""
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """Time from the first point to the last [s]."""
        return float(self.t[-1] - self.t[0])

    def stretched(self, k: float) -> 'Trajectory':
        """Return the same path run k times slower (t k, qd / k, qdd / k^2).

        Args:
            k: The stretch, finite and > 0 (1: unchanged).
        """
        if not (np.isfinite(k) and k > 0.0):
            raise TrajectoryError(f'stretch must be finite and > 0, got {k!r}')
        return Trajectory(self.joints, self.t * k, self.q, self.qd / k, self.qdd / (k * k))


def from_points(joints: Sequence[str], names: Sequence[str], positions: PointValues,
                velocities: PointValues, accelerations: PointValues,
                times: ArrayLike) -> Trajectory:
    """Check a trajectory given in the planner's joint order; return it in ``joints`` order.

    Args:
        joints: The model's joints (the order of the result); each must be in ``names``.
        names: The trajectory's joint names (any order; names not in ``joints`` are
            ignored).
        positions, velocities, accelerations: Per point, one value per entry of
            ``names``: a sequence of N sequences, or an (N, len(names)) array.
        times: Time from start of each point [s], N values.

    Raises:
        TrajectoryError: no points, a name twice, a model joint missing, an array of the
            wrong length, a non-finite value of a served joint, times not strictly
            increasing (the message names the point and the joint).
    """
    joints = tuple(joints)
    names = list(names)
    t = np.asarray(times, dtype=float).reshape(-1)
    count = t.size
    if count == 0:
        raise TrajectoryError('the trajectory has no points')
    where: Dict[str, int] = {}
    for i, name in enumerate(names):
        if name in where:
            raise TrajectoryError(f"joint_names: '{name}' appears twice (entries "
                                  f'{where[name]} and {i})', joint=name)
        where[name] = i
    missing = [name for name in joints if name not in where]
    if missing:
        raise TrajectoryError(f"joint_names: model joint '{missing[0]}' is missing"
                              + (f' (and {len(missing) - 1} more: {missing[1:]})'
                                 if len(missing) > 1 else ''), joint=missing[0])
    idx = np.array([where[name] for name in joints], dtype=np.intp)
    arrays = [_gathered(label, values, count, len(names), idx, joints)
              for label, values in zip(ARRAYS, (positions, velocities, accelerations))]
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        i = int(bad[0])
        raise TrajectoryError(f'point {i}: time_from_start is not finite ({t[i]})', point=i)
    step = np.diff(t)
    bad = np.flatnonzero(~(step > 0.0))
    if bad.size:
        i = int(bad[0]) + 1
        raise TrajectoryError(f'point {i}: time_from_start {t[i]:.9g} s is not after point '
                              f"{i - 1}'s {t[i - 1]:.9g} s (times must strictly increase)",
                              point=i)
    return Trajectory(joints, t, *arrays)


def _gathered(label: str, values: PointValues, count: int, width: int,
              idx: NDArray[np.intp], joints: Tuple[str, ...]) -> NDArray[np.float64]:
    """Return one per-point array's served columns as an (N, n) array, checked."""
    array = values if isinstance(values, np.ndarray) else None
    if array is None:
        rows = list(values)
        if len(rows) != count:
            raise TrajectoryError(f'{label}: {len(rows)} points of {label} for {count} '
                                  'times')
        for i, row in enumerate(rows):
            if len(row) != width:
                raise TrajectoryError(f'point {i}: {label} has {len(row)} entries for '
                                      f'{width} joint_names', point=i)
        array = np.array(rows, dtype=float).reshape(count, width)
    elif array.shape != (count, width):
        if array.ndim == 2 and array.shape[0] == count and count:
            # Every point has the same, wrong number of entries: name the first.
            raise TrajectoryError(f'point 0: {label} has {array.shape[1]} entries for '
                                  f'{width} joint_names', point=0)
        raise TrajectoryError(f'{label}: shape {array.shape}, expected ({count}, {width})')
    out = np.asarray(array, dtype=float)[:, idx]
    finite = np.isfinite(out)
    if not finite.all():
        i, j = (int(x) for x in np.argwhere(~finite)[0])
        raise TrajectoryError(f"point {i}: {label} of '{joints[j]}' is not finite "
                              f'({out[i, j]})', point=i, joint=joints[j])
    return out
