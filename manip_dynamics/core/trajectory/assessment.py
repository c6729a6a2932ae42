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

"""Everything said about one planned trajectory: its efforts, its check, a retimed path.

:func:`assess` is what the node and ``dynamics_trajectory`` run per trajectory: the
efforts at every point, the check against the effort limits with the uniform time scale,
and, when asked and needed, a retimed trajectory that fits: the uniform stretch when
1 < time_scale < inf, or the time-optimal retiming (``retiming='time_optimal'``) when the
input exceeds an effort or URDF velocity limit, or always when it may run faster than
planned.
"""

import dataclasses
import math
from typing import Callable
from typing import List
from typing import Optional
from typing import Tuple

import numpy as np
from numpy.typing import NDArray

from manip_dynamics.core.errors import InvalidParameterError
from manip_dynamics.core.trajectory import fit
from manip_dynamics.core.trajectory.efforts import PathDynamics
from manip_dynamics.core.trajectory.points import Trajectory

#: The retiming modes.
RETIMINGS = ('uniform', 'time_optimal')


@dataclasses.dataclass(frozen=True)
class Assessment:
    """The answers for one trajectory.

    Attributes:
        trajectory: The input, in the model's joint order.
        efforts: tau at each of its points [N·m or N], shape (N, n).
        check: The verdict (:class:`~manip_dynamics.core.trajectory.fit.TrajectoryCheck`).
        level: The level to report (the check's).
        message: One line: the check's message and what the retiming found.
        worst_velocity_ratio: max |qd| / URDF velocity limit over the input (0: no limit).
        retimed: The retimed trajectory, or None when none is offered.
        retimed_efforts: Its efforts, all within the limits, or None.
        retimed_duration: Its duration [s] for a time-optimal retiming (inf if none fits),
            else None.
    """

    trajectory: Trajectory
    efforts: NDArray[np.float64]
    check: fit.TrajectoryCheck
    level: int
    message: str
    worst_velocity_ratio: float
    retimed: Optional[Trajectory]
    retimed_efforts: Optional[NDArray[np.float64]]
    retimed_duration: Optional[float]

    def values(self) -> List[Tuple[str, str]]:
        """Return the (key, value) pairs to report, values as text."""
        values = self.check.values()
        values.append(('worst_velocity_ratio', repr(self.worst_velocity_ratio)))
        if self.retimed_duration is not None:
            values.append(('retimed_duration', repr(self.retimed_duration)))
        return values


def velocity_ratio(trajectory: Trajectory, limits: NDArray[np.float64]) -> float:
    """Return max |qd| / velocity limit over the trajectory (0 when no joint is limited)."""
    limited = np.isfinite(limits)
    if not limited.any():
        return 0.0
    return float(np.max(np.abs(trajectory.qd[:, limited]) / limits[limited]))


def assess(dynamics: PathDynamics, trajectory: Trajectory, warn_ratio: float = 0.9,
           retiming: str = 'uniform', no_faster_than_planned: bool = True,
           between_chunks: Optional[Callable[[], None]] = None) -> Assessment:
    """Compute a trajectory's efforts, check them and retime it as ``retiming`` says.

    Args:
        dynamics: The model's batched dynamics (friction, payload and limits as they are
            to be judged).
        trajectory: In ``dynamics``' joint order.
        warn_ratio: WARN above this share of an effort limit.
        retiming: 'uniform' or 'time_optimal'.
        no_faster_than_planned: For 'time_optimal': never faster than planned; when False
            a retimed trajectory is offered for any input.
        between_chunks: Called between batches of the work.

    Raises:
        InvalidParameterError: an unknown retiming.
    """
    if retiming not in RETIMINGS:
        raise InvalidParameterError('retiming', retiming, f'must be one of {list(RETIMINGS)}')
    split = dynamics.split(trajectory, between_chunks)
    efforts = split.efforts()
    check = fit.check(trajectory, split, dynamics.effort_limits, warn_ratio, efforts)
    speed = velocity_ratio(trajectory, dynamics.velocity_limits)
    message = check.message
    retimed = retimed_efforts = retimed_duration = None
    k = check.time_scale.k
    if retiming == 'uniform':
        if 1.0 < k < math.inf:
            stretch, retimed_efforts = fit.fitted_efforts(split, dynamics.effort_limits, k)
            retimed = trajectory.stretched(stretch)
    else:
        if speed > 1.0:
            message += f'; exceeds a URDF velocity limit ({100.0 * speed:.1f} %)'
        if check.worst_ratio > 1.0 or speed > 1.0 or not no_faster_than_planned:
            # toppra and scipy take seconds to import: only once a time-optimal retiming is
            # asked for (in the node, on its worker thread).
            from manip_dynamics.core.trajectory import retiming as retiming_module
            try:
                result = retiming_module.time_optimal(dynamics, trajectory,
                                                      no_faster_than_planned, True,
                                                      between_chunks, split)
            except retiming_module.RetimingError as err:
                retimed_duration = math.inf
                message += f'; time-optimal retiming: {err}'
            else:
                retimed, retimed_efforts = result.trajectory, result.efforts
                retimed_duration = result.duration
                uniform = k * trajectory.duration
                message += f'; time-optimal retiming takes {result.duration:.3f} s'
                if result.method == 'uniform':
                    message += ' (the uniform stretch within the velocity limits: faster here)'
                if k == 1.0 and uniform > 0.0:
                    message += f' ({result.duration / uniform:.2f} of the planned duration)'
                elif math.isfinite(uniform) and uniform > 0.0:
                    message += f' ({result.duration / uniform:.2f} of the uniform stretch)'
    return Assessment(trajectory, efforts, check, check.level, message, speed, retimed,
                      retimed_efforts, retimed_duration)
